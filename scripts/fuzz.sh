#!/usr/bin/env bash
# libFuzzer runs of floc's fuzz targets (tests/fuzz: floorplan parsers,
# ray-table cache loading, frame decoding, the server's proto conversions)
# with AddressSanitizer + UndefinedBehaviorSanitizer, each for a bounded time.
# A Clang build in build-fuzz/ (FLOC_FUZZ=ON); each target starts from its
# checked-in corpus (tests/fuzz/corpus/<target>, read only) and writes new
# inputs and any crash to out/fuzz/<target>/. Any crash fails the script;
# copy the crashing input into the corpus so the ctest replay keeps it.
# Usage: bash scripts/fuzz.sh [SECONDS_PER_TARGET (default 60)] [target ...]
# Environment: BUILD_DIR (default build-fuzz), JOBS (default: number of cores).
# Not part of CI. Measured here (2 cores): the Clang build ~4.5 min, then
# SECONDS_PER_TARGET per target (60 s each: 0.1-1.4 M runs, no crash).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
shift || true
TARGETS=("$@")
[[ ${#TARGETS[@]} -eq 0 ]] && TARGETS=(floorplan ray_table frame_decode proto)
BUILD_DIR=${BUILD_DIR:-build-fuzz}
JOBS=${JOBS:-$(nproc)}
SAN="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DFLOC_FUZZ=ON -DFLOC_WERROR=OFF \
  -DFLOC_BUILD_BENCHMARKS=OFF -DCMAKE_CXX_FLAGS="$SAN -fsanitize=fuzzer-no-link" \
  -DCMAKE_EXE_LINKER_FLAGS="$SAN" >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS" --target "${TARGETS[@]/#/floc_fuzz_}"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
status=0
for t in "${TARGETS[@]}"; do
  out="out/fuzz/$t"
  mkdir -p "$out/corpus"
  echo "fuzz: $t for ${SECONDS_PER_TARGET} s"
  # -rss_limit_mb / -timeout: an input that allocates > 2 GB or runs > 10 s
  # is a finding too. The work corpus comes first, so new inputs land there.
  if ! "$BUILD_DIR/tests/fuzz/floc_fuzz_$t" "$out/corpus" "tests/fuzz/corpus/$t" \
      -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -timeout=10 \
      -artifact_prefix="$out/" -print_final_stats=1 >"$out/log.txt" 2>&1; then
    echo "fuzz: $t FOUND A CRASH (see $out/log.txt and $out/crash-*)" >&2
    status=1
  fi
  grep -E "stat::number_of_executed_units|stat::new_units_added|cov:" "$out/log.txt" | tail -3 || true
done
[[ $status -eq 0 ]] && echo "fuzz: no crashes"
exit $status
