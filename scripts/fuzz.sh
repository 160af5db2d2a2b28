#!/usr/bin/env bash
# Runs every fuzz target (docs/fuzzing.md): the cargo-fuzz (libFuzzer) targets of fuzz/ and the
# atheris target of the Python .plan reader.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]   each target for SECONDS (default 60), all by default
#   FUZZ_RUNS=N scripts/fuzz.sh             each target for N executions instead
#   scripts/fuzz.sh --smoke                 CI: build all, every committed seed and 3 s of
#                                           mutation per target, scratch corpora only
#
# Installs what it needs: the nightly toolchain (rustup) and cargo-fuzz (crates.io), and for the
# Python target a virtual environment fuzz/.venv with fuzz/requirements.txt. Any that cannot be
# installed is an error, never a skip. Seeds are read from fuzz/corpus/<target> (never written);
# what a run finds goes to fuzz/work/<target> (kept between runs; --smoke uses a temporary one).
# A crash stops the run with the input in fuzz/artifacts/<target>/ and exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."

# The cargo-fuzz targets (fuzz/Cargo.toml) and the Python one.
RUST_TARGETS=(frame_parser autopilot vehicle_toml param_store_toml scenario_toml controller_toml
              replay_csv campaign_toml)
PY_TARGETS=(plan_reader)
# Largest input per target (libFuzzer -max_len): a few datagrams, a file of the kind.
declare -A MAX_LEN=([autopilot]=1024 [frame_parser]=2048)

smoke=0
seconds=60
if [ "${1:-}" = "--smoke" ]; then
  smoke=1
  seconds=3
  shift
elif [[ "${1:-}" =~ ^[0-9]+$ ]]; then
  seconds=$1
  shift
fi
want=("$@")
if [ ${#want[@]} -eq 0 ] && [ $smoke -eq 1 ]; then
  # The .plan reader's CI smoke is its hypothesis property test in the pytest pass
  # (tests/test_plan_fuzz.py); atheris runs it here only for the long runs.
  want=("${RUST_TARGETS[@]}")
elif [ ${#want[@]} -eq 0 ]; then
  want=("${RUST_TARGETS[@]}" "${PY_TARGETS[@]}")
fi
for t in "${want[@]}"; do
  if [[ ! " ${RUST_TARGETS[*]} ${PY_TARGETS[*]} " =~ " $t " ]]; then
    echo "fuzz.sh: no target $t (targets: ${RUST_TARGETS[*]} ${PY_TARGETS[*]})" >&2
    exit 2
  fi
done

step() { printf '\n==> %s\n' "$*"; }

step "toolchain: nightly and cargo-fuzz"
if ! rustup run nightly rustc --version >/dev/null 2>&1; then
  rustup toolchain install nightly --profile minimal
fi
rustup run nightly rustc --version
if ! cargo fuzz --version >/dev/null 2>&1; then
  cargo install cargo-fuzz --version 0.13.2 --locked
fi
cargo fuzz --version

if [ $smoke -eq 1 ]; then
  step "cargo fmt --check (fuzz/, its own workspace)"
  (cd fuzz && cargo fmt --check)
fi

step "build every fuzz target (nightly, sanitizer coverage, debug assertions, no ASan)"
# Safe Rust (firmware-core denies unsafe): the bugs to find are panics, overflow, non-finite
# values and broken invariants, which debug assertions and the targets' checks catch; ASan would
# halve the executions for nothing the compiler does not already rule out.
(cd fuzz && cargo +nightly fuzz build --sanitizer none --debug-assertions)
bin=fuzz/target/x86_64-unknown-linux-gnu/release

scratch=""
if [ $smoke -eq 1 ]; then
  scratch=$(mktemp -d)
  trap 'rm -rf "$scratch"' EXIT
fi
limit=(-max_total_time="$seconds")
if [ -n "${FUZZ_RUNS:-}" ] && [ $smoke -eq 0 ]; then
  limit=(-runs="$FUZZ_RUNS")
fi

summary=()
for t in "${want[@]}"; do
  [[ " ${RUST_TARGETS[*]} " =~ " $t " ]] || continue
  step "fuzz $t (${limit[*]})"
  work=${scratch:-fuzz/work}/$t
  mkdir -p "$work" "fuzz/artifacts/$t"
  args=("${limit[@]}" -dict="fuzz/dict/$t.dict" -artifact_prefix="fuzz/artifacts/$t/"
        -print_final_stats=1)
  if [ -n "${MAX_LEN[$t]:-}" ]; then
    args+=(-max_len="${MAX_LEN[$t]}")
  fi
  log=$(mktemp)
  if ! "$bin/$t" "${args[@]}" "$work" "fuzz/corpus/$t" 2>&1 | tee "$log" | grep --line-buffered -E 'INITED|DONE|ERROR|panicked|Test unit|stat::'; then
    :
  fi
  if grep -qE 'ERROR: libFuzzer|Test unit written|panicked' "$log"; then
    tail -40 "$log"
    echo "fuzz.sh: $t FAILED (input in fuzz/artifacts/$t/)" >&2
    exit 1
  fi
  if ! grep -q 'DONE' "$log"; then
    tail -40 "$log"
    echo "fuzz.sh: $t did not finish" >&2
    exit 1
  fi
  summary+=("$t: $(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | grep -oE '[0-9]+') executions, $(grep DONE "$log" | grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9A-Za-z]+')")
  rm -f "$log"
done

for t in "${want[@]}"; do
  [[ " ${PY_TARGETS[*]} " =~ " $t " ]] || continue
  step "fuzz $t (atheris)"
  if [ ! -x fuzz/.venv/bin/python ]; then
    python3 -m venv fuzz/.venv
  fi
  fuzz/.venv/bin/python -m pip install --quiet --disable-pip-version-check -r fuzz/requirements.txt
  work=${scratch:-fuzz/work}/$t
  mkdir -p "$work" "fuzz/artifacts/$t"
  log=$(mktemp)
  if ! fuzz/.venv/bin/python fuzz/plan_reader.py "${limit[@]}" -dict=fuzz/dict/$t.dict \
      -artifact_prefix="fuzz/artifacts/$t/" -print_final_stats=1 "$work" "fuzz/corpus/$t" \
      2>&1 | tee "$log" | grep --line-buffered -E 'INITED|DONE|ERROR|Test unit|stat::|Traceback'; then
    :
  fi
  if grep -qE 'ERROR: libFuzzer|Test unit written|Traceback|Uncaught' "$log" || ! grep -q DONE "$log"; then
    tail -40 "$log"
    echo "fuzz.sh: $t FAILED (input in fuzz/artifacts/$t/)" >&2
    exit 1
  fi
  summary+=("$t: $(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | grep -oE '[0-9]+') executions, $(grep DONE "$log" | grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9A-Za-z]+')")
  rm -f "$log"
done

step "fuzz summary"
printf '%s\n' "${summary[@]}"
