#!/usr/bin/env bash
# Runs the SITL with the default vehicle. Extra arguments go to `sitl run` (see `sitl run --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run --release -q -p sitl -- run "$@"
