#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer run of the engine's and the
# simulator's unit tests (core/, sim/): a Debug build with
# -fsanitize=address,undefined in build-asan/, then those test binaries.
# Usage: bash scripts/sanitize.sh [--all]   (--all: every ctest test, server
# and integration included; slow: ~3x the plain suite)
# Environment: BUILD_DIR (default build-asan), JOBS (default: number of cores).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-asan}
JOBS=${JOBS:-$(nproc)}
FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DFLOC_BUILD_BENCHMARKS=OFF \
  -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
if [[ "${1:-}" == "--all" ]]; then
  cmake --build "$BUILD_DIR" -j "$JOBS"
  ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" --timeout 1800
else
  cmake --build "$BUILD_DIR" -j "$JOBS" --target floc_core_test floc_sim_test
  "$BUILD_DIR/core/floc_core_test"
  "$BUILD_DIR/sim/floc_sim_test"
fi
echo "sanitize: clean"
