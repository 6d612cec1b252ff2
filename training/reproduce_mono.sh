#!/usr/bin/env bash
# Reproduces the shipped mono model from scratch: when the config names an
# "init_trunk" (out/pretrain/<run>/trunk.pt), first the 3D-prior pretraining
# that writes it (training/configs/<run>.json: floc-synth ScanNet-layout data,
# GCVI + VSAG), and when it names an "init_model" (out/train/<run>/best.pt),
# first that run, the same way; then floc-synth fine-tuning data (cached by its arguments),
# fine-tuning (resumable: rerun after an interruption), the choice of the checkpoint
# that ships (best.pt, the final weights or their average: the lowest column error on
# the wide held-out validation set, training/configs/val-wide.json), export to
# models/<name> with parity fixtures, the matching calibration and the run's results.
# Usage: bash training/reproduce_mono.sh [CONFIG]
#   (default training/configs/mono-3d-u24k.json, the shipped floc-mono-3d-u24k: one
#    24,000-iteration schedule from the pretrained trunk; training/configs/mono-3d-32k.json
#    reproduces the previous default, which trains floc-mono-3d-24k and floc-mono-3d-16k
#    first; training/configs/mono.json the scratch baseline floc-mono-v1)
# Budget on 2 idle cores (floc-mono-3d-u24k): ~10 min pretraining data + ~25-40 min
# pretraining, ~35 min fine-tuning data (two caches), ~2.2 h fine-tuning at 3
# iterations/s (2.8 h measured on a machine shared with other jobs), ~5 min
# validation data + ~10 min checkpoint selection, ~20 min calibration.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
CONFIG="${1:-training/configs/mono-3d-u24k.json}"
PY=/usr/bin/python3
export OMP_WAIT_POLICY=PASSIVE
NAME="$($PY -c 'import json,sys; print(json.load(open(sys.argv[1]))["name"])' "$CONFIG")"
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target floc-synth
cfg_get() { $PY -c 'import json,sys; print(json.load(open(sys.argv[1])).get(sys.argv[2], ""))' "$1" "$2"; }
# Trains CONFIG's network, first whatever it starts from: the pretraining run
# that writes its "init_trunk" (out/pretrain/<run>/trunk.pt, config
# training/configs/<run>.json), or the earlier run whose checkpoint is its
# "init_model" (out/train/<run>/best.pt, the config named <run>).
train_config() {
  local config="$1" trunk model run parent
  trunk="$(cfg_get "$config" init_trunk)"
  if [ -n "$trunk" ] && [ ! -f "$trunk" ]; then
    run="$(basename "$(dirname "$trunk")")"
    if [ "$trunk" != "out/pretrain/$run/trunk.pt" ] || [ ! -f "training/configs/$run.json" ]; then
      echo "reproduce_mono: $config's init_trunk $trunk is not out/pretrain/<run>/trunk.pt of a training/configs/<run>.json" >&2
      exit 2
    fi
    $PY training/pretrain.py --config "training/configs/$run.json"
  fi
  model="$(cfg_get "$config" init_model)"
  if [ -n "$model" ] && [ ! -f "$model" ]; then
    run="$(basename "$(dirname "$model")")"
    parent="$(grep -l "\"name\": \"$run\"" training/configs/*.json | head -1 || true)"
    if [ "$model" != "out/train/$run/best.pt" ] || [ -z "$parent" ]; then
      echo "reproduce_mono: $config's init_model $model is not out/train/<run>/best.pt of a config named <run>" >&2
      exit 2
    fi
    train_config "$parent"
  fi
  $PY training/make_data.py --config "$config"
  $PY training/train_mono.py --config "$config"
}
train_config "$CONFIG"
$PY training/make_data.py --config training/configs/val-wide.json
mkdir -p training/results
CKPT="$($PY training/select_checkpoint.py --run-dir "out/train/$NAME" --print-export \
        --out "training/results/$NAME-selection.json")"
$PY training/export_mono.py --run-dir "out/train/$NAME" --checkpoint "$CKPT" --out "models/$NAME"
# How flocd matches this model's rays (likelihood scale, ray fan), chosen on the
# calibration buildings and written into the manifest.
cmake --build build -j2 --target floc-eval
$PY training/calibrate_matching.py --model "models/$NAME" --apply
mkdir -p training/results
cp "out/train/$NAME/result.json" "training/results/$NAME-result.json"
cp "out/train/$NAME/metrics.jsonl" "training/results/$NAME-metrics.jsonl"
$PY training/plot_curves.py --out docs/results/training-curves.png "out/train/$NAME"
$PY training/ray_errors.py --run-dir "out/train/$NAME" --checkpoint "$CKPT" --out "training/results/$NAME-ray-errors.json"
# The suite figures in the model card come from scripts/eval_suite.sh (out/eval/results.json).
$PY training/model_card.py --model "models/$NAME" --eval out/eval/results.json
echo "reproduce_mono: models/$NAME ready"
