#!/usr/bin/env python3
"""Scores a mono model on the benchmark suite exactly as an ablation cell is scored.

The suite's "mono-l1" experiment (what flocd runs), matched with the shipped
model's calibrated matching, on the held-out benchmark buildings. Give a
training run (exported here first, without parity fixtures) or an exported
model directory (e.g. models/floc-mono-v1, for the baseline in the same run).

Usage: /usr/bin/python3 training/eval_candidate.py (--run-dir out/train/NAME | --model-dir DIR)
           --out training/results/NAME-suite-mono-l1.json
Needs build/eval/floc-eval (cmake --build build).
"""
import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
from floc_train.atomic import write_json
from ablation import PY, REPO, shipped_matching, suite_for, summarise


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--run-dir")
    src.add_argument("--model-dir")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    name = os.path.basename(os.path.normpath(a.run_dir or a.model_dir))
    work = os.path.join(REPO, "out", "candidates", name)
    os.makedirs(work, exist_ok=True)
    t0 = time.time()
    model = a.model_dir
    train = None
    if a.run_dir:
        model = os.path.join(work, "model")
        subprocess.run([PY, os.path.join(HERE, "export_mono.py"), "--run-dir", a.run_dir,
                        "--out", model, "--no-fixtures"], check=True)
        with open(os.path.join(a.run_dir, "result.json")) as f:
            train = json.load(f)
    suite = os.path.join(work, "suite.json")
    suite_for(os.path.abspath(model), suite)
    subprocess.run(["bash", os.path.join(REPO, "scripts", "eval_suite.sh"), "--suite", suite,
                    "--out", os.path.join(work, "eval")], check=True)
    res = {"model": name, "source": a.run_dir or a.model_dir, "train": train,
           "matching": shipped_matching(),
           "suite": summarise(os.path.join(work, "eval", "results.json")),
           "wall_s": round(time.time() - t0, 1)}
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    write_json(a.out, res)
    print(json.dumps(res["suite"]))


if __name__ == "__main__":
    main()
