#!/usr/bin/env bash
# Runs the studio: installs what is missing, builds, and starts `studio serve` with the
# simulated cell (paced to the wall clock). Extra arguments go to `studio serve`
# (e.g. --addr 0.0.0.0:8080). Prints the URL to open.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$root"
bash server/scripts/setup.sh
cargo build --release -p studio-server --bin studio
exec "$root/target/release/studio" serve "$@"
