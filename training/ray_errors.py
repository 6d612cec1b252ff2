"""Column-depth error statistics of a trained mono network.

Usage: /usr/bin/python3 training/ray_errors.py --run-dir out/train/floc-mono-v1 \
           [--cache data/train-cache/floc-mono-v1] [--suite-data data/eval-suite] \
           --out training/results/floc-mono-v1-ray-errors.json

* On the validation split of the cache (held-out buildings, seeds 500000+): median
  absolute column-depth error (m) and median relative error, by horizontal FoV and by
  clutter level (the shard's furniture density).
* On the benchmark suite's renders (data/eval-suite/<group>/f3loc, seeds 9,000,001+;
  Gibson camera), by scene group, through the full preprocessing (gravity alignment
  from the raw render).
Labels are the floorplan-only column depths (depth40), clipped to the network's
0.1-15 m range; the share of labels beyond 15 m is reported separately.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np
import torch

from floc_train.data import REPO, FrameSet, iter_suite_frames
from floc_train.model import D_MAX, D_MIN
from floc_train.train import Batcher, build_model
from export_mono import preprocess


def summarise(err, rel, far):
    return {"columns": int(err.size), "median_abs_m": float(np.median(err)),
            "mean_abs_m": float(err.mean()), "p90_abs_m": float(np.percentile(err, 90)),
            "median_rel": float(np.median(rel)), "label_beyond_15m": float(far.mean())}


@torch.no_grad()
def val_errors(net, cfg, cache):
    fs = FrameSet(os.path.join(cache, "val"))
    b = Batcher(fs, cfg, augment=False)
    errs, rels, fars = [], [], []
    for s in range(0, len(fs), 64):
        idx = np.arange(s, min(len(fs), s + 64))
        image, mask, target, raw = b.make(idx, None)
        d, _ = net.expectation(net(image, mask))
        errs.append((d - target).abs().numpy())
        rels.append(((d - target).abs() / target).numpy())
        fars.append((raw > D_MAX).numpy())
    err, rel, far = np.concatenate(errs), np.concatenate(rels), np.concatenate(fars)
    hfov = np.array([f["hfov"] for f in fs.meta["frames"]])
    clutter = np.array([f["clutter"] for f in fs.meta["frames"]])
    out = {"all": summarise(err, rel, far), "by_hfov_deg": {}, "by_clutter": {}}
    for lo, hi in ((60, 75), (75, 90), (90, 100), (100, 111)):
        sel = (hfov >= lo) & (hfov < hi)
        if sel.any():
            out["by_hfov_deg"][f"{lo}-{hi}"] = summarise(err[sel], rel[sel], far[sel])
    for lo, hi in ((0, 1), (1, 2), (2, 3.6)):
        sel = (clutter >= lo) & (clutter < hi)
        if sel.any():
            out["by_clutter"][f"{lo}-{hi}"] = summarise(err[sel], rel[sel], far[sel])
    return out


@torch.no_grad()
def suite_errors(net, root):
    out = {}
    for group in sorted(os.listdir(root)):
        errs, rels, fars = [], [], []
        for rgb, cam, d40 in iter_suite_frames(root, group, 4):   # the suite's single-frame stride
            image, mask = preprocess(rgb, cam, net.input_h, net.input_w)
            d, _ = net.expectation(net(image, mask))
            t = np.clip(d40, D_MIN, D_MAX)
            e = np.abs(d[0].numpy() - t)
            errs.append(e); rels.append(e / t); fars.append(d40 > D_MAX)
        if errs:
            out[group] = summarise(np.concatenate(errs), np.concatenate(rels), np.concatenate(fars))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run-dir", required=True)
    ap.add_argument("--checkpoint", default="best")
    ap.add_argument("--cache")
    ap.add_argument("--suite-data", default=os.path.join(REPO, "data", "eval-suite"))
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    torch.set_num_threads(2)
    cfg = json.load(open(os.path.join(a.run_dir, "config.json")))
    net = build_model(cfg)
    ck = torch.load(os.path.join(a.run_dir, a.checkpoint + ".pt"), map_location="cpu")
    net.load_state_dict(ck["model"])
    net.eval()
    cache = a.cache or os.path.join(REPO, "data", "train-cache", cfg["name"])
    res = {"model": cfg["name"], "checkpoint": a.checkpoint, "iteration": ck.get("iteration")}
    if os.path.isdir(os.path.join(cache, "val")):
        res["validation"] = val_errors(net, cfg, cache)
    if os.path.isdir(a.suite_data):
        res["suite"] = suite_errors(net, a.suite_data)
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(res, f, indent=1)
    os.replace(tmp, a.out)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
