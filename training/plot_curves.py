"""Learning curves of one or more runs (metrics.jsonl) -> a PNG.

Usage (from the repository root): /usr/bin/python3 training/plot_curves.py \
           --out docs/results/training-curves.png RUN_DIR_OR_METRICS_JSONL [...]
Left: training loss (smoothed over 20 logged steps) against iteration; right: the
validation median absolute column-depth error (m), the weight average's (train.ema_decay)
dashed. A run that starts from an earlier run's checkpoint ("init_model") is drawn after
its parents: its iterations are shifted by theirs, so a lineage reads as one schedule.
"""
import argparse, json, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from model_card import config_path, iterations_before, load as load_json, parent_run  # noqa: E402


def load(path):
    if os.path.isdir(path):
        path = os.path.join(path, "metrics.jsonl")
    rows = [json.loads(l) for l in open(path) if l.strip()]
    return [r for r in rows if r["kind"] == "train"], [r for r in rows if r["kind"] == "val"]


def run_name(run):
    if run.endswith("-metrics.jsonl"):  # a committed log: training/results/<name>-metrics.jsonl
        return os.path.basename(run)[:-len("-metrics.jsonl")]
    # a run dir, or its metrics.jsonl
    return os.path.basename(os.path.dirname(run) if run.endswith(".jsonl") else run.rstrip("/"))


def lineage_offset(name):
    """Iterations of the runs a run starts from (its config's "init_model", then theirs),
    0 for none or when a parent's result is missing (then the curve starts at 0)."""
    cfg = load_json(os.path.join("out", "train", name, "config.json")) or load_json(config_path(name))
    return (iterations_before(parent_run(cfg)) if cfg else 0) or 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    fig, (l, r) = plt.subplots(1, 2, figsize=(11, 4))
    for run in a.runs:
        tr, va = load(run)
        name = run_name(run)
        off = lineage_offset(name)
        if tr:
            it = np.array([x["iteration"] for x in tr]) + off
            loss = np.array([x["loss"] for x in tr])
            k = min(20, len(loss))
            sm = np.convolve(loss, np.ones(k) / k, mode="valid")
            l.plot(it[k - 1:], sm, label=name)
        if va:
            colour = None  # the average in its run's colour
            for kind, style in (("weights", "o-"), ("average", "s--")):
                pts = [x for x in va if x.get("weights", "weights") == kind]
                if pts:
                    (line,) = r.plot([x["iteration"] + off for x in pts],
                                     [x["val_median_abs_m"] for x in pts], style, color=colour,
                                     label=name if kind == "weights" else f"{name} (average)")
                    colour = line.get_color()
    l.set_xlabel("iteration"); l.set_ylabel("training loss (L1 + 20(1-cos) + 0.1 NLL)"); l.set_yscale("log")
    r.set_xlabel("iteration"); r.set_ylabel("validation median |column depth error| (m)")
    for ax in (l, r): ax.grid(alpha=0.3); ax.legend(fontsize=8)
    fig.tight_layout(); fig.savefig(a.out, dpi=110)
    print(f"plot_curves: wrote {a.out}")


if __name__ == "__main__":
    main()
