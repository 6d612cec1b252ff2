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
* --estimators: on the same validation columns, the error of other point estimates of
  each column's predicted distribution than its expectation (what flocd matches): the
  median (CDF linear between hypotheses), the first hypothesis holding half the mass,
  the most likely hypothesis, and the expectation of the distribution averaged with
  that of the horizontally flipped input (test-time flip); over all columns and over
  the columns whose label is within the ray table's 10 m range.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np
import torch

from floc_train.cache import default_cache_dir
from floc_train.data import REPO, FrameSet, iter_suite_frames
from floc_train.model import D_MAX, D_MIN
from floc_train.selection import CHECKPOINTS, checkpoint_state
from floc_train.train import Batcher, build_model
from export_mono import preprocess


def summarise(err, rel, far):
    return {"columns": int(err.size), "median_abs_m": float(np.median(err)),
            "mean_abs_m": float(err.mean()), "p90_abs_m": float(np.percentile(err, 90)),
            "median_rel": float(np.median(rel)), "label_beyond_15m": float(far.mean())}


@torch.no_grad()
def val_columns(net, cfg, cache):
    """Per-column absolute error (m), relative error and label-beyond-range flags of the
    cache's whole validation split, (frames, columns) each, and its FrameSet."""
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
    return np.concatenate(errs), np.concatenate(rels), np.concatenate(fars), fs


def val_errors(net, cfg, cache, columns=None):
    """summarise() of the validation split, overall, by FoV and by clutter; 'columns' is
    val_columns' result when the caller already has it."""
    err, rel, far, fs = columns if columns is not None else val_columns(net, cfg, cache)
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


def quantile_depth(prob, depths, q=0.5):
    """(B, D, 1, C) -> (B, C): the q-quantile with the CDF linear between hypotheses."""
    p = prob[:, :, 0, :]
    c = torch.cumsum(p, 1)
    k = (c < q).sum(1).clamp(max=len(depths) - 1)
    km = (k - 1).clamp(min=0)
    c_prev = torch.where(k > 0, c.gather(1, km.unsqueeze(1)).squeeze(1), torch.zeros_like(p[:, 0]))
    p_k = p.gather(1, k.unsqueeze(1)).squeeze(1).clamp_min(1e-12)
    t = ((q - c_prev) / p_k).clamp(0, 1)
    return torch.where(k > 0, depths[km] + t * (depths[k] - depths[km]), depths[0].expand_as(t))


@torch.no_grad()
def estimator_errors(net, cfg, cache, frames=1000):
    """Median abs / mean abs column error (m) of point estimates other than the
    expectation, on the validation frames train.py validates on."""
    fs = FrameSet(os.path.join(cache, "val"))
    b = Batcher(fs, cfg, augment=False)
    idx = np.sort(np.random.default_rng(12345).permutation(len(fs))[:frames])
    d = net.depths
    est = {k: [] for k in ("expectation", "median", "upper_half_mass", "mode", "flip_averaged")}
    targets = []
    for s in range(0, len(idx), 32):
        image, mask, target, _ = b.make(idx[s:s + 32], None)
        p = net(image, mask)
        flipped = torch.flip(image, [3]).clone()
        flipped[:, 3] = -flipped[:, 3]                    # x_n of the mirrored camera
        p_flip = torch.flip(net(flipped, torch.flip(mask, [3])), [3])
        est["expectation"].append(net.expectation(p)[0])
        est["median"].append(quantile_depth(p, d))
        est["upper_half_mass"].append(d[(torch.cumsum(p[:, :, 0], 1) < 0.5).sum(1).clamp(max=len(d) - 1)])
        est["mode"].append(d[p[:, :, 0].argmax(1)])
        est["flip_averaged"].append(net.expectation(0.5 * (p + p_flip))[0])
        targets.append(target)
    t = torch.cat(targets)
    near = t < 10.0
    out = {"frames": int(len(idx)), "columns_label_below_10m": float(near.float().mean())}
    for k, v in est.items():
        e = (torch.cat(v) - t).abs()
        out[k] = {"median_abs_m": float(e.median()), "mean_abs_m": float(e.mean()),
                  "below_10m_median_abs_m": float(e[near].median()),
                  "below_10m_mean_abs_m": float(e[near].mean())}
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
    ap.add_argument("--checkpoint", default="best", choices=CHECKPOINTS)
    ap.add_argument("--cache")
    ap.add_argument("--suite-data", default=os.path.join(REPO, "data", "eval-suite"))
    ap.add_argument("--out", required=True)
    ap.add_argument("--estimators", action="store_true",
                    help="also the validation error of other point estimates (see the doc)")
    a = ap.parse_args()
    torch.set_num_threads(2)
    cfg = json.load(open(os.path.join(a.run_dir, "config.json")))
    net = build_model(cfg)
    state, ck = checkpoint_state(a.run_dir, a.checkpoint)
    net.load_state_dict(state)
    net.eval()
    cache = a.cache or default_cache_dir(REPO, cfg)
    res = {"model": cfg["name"], "checkpoint": a.checkpoint, "iteration": ck.get("iteration")}
    if os.path.isdir(os.path.join(cache, "val")):
        res["validation"] = val_errors(net, cfg, cache)
        if a.estimators:
            res["validation_estimators"] = estimator_errors(net, cfg, cache)
    if os.path.isdir(a.suite_data):
        res["suite"] = suite_errors(net, a.suite_data)
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(res, f, indent=1)
    os.replace(tmp, a.out)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
