"""Scores a mono run's checkpoints on a held-out validation cache, for checkpoint and model selection.

Usage: /usr/bin/python3 training/select_checkpoint.py --run-dir out/train/floc-mono-3d-32k \
           [--run-dir ...] [--cache data/train-cache/floc-val-wide] [--out FILE.json]

Each run contributes up to three candidates: best.pt (what training kept by its own
validation split), and from last.pt the final weights and the final weight average
(when the run kept one). Every candidate is scored on ALL frames of the cache's "val"
split (held-out buildings, seeds 500,000+; never the benchmark suite's 9,000,001+) with
ray_errors.val_errors: median / mean / p90 absolute column-depth error (m), overall, by
horizontal FoV and by clutter. The wide cache is made once with

    /usr/bin/python3 training/make_data.py --config training/configs/val-wide.json

(24 shards x 16 buildings x 32 frames, each shard its own FoV / clutter / tilt draw over
the training ranges, where a run's own validation split is 2 shards). --baseline-model DIR adds a
shipped model (models/<name>, rebuilt from its ONNX graph by floc_train.onnx_import) as a
candidate named "shipped", so that a schedule started from it is ranked against where it
started; --print-export only ever names one of the runs' checkpoints. Candidates are
listed best first by --rank (default: the mean of the per-shard median errors, so that
each camera draw counts once whatever its frame count).
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np
import torch

from floc_train.atomic import write_json
from floc_train.data import REPO, FrameSet
from floc_train.model import D_MAX
from floc_train.selection import checkpoint_state
from floc_train.train import build_model
from ray_errors import val_columns, val_errors

DEFAULT_CACHE = os.path.join(REPO, "data", "train-cache", "floc-val-wide")
RANKS = ("shard_median_mean", "median_abs_m", "mean_abs_m", "p90_abs_m")


# Candidate names and the export_mono.py --checkpoint that exports each.
EXPORT_NAME = {"best": "best", "last-weights": "last", "last-average": "last-average"}


def candidates(run_dir, only=None):
    """(name, state_dict, iteration) of the run's checkpoints that exist (those in 'only',
    when given)."""
    out = []
    for name, ck_name in EXPORT_NAME.items():
        if only and name not in only:
            continue
        try:
            state, ck = checkpoint_state(run_dir, ck_name)
        except (OSError, ValueError):
            continue
        out.append((name, state, ck.get("iteration")))
    return out


def score(cfg, state, cache):
    net = build_model(cfg)
    net.load_state_dict(state)
    net.eval()
    cols = val_columns(net, cfg, cache)
    err, fs = cols[0], cols[3]
    res = val_errors(net, cfg, cache, columns=cols)
    shard = np.array([int(f["scene"][3:6]) for f in fs.meta["frames"]])
    res["per_shard_median_abs_m"] = [float(np.median(err[shard == k]))
                                     for k in sorted(set(shard.tolist()))]
    res["shard_median_mean"] = float(np.mean(res["per_shard_median_abs_m"]))
    # The share of frames whose own median column error is small: a frame that
    # localizes needs most of its columns right, not a low error pooled over frames.
    frame_med = np.median(err, axis=1)
    res["frames_median_below"] = {f"{t}m": float((frame_med < t).mean()) for t in (0.1, 0.2, 0.3)}
    return res


def report(row, log):
    """One progress line for a scored candidate."""
    r = row["scores"]
    it = f" it {row['iteration']}" if row["iteration"] is not None else ""
    print(f"{row['run']:24s} {row['candidate']:13s}{it}: shard-median mean "
          f"{r['shard_median_mean']:.4f}  median {r['all']['median_abs_m']:.4f}  "
          f"mean {r['all']['mean_abs_m']:.4f}  p90 {r['all']['p90_abs_m']:.4f} m  frames < 0.2 m "
          f"{r['frames_median_below']['0.2m']:.3f}", file=log, flush=True)


def shipped_candidate(model_dir):
    """(config, state_dict) of a shipped mono model: the config its manifest recorded at
    export, the weights rebuilt from its hash-checked graph."""
    from floc_train.onnx_frozen import mono_graph
    from floc_train.onnx_import import mono_state_from_onnx
    man, graph = mono_graph(model_dir)
    cfg = man["training"]["config"]
    return cfg, mono_state_from_onnx(graph, build_model(cfg))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run-dir", action="append", required=True)
    ap.add_argument("--baseline-model", action="append", default=[],
                    help="a shipped mono model directory scored beside the runs (never exported)")
    ap.add_argument("--cache", default=DEFAULT_CACHE)
    ap.add_argument("--rank", choices=RANKS, default="shard_median_mean")
    ap.add_argument("--only", help="comma-separated candidate names to score (default: all)")
    ap.add_argument("--out")
    ap.add_argument("--print-export", action="store_true",
                    help="print only the winner's export_mono.py --checkpoint on stdout "
                         "(progress goes to stderr)")
    a = ap.parse_args()
    log = sys.stderr if a.print_export else sys.stdout
    if not os.path.isfile(os.path.join(a.cache, "val", "frames.json")):
        sys.exit(f"select_checkpoint: no validation split in {a.cache}; make it with "
                 "/usr/bin/python3 training/make_data.py --config training/configs/val-wide.json")
    torch.set_num_threads(int(os.environ.get("FLOC_TORCH_THREADS", "2")))
    only = set(a.only.split(",")) if a.only else None
    baselines = []  # loaded first, so that a bad directory fails before any scoring
    for model_dir in a.baseline_model:
        try:
            baselines.append(shipped_candidate(model_dir))
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"select_checkpoint: --baseline-model: {e}")
    rows = []
    for run in a.run_dir:
        with open(os.path.join(run, "config.json")) as f:
            cfg = json.load(f)
        for name, state, it in candidates(run, only):
            r = score(cfg, state, a.cache)
            row = {"run": cfg["name"], "candidate": name, "iteration": it,
                   "shard_median_mean": r["shard_median_mean"], **r["all"], "scores": r}
            rows.append(row)
            report(row, log)
    if not rows:
        sys.exit("select_checkpoint: no candidate to score (no best.pt / last.pt, or --only "
                 "names none of best, last-weights, last-average)")
    for cfg, state in baselines:
        r = score(cfg, state, a.cache)
        rows.append({"run": cfg["name"], "candidate": "shipped", "iteration": None,
                     "shard_median_mean": r["shard_median_mean"], **r["all"], "scores": r})
        report(rows[-1], log)
    rows.sort(key=lambda r: r[a.rank])
    res = {"cache": os.path.relpath(a.cache, REPO), "rank": a.rank,
           "val_frames": len(FrameSet(os.path.join(a.cache, "val"))), "d_max_m": D_MAX,
           "candidates": rows}
    if a.out:
        write_json(a.out, res)
    print("ranked by", a.rank + ":", ", ".join(f"{r['run']}/{r['candidate']}" for r in rows),
          file=log)
    if a.print_export:
        print(EXPORT_NAME[next(r for r in rows if r["candidate"] != "shipped")["candidate"]])


if __name__ == "__main__":
    main()
