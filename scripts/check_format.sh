#!/usr/bin/env bash
# Fails (listing the files) when a C++ file of the tree differs from
# clang-format's output with the repository's .clang-format (Debian 12's
# clang-format 14). Fix with: clang-format -i <files>. Run by ctest
# (format_check) and by hand: bash scripts/check_format.sh
set -euo pipefail
cd "$(dirname "$0")/.."
CLANG_FORMAT=${CLANG_FORMAT:-clang-format}
if ! command -v "$CLANG_FORMAT" >/dev/null; then
  echo "check_format: $CLANG_FORMAT not found (apt install clang-format)" >&2
  exit 1
fi
bad=()
while IFS= read -r f; do
  if ! "$CLANG_FORMAT" --dry-run --Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done < <(git ls-files '*.cc' '*.h' 2>/dev/null || find core sim server client eval bench tools tests -name '*.cc' -o -name '*.h')
if [ ${#bad[@]} -gt 0 ]; then
  echo "check_format: ${#bad[@]} file(s) need clang-format:" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "check_format: all C++ files formatted"
