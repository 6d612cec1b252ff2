#!/usr/bin/env bash
# Reproduces the shipped mono model from scratch: floc-synth data (cached by its
# arguments), training (resumable: rerun after an interruption), export to
# models/floc-mono-v1 with parity fixtures, and the run's results.
# Usage: bash training/reproduce_mono.sh [CONFIG]   (default training/configs/mono.json)
# Budget: ~10 min data + ~1.5-2.5 h training + ~20 min calibration on 2 idle cores.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
CONFIG="${1:-training/configs/mono.json}"
PY=/usr/bin/python3
export OMP_WAIT_POLICY=PASSIVE
NAME="$($PY -c 'import json,sys; print(json.load(open(sys.argv[1]))["name"])' "$CONFIG")"
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target floc-synth
$PY training/make_data.py --config "$CONFIG"
$PY training/train_mono.py --config "$CONFIG"
$PY training/export_mono.py --run-dir "out/train/$NAME" --out "models/$NAME"
# How flocd matches this model's rays (likelihood scale, ray fan), chosen on the
# calibration buildings and written into the manifest.
cmake --build build -j2 --target floc-eval
$PY training/calibrate_matching.py --model "models/$NAME" --apply
mkdir -p training/results
cp "out/train/$NAME/result.json" "training/results/$NAME-result.json"
cp "out/train/$NAME/metrics.jsonl" "training/results/$NAME-metrics.jsonl"
$PY training/plot_curves.py --out docs/results/training-curves.png "out/train/$NAME"
$PY training/ray_errors.py --run-dir "out/train/$NAME" --out "training/results/$NAME-ray-errors.json"
# The suite figures in the model card come from scripts/eval_suite.sh (out/eval/results.json).
$PY training/model_card.py --model "models/$NAME" --eval out/eval/results.json
echo "reproduce_mono: models/$NAME ready"
