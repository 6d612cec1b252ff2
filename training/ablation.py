#!/usr/bin/env python3
"""The 3D-prior ablation (the paper's Tables 4 and 5) on floc's benchmark suite.

Grid: encoder {scratch, gcvi, vsag, gcvi-vsag} x label regime {full, low} x seed.
Every cell fine-tunes the mono network with the same budget and data
(configs/ablation.json: configs/mono.json with the ablation's iteration budget),
from a random trunk (scratch) or from the pretraining run's trunk.pt, exports it,
and runs the suite's "mono-l1" experiment (what flocd runs) on the held-out
benchmark buildings. Each finished cell writes
training/results/ablation/<encoder>-<regime>-s<seed>.json, which is what the
report reads and what a later session resumes from: a cell whose JSON exists is
skipped, so commit the JSONs as they land.

The control "scratch-long" is scratch fine-tuned for COMPUTE_MATCHED_ITERATIONS
instead of the grid's budget: the grid matches fine-tuning iterations, as the
paper does, so the pretrained cells have had the pretraining's CPU time on top;
this cell gets that time as extra fine-tuning instead (it is not in the default
--encoders; name it).

Usage: /usr/bin/python3 training/ablation.py [--encoders scratch,gcvi-vsag] [--regimes low]
           [--seeds 1,2,3] [--dry-run]
Needs: build/sim/floc-synth and build/eval/floc-eval (cmake --build build), the
pretraining runs (training/pretrain.py --config training/configs/pretrain-<encoder>.json)
for every pretrained encoder named.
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
from floc_train.data import REPO, make_cache

ENCODERS = ("scratch", "gcvi", "vsag", "gcvi-vsag")
CONTROLS = ("scratch-long",)
# 1,000 + 6,000: a fine-tuning iteration takes ~0.42 s on the idle 2-core
# machine (the VSAG cells: 413-443 s per 1,000), so 6,000 more are ~2,500 s,
# the GCVI + VSAG pretraining's time in its first run (2,468 s,
# results/pretrain-gcvi-vsag-result.json, on a machine it shared). A re-run on
# the idle machine (2026-12-24, bit-identical result) took 1,637 s, so this
# budget gives scratch ~1.5x the pretraining's compute: generous to scratch.
COMPUTE_MATCHED_ITERATIONS = 7000
REGIMES = {"full": 1.0, "low": 0.1}
RESULTS = os.path.join(REPO, "training", "results", "ablation")
PY = "/usr/bin/python3"


def cell_config(base, encoder, regime, seed):
    cfg = json.loads(json.dumps(base))
    cfg["name"] = f"ablation-{encoder}-{regime}-s{seed}"
    # "seed" also keys the data cache (floc_train.data): every cell keeps the base's
    # data and varies only the training RNG and the low-label building subset.
    cfg["train_seed"] = seed
    cfg["train"]["train_fraction"] = REGIMES[regime]
    if encoder == "scratch-long":
        cfg["train"]["iterations"] = COMPUTE_MATCHED_ITERATIONS
    return cfg


# Every cell and candidate is matched with this model's calibrated cost, scale and ray
# spacing (training/calibrate_matching.py), so they differ only in their rays. Pinned to
# the scratch baseline the ablation started from, not to whichever model ships, so the
# committed cells stay comparable with new ones when the shipped model changes.
ABLATION_MATCHING_MODEL = os.path.join(REPO, "models", "floc-mono-v1")


def ablation_matching():
    """ABLATION_MATCHING_MODEL's calibrated cost, scale and ray spacing."""
    with open(os.path.join(ABLATION_MATCHING_MODEL, "manifest.json")) as f:
        m = json.load(f).get("matching", {})
    return {k: m[k] for k in ("cost", "scale", "ray_spacing_deg") if k in m}


def benchmark_suite():
    """eval/suites/benchmark.json, the held-out suite every candidate is scored on."""
    with open(os.path.join(REPO, "eval", "suites", "benchmark.json")) as f:
        return json.load(f)


def suite_for(model_dir, out_path):
    """The benchmark suite with one experiment: mono-l1 on this model, matched as every
    ablation cell is (ablation_matching())."""
    suite = benchmark_suite()
    exp = next(e for e in suite["experiments"] if e["name"] == "mono-l1")
    exp = dict(exp, encoder_dir=model_dir, **ablation_matching())
    exp.pop("model_matching", None)
    suite["experiments"] = [exp]
    write_json(out_path, suite)


def recalls(refined):
    """A single-frame 'refined' block's success rates and frame count."""
    return {k: refined[k] for k in refined if k.startswith("sr_") or k == "frames"}


def tracking(sequences):
    """An experiment's 100-frame tracking figures (its "sequences" block)."""
    sq = sequences["refined"]
    return {"sr_1m": sq["success"]["1.0m"], "sr_0_5m": sq["success"]["0.5m"],
            "rmse_all_m": sq["rmse_all_m"], "rmse_succ_m": sq["rmse_succ_m"],
            "segments": sq["segments"]}


def summarise(results_json):
    with open(results_json) as f:
        r = json.load(f)
    e = r["experiments"][0]
    return {"single_frame": recalls(e["single_frame"]["refined"]),
            "tracking": tracking(e["sequences"]),
            "false_tracking_rate": e["sequences"]["false_tracking_rate"]}


def run_cell(base, encoder, regime, seed, cache, dry_run):
    name = f"{encoder}-{regime}-s{seed}"
    out_json = os.path.join(RESULTS, name + ".json")
    if os.path.exists(out_json):
        print(f"ablation: {name} done (results exist)", file=sys.stderr)
        return
    cfg = cell_config(base, encoder, regime, seed)
    work = os.path.join(REPO, "out", "ablation", name)
    os.makedirs(work, exist_ok=True)
    cfg_path = os.path.join(work, "finetune.json")
    write_json(cfg_path, cfg)
    trunk = None
    if not encoder.startswith("scratch"):
        trunk = os.path.join(REPO, "out", "pretrain", f"pretrain-{encoder}", "trunk.pt")
        if not os.path.exists(trunk):
            raise FileNotFoundError(f"{trunk} missing: run training/pretrain.py --config "
                                    f"training/configs/pretrain-{encoder}.json first")
    cmds = [[PY, os.path.join(HERE, "train_mono.py"), "--config", cfg_path, "--cache", cache,
             "--run-dir", os.path.join(work, "run"), "--quiet"] + (["--init-trunk", trunk] if trunk else []),
            [PY, os.path.join(HERE, "export_mono.py"), "--run-dir", os.path.join(work, "run"),
             "--out", os.path.join(work, "model"), "--no-fixtures"]]
    suite = os.path.join(work, "suite.json")
    suite_for(os.path.join(work, "model"), suite)
    cmds.append(["bash", os.path.join(REPO, "scripts", "eval_suite.sh"), "--suite", suite,
                 "--out", os.path.join(work, "eval")])
    t0 = time.time()
    for c in cmds:
        print("ablation: " + " ".join(c), file=sys.stderr)
        if not dry_run:
            subprocess.run(c, check=True, env=dict(os.environ, BUILD_DIR=os.environ.get("BUILD_DIR", "build")))
    if dry_run:
        return
    with open(os.path.join(work, "run", "result.json")) as f:
        train_result = json.load(f)
    pre = None
    if trunk:
        with open(os.path.join(os.path.dirname(trunk), "result.json")) as f:
            pre = json.load(f)
    res = {"encoder": encoder, "regime": regime, "train_fraction": REGIMES[regime], "seed": seed,
           "finetune_iterations": cfg["train"]["iterations"], "finetune": train_result,
           "pretrain": pre, "matching": ablation_matching(),
           "suite": summarise(os.path.join(work, "eval", "results.json")),
           "wall_s": round(time.time() - t0, 1)}
    os.makedirs(RESULTS, exist_ok=True)
    write_json(out_json, res)
    print(f"ablation: {name}: {json.dumps(res['suite'])}", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=os.path.join(HERE, "configs", "ablation.json"))
    ap.add_argument("--encoders", default=",".join(ENCODERS))
    ap.add_argument("--regimes", default="low,full")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--dry-run", action="store_true")
    a = ap.parse_args()
    with open(a.config) as f:
        base = json.load(f)
    # Every cell fine-tunes on the same cached data (the data section is shared).
    cache = os.path.join(REPO, "data", "train-cache", base["data_cache"])
    if not a.dry_run:
        make_cache(base, cache)
    for seed in [int(s) for s in a.seeds.split(",")]:
        for regime in a.regimes.split(","):
            for encoder in a.encoders.split(","):
                if encoder not in ENCODERS + CONTROLS or regime not in REGIMES:
                    raise SystemExit(f"unknown encoder {encoder!r} or regime {regime!r}")
                run_cell(base, encoder, regime, seed, cache, a.dry_run)


if __name__ == "__main__":
    main()
