"""Learning curves of one or more runs (metrics.jsonl) -> a PNG.

Usage: /usr/bin/python3 training/plot_curves.py --out docs/results/training-curves.png \
           RUN_DIR_OR_METRICS_JSONL [...]
Left: training loss (smoothed over 20 logged steps) against iteration; right: the
validation median absolute column-depth error (m).
"""
import argparse, json, os
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

def load(path):
    if os.path.isdir(path):
        path = os.path.join(path, "metrics.jsonl")
    rows = [json.loads(l) for l in open(path) if l.strip()]
    return [r for r in rows if r["kind"] == "train"], [r for r in rows if r["kind"] == "val"]

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    fig, (l, r) = plt.subplots(1, 2, figsize=(11, 4))
    for run in a.runs:
        tr, va = load(run)
        if run.endswith("-metrics.jsonl"):  # a committed log: training/results/<name>-metrics.jsonl
            name = os.path.basename(run)[:-len("-metrics.jsonl")]
        else:                                # a run dir, or its metrics.jsonl
            name = os.path.basename(os.path.dirname(run) if run.endswith(".jsonl") else run.rstrip("/"))
        if tr:
            it = np.array([x["iteration"] for x in tr]); loss = np.array([x["loss"] for x in tr])
            k = min(20, len(loss))
            sm = np.convolve(loss, np.ones(k) / k, mode="valid")
            l.plot(it[k - 1:], sm, label=name)
        if va:
            r.plot([x["iteration"] for x in va], [x["val_median_abs_m"] for x in va], "o-", label=name)
    l.set_xlabel("iteration"); l.set_ylabel("training loss (L1 + 20(1-cos) + 0.1 NLL)"); l.set_yscale("log")
    r.set_xlabel("iteration"); r.set_ylabel("validation median |column depth error| (m)")
    for ax in (l, r): ax.grid(alpha=0.3); ax.legend(fontsize=8)
    fig.tight_layout(); fig.savefig(a.out, dpi=110)
    print(f"plot_curves: wrote {a.out}")

if __name__ == "__main__":
    main()
