#!/usr/bin/env python3
"""Writes a fused (multi-frame) model directory's MODEL_CARD.md from the measurements.

Usage: /usr/bin/python3 training/fused_model_card.py --model models/floc-fused-v3 \
           [--eval out/eval/results.json [--eval out/eval-fused/results.json ...]] \
           [--latency training/results/floc-fused-v3-latency.md]
(a later --eval's experiments replace an earlier one's of the same name)
Sources: the manifest (graphs, selection, training provenance), the two training runs'
result.json (copied to training/results/<name>-{multiview,selection}-result.json), the
benchmark suite's results.json and the service benchmark's table. No hand-typed figures.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from model_card import M, P, load  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--eval", action="append", default=[])
    ap.add_argument("--latency")
    a = ap.parse_args()
    man = load(os.path.join(a.model, "manifest.json"))
    name = man["name"]
    tr = man.get("training", {})
    # A selection retrained on another fused model's graphs (train_multiview --from-model)
    # keeps that model's multi-view network: its training run is that model's.
    graphs_from = os.path.basename(os.path.normpath(tr["from_model"])) if tr.get("from_model") else name
    mv_res = load(f"training/results/{name}-multiview-result.json") or \
        load(f"training/results/{graphs_from}-multiview-result.json")
    if tr.get("mono_model"):
        mono_is = (f"the `{os.path.basename(os.path.normpath(tr['mono_model']))}` weights, version "
                   f"`{tr.get('mono_model_version')}`")
    elif tr.get("from_model"):
        mono_is = f"the mono half of `{graphs_from}`"
    else:
        mono_is = f"the weights of the mono run `{tr.get('mono_run', '?')}`"
    sel_res = load(f"training/results/{name}-selection-result.json")
    ev = None
    for path in a.eval or ["out/eval/results.json"]:
        more = load(path)
        if more:
            ev = ev or {"experiments": []}
            names = {e["name"] for e in more["experiments"]}
            ev["experiments"] = [e for e in ev["experiments"] if e["name"] not in names] + \
                more["experiments"]
    calibrated = "calibrated_on" in man.get("matching", {}) and \
        os.path.exists(f"training/results/{name}-calibration.json")
    mvm = man["multiview"]
    out = [f"# {name}\n",
           f"Version `{man['version']}`. A floc ray encoder of kind `fused` (core/multiframe_encoder.h):",
           "the mono network, F3Loc's multi-view network over a session's last 4 frames, and a learned",
           "selection that blends their depth distributions (the FLoc paper's Ours_s, Ours_m, Ours_f),",
           "trained on floc-synth only (docs/training.md, \"Multi-frame model\").\n",
           "## What is in the directory\n",
           f"* `{man['onnx']}`: the mono network ({mono_is}), 40 columns.",
           f"* `{mvm['frame_onnx']}`: per-frame column features, {mvm['feature_channels']} channels x "
           f"{mvm['columns']} columns.",
           f"* `{mvm['cost_onnx']}`: the cost network over the plane-sweep volume (built in C++), "
           f"{len(man['output']['depths_m'])} depth hypotheses x {mvm['columns']} columns.",
           f"* `manifest.json`: shapes, hashes, the selection MLP ({len(mvm['selection'])} layers, "
           "BatchNorm folded) and the matching "
           + ("calibration of this model (`training/calibrate_matching.py`, "
              f"training/results/{name}-calibration.json): " if calibrated
              else "calibration carried over from the mono model: ")
           + ", ".join(f"{k} {v}" for k, v in man.get("matching", {}).items() if k != "calibrated_on") + ".",
           "* `fixtures.json` + `fixtures/`: parity fixtures (two 6-frame tours) that"
           " core/multiframe_encoder_test.cc replays.\n",
           "## Training\n"]
    if mv_res:
        b = mv_res["best"]
        out.append("* Multi-view network" + ("" if graphs_from == name else f" (`{graphs_from}`'s)")
                   + f": {mv_res['iterations_done']} iterations in "
                   f"{mv_res['elapsed_s'] / 60:.0f} min on 2 CPU cores, {mv_res['train_chunks']} training "
                   f"windows, trunk from `{mv_res.get('init_trunk')}`; best validation median column "
                   f"error {M(b['val_median_abs_m'])} ({P(b['val_median_rel'])} relative) at iteration "
                   f"{b['iteration']}.")
    if sel_res:
        b = sel_res["best"]
        took = (f"{sel_res['elapsed_s'] / 60:.0f} min" if sel_res["elapsed_s"] >= 60
                else f"{sel_res['elapsed_s']:.0f} s")
        out.append(f"* Selection net: {sel_res['iterations_done']} iterations in {took} on the frozen "
                   f"networks ({sel_res.get('bank_windows', '?')} training windows run through them "
                   "first); validation median "
                   f"column error of the fused depth {M(b['val_median_abs_m'])} "
                   f"({P(b['val_median_rel'])} relative).")
    out.append("")
    if ev:
        E = {e["name"]: e for e in ev["experiments"]}
        out.append("## Measured on floc's held-out benchmark suite\n")
        out.append("`scripts/eval_suite.sh --only oracle-chunks,mono-chunks,multi-chunks,fused-chunks,"
                   "hard-rule-chunks,multi,fused,hard-rule` (docs/results.md has the tables in context).\n")
        rows = [(n, l) for n, l in (("oracle-chunks", "oracle rays"), ("mono-chunks", "mono"),
                                     ("multi-chunks", "multi-view"), ("fused-chunks", "fused"),
                                     ("hard-rule-chunks", "hard rule")) if n in E]
        if rows:
            out.append("| single frame (chunk reference frames) | frames | SR@0.5m | SR@1m | SR@1m30deg |")
            out.append("|---|---|---|---|---|")
            for n, l in rows:
                r = E[n]["single_frame"]["refined"]
                out.append(f"| {l} | {r['frames']} | {P(r['sr_0_5m'])} | {P(r['sr_1m'])} | {P(r['sr_1m_30deg'])} |")
            out.append("")
            groups = sorted({g for n, _ in rows
                             for g in E[n]["single_frame"].get("refined_by_group", {})})
            if len(groups) > 1:
                out.append("Single-frame SR@1m per chunk group: " + "; ".join(
                    g + ": " + ", ".join(
                        f"{l} {P(E[n]['single_frame']['refined_by_group'][g]['sr_1m'])}"
                        for n, l in rows if g in E[n]["single_frame"].get("refined_by_group", {}))
                    for g in groups) + ".\n")
        rows = [(n, l) for n, l in (("multi", "multi-view"), ("fused", "fused"), ("hard-rule", "hard rule"))
                if n in E and E[n].get("sequences")]
        if rows:
            out.append("| 100-frame tracking (tours) | segments | SR@1m | SR@0.5m | RMSE(All) |")
            out.append("|---|---|---|---|---|")
            for n, l in rows:
                q = E[n]["sequences"]["refined"]
                out.append(f"| {l} | {q['segments']} | {P(q['success']['1.0m'])} | "
                           f"{P(q['success']['0.5m'])} | {M(q['rmse_all_m'])} |")
            out.append("")
    if a.latency and os.path.exists(a.latency):
        out.append("## Latency in flocd\n")
        out.append(open(a.latency).read().strip() + "\n")
    out.append("## Limits\n")
    out.append("* Trained and measured on synthetic buildings only; real phone images have not been tried.")
    out.append("* The multi-view half needs the relative poses of the 3 previous frames (a phone's VIO);"
               " without them, or until the window fills, the session runs mono.")
    if not calibrated:
        out.append("* The matching calibration is the mono model's; it was not re-calibrated for the fused rays.")
    with open(os.path.join(a.model, "MODEL_CARD.md"), "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"wrote {os.path.join(a.model, 'MODEL_CARD.md')}")


if __name__ == "__main__":
    main()
