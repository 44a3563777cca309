#!/usr/bin/env bash
# Runs every check of EC Studio: installs what is missing, then formatting, clippy with
# -D warnings, and the whole test suite (unit, end-to-end, the PyPI mcap reader check) in one
# release build. CI (.ci/run) calls exactly this.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
bash server/scripts/setup.sh
echo "== cargo fmt --check" >&2
cargo fmt --all -- --check
echo "== cargo clippy -D warnings" >&2
cargo clippy --workspace --all-targets --release -- -D warnings
echo "== cargo test" >&2
cargo test --workspace --release
