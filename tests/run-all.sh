#!/usr/bin/env bash
# Runs every check of EC Studio: installs what is missing, then formatting, clippy with
# -D warnings, the browser app's type check and unit tests (Vitest), the whole Rust test suite
# (unit, end-to-end, the PyPI mcap reader check) in one release build, and the browser test of
# the whole teaching loop (headless Chromium; screenshots in target/figures/browser).
# CI (.ci/run) calls exactly this.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash server/scripts/setup.sh
echo "== web: tsc --noEmit, vitest" >&2
(cd web && npm run --silent check && npx vitest run --reporter=dot)
echo "== cargo fmt --check" >&2
cargo fmt --all -- --check
echo "== cargo clippy -D warnings" >&2
cargo clippy --workspace --all-targets --release -- -D warnings
echo "== cargo test" >&2
cargo test --workspace --release
echo "== browser test (tests/browser/loop.mjs)" >&2
node tests/browser/loop.mjs
