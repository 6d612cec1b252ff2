#!/usr/bin/python3
"""Writes docs/results.md from a benchmark run (out/eval/results.{json,md}).

Usage: eval/results_doc.py [--out-dir out/eval] [--doc docs/results.md]
                           [--gen-s N] [--eval-s N] [--machine TEXT]
The study tables and headline figures come from results.json; the full
tables are results.md as floc-eval wrote it; the plots are copied next to
the document (docs/results/).
"""
import argparse
import glob
import json
import os
import shutil

P = lambda x: "%.1f %%" % (100 * x)  # noqa: E731
M = lambda x: "%.3f m" % x  # noqa: E731


def _arg(args, flag, default=None):
    return args[args.index(flag) + 1] if flag in args else default


def suite_data_prose(suite_path):
    """The data paragraph, from the suite file (so it cannot go stale)."""
    suite = json.load(open(suite_path))
    d = suite.get("defaults", {})
    groups, chunk_groups, seeds, frames, cams = [], [], [], set(), set()
    total = 0
    for sc in suite["scenes"]:
        a = sc.get("synth_args", [])
        n = int(_arg(a, "--buildings", 1))
        total += n
        seeds.append(int(_arg(a, "--seed", 0)))
        cams.add("F3Loc's Gibson camera (640x480, f = 240, HFoV 106 deg)" if "--gibson-camera" in a
                 else "the default camera")
        text = "%d %s (%s-%s m, furniture at %s items / 8 m^2)" % (
            n, sc["name"], _arg(a, "--min-size", "?"), _arg(a, "--max-size", "?"),
            _arg(a, "--clutter", "?"))
        if _arg(a, "--trajectory", "t") in ("f", "g"):
            chunk_groups.append("%s: %s frames = %d 4-frame chunks of style %s per building" % (
                text, _arg(a, "--frames", "?"), int(_arg(a, "--frames", 0)) // 4,
                _arg(a, "--trajectory")))
        else:
            frames.add(int(_arg(a, "--frames", 0)))
            groups.append(text)
    seg = d.get("segment_length", 100)
    per = d.get("segments_per_scene", 3)
    chunks = ""
    if chunk_groups:
        chunks = ("Chunk scenes (F3Loc's Gibson(f) and Gibson(g) layouts, for the multi-frame\n"
                  "models): %s; single-frame results there use each chunk's reference (last) frame.\n"
                  % "; ".join(chunk_groups))
    return ("%d procedural buildings never used for training (floc-synth `--seed` %s to %s, from\n"
            "`%s`; training uses seeds below 1,000,000). Tour scenes: %s. One %s-frame Gibson(t)-style\n"
            "tour per building (through doors between rooms, hand-held height and tilt jitter), %s.\n"
            "Sequences: up to %d %d-frame segments per tour, each from a uniform prior, with ground-truth\n"
            "odometry as in F3Loc's evaluation. Single frame: every %s frame of the tours (unless an\n"
            "experiment sets its own stride).\n%s"
            % (total, "{:,}".format(min(seeds)), "{:,}".format(max(seeds)), suite_path,
               "; ".join(groups), "/".join(str(f) for f in sorted(frames)), " and ".join(sorted(cams)),
               per, seg, {1: "", 2: "2nd", 3: "3rd"}.get(d.get("single_frame_stride", 1),
                                                      "%dth" % d.get("single_frame_stride", 1)),
               chunks))


def suite_model_dir(suite_path, experiment):
    """The encoder_dir of the suite's experiment named 'experiment' ("" when absent)."""
    for e in json.load(open(suite_path)).get("experiments", []):
        if e.get("name") == experiment:
            return e.get("encoder_dir", "")
    return ""


def learned_section(w, E, sf, sq, a):
    """The learned mono model next to oracle and depth-image rays on the same frames."""
    if "mono" not in E or not E["mono"].get("single_frame"):
        w("## Learned mono model\n\nNot in this run (no model directory, or the experiment was skipped).\n")
        return
    w("## Learned mono model (RGB frames -> rays)\n")
    model = a.model_dir
    mt = {}
    if os.path.exists(os.path.join(model, "manifest.json")):
        mt = json.load(open(os.path.join(model, "manifest.json"))).get("matching", {})
    w("`%s` (docs/training.md, its MODEL_CARD.md) on the suite's RGB frames, the\n"
      "same frames and floorplans as the oracle and depth-image rows. `mono-l1` is matched as flocd\n"
      "matches RGB sessions, with the manifest's calibrated matching (%s; chosen on separate\n"
      "calibration buildings by `training/calibrate_matching.py`, docs/training.md); the other rows\n"
      "use 11 rays 10 deg apart and the depth images' likelihood scale (12/m).\n"
      % (model, ", ".join("%s %s" % (k, v) for k, v in mt.items() if k != "calibrated_on") or "none"))
    if "mono-l1-scratch" in E:
        w("`mono-l1-scratch` is `%s`: the same network with a randomly initialised\n"
          "encoder instead of the GCVI + VSAG pretrained one (its data and schedule: its\n"
          "MODEL_CARD.md), matched with its own calibrated matching.\n"
          % suite_model_dir(a.suite, "mono-l1-scratch"))
    if "mono-l1-previous" in E:
        w("`mono-l1-previous` is `%s`, flocd's previous default (its MODEL_CARD.md), matched\n"
          "with its own calibrated matching.\n" % suite_model_dir(a.suite, "mono-l1-previous"))
    w("| rays | cost | frames | SR@0.1m | SR@0.5m | SR@1m | SR@1m30deg | median error |\n"
      "|---|---|---|---|---|---|---|---|")
    rows = [("oracle", "oracle (floorplan ray casts)", "L1"), ("depth", "rendered depth image", "asymmetric"),
            ("mono-l1", "learned mono (RGB)", "L1, calibrated (what flocd runs)"),
            ("mono-l1-no-scale-search", "learned mono (RGB)", "L1, calibrated, no range-scale search"),
            ("mono-l1-previous", "learned mono, previous default", "L1, its calibration"),
            ("mono-l1-scratch", "learned mono, scratch encoder", "L1, its calibration"),
            ("mono-l1-uncalibrated", "learned mono (RGB)", "L1, scale 12, 10 deg (before calibration)"),
            ("mono", "learned mono (RGB)", "asymmetric (the depth default)"),
            ("mono-weighted", "learned mono, uncertainty weights", "asymmetric"),
            ("oracle-cluttered", "oracle, cluttered buildings", "L1"),
            ("mono-cluttered", "learned mono, cluttered buildings", "L1, calibrated (what flocd runs)")]
    for n, label, cost in rows:
        if n not in E or not E[n].get("single_frame"):
            continue
        r = sf(n)
        w("| %s | %s | %d | %s | %s | %s | %s | %s |" % (label, cost, r["frames"], P(r["sr_0_1m"]),
                                                         P(r["sr_0_5m"]), P(r["sr_1m"]),
                                                         P(r["sr_1m_30deg"]), M(r["median_position_m"])))
    best = "mono-l1" if "mono-l1" in E else "mono"
    ratio = sf(best)["sr_1m"] / max(1e-9, sf("oracle")["sr_1m"])
    w("\nSingle-frame SR@1m of the learned rays (`%s`, what flocd runs) is %.3f x the oracle's on the\n"
      "same frames (goal: at least 0.75 x; %s). For scale: the FLoc paper's Ours_s reaches\n"
      "43.1 %% on real Gibson(g).\n"
      % (best, ratio, "reached" if ratio >= 0.75 else "not reached"))
    if all(n in E and E[n].get("single_frame") and E[n].get("sequences")
           for n in ("mono", "mono-weighted")):
        w("Per-ray weights from the predicted spread (`mono-weighted` against `mono`, both with the\n"
          "asymmetric cost): single-frame SR@1m %s against %s, tracking SR@1m %s against %s, RMSE(All)\n"
          "%s against %s. They stay off by default; under the calibrated L1 they cost single-frame\n"
          "SR@1m too (docs/training.md, \"What else was tried on its rays\").\n"
          % (P(sf("mono-weighted")["sr_1m"]), P(sf("mono")["sr_1m"]),
             P(sq("mono-weighted")["success"]["1.0m"]), P(sq("mono")["success"]["1.0m"]),
             M(sq("mono-weighted")["rmse_all_m"]), M(sq("mono")["rmse_all_m"])))
    w("| rays | segments | SR@1m | SR@0.5m | SR@0.2m | RMSE(Succ) | RMSE(All) | false tracking |\n"
      "|---|---|---|---|---|---|---|---|")
    for n, label in (("oracle", "oracle"), ("depth", "rendered depth image"),
                     ("mono-l1", "learned mono (RGB), calibrated L1 (what flocd runs)"),
                     ("mono-l1-no-scale-search", "learned mono, calibrated L1 without the range-scale search"),
                     ("mono-l1-previous", "learned mono, previous default, its calibrated L1"),
                     ("mono-l1-scratch", "learned mono, scratch encoder, its calibrated L1"),
                     ("mono-l1-uncalibrated", "learned mono, L1 at scale 12, 10 deg (before calibration)"),
                     ("mono", "learned mono, asymmetric cost"),
                     ("mono-weighted", "learned mono, uncertainty weights"),
                     ("mono-cluttered", "learned mono, cluttered buildings, calibrated L1")):
        if n not in E or not E[n].get("sequences"):
            continue
        q = sq(n)
        w("| %s | %d | %s | %s | %s | %s | %s | %s |" % (
            label, q["segments"], P(q["success"]["1.0m"]), P(q["success"]["0.5m"]),
            P(q["success"]["0.2m"]), M(q["rmse_succ_m"]), M(q["rmse_all_m"]),
            P(E[n]["sequences"]["false_tracking_rate"])))
    q = sq(best)
    met = q["success"]["1.0m"] >= 0.95 and q["rmse_all_m"] <= 0.35
    w("\n100-frame segments from a uniform prior (goal: SR@1m >= 95 %%, RMSE(All) <= 0.35 m; `%s`: %s\n"
      "and %s, so %s; the paper's Ours_s on Gibson(t): 97.3 %% / 0.35 m). False tracking = share of\n"
      "frames reported as tracking while more than 1 m off.\n"
      % (best, P(q["success"]["1.0m"]), M(q["rmse_all_m"]), "reached" if met else "not reached"))
    if a.ray_errors and os.path.exists(a.ray_errors):
        re = json.load(open(a.ray_errors))
        w("### Column-depth errors\n")
        w("From `%s` (`training/ray_errors.py`): the network's 40 column depths against the\n"
          "floorplan-only labels (depth40, clipped to 0.1-15 m).\n" % a.ray_errors)
        w("| frames | group | columns | median abs error | p90 abs error | median relative | labels > 15 m |\n"
          "|---|---|---|---|---|---|---|")
        for g, v in sorted(re.get("suite", {}).items()):
            w("| benchmark suite (Gibson camera) | %s | %d | %s | %s | %s | %s |" % (
                g, v["columns"], M(v["median_abs_m"]), M(v["p90_abs_m"]), P(v["median_rel"]),
                P(v["label_beyond_15m"])))
        val = re.get("validation", {})
        for key, label in (("by_hfov_deg", "HFoV %s deg"), ("by_clutter", "clutter %s items / 8 m^2")):
            for g, v in val.get(key, {}).items():
                w("| validation buildings (seeds 500000+) | %s | %d | %s | %s | %s | %s |" % (
                    label % g, v["columns"], M(v["median_abs_m"]), M(v["p90_abs_m"]),
                    P(v["median_rel"]), P(v["label_beyond_15m"])))
        w("")
    abl = "training/results/ablation-summary.json"
    if os.path.exists(abl):
        import importlib.util
        spec = importlib.util.spec_from_file_location("ablation_report", "training/ablation_report.py")
        rep = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(rep)
        w(rep.results_section(json.load(open(abl))["rows"]))
    lat = "training/results/%s-latency.md" % os.path.basename(os.path.normpath(model))
    if os.path.exists(lat):
        w("### Latency in flocd\n")
        w("`build/tests/floc_service_bench --kind rgb` (%s; medians and p99 of one run, same\n"
          "machine; the command and conditions follow the tables):\n" % lat)
        w(open(lat).read().strip() + "\n")


def multiframe_section(w, E, sf, sq, suite):
    """The multi-frame models (multi-view, fused, hard rule) next to mono and oracle."""
    chunk = [n for n in ("oracle-chunks", "mono-chunks", "multi-chunks", "fused-chunks",
                         "hard-rule-chunks") if n in E and E[n].get("single_frame")]
    fused_dir = suite_model_dir(suite, "fused") or suite_model_dir(suite, "fused-chunks")
    fman = {}
    if fused_dir and os.path.exists(os.path.join(fused_dir, "manifest.json")):
        fman = json.load(open(os.path.join(fused_dir, "manifest.json")))
    mt = fman.get("matching", {})

    def is_fused_mono_half(n):
        """Whether experiment n's mono model has the fused model's mono graph (same hash)."""
        try:
            man = json.load(open(os.path.join(suite_model_dir(suite, n), "manifest.json")))
        except (OSError, ValueError):
            return False
        return bool(man.get("onnx_sha256")) and man.get("onnx_sha256") == fman.get("onnx_sha256")

    def mono_label(n):
        """'mono (<model>, ...)': which mono model an experiment ran, and whether it is the
        fused model's mono half (the like-for-like row) and flocd's default."""
        tags = ["the fused model's mono half"] if is_fused_mono_half(n) else []
        if n == "mono-l1":
            tags.append("flocd's default")
        d = suite_model_dir(suite, n) or "?"
        return "mono (%s)" % ", ".join([os.path.basename(os.path.normpath(d))] + tags)

    # Tours: flocd's default mono model, and the scratch baseline only when it is the fused
    # model's mono half (then it is the like-for-like row).
    tours = [n for n in ("mono-l1-scratch", "mono-l1-previous", "mono-l1", "multi", "fused", "hard-rule")
             if n in E and E[n].get("sequences")
             and (n not in ("mono-l1-scratch", "mono-l1-previous") or is_fused_mono_half(n))]
    if not any(n in E for n in ("multi-chunks", "fused-chunks", "multi", "fused")):
        w("## Multi-frame model\n\nNot in this run (no fused model, or the experiments were skipped).\n")
        return
    w("## Multi-frame model (the paper's Ours_m and Ours_f)\n")
    w("`" + (fused_dir or "?") + "` (docs/training.md, \"Multi-frame model\"): the mono network, the\n"
      "multi-view network over each frame's 3 predecessors and the learned selection that fuses\n"
      "them, matched with the manifest's calibration (%s). Single frames: the reference frames of\n"
      "4-frame chunks (scenes chunks-f and chunks-g, ground-truth relative poses as in F3Loc's\n"
      "evaluation); each model sees the chunk's 3 earlier frames first.\n"
      % (", ".join("%s %s" % (k, v) for k, v in mt.items() if k != "calibrated_on") or "none"))
    labels = {"oracle-chunks": "oracle", "mono-chunks": "mono", "multi-chunks": "multi-view",
              "fused-chunks": "fused (learned selection)", "hard-rule-chunks": "hard rule (F3Loc)",
              "mono-l1-scratch": mono_label("mono-l1-scratch"), "mono-l1": mono_label("mono-l1"),
              "mono-l1-previous": mono_label("mono-l1-previous"),
              "multi": "multi-view", "fused": "fused (learned selection)",
              "hard-rule": "hard rule (F3Loc)"}
    if chunk:
        w("| rays | frames | SR@0.1m | SR@0.5m | SR@1m | SR@1m30deg | median error |\n"
          "|---|---|---|---|---|---|---|")
        for n in chunk:
            r = sf(n)
            w("| %s | %d | %s | %s | %s | %s | %s |" % (labels[n], r["frames"], P(r["sr_0_1m"]),
                                                      P(r["sr_0_5m"]), P(r["sr_1m"]),
                                                      P(r["sr_1m_30deg"]), M(r["median_position_m"])))
        got = {n: sf(n)["sr_1m"] for n in chunk}
        groups = {n: E[n]["single_frame"].get("refined_by_group", {}) for n in chunk}
        names = sorted(set().union(*[set(g) for g in groups.values()]))
        if len(names) > 1:
            w("\nThe same per scene group (each row's frames are that group's chunk reference frames):\n")
            w("| group | rays | frames | SR@0.1m | SR@0.5m | SR@1m | SR@1m30deg | median error |\n"
              "|---|---|---|---|---|---|---|---|")
            for g in names:
                for n in chunk:
                    r = groups[n].get(g)
                    if r:
                        w("| %s | %s | %d | %s | %s | %s | %s | %s |" % (
                            g, labels[n], r["frames"], P(r["sr_0_1m"]), P(r["sr_0_5m"]),
                            P(r["sr_1m"]), P(r["sr_1m_30deg"]), M(r["median_position_m"])))
        if all(k in got for k in ("mono-chunks", "multi-chunks", "fused-chunks")):
            best_single = max(got["mono-chunks"], got["multi-chunks"])
            w("\nGoal: fused >= max(mono, multi-view) in single-frame SR@1m: %s vs %s, %s.\n"
              % (P(got["fused-chunks"]), P(best_single),
                 "reached" if got["fused-chunks"] >= best_single else "not reached"))
            for g in names if len(names) > 1 else []:
                v = {k: groups[k].get(g, {}).get("sr_1m") for k in ("mono-chunks", "multi-chunks",
                                                                    "fused-chunks")}
                if None in v.values():
                    continue
                b = max(v["mono-chunks"], v["multi-chunks"])
                w("* %s: fused %s vs %s, %s." % (g, P(v["fused-chunks"]), P(b),
                                                 "reached" if v["fused-chunks"] >= b
                                                 else "not reached"))
            w("")
    if tours:
        w("| rays (100-frame tracking, tours) | segments | SR@1m | SR@0.5m | SR@0.2m | RMSE(Succ) | RMSE(All) | false tracking |\n"
          "|---|---|---|---|---|---|---|---|")
        for n in tours:
            q = sq(n)
            w("| %s | %d | %s | %s | %s | %s | %s | %s |" % (
                labels[n], q["segments"], P(q["success"]["1.0m"]), P(q["success"]["0.5m"]),
                P(q["success"]["0.2m"]), M(q["rmse_succ_m"]), M(q["rmse_all_m"]),
                P(E[n]["sequences"]["false_tracking_rate"])))
        tgroups = sorted({seg["scene"].split("/")[0] for n in tours
                          for seg in E[n]["sequences"].get("segments", [])})
        if len(tgroups) > 1:
            w("\nTracking SR@1m per scene group (segments succeeding / segments):\n")
            w("| rays | " + " | ".join(tgroups) + " |\n|---|" + "---|" * len(tgroups))
            for n in tours:
                cells = []
                for g in tgroups:
                    segs = [x for x in E[n]["sequences"].get("segments", [])
                            if x["scene"].split("/")[0] == g]
                    ok = sum(1 for x in segs if x["success"].get("1.0m"))
                    cells.append("%d / %d" % (ok, len(segs)) if segs else "-")
                w("| %s | %s |" % (labels[n], " | ".join(cells)))
        if "fused" in tours:
            q = sq("fused")
            met = q["success"]["1.0m"] >= 0.98 and q["rmse_all_m"] <= 0.3
            w("\nGoal: fused tracking SR@1m >= 98 %%, RMSE(All) <= 0.3 m (the paper's Ours_f on Gibson(t):\n"
              "98.1 %% / 0.31 m): %s and %s, %s.\n"
              % (P(q["success"]["1.0m"]), M(q["rmse_all_m"]), "reached" if met else "not reached"))
    fused_name = fman.get("name", "floc-fused")
    ce = "training/results/%s-column-errors.json" % fused_name
    if os.path.exists(ce):
        c = json.load(open(ce))
        m = c["models"]
        w("Why fused is hardly better than mono here: on %d validation windows\n"
          "(`training/mv_column_errors.py`, reference frame, 160 columns) the median column-depth\n"
          "error is %s for mono, %s for the multi-view network, %s fused and %s with the hard rule;\n"
          "the selection gives the multi-view network a mean weight of %.2f. At this CPU scale the\n"
          "multi-view network is the weaker half, so the fusion leans on mono, and single-frame\n"
          "differences of a few frames in 240 (or in a group's 120) are within noise.\n"
          % (c["chunks"], M(m["mono"]["median_abs_m"]), M(m["multi"]["median_abs_m"]),
             M(m["fused"]["median_abs_m"]), M(m["hard_rule"]["median_abs_m"]),
             c["selection_weight_mv_mean"]))
    lat = "training/results/%s-latency.md" % fused_name
    if os.path.exists(lat):
        w("### Latency in flocd (fused model)\n")
        text = open(lat).read().strip()
        w(text + "\n")
        one = latency_row(text, 1)
        if one:
            enc = (one["encoder in flocd p50 ms"], one["encoder p99 ms"])
            svc = (one["service p50 ms"], one["service p99 ms"])
            w("Goal: a fused frame in flocd <= 50 ms at 2 threads (p50 / p99, one session): the fused\n"
              "encoder %.1f / %.1f ms, %s; the whole frame through the service, which adds decoding and\n"
              "matching on this building, %.1f / %.1f ms%s.\n"
              % (enc[0], enc[1], "reached" if max(enc) <= 50 else "not reached", svc[0], svc[1],
                 "" if max(svc) <= 50 else " (over 50 ms)"))


def pool_rates(parts):
    """(count, mean) pairs -> (count, count-weighted mean) of all of them together: the rate
    or mean over every frame (or segment) of the parts."""
    n = sum(k for k, _ in parts)
    return n, (sum(k * r for k, r in parts) / n if n else 0.0)


def binomial_se(n, p):
    """Standard error of a rate over n independent trials. Frames of one building are not
    independent, so the real uncertainty is larger: a lower bound."""
    return (p * (1 - p) / n) ** 0.5 if n else 0.0


def wide_section(w, E, W, wide_suite, wide_dir):
    """The second held-out sample (a wider suite run) beside the fixed suite, pooled, for the
    goals the fixed suite's few buildings cannot resolve (issue 8's single-frame ratio, issue
    10's per-group fusion goal). W: the wide run's experiments by name."""
    def rate(X, n, group=None, k="sr_1m"):
        if n not in X or not X[n].get("single_frame"):
            return None
        r = (X[n]["single_frame"]["refined_by_group"].get(group) if group
             else X[n]["single_frame"]["refined"])
        return (r["frames"], r[k]) if r else None

    w("## A wider held-out sample (`%s`)\n" % wide_suite)
    w("Single-frame goals that the fixed suite decides by a few frames (above) are below what its\n"
      "few buildings per group resolve. This second sample uses the same scene recipes with other\n"
      "seeds and more buildings.\n"
      "Its data: " + suite_data_prose(wide_suite) + "\n"
      "Run with `scripts/eval_suite.sh --suite %s --data data/eval-wide --out %s`, the same tree\n"
      "and models as the fixed suite. The rule, fixed before its first run: the goals are judged on the\n"
      "pooled figure (every frame of both samples, frame-weighted); nothing was chosen on it. `+-` is\n"
      "the binomial standard error, a lower bound (frames of one building are correlated).\n"
      % (wide_suite, wide_dir))
    w("| rays | fixed suite | wide sample | pooled |\n|---|---|---|---|")
    cells = {}
    for n, label in (("oracle", "oracle, single-frame SR@1m"),
                     ("mono-l1", "learned mono (what flocd runs), single-frame SR@1m")):
        a, b = rate(E, n), rate(W, n)
        if not a or not b:
            continue
        pooled = pool_rates([a, b])
        cells[n] = (a, b, pooled)
        w("| %s | %s (%d frames) | %s (%d) | %s +- %.1f (%d) |" % (
            label, P(a[1]), a[0], P(b[1]), b[0], P(pooled[1]), 100 * binomial_se(*pooled),
            pooled[0]))
    if "oracle" in cells and "mono-l1" in cells:
        ratios = [cells["mono-l1"][i][1] / max(1e-9, cells["oracle"][i][1]) for i in range(3)]
        w("\nSingle-frame SR@1m of the learned rays against the oracle's on the same frames: %.3f x\n"
          "(fixed), %.3f x (wide), **%.3f x pooled** (goal: at least 0.75 x; %s on the pooled sample).\n"
          % (ratios[0], ratios[1], ratios[2], "reached" if ratios[2] >= 0.75 else "not reached"))
    if "mono-l1" in W and W["mono-l1"].get("sequences") and "mono-l1" in E:
        qa, qb = E["mono-l1"]["sequences"]["refined"], W["mono-l1"]["sequences"]["refined"]
        # Segment-weighted: RMSE(All) is the mean of the segments' RMSE (eval/metrics.cc).
        n, sr = pool_rates([(q["segments"], q["success"]["1.0m"]) for q in (qa, qb)])
        _, rm = pool_rates([(q["segments"], q["rmse_all_m"]) for q in (qa, qb)])
        w("Tracking (100-frame segments from a uniform prior, `mono-l1`): fixed %s / %s (%d segments),\n"
          "wide %s / %s (%d), pooled **%s / %s** (%d; SR@1m / RMSE(All), the mean of the segments'\n"
          "RMSE; goal SR@1m >= 95 %%, RMSE(All) <= 0.35 m: %s).\n"
          % (P(qa["success"]["1.0m"]), M(qa["rmse_all_m"]), qa["segments"],
             P(qb["success"]["1.0m"]), M(qb["rmse_all_m"]), qb["segments"], P(sr), M(rm), n,
             "reached" if sr >= 0.95 and rm <= 0.35 else "not reached"))
    chunk = [n for n in ("oracle-chunks", "mono-chunks", "multi-chunks", "fused-chunks",
                         "hard-rule-chunks") if rate(E, n) and rate(W, n)]
    if not chunk:
        return
    labels = {"oracle-chunks": "oracle", "mono-chunks": "mono", "multi-chunks": "multi-view",
              "fused-chunks": "fused (learned selection)", "hard-rule-chunks": "hard rule (F3Loc)"}
    groups = sorted(set(E[chunk[0]]["single_frame"]["refined_by_group"])
                    & set(W[chunk[0]]["single_frame"]["refined_by_group"]))
    w("\nMulti-frame models on the chunks' reference frames, single-frame SR@1m:\n")
    w("| group | rays | fixed suite | wide sample | pooled |\n|---|---|---|---|---|")
    pooled = {}
    for g in groups + [None]:
        for n in chunk:
            a, b = rate(E, n, g), rate(W, n, g)
            if not a or not b:
                continue
            pooled[(g, n)] = pool_rates([a, b])
            w("| %s | %s | %s (%d) | %s (%d) | %s +- %.1f (%d) |" % (
                g or "all", labels[n], P(a[1]), a[0], P(b[1]), b[0], P(pooled[(g, n)][1]),
                100 * binomial_se(*pooled[(g, n)]), pooled[(g, n)][0]))
    w("\nGoal: fused >= max(mono, multi-view) on every scene group, pooled:")
    for g in groups + [None]:
        v = {n: pooled.get((g, n)) for n in ("mono-chunks", "multi-chunks", "fused-chunks")}
        if None in v.values():
            continue
        best = max(v["mono-chunks"][1], v["multi-chunks"][1])
        w("* %s: fused %s vs %s, %s." % (g or "all chunks", P(v["fused-chunks"][1]), P(best),
                                         "reached" if v["fused-chunks"][1] >= best
                                         else "not reached"))
    w("")


def latency_row(md, sessions):
    """The row of floc_service_bench's (first) table for 'sessions', as {column: float}."""
    lines = []
    for ln in md.splitlines():
        if ln.startswith("|"):
            lines.append(ln)
        elif lines:
            break  # the first table ended (the stage-timings table follows)
    if len(lines) < 3:
        return None
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    for ln in lines[2:]:
        cells = [c.strip().rstrip("%") for c in ln.strip("|").split("|")]
        if cells and cells[0] == str(sessions):
            try:
                return {h: float(c) for h, c in zip(head, cells)}
            except ValueError:
                return None
    return None


PLAN_TRACKING_GOAL = 0.90    # issue 13: tracking SR@1m with 20 % of walls perturbed
PLAN_FALSE_TRACKING_GOAL = 0.01  # ... and false tracking (of all frames) on every plan
PLAN_SCALE_GOAL = 0.03       # ... and the calibrated scale within 3 % after 50 m


def pool_plan_rows(runs):
    """Per plan, floc-plan-bench rows of several building sets pooled segment-weighted:
    every figure is a mean over frames or segments (RMSE(All) is the mean of the
    segments' tail RMSE), so the weighted mean is the figure of all segments together.
    Returns [(plan, pooled row, [per-set rows])] in the first run's plan order."""
    order, by_plan = [], {}
    for run in runs:
        for r in run["rows"]:
            if r["plan"] not in by_plan:
                order.append(r["plan"])
                by_plan[r["plan"]] = []
            by_plan[r["plan"]].append(r)
    keys = ("single_sr_1m", "tracking_sr_1m", "rmse_all_m", "right_tracking_of_all",
            "false_tracking_of_all")
    pooled = []
    for plan in order:
        rows = by_plan[plan]
        n = sum(r["segments"] for r in rows)
        row = {k: sum(r[k] * r["segments"] for r in rows) / n for k in keys}
        row["segments"] = n
        pooled.append((plan, row, rows))
    return pooled


def encoder_matching_label(run):
    """How a floc-plan-bench --encoder run matched: the manifest's, or the overrides its
    command line names."""
    args = run["command"].split()

    def arg(name):
        return args[args.index(name) + 1] if name in args else None
    if arg("--encoder-cost") is None and arg("--likelihood-scale") is None:
        return "the model's manifest"
    parts = [arg("--encoder-cost") or "manifest cost"]
    if arg("--truncation"):
        parts.append("cap %s m" % arg("--truncation"))
    parts.append("%s/m" % arg("--likelihood-scale") if arg("--likelihood-scale")
                 else "the manifest's scale")
    if arg("--wall-crossing"):
        parts.append("crossing %s" % arg("--wall-crossing"))
    if arg("--pass-through"):
        parts.append("pass-through %s m" % arg("--pass-through"))
    return ", ".join(parts)


def plan_section(w, tolerant_paths, scale_paths, encoder_paths=(), wide_paths=()):
    """docs/plans.md's plan-versus-reality figures, from floc-plan-bench's JSON files:
    the plan-tolerant settings pooled over the building sets given, the learned model's
    runs (encoder_paths) and the scale calibrations (scale_paths). Nothing is written when no
    tolerant file is given."""
    runs = [json.load(open(p)) for p in tolerant_paths]
    if not runs:
        return
    w("## Plan versus reality (`floc-plan-bench`)\n")
    w("Localization when the uploaded plan differs from the building (docs/plans.md has the design,\n"
      "the settings' choice and the failure analysis): floc-synth buildings (seeds 9,100,001+, 12-30 m,\n"
      "2 per style per set, 300-frame tours = three 100-frame segments each) rendered from the true\n"
      "building, oracle rays (11, 10 deg apart) cast in the REAL building, matched against a perturbed\n"
      "plan with the plan-tolerant settings (truncated L1 at 1/m, rays capped at 1 m, plan walls up to\n"
      "0.3 m crossable with probability 0.3, rays that may pass one such wall at a 0.3 m penalty).\n"
      "False tracking: frames reported `tracking` while more\n"
      "than 1 m off, of all frames; right tracking: `tracking` within 1 m. `scripts/plan_bench.sh`\n"
      "runs the sets and the scale calibration. Sets (`--first-building`):\n")
    for p, run in zip(tolerant_paths, runs):
        w("* %d (`%s`, %.0f s): `%s`" % (run["first_building"], p, run["wall_s"], run["command"]))
    pooled = pool_plan_rows(runs)
    sets = " / ".join(str(r["first_building"]) for r in runs)
    w("\nPooled over the %d sets (%d segments per plan):\n" % (len(runs), pooled[0][1]["segments"]))
    w("| plan | single-frame SR@1m | tracking SR@1m | RMSE(All) | right tracking | false tracking | "
      "tracking SR@1m per set (%s) | false tracking per set |" % sets)
    w("|---|---|---|---|---|---|---|---|")
    for plan, row, rows in pooled:
        w("| %s | %s | %s | %s | %s | **%s** | %s | %s |" % (
            plan, P(row["single_sr_1m"]), P(row["tracking_sr_1m"]), M(row["rmse_all_m"]),
            P(row["right_tracking_of_all"]), "%.2f %%" % (100 * row["false_tracking_of_all"]),
            " / ".join("%.1f" % (100 * r["tracking_sr_1m"]) for r in rows),
            " / ".join("%.2f" % (100 * r["false_tracking_of_all"]) for r in rows)))
    rows = {plan: (row, per) for plan, row, per in pooled}
    if "walls-20" in rows:
        t = rows["walls-20"][0]["tracking_sr_1m"]
        w("\nGoal: with 20 %% of walls perturbed (`walls-20`), tracking SR@1m >= %.0f %%: %s, %s." % (
            100 * PLAN_TRACKING_GOAL, P(t), "reached" if t >= PLAN_TRACKING_GOAL else "not reached"))
    worst_pooled = max(pooled, key=lambda x: x[1]["false_tracking_of_all"])
    worst_set = max(((plan, r) for plan, _, per in pooled for r in per),
                    key=lambda x: x[1]["false_tracking_of_all"])
    w("Goal: false tracking <= %.0f %% everywhere: at most %.2f %% pooled (%s), %s; in a single set at\n"
      "most %.2f %% (%s, set %d), %s." % (
          100 * PLAN_FALSE_TRACKING_GOAL, 100 * worst_pooled[1]["false_tracking_of_all"],
          worst_pooled[0],
          "reached" if worst_pooled[1]["false_tracking_of_all"] <= PLAN_FALSE_TRACKING_GOAL
          else "not reached",
          100 * worst_set[1]["false_tracking_of_all"], worst_set[0],
          next(run["first_building"] for run in runs if worst_set[1] in run["rows"]),
          "reached" if worst_set[1]["false_tracking_of_all"] <= PLAN_FALSE_TRACKING_GOAL
          else "not reached"))
    plan_wide_section(w, runs, wide_paths)
    if encoder_paths:
        encoder_runs = [json.load(open(p)) for p in encoder_paths]
        plans = [r["plan"] for r in encoder_runs[0]["rows"]]
        w("\nThe learned model on RGB frames of the real building (docs/plans.md, \"The learned model on\n"
          "plans that differ\"), tracking SR@1m / **false tracking** per plan, 24 segments each:\n")
        w("| set | matching | file | %s |" % " | ".join(plans))
        w("|---|---|---|%s" % ("---|" * len(plans)))
        for p, run in zip(encoder_paths, encoder_runs):
            w("| %d | %s | `%s` | %s |" % (
                run["first_building"], encoder_matching_label(run), os.path.basename(p),
                " | ".join("%s / **%.2f %%**" % (P(r["tracking_sr_1m"]),
                                                 100 * r["false_tracking_of_all"])
                           for r in run["rows"])))
    scale_runs = [(p, json.load(open(p))) for p in scale_paths if os.path.exists(p)]
    if scale_runs:
        w("\nScale calibration: the exact plan stated 0.8x or 1.25x its true resolution, calibrated\n"
          "over the first 50 m of each tour with 40 oracle rays and the relative motion, true or with\n"
          "VIO-like noise per step (goal: within %.0f %% after 50 m for a plan 20 %% off). Rays with\n"
          "nothing within the sensor's range are no-return rays. Per walk: docs/plans.md.\n"
          % (100 * PLAN_SCALE_GOAL))
        w("| set | sensor range | odometry | file | within %.0f %% | worst error | resolved | "
          "resolved but > %.0f %% off |" % (100 * PLAN_SCALE_GOAL, 100 * PLAN_SCALE_GOAL))
        w("|---|---|---|---|---|---|---|---|")
        for p, sc in scale_runs:
            walks = sc["scale"]
            within = [x for x in walks if abs(x["relative_error"]) <= PLAN_SCALE_GOAL]
            resolved = [x for x in walks if x["resolved"]]
            wrong = [x for x in resolved if abs(x["relative_error"]) > PLAN_SCALE_GOAL]
            worst = max(walks, key=lambda x: abs(x["relative_error"]))
            sensor = walks[0].get("sensor_range_m")
            vio = walks[0].get("vio_noise", 0)
            w("| %d | %s | %s | `%s` | %d / %d | %+.1f %% (%s x%.2f) | %d / %d | %d |" % (
                sc.get("first_building", 0),
                "%.0f m" % sensor if sensor else "10 m, every ray valid",
                "VIO noise %.0f %% per step" % (100 * vio) if vio else "true",
                os.path.basename(p), len(within), len(walks), 100 * worst["relative_error"],
                worst["building"], worst["stated_factor"], len(resolved), len(walks), len(wrong)))
        met = all(abs(x["relative_error"]) <= PLAN_SCALE_GOAL
                  for _, sc in scale_runs for x in sc["scale"])
        w("\nGoal: the calibrated scale within %.0f %% after 50 m: %s.\n" % (
            100 * PLAN_SCALE_GOAL, "reached on every walk" if met else "not reached on every walk"))


def plan_wide_section(w, runs, wide_paths):
    """More building sets for the plan-versus-reality goals (issue 13): the wider sets alone and
    pooled with the five sets above, for the plans the wider runs have. runs: the five sets'
    floc-plan-bench JSON; wide_paths: the wider sets' files."""
    wide = [json.load(open(p)) for p in wide_paths]
    if not wide:
        return
    plans = [r["plan"] for r in wide[0]["rows"]]
    first = [r["first_building"] for r in wide]
    w("\n### A wider held-out sample of building sets\n")
    w("The %d sets above decide the tracking goal by a few segments. %d more sets\n"
      "(`--first-building` %d to %d: buildings never used to choose a setting), the same\n"
      "settings, the plans %s (`%s` and its neighbours; %.0f-%.0f s per set), pooled with\n"
      "those above. The rule, fixed before the first wider set ran: the goals are judged on all\n"
      "sets together.\n" % (len(runs), len(wide), min(first), max(first),
                            ", ".join("`%s`" % x for x in plans),
                            os.path.basename(wide_paths[0]), min(r["wall_s"] for r in wide),
                            max(r["wall_s"] for r in wide)))
    five = {plan: row for plan, row, _ in pool_plan_rows(runs)}
    alone = {plan: (row, per) for plan, row, per in pool_plan_rows(wide)}
    both = {plan: (row, per) for plan, row, per in pool_plan_rows(
        [dict(r, rows=[x for x in r["rows"] if x["plan"] in plans]) for r in runs] + wide)}
    w("| plan | tracking SR@1m: the %d sets / wider / all | segments (all) | false tracking: the %d "
      "/ wider / all | worst set |" % (len(runs), len(runs)))
    w("|---|---|---|---|---|")
    for plan in plans:
        a, (b, _), (c, per) = five.get(plan), alone[plan], both[plan]
        worst = max(per, key=lambda r: r["false_tracking_of_all"])
        w("| %s | %s / %s / **%s** | %d | %s / %s / **%s** | %.2f %% |" % (
            plan, P(a["tracking_sr_1m"]) if a else "-", P(b["tracking_sr_1m"]),
            P(c["tracking_sr_1m"]), c["segments"],
            "%.2f %%" % (100 * a["false_tracking_of_all"]) if a else "-",
            "%.2f %%" % (100 * b["false_tracking_of_all"]),
            "%.2f %%" % (100 * c["false_tracking_of_all"]), 100 * worst["false_tracking_of_all"]))
    if "walls-20" in both:
        t = both["walls-20"][0]
        w("\nGoal on all sets: with 20 %% of walls perturbed, tracking SR@1m >= %.0f %%: %s +- %.1f "
          "(%d segments), %s." % (100 * PLAN_TRACKING_GOAL, P(t["tracking_sr_1m"]),
                                  100 * binomial_se(t["segments"], t["tracking_sr_1m"]),
                                  t["segments"],
                                  "reached" if t["tracking_sr_1m"] >= PLAN_TRACKING_GOAL
                                  else "not reached"))
    worst_plan = max(plans, key=lambda x: both[x][0]["false_tracking_of_all"])
    cells = [(plan, r) for plan in plans for r in both[plan][1]]
    over = [(plan, r) for plan, r in cells if r["false_tracking_of_all"] > PLAN_FALSE_TRACKING_GOAL]
    w("Goal on all sets: false tracking <= %.0f %%: at most %.2f %% pooled (%s), %s; %d of %d\n"
      "plan-and-set cells over it.\n" % (
          100 * PLAN_FALSE_TRACKING_GOAL, 100 * both[worst_plan][0]["false_tracking_of_all"],
          worst_plan, "reached" if both[worst_plan][0]["false_tracking_of_all"]
          <= PLAN_FALSE_TRACKING_GOAL else "not reached", len(over), len(cells)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ray-errors", default="",
                    help="training/ray_errors.py output for the learned model's section "
                         "(default: training/results/<model name>-ray-errors.json)")
    ap.add_argument("--extra", action="append", default=[],
                    help="another floc-eval results.json (e.g. an --only rerun) whose experiments "
                         "replace the main run's of the same name; named in the document")
    ap.add_argument("--plan-bench", action="append", default=None,
                    help="floc-plan-bench --out JSON with the plan-tolerant settings, one per "
                         "building set (default: docs/results/plan-bench-tolerant-b*.json)")
    ap.add_argument("--plan-wide", action="append", default=None,
                    help="floc-plan-bench JSON of more building sets, pooled with --plan-bench "
                         "(default: docs/results/plan-bench-wide-b*.json)")
    ap.add_argument("--plan-encoder", action="append", default=None,
                    help="floc-plan-bench --encoder JSON (default: "
                         "docs/results/plan-bench-u24k-b*.json)")
    ap.add_argument("--plan-scale", action="append", default=None,
                    help="floc-plan-bench scale-calibration JSON, one per set and sensor range "
                         "(default: docs/results/plan-bench-scale-*.json; '' for none)")
    ap.add_argument("--wide", default="",
                    help="a second suite's floc-eval output dir (results.json), the wider held-out "
                         "sample (default: docs/results/eval-wide-*.json when present)")
    ap.add_argument("--wide-suite", default="eval/suites/benchmark-wide.json")
    ap.add_argument("--out-dir", default="out/eval")
    ap.add_argument("--suite", default="eval/suites/benchmark.json")
    ap.add_argument("--doc", default="docs/results.md")
    ap.add_argument("--gen-s", type=float, default=0)
    ap.add_argument("--eval-s", type=float, default=0)
    ap.add_argument("--machine", default="the 2-core development machine, otherwise idle",
                    help="where and how the suite ran (latencies depend on it)")
    a = ap.parse_args()
    # The learned model the document describes: the one the suite's mono-l1 (what flocd
    # runs) experiment evaluates.
    a.model_dir = suite_model_dir(a.suite, "mono-l1")
    if a.plan_bench is None:
        a.plan_bench = sorted(glob.glob("docs/results/plan-bench-tolerant-b*.json"),
                              key=lambda p: int(p.rsplit("-b", 1)[1].split(".")[0]))
    if a.plan_wide is None:
        a.plan_wide = sorted(glob.glob("docs/results/plan-bench-wide-b*.json"),
                             key=lambda p: int(p.rsplit("-b", 1)[1].split(".")[0]))
    if a.plan_scale is None:
        a.plan_scale = sorted(glob.glob("docs/results/plan-bench-scale-*.json"))
    a.plan_scale = [p for p in a.plan_scale if p]
    if a.plan_encoder is None:
        a.plan_encoder = sorted(glob.glob("docs/results/plan-bench-u24k-b*.json"))
    if not a.ray_errors:
        a.ray_errors = "training/results/%s-ray-errors.json" % os.path.basename(
            os.path.normpath(a.model_dir))
    res = json.load(open(os.path.join(a.out_dir, "results.json")))
    gen_md = open(os.path.join(a.out_dir, "results.md")).read()
    E = {e["name"]: e for e in res["experiments"]}
    extra_names = []
    for path in a.extra:
        for e in json.load(open(path))["experiments"]:
            E[e["name"]] = e
            if e["name"] not in extra_names:
                extra_names.append(e["name"])

    def sf(n, k="refined"):
        return E[n]["single_frame"][k]

    def sq(n, k="refined"):
        return E[n]["sequences"][k]

    out = []
    w = out.append
    w("# floc benchmark results\n")
    w("The current results of floc's fixed benchmark suite (`eval/suites/benchmark.json`), with the\n"
      "papers' metrics (definitions in [eval.md](eval.md) and `shared/reference/f3loc-notes.md`,\n"
      "\"Metrics\"). Regenerate with the command below, then `eval/results_doc.py`.\n")
    w("Produced by (from a clean checkout):\n\n```\nscripts/eval_suite.sh\n```\n")
    w("which runs `floc-synth` for every scene group into `data/eval-suite/` (skipped when its\n"
      "manifest matches) and then\n\n```\n%s\n```\n" % res["command"].replace(
          "floc-eval", "build-eval/eval/floc-eval", 1))
    timing = ""
    if a.gen_s:
        timing = " Generation took %.0f s and evaluation %.0f s (%.1f minutes in all)." % (
            a.gen_s, a.eval_s, (a.gen_s + a.eval_s) / 60)
    elif a.eval_s:
        timing = " Evaluation took %.0f s (the generated data was reused)." % a.eval_s
    w("Run on %s.%s\n"
      "The numbers belong to the engine of this tree at the time of the run (in-process backend,\n"
      "`LocalizerOptions` defaults except what each experiment sets); re-run after engine changes.\n"
      % (a.machine, timing))
    if extra_names:
        w("Experiments %s come from a separate run of the same suite and tree (`scripts/eval_suite.sh\n"
          "--only ...`); the full tables at the end are the main run's.\n"
          % ", ".join("`%s`" % n for n in extra_names))

    w("## The data\n")
    w(suite_data_prose(a.suite))

    o = E["oracle"]
    w("## Headlines\n")
    w("* **Oracle rays (the upper bound)**, %d segments: SR@1m %s, SR@0.5m %s, SR@0.2m %s,\n"
      "  RMSE(Succ) %s, RMSE(All) %s; error < 1 m for good after %.1f frames (median; mean %.1f).\n"
      "  For scale only (real Gibson scenes, learned rays): F3Loc_f on Gibson(t) reports SR@1m 94.6 %%,\n"
      "  SR@0.2m 62.2 %%, RMSE(Succ) 0.12 m; the FLoc paper 98.1 %%, 74.6 %%, 0.11 m."
      % (sq("oracle")["segments"], P(sq("oracle")["success"]["1.0m"]),
         P(sq("oracle")["success"]["0.5m"]), P(sq("oracle")["success"]["0.2m"]),
         M(sq("oracle")["rmse_succ_m"]), M(sq("oracle")["rmse_all_m"]),
         o["sequences"]["convergence"]["to_1m"]["median_frames"],
         o["sequences"]["convergence"]["to_1m"]["mean_frames"]))
    w("* **Rendered depth images** (they see the furniture the floorplan lacks), asymmetric cost:\n"
      "  SR@1m %s, SR@0.2m %s, RMSE(Succ) %s. The default depth-to-ray conversion takes the 0.98\n"
      "  quantile of each column, which recovers the wall behind furniture lower than the camera."
      % (P(sq("depth")["success"]["1.0m"]), P(sq("depth")["success"]["0.2m"]),
         M(sq("depth")["rmse_succ_m"])))
    w("* **Single frame is ambiguous even with perfect rays**: oracle SR@1m %s, because procedural\n"
      "  buildings repeat rooms and 11 rays over 100 deg often cannot tell them apart. When the right\n"
      "  mode wins (most frames) floc is precise: the median error over all frames is %s refined\n"
      "  versus %s for the argmax.\n"
      % (P(sf("oracle")["sr_1m"]), M(sf("oracle")["median_position_m"]),
         M(sf("oracle", "argmax")["median_position_m"])))

    w("## Quantization study (oracle rays, single frame, %d frames)\n" % sf("oracle")["frames"])
    w("| ray table and matching | estimate | SR@0.1m | SR@1m | median error |\n|---|---|---|---|---|")
    rows = [("oracle-f3loc", "36 headings (10 deg), F3Loc's exact matching"),
            ("oracle", "36 headings (10 deg), floc's general L1"),
            ("oracle-72", "72 headings (5 deg), floc's general L1")]
    for n, label in rows:
        for k, est in (("argmax", "argmax, as F3Loc reports it"), ("refined", "floc refined")):
            w("| %s (`%s`) | %s | %s | %s | %s |" % (label, n, est, P(sf(n, k)["sr_0_1m"]),
                                                   P(sf(n, k)["sr_1m"]),
                                                   M(sf(n, k)["median_position_m"])))
    gain36 = sf("oracle")["sr_0_1m"] - sf("oracle", "argmax")["sr_0_1m"]
    gain72a = sf("oracle-72", "argmax")["sr_0_1m"] - sf("oracle", "argmax")["sr_0_1m"]
    gain72r = sf("oracle-72")["sr_0_1m"] - sf("oracle")["sr_0_1m"]
    w("\nWith perfect rays the 0.1 m / 10 deg argmax puts %s of the frames within 0.1 m: a heading\n"
      "off by up to 5 deg moves the best cell. Refinement (coarse-to-fine search with exact ray\n"
      "casts around the argmax) adds %.1f points at 36 headings; 72 headings add %.1f points to the\n"
      "argmax and %.1f to the refined estimate. In sequences the filter's refined estimate against\n"
      "its raw argmax at 0.2 m: %s vs %s (oracle), %s vs %s (depth).\n"
      % (P(sf("oracle", "argmax")["sr_0_1m"]), 100 * gain36, 100 * gain72a, 100 * gain72r,
         P(sq("oracle")["success"]["0.2m"]), P(sq("oracle", "argmax")["success"]["0.2m"]),
         P(sq("depth")["success"]["0.2m"]), P(sq("depth", "argmax")["success"]["0.2m"])))

    segs = sq("clutter-l1")["segments"]
    w("## Robust cost on depth-image rays in cluttered rooms (%d segments, %d frames)\n"
      % (segs, sf("clutter-l1")["frames"]))
    w("| rays | cost | single SR@1m | single SR@0.1m | seq SR@1m | seq SR@0.2m | RMSE(All) | false tracking |\n"
      "|---|---|---|---|---|---|---|---|")
    for prefix, rays in (("clutter", "depth image (0.98 quantile per column)"),
                         ("clutter-scan", "virtual laser 0.3-0.7 m above the floor (sees furniture)")):
        for i, (suffix, cost) in enumerate((("l1", "L1"), ("trunc", "truncated L1 (1.5 m)"),
                                            ("asym", "asymmetric (short rays x0.3)"),
                                            ("beam", "beam mixture (AMCL)"))):
            n = "%s-%s" % (prefix, suffix)
            if n not in E:
                continue
            w("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
                rays if i == 0 else "", cost, P(sf(n)["sr_1m"]), P(sf(n)["sr_0_1m"]),
                P(sq(n)["success"]["1.0m"]), P(sq(n)["success"]["0.2m"]), M(sq(n)["rmse_all_m"]),
                P(E[n]["sequences"]["false_tracking_rate"])))
    w("")
    for prefix, rays in (("clutter", "depth-image rays"), ("clutter-scan", "virtual-laser rays")):
        names = ["%s-%s" % (prefix, x) for x in ("trunc", "asym", "beam")]
        base = "%s-l1" % prefix
        if base not in E or not all(n in E for n in names):
            continue
        ds = [100 * (sq(n)["success"]["1.0m"] - sq(base)["success"]["1.0m"]) for n in names]
        df = [100 * (sf(n)["sr_1m"] - sf(base)["sr_1m"]) for n in names]
        rng = lambda v: ("%+.1f" % v[0]) if max(v) - min(v) < 0.05 else ("%+.1f to %+.1f" % (min(v), max(v)))  # noqa: E731
        w("* %s: against plain L1 the robust costs change sequence SR@1m by %s points\n"
          "  and single-frame SR@1m by %s points." % (rays, rng(ds), rng(df)))
    scan_rates = [100 * E[n]["sequences"]["false_tracking_rate"] for n in E if n.startswith("clutter-scan-")]
    scan_false = ("%.0f-%.0f %%" % (min(scan_rates), max(scan_rates))) if scan_rates else "some"
    w("\nThe depth-image rays already ignore most furniture (the 0.98 quantile finds the wall above it),\n"
      "so there the robust costs mainly protect against the few rays that still come back short. The\n"
      "virtual laser is the stress case where most rays hit furniture: robust costs help but cannot\n"
      "make up for it. A fix whose rays do not fit (mean residual above 0.3 m) is reported as\n"
      "converging, not tracking; even so %s of the stress case's tracking frames are more than 1 m\n"
      "off, because wrong rays can fit a wrong pose: under such systematic errors the status is\n"
      "still over-confident.\n" % scan_false)
    w("\nOne segment is %.0f points of sequence success here: read differences of one segment as noise.\n"
      % (100.0 / segs))
    learned_section(w, E, sf, sq, a)
    multiframe_section(w, E, sf, sq, a.suite)
    wide = a.wide and os.path.join(a.wide, "results.json")
    if not wide:
        found = sorted(glob.glob("docs/results/eval-wide-*.json"))
        wide = found[-1] if found else ""
    if wide:
        W = {e["name"]: e for e in json.load(open(wide))["experiments"]}
        wide_section(w, E, W, a.wide_suite, a.wide or "out/eval-wide")
    plan_section(w, a.plan_bench, a.plan_scale, a.plan_encoder, a.plan_wide)

    plot_dir = os.path.join(os.path.dirname(a.doc), "results")
    os.makedirs(plot_dir, exist_ok=True)
    plots = [("recall_curves.png", "recall"), ("success_vs_frames.png", "success vs frames"),
             ("trajectories_depth.png", "trajectories"), ("posterior_oracle.png", "posterior")]
    w("## Plots\n")
    w("Recall curves (refined), success at 1 m versus frames used, a depth-ray trajectory over its\n"
      "floorplan, and the oracle posterior over a segment's first 100 frames. Every experiment's\n"
      "plots are in `out/eval/` after a run.\n")
    for f, alt in plots:
        shutil.copyfile(os.path.join(a.out_dir, f), os.path.join(plot_dir, f))
        w("![%s](results/%s)" % (alt, f))
    w("\n## Full tables (as floc-eval wrote them)\n")
    body = gen_md[gen_md.index("## Experiments"):]
    w("\n".join(("#" + l if l.startswith("#") else l) for l in body.split("\n")))
    open(a.doc, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
