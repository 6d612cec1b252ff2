"""Writes a model directory's MODEL_CARD.md from the measurements (no hand-typed figures).

Usage: /usr/bin/python3 training/model_card.py --model models/<name> \
           [--result training/results/<name>-result.json] \
           [--ray-errors training/results/<name>-ray-errors.json] \
           [--eval out/eval/results.json] [--latency training/results/<name>-latency.md]
Sources: the manifest (architecture, training config, validation score), the run's
result.json (iterations, wall time), ray_errors.py's JSON, the benchmark suite's
results.json (floc-eval) and the service benchmark's table.
"""
import argparse
import json
import os
import re

P = lambda x: "%.1f %%" % (100 * x)  # noqa: E731
M = lambda x: "%.2f m" % x  # noqa: E731


def config_path(name):
    """The training/configs/*.json whose "name" is 'name' (the run's config file)."""
    d = "training/configs"
    for f in sorted(os.listdir(d)) if os.path.isdir(d) else []:
        c = load(os.path.join(d, f)) if f.endswith(".json") else None
        if c and c.get("name") == name:
            return os.path.join(d, f)
    return f"{d}/<the config named {name}>"


def run_of_checkpoint(path):
    """The run a checkpoint out/train/<run>/best.pt belongs to."""
    return os.path.basename(os.path.dirname(path))


def parent_run(cfg):
    """The run whose checkpoint a config's "init_model" (out/train/<run>/best.pt) names, or
    whose shipped graph its "init_onnx_model" (models/<run>) names, or None."""
    if cfg.get("init_model"):
        return run_of_checkpoint(cfg["init_model"])
    if cfg.get("init_onnx_model"):
        return os.path.basename(os.path.normpath(cfg["init_onnx_model"]))
    return None


def result_parent(res):
    """The run a result.json's run started from: its "init_model" checkpoint's run or its
    "init_onnx" graph's model (models/<run>/mono.onnx), or None."""
    for key in ("init_model", "init_onnx"):
        if res.get(key):
            return run_of_checkpoint(res[key]["path"])
    return None


def pretrained_trunk(cfg):
    """The 3D-prior trunk a model descends from: its own "init_trunk", else its parent
    run's (through "init_model", as far back as the configs go), or None."""
    seen = set()
    while cfg and cfg.get("name") not in seen:
        if cfg.get("init_trunk"):
            return cfg["init_trunk"]
        seen.add(cfg.get("name"))
        run = parent_run(cfg)
        cfg = load(config_path(run)) if run else None
    return None


def load(path):
    if path and os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    return None


def model_dir_of(experiment):
    """The model directory a floc-eval experiment ran: its results' config (floc-eval writes
    encoder_dir since 2026-12-24), else the benchmark suite's experiment of the same name."""
    got = experiment.get("config", {}).get("encoder_dir")
    if got:
        return got
    suite = load("eval/suites/benchmark.json") or {}
    return next((e.get("encoder_dir") for e in suite.get("experiments", [])
                 if e.get("name") == experiment.get("name")), None)


def default_model_name():
    """The model flocd loads by default (FLOC_DEFAULT_MODEL_DIR), or None."""
    path = "CMakeLists.txt"  # run from the repository root, as every path here
    if not os.path.exists(path):
        return None
    m = re.search(r'set\(FLOC_DEFAULT_MODEL_DIR\s+"[^"]*/models/([^"/]+)"', open(path).read())
    return m.group(1) if m else None


def median_rate(metrics_path):
    """Median iterations per second between consecutive logged training steps of a run's
    metrics.jsonl (what the run sustains; resumes and evaluation pauses fall in the tail),
    or None without the log."""
    if not os.path.exists(metrics_path):
        return None
    steps = []
    with open(metrics_path) as f:
        for line in f:
            r = json.loads(line)
            if r.get("kind") == "train":
                steps.append((r["iteration"], r["elapsed_s"]))
    rates = sorted((i1 - i0) / (t1 - t0) for (i0, t0), (i1, t1) in zip(steps, steps[1:])
                   if i1 > i0 and t1 > t0)
    return rates[len(rates) // 2] if rates else None


def training_budget(model_dir):
    """(fine-tuning iterations, training frames) from a model's manifest, or None."""
    man = load(os.path.join(model_dir, "manifest.json")) if model_dir else None
    res = ((man or {}).get("training") or {}).get("result") or {}
    if "iterations_done" not in res or "train_frames" not in res:
        return None
    # A later schedule: count its parent runs' iterations too, as far back as they go.
    before = iterations_before(result_parent(res))
    return None if before is None else (res["iterations_done"] + before, res["train_frames"])


def iterations_before(run):
    """Fine-tuning iterations of 'run' and of every run it started from (through each
    result's "init_model"), from training/results/<run>-result.json (else the run's
    out/train/<run>/result.json); 0 for no run, None when a link is missing or loops."""
    its, seen = 0, set()
    while run:
        res = None if run in seen else (load(f"training/results/{run}-result.json")
                                        or load(os.path.join("out", "train", run, "result.json")))
        if not res:
            return None
        seen.add(run)
        its += res["iterations_done"]
        run = result_parent(res)
    return its


def budget_phrase(trunk, budget, mine):
    """'the same network ... from <trunk>' for a model trained on 'budget' (iterations, frames),
    compared with this card's model trained on 'mine'; either may be None (unknown)."""
    if budget is None or mine is None or budget == mine:
        return f"the same network, data and fine-tuning from {trunk}"
    return (f"the same network from {trunk}, fine-tuned for {budget[0]:,} iterations on "
            f"{budget[1]:,} frames (this model: {mine[0]:,} on {mine[1]:,})")


def scratch_comparison(ev, experiment="mono-l1"):
    """This model's experiment against mono-l1-scratch (the scratch-trunk baseline) in one
    suite run (for the baseline's own card: mono-l1, flocd's default), or None when the run
    lacks either."""
    E = {e["name"]: e for e in (ev or {}).get("experiments", [])}
    other = "mono-l1" if experiment == "mono-l1-scratch" else experiment
    a, b = E.get("mono-l1-scratch"), E.get(other)
    if not (a and b and a.get("single_frame") and b.get("single_frame") and a.get("sequences")
            and b.get("sequences")):
        return None
    return {"scratch": model_dir_of(a) or "the scratch baseline",
            "pretrained": model_dir_of(b) or "the pretrained model",
            "budgets": (training_budget(model_dir_of(a)), training_budget(model_dir_of(b))),
            "single": (a["single_frame"]["refined"]["sr_1m"], b["single_frame"]["refined"]["sr_1m"]),
            "tracking": (a["sequences"]["refined"]["rmse_all_m"], b["sequences"]["refined"]["rmse_all_m"]),
            "source": f"`mono-l1-scratch` and `{other}` of docs/results.md"}


def encoder_section(w, cfg, scratch_pair=None):
    """Which encoder the model was fine-tuned from and why, from the 3D-prior ablation's
    summary and the full-budget comparison of a pretrained trunk (eval_candidate.py)."""
    abl = load("training/results/ablation-summary.json")
    mine = load("training/results/floc-mono-v1-suite-mono-l1.json")
    pre = load("training/results/floc-mono-3d-v1-suite-mono-l1.json")
    if not abl:
        return
    w("## Encoder\n")
    w("The 3D-prior ablation (`training/ablation.py`, docs/results.md; 1,000 fine-tuning iterations per\n"
      "cell, single-frame SR@1m, mean +- std over seeds):\n")
    w("| encoder | 10 % of the labels | all labels |")
    w("|---|---|---|")
    by = {(r["encoder"], r["regime"]): r for r in abl["rows"]}
    labels = {"scratch": "scratch", "gcvi": "GCVI", "vsag": "VSAG", "gcvi-vsag": "GCVI + VSAG",
              "scratch-long": "scratch, compute-matched"}

    def cell(r):
        if r is None:
            return "-"
        n = len(r["seeds"])
        spread = "" if r["sr_1m"][1] is None else " +- %.1f" % r["sr_1m"][1]
        return "%.1f%s %% (%d seed%s)" % (r["sr_1m"][0], spread, n, "" if n == 1 else "s")

    for enc, label in labels.items():
        rows = [by.get((enc, regime)) for regime in ("low", "full")]
        if any(rows):
            its = next(r["finetune_iterations"] for r in rows if r)
            if its != 1000:  # the control: the pretraining's time spent as fine-tuning
                label += " (%s iterations)" % format(its, ",")
            w(f"| {label} | {cell(rows[0])} | {cell(rows[1])} |")
    w("")
    if cfg.get("init_trunk"):
        run = os.path.basename(os.path.dirname(cfg["init_trunk"]))
        pt = load(f"training/results/{run}-result.json") or {}
        w(f"This model was fine-tuned from `{cfg['init_trunk']}`, the encoder of the `{run}` pretraining\n"
          f"(`training/configs/{run}.json`"
          + (f", {pt['iterations_done']} steps, {pt['elapsed_s'] / 60:.0f} min" if pt else "")
          + "; docs/training.md), the best encoder of the ablation.\n")
        if scratch_pair:
            (sa, sb), (qa, qb) = scratch_pair["single"], scratch_pair["tracking"]
            scratch, mine = scratch_pair.get("budgets") or (None, None)
            w(f"At the shipped budget {budget_phrase('a random trunk', scratch, mine)}\n"
              f"(`{scratch_pair['scratch']}`) reaches single-frame SR@1m {P(sa)} against this model's {P(sb)}, tracking\n"
              f"RMSE(All) {M(qa)} against {M(qb)}, on the same suite, each with its own calibrated matching\n"
              f"({scratch_pair['source']}).\n")
        return
    if mine and pre:
        a, b = mine["suite"]["single_frame"]["sr_1m"], pre["suite"]["single_frame"]["sr_1m"]
        train = pre.get("train") or {}
        own = load("training/results/floc-mono-v1-result.json") or {}
        pt = load("training/results/pretrain-gcvi-vsag-result.json") or {}
        full = [r for r in abl["rows"] if r["regime"] == "full" and r["encoder"] in
                ("scratch", "gcvi", "vsag", "gcvi-vsag")]
        best = max(full, key=lambda r: r["sr_1m"][0])["encoder"] if full else "gcvi-vsag"
        w(f"{labels[best]} is the best encoder at the ablation's budget. Fine-tuned from the GCVI + VSAG\n"
          f"trunk for {train.get('iterations_done')} iterations "
          f"({train.get('elapsed_s', 0):.0f} s, plus {pt.get('elapsed_s', 0):.0f} s of pretraining, against this "
          f"model's {own.get('elapsed_s', 0):.0f} s of training),\n"
          f"the network reached single-frame SR@1m {P(b)} against this model's {P(a)} on the same suite\n"
          "and matching (`training/results/floc-mono-{v1,3d-v1}-suite-mono-l1.json`): no better.\n")
    if scratch_pair:
        (sa, sb), (qa, qb) = scratch_pair["single"], scratch_pair["tracking"]
        mine, pretrained = scratch_pair.get("budgets") or (None, None)
        how = budget_phrase("the GCVI + VSAG trunk", pretrained, mine)
        w(f"With the pretrained trunk the network localizes single frames better: `{scratch_pair['pretrained']}` ({how})\n"
          f"reaches single-frame SR@1m {P(sb)} against this model's {P(sa)}, tracking RMSE(All) {M(qb)}\n"
          f"against {M(qa)} ({scratch_pair['source']}). A pretrained model replaced this one as flocd's\n"
          "default on 2026-12-24; this model stays in models/ as the ablation's scratch baseline (its\n"
          "matching scores every cell).\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--result")
    ap.add_argument("--ray-errors")
    ap.add_argument("--eval", default="out/eval/results.json")
    ap.add_argument("--latency")
    ap.add_argument("--experiment", default="mono-l1",
                    help="the --eval experiment that ran this model as flocd runs it; the other "
                         "mono-* variants are listed only for the default mono-l1")
    a = ap.parse_args()
    man = load(os.path.join(a.model, "manifest.json"))
    name = man["name"]
    result = load(a.result or f"training/results/{name}-result.json")
    rerr = load(a.ray_errors or f"training/results/{name}-ray-errors.json")
    ev = load(a.eval)
    cfg = man["training"]["config"]
    trunk = pretrained_trunk(cfg)
    parent = parent_run(cfg)
    init = ("initialised from the 3D-prior pretrained trunk `%s`" % trunk
            if trunk else "random initialisation")
    d, t = cfg["data"], cfg["train"]
    onnx_mb = os.path.getsize(os.path.join(a.model, man["onnx"])) / 1e6
    out = []
    w = out.append
    w(f"# {name}: floc's learned mono observation model\n")
    w(f"Version `{man['version']}` (name + the first 12 hex digits of the ONNX file's SHA-256).\n"
      "Generated by `training/model_card.py` from the manifest and the measured results; do not edit\n"
      "by hand.\n")
    default = default_model_name()
    if default and default != name:
        w(f"**Not flocd's default:** `models/{default}` is (the top-level CMakeLists.txt's\n"
          "`FLOC_DEFAULT_MODEL_DIR`; its MODEL_CARD.md, and both in docs/results.md).\n")
    w("## What it does\n")
    w("One gravity-aligned RGB frame from any pinhole camera (the intrinsics are an input) -> a\n"
      f"distribution over {len(man['output']['depths_m'])} depth hypotheses "
      f"({man['output']['depths_m'][0]:.1f}-{man['output']['depths_m'][-1]:.0f} m) for each of "
      f"{man['output']['columns']} image columns -> the\n"
      "floorplan-wall depth of each column (expected value) and its spread. flocd turns them into rays\n"
      "at the session's matching bearings (`core::MonoRayEncoder`). This is F3Loc's mono network\n"
      "(the FLoc paper's Ours_s) at CPU scale, "
      + ("fine-tuned from a 3D-prior pretrained trunk (see \"Encoder\").\n" if trunk else
         "trained from a randomly initialised trunk: the 3D-prior pretraining's\n"
         "scratch baseline (see \"Encoder\").\n"))
    w("## Architecture\n")
    w(f"* Input {man['input']['height']}x{man['input']['width']}, 5 channels: RGB normalised with "
      f"mean {man['input']['rgb_mean']} / std {man['input']['rgb_std']} and\n"
      "  multiplied by the alignment mask, plus the camera-ray channels x_n = (u - cx) / fx and\n"
      "  y_n = (v - cy) / fy; a second input is the alignment mask.\n"
      f"* Trunk: ResNet-18 to {man['trunk']} ({init}, 5-channel stem); head: column\n"
      "  attention (masked column means as queries + learned position codes, one attention layer over\n"
      "  every feature position), 1x1 convs to 128 logits per column, softmax.\n"
      f"* ONNX opset 11, {onnx_mb:.1f} MB, for OpenCV 4.6's dnn module; parity fixtures in\n"
      "  `fixtures.json` (C++ test: within 1e-4 relative of torch).\n")
    w("## Training data\n")
    frames = result["train_frames"] if result else None
    extra = cfg.get("extra_train_data", [])
    w(f"* floc-synth procedural buildings (apartment, office, hall, mall), seeds 1000-499999 for\n"
      f"  training ({d['train_shards'] * d['buildings_per_shard'] * (1 + len(extra))} buildings"
      + (f", {frames} frames" if frames else "") + "), 500000-999999 for validation\n"
      f"  ({d['val_shards'] * d['buildings_per_shard']} buildings"
      + (f", {result['val_frames_total']} frames" if result else "") + "); the benchmark suite "
      "(seeds 9,000,001+) was never\n  generated for training.\n"
      f"* Cameras: horizontal FoV {d['hfov_deg'][0]}-{d['hfov_deg'][1]} deg, images "
      + ", ".join(f"{w_}x{h_}" for w_, h_ in sorted({tuple(x) for x in d['aspects']}))
      + f", hand-held tilt (wobble sigma {d['tilt_sigma_deg'][0]}-{d['tilt_sigma_deg'][1]} deg),\n"
      f"  camera height {d['camera_height_m'][0]}-{d['camera_height_m'][1]} m; furniture that is "
      f"not in the floorplan at {d['clutter'][0]}-{d['clutter'][1]} items / 8 m^2.\n"
      "* Labels: the floorplan-only column depths (depth40), as F3Loc.\n")
    w("## Training\n")
    w(f"* `bash training/reproduce_mono.sh {config_path(cfg['name'])}` (seed {cfg['seed']}"
      + (f"; it trains `{parent}` first" if parent and not cfg.get("init_onnx_model") else "")
      + ("; it runs the trunk's pretraining first" if trunk and not parent else "") + ").\n"
      f"* Loss: L1 + {t['shape_weight']:g} (1 - cos) on the expected depth + {t.get('nll_weight', 0):g} "
      "x NLL of the label bin.\n"
      f"* AdamW lr {t['lr']:g} ({t['warmup']} warm-up iterations, cosine to "
      f"{100 * t['final_lr_fraction']:.0f} %), weight decay {t['weight_decay']:g}, batch {t['batch']}, "
      f"{t['iterations']} iterations, flip and colour augmentation.\n")
    if parent:
        pres = load(f"training/results/{parent}-result.json") or {}
        start = (f"`{cfg['init_model']}`, the selected\n  checkpoint of the `{parent}` run"
                 if cfg.get("init_model") else
                 f"the shipped graph `{cfg['init_onnx_model']}/mono.onnx` (BatchNorms folded\n"
                 "  and frozen: `train.freeze_bn`), the export of the"
                 f" `{parent}` run")
        w(f"* A schedule on top of an earlier run: the whole network starts from {start} (`{config_path(parent)}`"
          + (f", {pres['iterations_done']:,} iterations" if pres else "") + "), "
          + f"on the `{cfg.get('cache_name', cfg['name'])}` cache (data seed {cfg['seed']})"
          + "".join(f" plus {d['train_shards'] * d['buildings_per_shard']} fresh buildings"
                    f" (data seed {e['seed']}, the `{e['cache_name']}` cache)" for e in extra)
          + ", training seed "
          f"{cfg.get('train_seed', cfg['seed'])}.\n")
    ckpt = man["training"].get("checkpoint", "best")
    if t.get("ema_decay") and ckpt == "best":
        w(f"* Weight average: an exponential moving average of the weights (decay {t['ema_decay']:g}) is\n"
          "  scored at every evaluation next to the weights themselves; the selected checkpoint is\n"
          f"  whichever scored lower (here: the {man['training']['validation'].get('weights', 'weights')}).\n")
    elif t.get("ema_decay"):
        w(f"* Weight average: an exponential moving average of the weights (decay {t['ema_decay']:g}).\n")
    if result:
        rate = median_rate(f"training/results/{name}-metrics.jsonl")
        w(f"* Wall time: {result['elapsed_s'] / 3600:.2f} h of "
          + ("fine-tuning" if trunk else "training")
          + " on the 2-core development machine "
          "(2 torch threads; partly shared with builds and other runs)"
          + (f"; at its median logged rate, {rate:.2f} iterations/s, the {t['iterations']} iterations "
             f"take {t['iterations'] / rate / 60:.0f} min" if rate else "")
          + (f", after `{parent}`'s.\n" if parent else
             ", after the trunk's pretraining (see \"Encoder\").\n" if trunk else ".\n"))
    v = man["training"]["validation"]
    sel = load(f"training/results/{name}-selection.json")
    if ckpt != "best":
        what = {"last": "the final weights", "last-average": "the final weight average"}.get(ckpt, ckpt)
        w(f"* Shipped checkpoint: {what} (iteration {man['training']['iteration']}), chosen by "
          "`training/select_checkpoint.py` over `best.pt`, the final weights and their average on the\n"
          "  wide held-out validation set (`training/configs/val-wide.json`: 384 buildings, 24 camera "
          "draws; docs/training.md)"
          + (f": mean of the shards' median |column error| {M(sel['candidates'][0]['shard_median_mean'])}, "
             f"median {M(sel['candidates'][0]['median_abs_m'])}, mean {M(sel['candidates'][0]['mean_abs_m'])} "
             f"over {sel['val_frames']:,} frames" if sel and sel.get("candidates") else "")
          + ".\n")
    elif v:
        w(f"* Selected checkpoint: iteration {man['training']['iteration']}, validation median "
          f"|column error| {M(v['val_median_abs_m'])}, median relative {P(v['val_median_rel'])}, "
          f"mean {M(v['val_l1'])} ({v['val_frames']} held-out frames).\n")
    w("* Learning curves: `docs/results/training-curves.png`; the log: "
      f"`training/results/{name}-metrics.jsonl`.\n")
    encoder_section(w, dict(cfg, init_trunk=trunk) if trunk else cfg,
                    scratch_comparison(ev, a.experiment))
    if ev:
        E = {e["name"]: e for e in ev["experiments"]}
        w("## Results on floc's benchmark suite (docs/results.md)\n")
        w("Held-out buildings (seeds 9,000,001+), F3Loc's Gibson camera (640x480, HFoV 106 deg), hand-held.\n")
        w("| rays | single SR@0.1m | SR@0.5m | SR@1m | SR@1m30deg | seq SR@1m | seq RMSE(All) |\n"
          "|---|---|---|---|---|---|---|")
        mine_rows = [(a.experiment, "this model as flocd runs it (L1, calibrated matching)")]
        if a.experiment == "mono-l1":
            mine_rows += [("mono-l1-uncalibrated", "this model, L1, scale 12, rays 10 deg (before calibration)"),
                          ("mono", "this model, asymmetric cost"),
                          ("mono-weighted", "this model, uncertainty weights"),
                          ("mono-cluttered", "this model, cluttered buildings")]
        for n, label in [("oracle", "oracle (upper bound)"), ("depth", "rendered depth")] + mine_rows:
            e = E.get(n)
            if not e or not e.get("single_frame"):
                continue
            ran = e.get("config", {}).get("model_version")
            if label.startswith("this model") and ran and ran != man["version"]:
                raise SystemExit(f"model_card: {a.eval}'s {n} ran {ran}, not {man['version']} "
                                 "(pick the experiment that ran this model with --experiment)")
            s = e["single_frame"]["refined"]
            q = e.get("sequences", {}).get("refined") if e.get("sequences") else None
            w("| %s | %s | %s | %s | %s | %s | %s |" % (
                label, P(s["sr_0_1m"]), P(s["sr_0_5m"]), P(s["sr_1m"]), P(s["sr_1m_30deg"]),
                P(q["success"]["1.0m"]) if q else "-", M(q["rmse_all_m"]) if q else "-"))
        w("")
    cal = load(f"training/results/{name}-calibration.json")
    if man.get("matching"):
        mt = man["matching"]
        w("## Matching (how flocd uses the rays)\n")
        search = (f", best of {mt['range_scale_samples']} range scales within x/ "
                  f"{mt['range_scale_max']:g} (LikelihoodOptions::range_scale_samples)"
                  if mt.get("range_scale_samples", 1) > 1 else "")
        w(f"The manifest's `matching`: cost {mt.get('cost', 'default')}, likelihood scale "
          f"{mt.get('scale', 'default')} per metre, rays {mt.get('ray_spacing_deg', 10)} deg apart{search}; "
          "flocd applies it to RGB sessions\n(a client's or the operator's explicit scale wins). "
          "Chosen by `training/calibrate_matching.py` on the\ncalibration buildings "
          "(`eval/suites/calibration.json`, seeds 700,001+, not the benchmark suite).\n")
        if cal:
            w("| scale /m | rays deg | range-scale search | single SR@1m | tracking SR@1m | "
              "tracking RMSE(All) | frames to converge |\n|---|---|---|---|---|---|---|")
            def search(r):
                n = r.get("range_scale_samples", 1)
                return "off" if n <= 1 else f"{n} within x/ {r['range_scale_max']:g}"
            for r in sorted(cal["rows"], key=lambda r: (r["ray_spacing_deg"],
                                                        r.get("range_scale_samples", 1), r["scale"])):
                w(f"| {r['scale']:g} | {r['ray_spacing_deg']:g} | {search(r)} | {P(r['single_sr_1m'])} | "
                  f"{P(r['tracking_sr_1m'])} | {M(r['tracking_rmse_all_m'])} | "
                  f"{r.get('median_frames_to_converge_1m', '-')} |")
            w("")
    if rerr and "suite" in rerr:
        w("## Column-depth errors\n")
        w("| frames | median abs | p90 abs | median relative |\n|---|---|---|---|")
        for g, x in sorted(rerr["suite"].items()):
            w(f"| suite: {g} | {M(x['median_abs_m'])} | {M(x['p90_abs_m'])} | {P(x['median_rel'])} |")
        for key in ("by_hfov_deg", "by_clutter"):
            for g, x in rerr.get("validation", {}).get(key, {}).items():
                label = ("HFoV %s deg" if key == "by_hfov_deg" else "clutter %s / 8 m^2") % g
                w(f"| validation: {label} | {M(x['median_abs_m'])} | {M(x['p90_abs_m'])} | "
                  f"{P(x['median_rel'])} |")
        w("")
    if a.latency and os.path.exists(a.latency):
        w("## Latency\n")
        w(open(a.latency).read().strip() + "\n")
    w("## Known limits\n")
    w("* Trained on synthetic renders only (procedural textures and lighting): expect a domain gap on\n"
      "  real photos; fine-tune on real data (F3Loc's Gibson layout reads directly) before relying on it.\n"
      "* Depths beyond 15 m saturate at the top hypothesis (malls and halls have many such columns).\n"
      "* Landscape cameras with HFoV 60-110 deg were trained; portrait phones (HFoV ~50 deg) and\n"
      "  fisheye lenses were not. Undistort images first: the model assumes a pinhole.\n"
      "* Single frames are ambiguous in buildings with repeated rooms; use sessions (the filter) for\n"
      "  localization, single-frame figures are for comparison with the papers.\n")
    w("## License\n")
    w(("Pretrained and trained" if trunk else "Trained from scratch")
      + " on data floc generates only: no third-party weights or datasets are in it. The\n"
      "weights are distributed under floc's repository license; the repository does not name one yet\n"
      "(no LICENSE file), which its maintainers must settle before a public release.\n")
    path = os.path.join(a.model, "MODEL_CARD.md")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(path + ".tmp", path)
    print(f"model_card: wrote {path}")


if __name__ == "__main__":
    main()
