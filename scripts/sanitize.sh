#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer run of the engine's and the
# simulator's unit tests (core/, sim/): a Debug build with
# -fsanitize=address,undefined in build-asan/, then those test binaries.
# Usage: bash scripts/sanitize.sh [--all | --tsan]
#   --all: every ctest test, server and integration included (slow: ~3x the
#          plain suite)
#   --tsan: ThreadSanitizer instead, over the concurrency tests: the thread
#          pool, the server's handlers (pipelined streams, overload) and the
#          integration tests with concurrent sessions, uploads and drains
#          (build dir build-tsan)
# Environment: BUILD_DIR (default build-asan), JOBS (default: number of cores).
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}
if [[ "${1:-}" == "--tsan" ]]; then
  BUILD_DIR=${BUILD_DIR:-build-tsan}
  FLAGS="-fsanitize=thread -fno-omit-frame-pointer"
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFLOC_BUILD_BENCHMARKS=OFF \
    -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread"
  cmake --build "$BUILD_DIR" -j "$JOBS" --target floc_core_test floc_server_test \
    floc_integration_test floc-synth flocd
  export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
  "$BUILD_DIR/core/floc_core_test" --gtest_filter='ThreadPool*:Parallel*:RayTable*'
  "$BUILD_DIR/server/floc_server_test"
  "$BUILD_DIR/tests/floc_integration_test" \
    --gtest_filter='ServiceTest.ConcurrentSessions:ServiceTest.NewVersionDoesNotBreakRunningSession:ServiceTest.CancelledUploadLeavesNoEntry:ServiceTest.ShutdownDrainsWithThePortOpen:ServiceTest.ShutdownReportsNotServingAndRefusesNewCalls:ServiceTest.HealthAndIdleExpiry:BadInputTest.SessionCapAndDeleteInUse'
  echo "sanitize --tsan: clean"
  exit 0
fi
BUILD_DIR=${BUILD_DIR:-build-asan}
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
