#!/usr/bin/env bash
# The README's test command: installs what is missing (Debian 12), configures,
# builds everything, runs the whole ctest suite, then the static checks
# (clang-tidy + Clang's -Wthread-safety, scripts/static_check.sh).
# Usage: bash scripts/test.sh
# Environment: BUILD_DIR (default build), JOBS (default: number of cores).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$JOBS"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" --timeout 600
BUILD_DIR="$BUILD_DIR" JOBS="$JOBS" bash scripts/static_check.sh
