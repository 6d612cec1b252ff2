#!/usr/bin/env python3
"""Column-depth errors of mono, multi-view and fused on the multi-frame validation windows.

Usage: /usr/bin/python3 training/mv_column_errors.py --selection-run out/train/floc-mv-v1-selection \
           [--cache data/train-cache/floc-mv-v1] [--chunks 400] [--out training/results/floc-fused-v1-column-errors.json]
The reference frame's 160 floorplan column depths (labels clipped to 0.1-15 m) against each
model's expected depth; mono's 40 columns are resized to 160 as the fusion does. Also the
hard rule and the selection weights' mean, and the split by trajectory style (f, g, t).
"window_oracle" is what a per-window selection could reach at best: each window takes
whichever of mono and multi-view has the lower mean column error there (with the share
of windows where multi-view is the lower one).
"""
import argparse, json, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import numpy as np
import torch

from floc_train.atomic import write_json
from floc_train.data import REPO
from floc_train.multiview import SelectionNet, fuse, hard_rule_uses_mono, selection_features
from floc_train.mv_data import ChunkSet
from floc_train.mv_train import ChunkBatcher, frozen_networks, mono_on_reference


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selection-run", required=True)
    ap.add_argument("--cache", default=os.path.join(REPO, "data", "train-cache", "floc-mv-v1"))
    ap.add_argument("--chunks", type=int, default=400)
    ap.add_argument("--out", default=os.path.join(REPO, "training", "results", "floc-fused-v1-column-errors.json"))
    a = ap.parse_args()
    torch.set_num_threads(2)
    ck = torch.load(os.path.join(a.selection_run, "best.pt"), map_location="cpu")
    mono, mv, _ = frozen_networks(ck.get("mono_run"), ck.get("mv_run"), ck.get("from_model"),
                                  ck.get("mono_model"))
    sel = SelectionNet(); sel.load_state_dict(ck["model"]); sel.eval()
    cfg = ck["config"]
    val = ChunkSet(os.path.join(a.cache, "val"))
    idx = np.sort(np.random.default_rng(777).permutation(len(val))[:a.chunks])
    vb = ChunkBatcher(val, cfg, False)
    errs = {k: [] for k in ("mono", "multi", "fused", "hard_rule")}
    styles, weights = [], []
    with torch.no_grad():
        for s in range(0, len(idx), 16):
            b = vb.make(idx[s:s + 16], None)
            p_mono = mono_on_reference(mono, b)
            p_mv = mv(b["image"], b["mask"], b["cams"], b["rel"]).reshape(p_mono.shape)
            d_mono, _ = mv.expectation(p_mono)
            d_mv, _ = mv.expectation(p_mv)
            w = sel(selection_features(b["rel"], d_mono, d_mv))
            d_f, _ = mv.expectation(fuse(w, p_mono, p_mv))
            use_mono = hard_rule_uses_mono(b["positions"])
            d_h = torch.where(use_mono[:, None], d_mono, d_mv)
            t = b["target"]
            for k, d in (("mono", d_mono), ("multi", d_mv), ("fused", d_f), ("hard_rule", d_h)):
                errs[k].append((d - t).abs().numpy())
            weights.append(w.numpy())
            styles += [val.meta["chunks"][i]["trajectory"] for i in idx[s:s + 16]]
    styles = np.array(styles)
    out = {"chunks": int(len(idx)), "selection_weight_mv_mean": float(np.concatenate(weights)[:, 1].mean()),
           "models": {}}
    e_mono, e_mv = np.concatenate(errs["mono"]), np.concatenate(errs["multi"])
    mv_wins = e_mv.mean(axis=1) < e_mono.mean(axis=1)
    errs["window_oracle"] = [np.where(mv_wins[:, None], e_mv, e_mono)]
    out["multi_better_windows"] = float(mv_wins.mean())
    for k, v in errs.items():
        e = np.concatenate(v)
        row = {"median_abs_m": float(np.median(e)), "mean_abs_m": float(e.mean())}
        for st in sorted(set(styles)):
            row[f"median_abs_m_{st}"] = float(np.median(e[styles == st]))
        out["models"][k] = row
    write_json(a.out, out)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
