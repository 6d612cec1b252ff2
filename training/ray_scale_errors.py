#!/usr/bin/env python3
"""How much of a mono model's column-depth error is one scale per frame.

Usage: /usr/bin/python3 training/ray_scale_errors.py [--model models/floc-mono-v1]
           [--suite-data data/eval-suite] [--stride 8]
           [--out training/results/floc-mono-v1-scale-errors.json]

Runs the shipped ONNX model through OpenCV's dnn module (as flocd does; no torch) on
the benchmark suite's RGB frames (every stride-th frame of each scene of the four
building groups, full preprocessing from the raw render), and reports the median
absolute column error against the floorplan-only labels (depth40, clipped to the
network's 0.1-15 m), the per-frame scale s = exp(median log(pred / label)), and the
median error once each frame's depths are divided by its own s. That last figure is
an oracle bound (s comes from the labels): what matching with a free per-frame scale
(LikelihoodOptions::range_scale_samples) could recover at the true pose.
"""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import cv2
import numpy as np

from floc_train.data import REPO, iter_suite_frames
from floc_train.model import D_MAX, D_MIN
from export_mono import preprocess

GROUPS = ("apartment", "office", "hall", "mall")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=os.path.join(REPO, "models", "floc-mono-v1"))
    ap.add_argument("--suite-data", default=os.path.join(REPO, "data", "eval-suite"))
    ap.add_argument("--stride", type=int, default=8)
    ap.add_argument("--out", default=os.path.join(REPO, "training", "results",
                                                  "floc-mono-v1-scale-errors.json"))
    a = ap.parse_args()
    man = json.load(open(os.path.join(a.model, "manifest.json")))
    net = cv2.dnn.readNetFromONNX(os.path.join(a.model, man["onnx"]))
    depths = np.array(man["output"]["depths_m"])
    h, w = man["input"]["height"], man["input"]["width"]
    per_group = {}
    for group in GROUPS:
        if not os.path.isdir(os.path.join(a.suite_data, group, "f3loc")):
            raise SystemExit(f"ray_scale_errors: {a.suite_data}/{group} is missing (run scripts/eval_suite.sh)")
        rows = []
        for rgb, cam, d40 in iter_suite_frames(a.suite_data, group, a.stride):
            image, mask = preprocess(rgb, cam, h, w)
            net.setInput(image.numpy(), "image")
            net.setInput(mask.numpy(), "mask")
            p = net.forward()[0, :, 0, :]
            rows.append(((p * depths[:, None]).sum(0), np.clip(d40, D_MIN, D_MAX)))
        per_group[group] = rows
    def summary(rows):
        err = np.concatenate([np.abs(d - t) for d, t in rows])
        ls = np.array([np.median(np.log(d / t)) for d, t in rows])
        err_s = np.concatenate([np.abs(d / np.exp(s) - t) for (d, t), s in zip(rows, ls)])
        return {"frames": len(rows), "median_abs_m": float(np.median(err)),
                "median_abs_after_frame_scale_m": float(np.median(err_s)),
                "median_log_scale": float(np.median(ls)),
                "median_abs_log_scale": float(np.median(np.abs(ls))),
                "p90_abs_log_scale": float(np.percentile(np.abs(ls), 90))}
    res = {"model": man["version"], "stride": a.stride,
           "all": summary([r for g in GROUPS for r in per_group[g]]),
           "by_group": {g: summary(per_group[g]) for g in GROUPS}}
    with open(a.out + ".tmp", "w") as f:
        json.dump(res, f, indent=1)
    os.replace(a.out + ".tmp", a.out)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
