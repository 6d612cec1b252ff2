#!/usr/bin/env python3
"""Summarises the 3D-prior ablation from its committed JSONs (training/results/ablation/).

Usage: /usr/bin/python3 training/ablation_report.py [--plot docs/results/ablation.png]
           [--out training/results/ablation-summary.json] [--markdown -]
           [--update-doc docs/results.md]
Per (encoder, regime), the control scratch-long (compute-matched iterations,
training/ablation.py) last: mean and sample std over the seeds that finished of
single-frame SR@0.1m / 0.5m / 1m / 1m30deg and tracking SR@1m / RMSE(All), in %
and metres. results_section() is docs/results.md's "3D-prior ablation" section
(eval/results_doc.py writes it with the rest; --update-doc replaces just that
section in place, for new cells between benchmark runs).
"""
import argparse
import glob
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from floc_train.atomic import write_json, write_text  # noqa: E402
from ablation import ABLATION_MATCHING_MODEL  # noqa: E402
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


SECTION = "### 3D-prior ablation (GCVI / VSAG pretraining)"


def _diff(by, enc, regime, key="sr_1m"):
    s_, e_ = by.get(("scratch", regime)), by.get((enc, regime))
    return None if not (s_ and e_) else e_[key][0] - s_[key][0]


def results_section(rows, cell_dir=os.path.join(REPO, "training", "results", "ablation"),
                    matching_manifest=os.path.join(ABLATION_MATCHING_MODEL, "manifest.json")):
    """docs/results.md's ablation section (markdown, ending in a blank line)."""
    out = [SECTION + "\n",
           "`training/ablation.py` then `training/ablation_report.py` (from the committed cells in\n"
           "`training/results/ablation/`): the mono network fine-tuned with one budget from a random\n"
           "trunk or from a pretrained one, evaluated as `mono-l1` (with the calibrated matching of the\n"
           "scratch baseline floc-mono-v1, the same for every cell) on this suite. Single-frame and tracking figures in % (mean +- std over seeds when\n"
           "there are several). docs/training.md says how the pretraining and the cells were sized.\n",
           markdown(rows)]
    # When the cells ran: their matching, and the last commit of the cell files.
    cell_matchings = set()
    for f in sorted(os.listdir(cell_dir)) if os.path.isdir(cell_dir) else []:
        if f.endswith(".json"):
            with open(os.path.join(cell_dir, f)) as fh:
                cell_matchings.add(json.dumps(json.load(fh).get("matching"), sort_keys=True))
    try:
        last = subprocess.run(["git", "log", "-1", "--format=%cs", "--", cell_dir], cwd=REPO,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        last = ""
    shipped = {}
    if os.path.exists(matching_manifest):
        with open(matching_manifest) as fh:
            shipped = {k: v for k, v in json.load(fh).get("matching", {}).items()
                       if k != "calibrated_on"}
    if cell_matchings and cell_matchings != {json.dumps(shipped, sort_keys=True)}:
        out.append("The cells were matched with %s (the calibration when they ran; cells last committed %s),\n"
                   "not with floc-mono-v1's current calibration (%s), and by the engine of that time: compare\n"
                   "rows with each other, not with the tables above.\n"
                   % (" / ".join(sorted(cell_matchings)), last or "unknown",
                      json.dumps(shipped, sort_keys=True)))
    by = {(r["encoder"], r["regime"]): r for r in rows}
    for regime, goal in (("low", "at least +10 points"), ("full", "more than the seed spread")):
        s_, b_ = by.get(("scratch", regime)), by.get(("gcvi-vsag", regime))
        if not (s_ and b_):
            continue
        n = min(len(s_["seeds"]), len(b_["seeds"]))
        d = _diff(by, "gcvi-vsag", regime)
        if n < 3:
            out.append("* %s labels: GCVI + VSAG minus scratch, single-frame SR@1m %+.1f points, tracking SR@1m\n"
                       "  %+.1f points (goal %s; %d seed%s so far, so not yet a result).\n"
                       % (regime, d, _diff(by, "gcvi-vsag", regime, "tracking_sr_1m"), goal, n,
                          "" if n == 1 else "s"))
        elif regime == "low":
            out.append("* low labels: GCVI + VSAG minus scratch, single-frame SR@1m %+.1f points (goal %s): %s.\n"
                       % (d, goal, "met" if d >= 10 else "not met"))
        else:
            spread = max(s_["sr_1m"][1] or 0, b_["sr_1m"][1] or 0)
            out.append("* full labels: GCVI + VSAG minus scratch, single-frame SR@1m %+.1f points against a seed\n"
                       "  spread (the larger std) of %.1f (goal %s): %s.\n"
                       % (d, spread, goal, "met" if d > spread else "not met"))
    # Each prior alone against scratch (the paper's Table 4 rows), once it has cells.
    for enc, label in (("gcvi", "GCVI"), ("vsag", "VSAG")):
        parts = ["%s labels %+.1f points (%d seed%s)" % (
                     regime, _diff(by, enc, regime), len(by[(enc, regime)]["seeds"]),
                     "" if len(by[(enc, regime)]["seeds"]) == 1 else "s")
                 for regime in ("low", "full") if _diff(by, enc, regime) is not None]
        if parts:
            out.append("* %s alone minus scratch, single-frame SR@1m: %s.\n" % (label, "; ".join(parts)))
    # The compute-matched control: scratch given the pretraining's time as fine-tuning.
    for regime in ("low", "full"):
        c_, b_ = by.get(("scratch-long", regime)), by.get(("gcvi-vsag", regime))
        if c_ and b_:
            gap = b_["sr_1m"][0] - c_["sr_1m"][0]
            out.append("* %s labels, compute-matched: scratch fine-tuned %s iterations (the pretraining's time\n"
                       "  spent on fine-tuning) reaches single-frame SR@1m %.1f %% (%d seed%s), %+.1f points from\n"
                       "  scratch at the grid's budget; GCVI + VSAG is %.1f points %s it.\n"
                       % (regime, format(c_["finetune_iterations"], ","), c_["sr_1m"][0], len(c_["seeds"]),
                          "" if len(c_["seeds"]) == 1 else "s", _diff(by, "scratch-long", regime),
                          abs(gap), "above" if gap >= 0 else "below"))
    if os.path.exists(os.path.join(REPO, "docs", "results", "ablation.png")):
        out.append("![ablation](results/ablation.png)\n")
    return "\n".join(out) + "\n"


def update_doc(path, section):
    """Replaces the ablation section of 'path' (from its heading to the next heading
    of the same or a higher level) with 'section'; atomic."""
    with open(path) as f:
        text = f.read()
    start = text.find(SECTION)
    if start < 0:
        raise SystemExit(f"{path}: no '{SECTION}' section to replace")
    nxt = [i for i in (text.find("\n### ", start + 1), text.find("\n## ", start + 1)) if i >= 0]
    end = min(nxt) + 1 if nxt else len(text)
    write_text(path, text[:start] + section + text[end:])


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
    ap.add_argument("--update-doc", help="replace the ablation section of this document (docs/results.md)")
    a = ap.parse_args()
    rows = summarise(load(a.results))
    write_json(a.out, {"rows": rows, "command": "training/ablation.py; training/ablation_report.py"})
    if rows and a.plot:
        plot(rows, a.plot)
    if a.markdown == "-":
        sys.stdout.write(markdown(rows))
    if a.update_doc:
        update_doc(a.update_doc, results_section(rows))


if __name__ == "__main__":
    main()
