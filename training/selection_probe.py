#!/usr/bin/env python3
"""Probe: could a per-column selection (fed each network's spread) fuse better than F3Loc's
per-frame one? Trains both on one bank of a fused model's frozen outputs and reports the
validation column errors, with mono and multi-view alone and a per-column oracle.

Usage: /usr/bin/python3 training/selection_probe.py --from-model models/floc-fused-v3 \
           [--cache data/train-cache/floc-mv-v1] [--bank-windows 1500] [--iterations 3000] \
           [--out training/results/selection-probe.json]
Both selections train with the fusion's loss (L1 + 20 (1 - cos) on the fused expected depth),
Adam 1e-3, batch 32, on the same bank (config training/configs/multiview-selection-v3.json's
split and seed). The per-column net is an MLP over [the 9 relative-pose numbers, log mono and
multi-view depth, log of each spread, log of their ratio] of each of the 160 columns, giving
that column's (w_mono, w_mv). A probe: nothing here ships.
Frames and units: as floc_train.multiview (metres).
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import numpy as np
import torch
import torch.nn as nn

from floc_train.atomic import write_json
from floc_train.data import REPO
from floc_train.multiview import SelectionNet, fuse, mv_loss, selection_features
from floc_train.mv_data import ChunkSet
from floc_train.mv_train import ChunkBatcher, _bank, frozen_networks, split_indices


class ColumnSelection(nn.Module):
    """'expectation': the frozen multi-view network's (prob -> expected depth, spread)."""

    def __init__(self, expectation, hidden=32):
        super().__init__()
        self.expectation = expectation
        self.net = nn.Sequential(nn.Linear(14, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                 nn.ReLU(), nn.Linear(hidden, 2))

    def forward(self, rel, p_mono, p_mv):
        m1, s1 = self.expectation(p_mono)
        m2, s2 = self.expectation(p_mv)
        b, c = m1.shape
        f = torch.stack([m1.log(), m2.log(), (s1 + 1e-3).log(), (s2 + 1e-3).log(), (m1 / m2).log()], -1)
        w = torch.softmax(self.net(torch.cat([rel.flatten(1)[:, None].expand(b, c, 9), f], -1)), -1)
        return w[..., 0][:, None, None] * p_mono + w[..., 1][:, None, None] * p_mv


def stats(err):
    e = err.numpy().ravel()
    return {"median_abs_m": float(np.median(e)), "mean_abs_m": float(e.mean())}


def train(kind, bank, vbank, iterations, expectation, seed=0):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = SelectionNet() if kind == "per_frame" else ColumnSelection(expectation)
    opt = torch.optim.Adam(net.parameters(), 1e-3)

    def fused(bk, rows):
        pm, pv, rel = bk["p_mono"][rows], bk["p_mv"][rows], bk["rel"][rows]
        if kind == "per_frame":
            return expectation(fuse(net(selection_features(rel, expectation(pm)[0], expectation(pv)[0])), pm, pv))[0]
        return expectation(net(rel, pm, pv))[0]

    for _ in range(iterations):
        rows = torch.from_numpy(np.sort(rng.choice(len(bank["target"]), 32, replace=False)))
        loss, _ = mv_loss(fused(bank, rows), bank["target"][rows])
        opt.zero_grad()
        loss.backward()
        opt.step()
    net.eval()
    with torch.no_grad():
        return stats((fused(vbank, torch.arange(len(vbank["target"]))) - vbank["target"]).abs())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-model", required=True)
    ap.add_argument("--cache", default=os.path.join(REPO, "data", "train-cache", "floc-mv-v1"))
    ap.add_argument("--bank-windows", type=int, default=1500)
    ap.add_argument("--iterations", type=int, default=3000)
    ap.add_argument("--out")
    a = ap.parse_args()
    torch.set_num_threads(2)
    with open(os.path.join(REPO, "training", "configs", "multiview-selection-v3.json")) as f:
        cfg = json.load(f)
    tr, va = ChunkSet(os.path.join(a.cache, "train")), ChunkSet(os.path.join(a.cache, "val"))
    ti, _ = split_indices(cfg, tr, 0)
    _, vi = split_indices(cfg, va, 0)
    mono, mv, source = frozen_networks(from_model=a.from_model)
    bi = np.sort(np.random.default_rng(cfg["seed"]).permutation(ti)[:a.bank_windows])
    bank = _bank(mono, mv, ChunkBatcher(tr, cfg, False), bi)
    vbank = _bank(mono, mv, ChunkBatcher(va, cfg, False), vi)
    t = vbank["target"]
    e_mono = (mv.expectation(vbank["p_mono"])[0] - t).abs()
    e_mv = (mv.expectation(vbank["p_mv"])[0] - t).abs()
    res = dict(source, bank_windows=int(len(bi)), val_windows=int(len(vi)), iterations=a.iterations,
               mono=stats(e_mono), multi=stats(e_mv), per_column_oracle=stats(torch.minimum(e_mono, e_mv)),
               per_frame_selection=train("per_frame", bank, vbank, a.iterations, mv.expectation),
               per_column_selection=train("per_column", bank, vbank, a.iterations, mv.expectation))
    if a.out:
        write_json(a.out, res)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
