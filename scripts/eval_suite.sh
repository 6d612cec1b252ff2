#!/usr/bin/env bash
# Runs floc's fixed benchmark suite (eval/suites/benchmark.json):
#  1. builds floc-synth and floc-eval (build dir: $BUILD_DIR, default build-eval),
#  2. generates every suite scene group with floc-synth into data/eval-suite/<group>
#     (skipped when data/eval-suite/MANIFEST.sha256 matches the suite's scenes and
#     the generator's sources),
#  3. runs floc-eval over every experiment, writing out/eval/{results.md,results.json,*.png}.
# Usage: scripts/eval_suite.sh [--only exp1,exp2] [--suite FILE] [--out DIR] [--data DIR]
# Budget: about 11 minutes on a 2-core machine (generation ~4 min, evaluation ~7 min).
# Afterwards eval/results_doc.py turns out/eval into docs/results.md.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
SUITE="eval/suites/benchmark.json"
DATA="data/eval-suite"
OUT="out/eval"
BUILD_DIR="${BUILD_DIR:-build-eval}"
JOBS="${JOBS:-2}"
ONLY=""
while [ $# -gt 0 ]; do
  case "$1" in
    --only) ONLY="$2"; shift 2 ;;
    --suite) SUITE="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --data) DATA="$2"; shift 2 ;;
    *) echo "eval_suite: unknown argument $1" >&2; exit 2 ;;
  esac
done

PY=/usr/bin/python3
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLOC_BUILD_SERVER=OFF >/dev/null
fi
cmake --build "$BUILD_DIR" -j"$JOBS" --target floc-synth floc-eval
SYNTH="$BUILD_DIR/sim/floc-synth"
EVAL="$BUILD_DIR/eval/floc-eval"

# The manifest: the suite's scene list (canonical JSON) plus the generator's sources.
manifest() {
  {
    "$PY" -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))["scenes"], sort_keys=True))' "$SUITE"
    cat sim/*.h sim/*.cc
  } | sha256sum | cut -d' ' -f1
}
WANT="$(manifest)"
HAVE="$(cat "$DATA/MANIFEST.sha256" 2>/dev/null || true)"
if [ "$WANT" = "$HAVE" ]; then
  echo "eval_suite: $DATA is up to date (manifest $WANT)" >&2
else
  echo "eval_suite: generating $DATA (manifest $WANT)" >&2
  rm -rf "$DATA"
  mkdir -p "$DATA"
  start=$(date +%s)
  # One floc-synth call per scene group, with the arguments the suite lists.
  "$PY" -c '
import json, shlex, sys
for s in json.load(open(sys.argv[1]))["scenes"]:
    print(s["name"] + "\t" + " ".join(shlex.quote(a) for a in s.get("synth_args", [])))
' "$SUITE" | while IFS=$'\t' read -r name args; do
    echo "eval_suite: floc-synth $name: $args" >&2
    eval "\"$SYNTH\" --out \"$DATA/$name\" --threads $JOBS --quiet $args"
  done
  echo "$WANT" > "$DATA/MANIFEST.sha256"
  echo "eval_suite: generated in $(( $(date +%s) - start )) s" >&2
fi

# Stale plots of experiments that no longer exist would mislead: start clean.
rm -f "$OUT"/results.md "$OUT"/results.json "$OUT"/*.png
ARGS=(--suite "$SUITE" --suite-data "$DATA" --out "$OUT" --threads "$JOBS"
      --title "floc benchmark suite")
if [ -n "$ONLY" ]; then ARGS+=(--only "$ONLY"); fi
start=$(date +%s)
"$EVAL" "${ARGS[@]}"
echo "eval_suite: evaluated in $(( $(date +%s) - start )) s; results in $OUT/results.md" >&2
