#!/usr/bin/env bash
# The sanitizer stage of CI (issue 12): the libraries, the expcap program and every test built with
# AddressSanitizer + UndefinedBehaviorSanitizer + _GLIBCXX_ASSERTIONS (-O1, no debug info, no
# benchmarks, no fuzzers) in a build folder of its own, then the whole test suite through ctest.
# Any finding fails: UBSan does not recover, ASan and LSan abort the process, and the tests that
# run the expcap program fail on a sanitizer report in its stderr (tests/support).
#
#   bash scripts/sanitize.sh [BUILD_DIR]        (default build-sanitize; JOBS=N, default nproc)
#
# dlib, OpenCV, FFmpeg and the other Debian libraries are not instrumented: ASan still sees their
# heap through its malloc, LSan may report allocations they keep on purpose; the suppressions in
# scripts/sanitizers/ are scoped to those libraries (each says why).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build-sanitize}
JOBS=${JOBS:-$(nproc)}
SUPP="$PWD/scripts/sanitizers"

cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DEXPCAP_SANITIZE=ON -DEXPCAP_BUILD_BENCH=OFF \
  > "$BUILD.configure.log" 2>&1 || { cat "$BUILD.configure.log"; exit 1; }

export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=0:abort_on_error=0:halt_on_error=1:print_summary=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$SUPP/ubsan.supp"
export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"

# The build runs the test binaries once (gtest test discovery), under the same options.
cmake --build "$BUILD" -j"$JOBS"
ctest --test-dir "$BUILD" -j"$JOBS" --output-on-failure ${EXPCAP_SANITIZE_CTEST_ARGS:-}
