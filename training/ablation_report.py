#!/usr/bin/env python3
"""Summarises the 3D-prior ablation from its committed JSONs (training/results/ablation/).

Usage: /usr/bin/python3 training/ablation_report.py [--plot docs/results/ablation.png]
           [--out training/results/ablation-summary.json] [--markdown -]
Per (encoder, regime), the control scratch-long (compute-matched iterations,
training/ablation.py) last: mean and sample std over the seeds that finished of
single-frame SR@0.1m / 0.5m / 1m / 1m30deg and tracking SR@1m / RMSE(All), in %
and metres. eval/results_doc.py puts the markdown table into docs/results.md.
"""
import argparse
import glob
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
ORDER = ("scratch", "gcvi", "vsag", "gcvi-vsag", "scratch-long")
LABEL = {"scratch": "scratch", "gcvi": "GCVI", "vsag": "VSAG", "gcvi-vsag": "GCVI + VSAG",
         "scratch-long": "scratch, compute-matched"}
SF = (("sr_0_1m", "SR@0.1m"), ("sr_0_5m", "SR@0.5m"), ("sr_1m", "SR@1m"),
      ("sr_1m_30deg", "SR@1m30°"))


def load(results_dir):
    cells = []
    for p in sorted(glob.glob(os.path.join(results_dir, "*.json"))):
        with open(p) as f:
            cells.append(json.load(f))
    return cells


def summarise(cells):
    groups = {}
    for c in cells:
        groups.setdefault((c["encoder"], c["regime"]), []).append(c)
    out = []
    for regime in ("low", "full"):
        for enc in ORDER:
            g = groups.get((enc, regime))
            if not g:
                continue
            row = {"encoder": enc, "regime": regime, "seeds": sorted(c["seed"] for c in g),
                   "finetune_iterations": g[0]["finetune_iterations"]}
            for key, _ in SF:
                v = np.array([100 * c["suite"]["single_frame"][key] for c in g])
                row[key] = [float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else None]
            for key, scale in (("sr_1m", 100), ("rmse_all_m", 1)):
                v = np.array([scale * c["suite"]["tracking"][key] for c in g])
                row["tracking_" + key] = [float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else None]
            out.append(row)
    return out


def _fmt(ms, digits=1):
    m, s = ms
    return f"{m:.{digits}f}" if s is None else f"{m:.{digits}f} ± {s:.{digits}f}"


def markdown(rows):
    if not rows:
        return "No ablation cell has finished yet (training/results/ablation/ is empty).\n"
    lines = ["| regime | encoder | seeds | " + " | ".join(n for _, n in SF) +
             " | tracking SR@1m | tracking RMSE(All) m |",
             "|---|---|---|" + "---|" * (len(SF) + 2)]
    for r in rows:
        lines.append(f"| {r['regime']} | {LABEL[r['encoder']]} | {len(r['seeds'])} | " +
                     " | ".join(_fmt(r[k]) for k, _ in SF) +
                     f" | {_fmt(r['tracking_sr_1m'])} | {_fmt(r['tracking_rmse_all_m'], 2)} |")
    return "\n".join(lines) + "\n"


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
    for ax, regime in zip(axes, ("low", "full")):
        rs = [r for r in rows if r["regime"] == regime]
        x = np.arange(len(SF))
        for n, r in enumerate(rs):
            m = [r[k][0] for k, _ in SF]
            e = [r[k][1] or 0 for k, _ in SF]
            ax.bar(x + (n - (len(rs) - 1) / 2) * 0.2, m, 0.2, yerr=e, label=LABEL[r["encoder"]],
                   capsize=2)
        ax.set_xticks(x, [n for _, n in SF])
        ax.set_title(f"{regime} labels" + (" (10% of buildings)" if regime == "low" else ""))
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("single-frame success, % (mean ± std over seeds)")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=os.path.join(REPO, "training", "results", "ablation"))
    ap.add_argument("--out", default=os.path.join(REPO, "training", "results", "ablation-summary.json"))
    ap.add_argument("--plot", default=os.path.join(REPO, "docs", "results", "ablation.png"))
    ap.add_argument("--markdown", help="also print the table ('-' = stdout)")
    a = ap.parse_args()
    rows = summarise(load(a.results))
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"rows": rows, "command": "training/ablation.py; training/ablation_report.py"},
                  f, indent=1)
    os.replace(tmp, a.out)
    if rows and a.plot:
        plot(rows, a.plot)
    if a.markdown == "-":
        sys.stdout.write(markdown(rows))


if __name__ == "__main__":
    main()
