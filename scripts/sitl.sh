#!/usr/bin/env bash
# Runs the SITL: the default vehicle (params/chen2019.toml) floating at home, MAVLink 2 on UDP in PX4
# SITL's convention (sends to 127.0.0.1:14550 and :14540, answers on 18570 and 14580). Extra arguments
# go to `sitl run`, e.g. --speedup 20, --instance 1, -w; see `sitl run --help` and docs/sitl.md.
# Ctrl-C stops it cleanly; logs are in sitl-data/<instance>/logs/.
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run --release -q -p sitl -- run "$@"
