#!/usr/bin/env python3
"""Calibrates how a learned model's rays are matched, and writes it into its manifest.

The likelihood's sharpness (scale, 1/m of mean ray cost) and the matching fan's
spacing decide how a histogram filter trusts a model's rays; the right values
depend on the model's error distribution, so they are chosen per model, on the
calibration buildings (eval/suites/calibration.json: seeds 700,001+, never
trained on and not the benchmark suite), and stored in the manifest's
"matching" object, which flocd and floc-eval's model_matching apply.

Grid: cost l1 x scales x spacings x range-scale searches (LikelihoodOptions::
range_scale_samples / range_scale_max, written N@MAX; 1 = off), each a floc-eval
experiment (single frame + 100-frame tracking segments). Choice (see choose()):
among the cells whose median convergence (frames until the estimate stays within
1 m, and frames until the session reports tracking) is within 1.5 x the fastest
cell's, the highest tracking SR@1m, then the lowest tracking RMSE(All), then the highest
single-frame SR@1m, then the wider spacing and the smaller search (cheaper
matching).

Usage: /usr/bin/python3 training/calibrate_matching.py --model models/floc-mono-v1
           [--scales 2,3,4,6] [--spacings 10,5] [--range-scales 1,5@1.15] [--apply]
Writes training/results/<model name>-calibration.json; --apply also writes the
choice into <model>/manifest.json (atomically; the ONNX and its hash are untouched).
Budget: about 2 minutes per grid cell on 2 cores, plus ~1.5 min to render the
buildings once.
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from floc_train.atomic import write_json  # noqa: E402


def parse_range_scales(text):
    """'1,5@1.15' -> [(1, None), (5, 1.15)]: search samples and largest scale."""
    out = []
    for item in text.split(","):
        n, _, m = item.partition("@")
        n = int(n)
        if n < 1 or n > 9 or (n > 1 and not m):
            raise SystemExit(f"calibrate: bad --range-scales entry {item!r} (want N or N@MAX, N in 1-9)")
        out.append((n, float(m) if n > 1 else None))
    return out


def grid_suite(model_dir, scales, spacings, range_scales=((1, None),)):
    with open(os.path.join(REPO, "eval", "suites", "calibration.json")) as f:
        suite = json.load(f)
    exps = []
    for n, m in range_scales:
        for sp in spacings:
            for sc in scales:
                e = {"name": f"l1-s{sc:g}-r{sp:g}", "source": "encoder", "encoder_dir": model_dir,
                     "cost": "l1", "scale": sc, "ray_spacing_deg": sp,
                     "description": f"plain L1, scale {sc:g}/m, rays {sp:g} deg apart"}
                if n > 1:
                    e["name"] += f"-k{n}x{m:g}"
                    e["range_scale_samples"], e["range_scale_max"] = n, m
                    e["description"] += f", best of {n} range scales within x/ {m:g}"
                exps.append(e)
    suite["experiments"] = exps
    return suite


def rows_from(results):
    rows = []
    for e in results["experiments"]:
        sf, sq = e["single_frame"]["refined"], e["sequences"]["refined"]
        c = e["config"]
        rows.append({"name": e["name"], "cost": c["cost"], "scale": c["scale"],
                     "ray_spacing_deg": float(e["name"].split("-r")[-1].split("-")[0]),
                     "range_scale_samples": c.get("range_scale_samples", 1),
                     "range_scale_max": c.get("range_scale_max"),
                     "single_sr_1m": sf["sr_1m"], "single_sr_0_5m": sf["sr_0_5m"],
                     "tracking_sr_1m": sq["success"]["1.0m"],
                     "tracking_sr_0_5m": sq["success"]["0.5m"],
                     "tracking_rmse_all_m": sq["rmse_all_m"], "tracking_rmse_succ_m": sq["rmse_succ_m"],
                     "false_tracking_rate": e["sequences"]["false_tracking_rate"],
                     "segments": sq["segments"], "single_frames": sf["frames"],
                     "median_frames_to_converge_1m": _median_frames(e["sequences"]["segments"],
                                                                     "frames_to_converge_1m"),
                     "median_frames_to_reported_tracking": _median_frames(
                         e["sequences"]["segments"], "frames_to_reported_tracking")})
    return rows


def _median_frames(segments, key):
    """Median over segments of 'key' (frames until the estimate first stays within 1 m,
    or until the session first reports tracking); a segment that never gets there counts
    as its length + 1."""
    v = sorted(g[key] if g.get(key) is not None else len(g["errors_m"]) + 1 for g in segments)
    return v[len(v) // 2] if v else None


CONVERGE_SLACK = 1.5


def choose(rows):
    """Among the cells that converge within CONVERGE_SLACK x the fastest cell's, both in
    median frames until the estimate stays within 1 m and in median frames until the
    session reports tracking (what a user sees), the highest tracking SR@1m, then the
    lowest RMSE(All), then the highest single-frame SR@1m, then the wider spacing. The
    convergence guard keeps a soft likelihood from buying tail accuracy with a user
    waiting twice as long. Rows without the reported-tracking figure (results cached
    before it was recorded) are guarded on the first only."""
    fastest = min(r["median_frames_to_converge_1m"] for r in rows)
    reported = [r["median_frames_to_reported_tracking"] for r in rows
                if r.get("median_frames_to_reported_tracking") is not None]
    fastest_reported = min(reported) if reported else None
    ok = [r for r in rows if r["median_frames_to_converge_1m"] <= CONVERGE_SLACK * fastest and
          (fastest_reported is None or r.get("median_frames_to_reported_tracking") is None or
           r["median_frames_to_reported_tracking"] <= CONVERGE_SLACK * fastest_reported)]
    return max(ok, key=lambda r: (r["tracking_sr_1m"], -r["tracking_rmse_all_m"],
                                  r["single_sr_1m"], r["ray_spacing_deg"],
                                  -r["range_scale_samples"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--scales", default="2,3,4,6")
    ap.add_argument("--spacings", default="10,5")
    ap.add_argument("--range-scales", default="1", help="range-scale searches, N or N@MAX (1 = off)")
    ap.add_argument("--apply", action="store_true")
    ap.add_argument("--rerun", action="store_true", help="evaluate even if results exist")
    a = ap.parse_args()
    model = os.path.abspath(a.model)
    with open(os.path.join(model, "manifest.json")) as f:
        manifest = json.load(f)
    name = manifest["name"]
    out = os.path.join(REPO, "out", "calibration", name)
    os.makedirs(out, exist_ok=True)
    suite_path = os.path.join(out, "suite.json")  # the cells that run this time
    suite = grid_suite(model, [float(s) for s in a.scales.split(",")],
                       [float(s) for s in a.spacings.split(",")], parse_range_scales(a.range_scales))
    # One cached result per grid cell (out/calibration/<name>/cells/<cell>.json, with the
    # cell's definition and the model version): only missing or changed cells run.
    cells_dir = os.path.join(out, "cells")
    os.makedirs(cells_dir, exist_ok=True)
    results, missing = {}, []
    for e in suite["experiments"]:
        path = os.path.join(cells_dir, e["name"] + ".json")
        if os.path.exists(path) and not a.rerun:
            with open(path) as f:
                cell = json.load(f)
            if cell["definition"] == e and cell["model"] == manifest["version"]:
                results[e["name"]] = cell["result"]
                continue
        missing.append(e)
    if missing:
        run_suite = dict(suite, experiments=missing)
        write_json(suite_path, run_suite)
        subprocess.run(["bash", os.path.join(REPO, "scripts", "eval_suite.sh"), "--suite", suite_path,
                        "--data", os.path.join(REPO, "data", "calib-suite"), "--out", out],
                       check=True, env=dict(os.environ, BUILD_DIR=os.environ.get("BUILD_DIR", "build")))
        with open(os.path.join(out, "results.json")) as f:
            ran = {e["name"]: e for e in json.load(f)["experiments"]}
        for e in missing:
            results[e["name"]] = ran[e["name"]]
            write_json(os.path.join(cells_dir, e["name"] + ".json"),
                       {"definition": e, "model": manifest["version"], "result": ran[e["name"]]}, indent=None)
    rows = rows_from({"experiments": [results[e["name"]] for e in suite["experiments"]]})
    best = choose(rows)
    matching = {"cost": best["cost"], "scale": best["scale"],
                "ray_spacing_deg": best["ray_spacing_deg"]}
    if best["range_scale_samples"] > 1:
        matching["range_scale_samples"] = best["range_scale_samples"]
        matching["range_scale_max"] = best["range_scale_max"]
    matching["calibrated_on"] = f"{suite['name']} ({os.path.relpath(__file__, REPO)})"
    record = {"model": manifest["version"], "suite": suite["name"],
              "criterion": "among cells with median frames-to-converge(1 m) and median "
                           "frames-to-reported-tracking each <= 1.5 x the fastest cell's: max "
                           "tracking SR@1m, then min tracking RMSE(All), then max single-frame "
                           "SR@1m, then the wider spacing",
              "command": "training/calibrate_matching.py --model " + os.path.relpath(model, REPO) +
                         f" --scales {a.scales} --spacings {a.spacings} --range-scales {a.range_scales}",
              "rows": rows, "chosen": matching}
    res = os.path.join(REPO, "training", "results", f"{name}-calibration.json")
    write_json(res, record)
    print(json.dumps(matching))
    if a.apply:
        manifest["matching"] = matching
        path = os.path.join(model, "manifest.json")
        write_json(path, manifest)
        print(f"calibrate: wrote matching into {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
