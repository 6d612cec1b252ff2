#!/usr/bin/env python3
"""Scores a candidate model on the benchmark suite, as the shipped one is scored.

A mono model: the suite's "mono-l1" experiment (what flocd runs), matched with the
ablation's pinned matching (floc-mono-v1's calibrated cost, scale and ray spacing;
ablation.ablation_matching()), exactly as an ablation cell is scored. Give a
training run (exported here first, without parity fixtures) or an exported model
directory (e.g. models/floc-mono-v1, for the baseline in the same run).

A fused model (--fused, an exported model directory): the suite's chunk experiments
(mono, multi-view, fused and hard rule on the f- and g-style chunks' reference
frames, per scene group) and fused 100-frame tracking, each matched with the
model's own calibration, as flocd runs it.

Usage: /usr/bin/python3 training/eval_candidate.py (--run-dir out/train/NAME | --model-dir DIR)
           --out training/results/NAME-suite-mono-l1.json
       /usr/bin/python3 training/eval_candidate.py --fused --model-dir DIR --out training/results/NAME-suite-fused.json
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
from floc_train.selection import CHECKPOINTS
from ablation import PY, REPO, benchmark_suite, recalls, ablation_matching, suite_for, summarise, tracking

# The benchmark suite's experiments a fused model is judged on (eval/suites/benchmark.json).
FUSED_EXPERIMENTS = ("mono-chunks", "multi-chunks", "fused-chunks", "hard-rule-chunks", "fused")


def fused_suite_for(model_dir, out_path):
    """The benchmark suite with FUSED_EXPERIMENTS on this model (its own matching)."""
    suite = benchmark_suite()
    suite["experiments"] = [dict(e, encoder_dir=model_dir) for e in suite["experiments"]
                            if e["name"] in FUSED_EXPERIMENTS]
    write_json(out_path, suite)


def summarise_fused(results_json):
    """Per experiment: single-frame recalls per scene group, and tracking where it ran."""
    with open(results_json) as f:
        r = json.load(f)
    out = {}
    for e in r["experiments"]:
        s = {}
        if "single_frame" in e:
            s["single_frame_by_group"] = {g: recalls(v) for g, v in
                                          e["single_frame"]["refined_by_group"].items()}
        if "sequences" in e:
            s["tracking"] = tracking(e["sequences"])
            s["false_tracking_rate"] = e["sequences"]["false_tracking_rate"]
        out[e["name"]] = s
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--run-dir")
    src.add_argument("--model-dir")
    ap.add_argument("--out", required=True)
    ap.add_argument("--checkpoint", default="best", choices=CHECKPOINTS,
                    help="with --run-dir: which of the run's checkpoints (export_mono.py --checkpoint)")
    ap.add_argument("--fused", action="store_true", help="a fused model dir: chunk and fused experiments")
    a = ap.parse_args()
    if a.fused and not a.model_dir:
        ap.error("--fused needs --model-dir (export the selection run with export_multiview.py)")
    name = os.path.basename(os.path.normpath(a.run_dir or a.model_dir))
    if a.run_dir and a.checkpoint != "best":
        name += "-" + a.checkpoint
    work = os.path.join(REPO, "out", "candidates", name)
    os.makedirs(work, exist_ok=True)
    t0 = time.time()
    model = a.model_dir
    train = None
    if a.run_dir:
        model = os.path.join(work, "model")
        subprocess.run([PY, os.path.join(HERE, "export_mono.py"), "--run-dir", a.run_dir,
                        "--out", model, "--no-fixtures", "--checkpoint", a.checkpoint], check=True)
        with open(os.path.join(a.run_dir, "result.json")) as f:
            train = json.load(f)
    suite = os.path.join(work, "suite.json")
    (fused_suite_for if a.fused else suite_for)(os.path.abspath(model), suite)
    subprocess.run(["bash", os.path.join(REPO, "scripts", "eval_suite.sh"), "--suite", suite,
                    "--out", os.path.join(work, "eval")], check=True)
    results = os.path.join(work, "eval", "results.json")
    if a.fused:
        with open(os.path.join(model, "manifest.json")) as f:
            man = json.load(f)
        res = {"model": name, "version": man.get("version"), "source": a.model_dir,
               "matching": man.get("matching"), "experiments": summarise_fused(results)}
    else:
        res = {"model": name, "source": a.run_dir or a.model_dir, "train": train,
               "checkpoint": a.checkpoint if a.run_dir else None,
               "matching": ablation_matching(), "suite": summarise(results)}
    res["wall_s"] = round(time.time() - t0, 1)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    write_json(a.out, res)
    print(json.dumps(res.get("suite") or res["experiments"]))


if __name__ == "__main__":
    main()
