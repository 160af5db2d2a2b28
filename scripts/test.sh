#!/usr/bin/env bash
# Runs every test of the project on a fresh machine, installing what it needs first:
# the Cortex-M target (rustup), the pinned Python packages (a local .venv), then
#   fmt, clippy, the Rust tests, the no_std firmware build, the fuzz smoke (nightly and cargo-fuzz,
#   installed if missing), and the flight tests over real UDP.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "toolchain: thumbv7em-none-eabihf target, rustfmt, clippy"
rustup target add thumbv7em-none-eabihf >/dev/null
rustup component add rustfmt clippy >/dev/null 2>&1 || true

step "python: .venv with gcs-scripts/requirements.txt"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r gcs-scripts/requirements.txt
# MAVProxy without its GUI dependencies (gcs-scripts/requirements.txt says why).
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -r gcs-scripts/requirements-mavproxy.txt
# MAVSDK-Python 3.x (gRPC) in a venv of its own, for the 3.x flight tests (uauv.harness.run_mavsdk3).
if [ ! -x .venv-mavsdk3/bin/python ]; then
  python3 -m venv .venv-mavsdk3
fi
.venv-mavsdk3/bin/python -m pip install --quiet --disable-pip-version-check -r gcs-scripts/requirements-mavsdk3.txt

# The live view's browser test (tests/test_view.py): Debian's chromium, driven by Playwright
# (pinned in gcs-scripts/requirements.txt) through executable_path; never `playwright install`.
if ! command -v chromium >/dev/null; then
  step "chromium for the browser test of the live view"
  apt-get update -qq && apt-get install -y -qq chromium >/dev/null
fi

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "firmware-core: no_std build and link check for thumbv7em-none-eabihf"
cargo build -p firmware-core --target thumbv7em-none-eabihf --no-default-features --features embedded
(cd firmware-check && cargo build --release --target thumbv7em-none-eabihf)

step "PIL: qemu-system-arm and the firmware-pil image for QEMU's netduinoplus2 (docs/pil.md)"
if ! command -v qemu-system-arm >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && apt-get install -y -qq qemu-system-arm >/dev/null
  else
    sudo apt-get update -qq && sudo apt-get install -y -qq qemu-system-arm >/dev/null
  fi
fi
(cd firmware-pil && cargo fmt -- --check \
  && CARGO_TARGET_DIR=../target/pil cargo clippy --release -- -D warnings \
  && CARGO_TARGET_DIR=../target/pil cargo build --release)

step "cargo test (release: the physics and closed-loop tests fly many simulated seconds)"
cargo test --workspace --release

step "benchmarks compile (run them with: cargo bench)"
cargo bench --workspace --no-run

step "fuzz smoke: every fuzz target on its committed seeds, then 3 s of mutation (scripts/fuzz.sh --smoke)"
./scripts/fuzz.sh --smoke

step "flight tests over real UDP (pytest, pymavlink, MAVSDK)"
cargo build --release -p sitl
if compgen -G "tests/test_*.py" >/dev/null; then
  .venv/bin/python -m pytest tests -q -p no:cacheprovider "$@"
else
  echo "no flight tests yet"
fi
