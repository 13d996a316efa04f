#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan) in a build folder of their own, makes
# their seed corpora from the project's own outputs (a synthetic clip of `expcap synth` and the
# files the expcap commands write from it), and runs every target (fuzz/README.md).
#
#   bash scripts/fuzz.sh [--runs N] [--time S] [--seed S] [--only NAME,...] [--bin EXPCAP] [BUILD_DIR]
#     --runs N   executions per target (default 1000000)
#     --time S   instead: S seconds per target
#     --seed S   libFuzzer's random seed (default: a new one each run). CI runs --runs 20000 --seed 1:
#                the same inputs every time, so CI's verdict does not depend on luck or load; the
#                exploring is done by the long runs without a seed
#     --only     a comma-separated subset of targets (track_csv, shapes_json, pts, motion_json, ...)
#     --bin      the expcap program that makes the seeds (default build/cli/expcap, the default
#                Release build; it is built there if missing)
#     BUILD_DIR  default build-fuzz
# Prints one line a target (executions, seconds, corpus size, result) and writes the same table
# to BUILD_DIR/fuzz-summary.txt; a crashing input is kept in BUILD_DIR/fuzz-findings/. Exit
# status 1 if any target found something.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
RUNS=1000000
TIME=""
SEED=""
ONLY=""
BIN=""
BUILD=build-fuzz
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS=$2; shift 2 ;;
    --time) TIME=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    --only) ONLY=$2; shift 2 ;;
    --bin) BIN=$2; shift 2 ;;
    -h|--help) sed -n 2,19p "$0"; exit 0 ;;
    *) BUILD=$1; shift ;;
  esac
done
JOBS=${JOBS:-$(nproc)}
# The build folder as an absolute path (a relative one is relative to the project root).
BUILD_DIR=$(realpath -m "$BUILD")
TARGETS=(track_csv shapes_json pts motion_json expression_json library_json library_csv video
         batch_manifest landmarks_csv shape_model_json eigenspace_json mouth_population_json
         shape_cascade)
if [ -n "$ONLY" ]; then IFS=, read -r -a TARGETS <<< "$ONLY"; fi

# --- build -------------------------------------------------------------------------------------
CC=clang CXX=clang++ cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DEXPCAP_BUILD_FUZZ=ON \
  -DEXPCAP_BUILD_TESTS=OFF -DEXPCAP_BUILD_BENCH=OFF > "$BUILD.configure.log" 2>&1 \
  || { cat "$BUILD.configure.log"; exit 1; }
cmake --build "$BUILD" -j"$JOBS" --target fuzzers

# --- seeds ---------------------------------------------------------------------------------------
if [ -z "$BIN" ]; then
  BIN=build/cli/expcap
  if [ ! -x "$BIN" ]; then
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.configure.log 2>&1
    cmake --build build -j"$JOBS" --target expcap
  fi
fi
BIN=$(realpath "$BIN")
SEEDS=$BUILD_DIR/fuzz-seeds
bash "$ROOT/fuzz/make_seeds.sh" "$BIN" "$SEEDS"

# --- run -----------------------------------------------------------------------------------------
CORPUS=$BUILD_DIR/fuzz-corpus
FINDINGS=$BUILD_DIR/fuzz-findings
LOGS=$BUILD_DIR/fuzz-logs
mkdir -p "$CORPUS" "$FINDINGS" "$LOGS"
SUMMARY=$BUILD_DIR/fuzz-summary.txt
: > "$SUMMARY"
failed=0
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
printf '%-16s %12s %9s %8s %s\n' target executions seconds corpus result | tee -a "$SUMMARY"
for t in "${TARGETS[@]}"; do
  exe=$BUILD_DIR/fuzz/fuzz_$t
  [ -x "$exe" ] || { echo "no fuzz target $t" >&2; exit 1; }
  mkdir -p "$CORPUS/$t" "$SEEDS/$t"
  # Video inputs are whole containers; for the text files libFuzzer picks the length from the seeds.
  max_len=(); [ "$t" = video ] && max_len=(-max_len=131072)
  limit=(-runs="$RUNS"); [ -n "$TIME" ] && limit=(-max_total_time="$TIME")
  [ -n "$SEED" ] && limit+=(-seed="$SEED")
  start=$(date +%s.%N)
  set +e
  "$exe" "$CORPUS/$t" "$SEEDS/$t" "${limit[@]}" "${max_len[@]}" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$FINDINGS/$t-" > "$LOGS/$t.log" 2>&1
  rc=$?
  set -e
  seconds=$(echo "$(date +%s.%N) - $start" | bc)
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$LOGS/$t.log" | grep -o '[0-9]*$' | tail -1)
  [ -z "$execs" ] && execs=$(grep -o '#[0-9]*' "$LOGS/$t.log" | tail -1 | tr -d '#')
  result=ok
  if [ $rc -ne 0 ]; then
    result="FINDING (rc $rc, see $LOGS/$t.log)"
    failed=1
  fi
  printf '%-16s %12s %9.0f %8s %s\n' "$t" "${execs:-?}" "$seconds" "$(ls "$CORPUS/$t" | wc -l)" \
    "$result" | tee -a "$SUMMARY"
done
exit $failed
