#!/usr/bin/env bash
# Runs the plan-versus-reality benchmark (docs/plans.md) as docs/results.md reports it:
#  1. builds floc-plan-bench (build dir: $BUILD_DIR, default build-eval),
#  2. runs every perturbed plan with the plan-tolerant settings on each building set
#     (--first-building 0, 2, 4, 6, 8 by default; each set ~5 min on 2 cores) into
#     $OUT/tolerant-b<N>/plan-bench.json, with every segment in tolerant-b<N>.jsonl,
#  3. unless --no-scale, the scale calibration on building sets 0 and 2, with a 10 m
#     (depth camera) and a 15 m (the learned model's reach) sensor, and at 10 m with VIO-like
#     odometry noise (~7-9 min each) into $OUT/scale-s<R>-b<N>/ and $OUT/scale-vio-s10-b<N>/.
# With --wide it instead runs the wider held-out sample (sets 10, 12, ..., 38; the plans
# exact, walls-20, doors-closed-30 and mixed; ~2.2 min per set, ~35 min in all) into
# $OUT/wide-b<N>/plan-bench.json, with every segment in wide-b<N>.jsonl.
# Afterwards copy the JSON files to docs/results/plan-bench-tolerant-b<N>.json (--wide:
# plan-bench-wide-b<N>.json), plan-bench-scale-s<R>-b<N>.json and
# plan-bench-scale-vio-s10-b<N>.json and run eval/results_doc.py, which pools the sets.
# Usage: scripts/plan_bench.sh [--sets 0,2,4,6,8] [--out DIR] [--no-scale] [--wide]
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OUT="out/plan-bench"
SETS="0,2,4,6,8"
SCALE=1
WIDE=0
BUILD_DIR="${BUILD_DIR:-build-eval}"
JOBS="${JOBS:-2}"
while [ $# -gt 0 ]; do
  case "$1" in
    --sets) SETS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --no-scale) SCALE=0; shift ;;
    --wide) WIDE=1; shift ;;
    *) echo "plan_bench: unknown argument $1" >&2; exit 2 ;;
  esac
done
if ! [[ "$SETS" =~ ^[0-9]+(,[0-9]+)*$ ]]; then
  echo "plan_bench: --sets wants a comma list of building indices, got '$SETS'" >&2
  exit 2
fi

if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DFLOC_BUILD_SERVER=OFF >/dev/null
fi
cmake --build "$BUILD_DIR" -j"$JOBS" --target floc-plan-bench
BENCH="$BUILD_DIR/eval/floc-plan-bench"

# The plan-tolerant settings (docs/plans.md, "Plan versus reality").
TOLERANT=(--costs truncated_l1 --likelihood-scale 1 --truncation 1 --wall-crossing 0.3 --pass-through 0.3)
if [ "$WIDE" = 1 ]; then
  # The wider sample: more building sets, none used to choose a setting (docs/plans.md).
  for b in $(seq 10 2 38); do
    start=$(date +%s)
    "$BENCH" --buildings 2 --first-building "$b" --frames 300 "${TOLERANT[@]}" --no-scale \
      --variants exact,walls-20,doors-closed-30,mixed \
      --segments-out "$OUT/wide-b$b.jsonl" --out "$OUT/wide-b$b"
    echo "plan_bench: wide set $b in $(( $(date +%s) - start )) s: $OUT/wide-b$b/plan-bench.json" >&2
  done
  exit 0
fi
IFS=',' read -r -a sets <<< "$SETS"
for b in "${sets[@]}"; do
  start=$(date +%s)
  "$BENCH" --buildings 2 --first-building "$b" --frames 300 "${TOLERANT[@]}" --no-scale \
    --segments-out "$OUT/tolerant-b$b.jsonl" --out "$OUT/tolerant-b$b"
  echo "plan_bench: set $b in $(( $(date +%s) - start )) s: $OUT/tolerant-b$b/plan-bench.json" >&2
done
if [ "$SCALE" = 1 ]; then
  for b in 0 2; do
    for r in 10 15; do
      "$BENCH" --buildings 2 --first-building "$b" --frames 300 --variants none --costs none \
        --sensor-range "$r" --out "$OUT/scale-s$r-b$b"
    done
    "$BENCH" --buildings 2 --first-building "$b" --frames 300 --variants none --costs none \
      --sensor-range 10 --vio-noise 0.02 --out "$OUT/scale-vio-s10-b$b"
  done
fi
