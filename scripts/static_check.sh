#!/usr/bin/env bash
# clang-tidy (checks in .clang-tidy) plus Clang's thread-safety analysis
# (-Wthread-safety: every ABSL_GUARDED_BY / ABSL_EXCLUSIVE_LOCKS_REQUIRED is
# verified) over each of floc's translation units, using the compile commands
# of an existing build. Any finding fails. Run by scripts/test.sh after ctest,
# and by hand: bash scripts/static_check.sh [file.cc ...]
# Environment: BUILD_DIR (default build; must have been configured, and built
# far enough that the generated protobuf headers exist), JOBS (default: cores).
# Takes ~8 s of CPU per file: 638-738 s for the 144 files on 2 cores (measured in
# the fresh-clone CI runs of 2026-12-17).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
CLANG_TIDY=${CLANG_TIDY:-clang-tidy}
if ! command -v "$CLANG_TIDY" >/dev/null; then
  echo "static_check: $CLANG_TIDY not found (apt install clang-tidy)" >&2
  exit 1
fi
if [[ ! -f "$BUILD_DIR/compile_commands.json" ]]; then
  echo "static_check: $BUILD_DIR/compile_commands.json missing (configure with cmake first)" >&2
  exit 1
fi
files=("$@")
if [[ ${#files[@]} -eq 0 ]]; then
  # Our own sources only: not the generated protobuf code under the build dir.
  mapfile -t files < <(/usr/bin/python3 - "$BUILD_DIR" <<'PY'
import json, os, sys
root = os.getcwd()
build = os.path.realpath(sys.argv[1])
for entry in json.load(open(os.path.join(sys.argv[1], "compile_commands.json"))):
    f = os.path.realpath(os.path.join(entry["directory"], entry["file"]))
    if f.startswith(root + os.sep) and not f.startswith(build + os.sep):
        print(os.path.relpath(f, root))
PY
  )
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
start=$(date +%s)
# -Wno-unknown-warning-option: the compile commands are GCC's (-Wshadow=local).
if ! printf '%s\n' "${files[@]}" | xargs -P "$JOBS" -n 1 "$CLANG_TIDY" -p "$BUILD_DIR" --quiet \
  --extra-arg=-Wthread-safety --extra-arg=-Wno-unknown-warning-option >"$log" 2>&1; then
  grep -E "(warning|error):" "$log" | sort -u >&2 || cat "$log" >&2
  echo "static_check: findings above (clang-tidy, .clang-tidy checks + -Wthread-safety)" >&2
  exit 1
fi
echo "static_check: ${#files[@]} files clean ($(( $(date +%s) - start )) s)"
