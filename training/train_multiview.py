#!/usr/bin/env python3
"""Trains the multi-frame model (resumes when the run dir has a checkpoint).

Usage: OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 training/train_multiview.py \
           --config training/configs/multiview.json --stage multiview \
           [--init-trunk out/train/floc-mono-v1/best.pt | out/pretrain/<run>/trunk.pt]
       ... --stage selection --mono-run out/train/floc-mono-v1 --mv-run out/train/floc-mv-v1
       ... --stage selection --from-model models/floc-fused-v3   (the runs gone: the model's graphs)
       [--run-dir DIR] [--cache DIR] [--max-iterations N] [--quiet]
Stage "multiview" trains the multi-view network (run dir out/train/<name>);
stage "selection" the fusion's selection net on the frozen mono and multi-view
networks (run dir out/train/<name>-selection). Builds the chunk cache first if it
is missing (data/train-cache/<name>, keyed by the config's data section).
"""
import argparse, json, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
from floc_train.data import REPO
from floc_train.mv_data import make_cache
from floc_train.mv_train import train_multiview, train_selection


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True)
    ap.add_argument("--stage", choices=["multiview", "selection"], required=True)
    ap.add_argument("--run-dir")
    ap.add_argument("--cache")
    ap.add_argument("--max-iterations", type=int)
    ap.add_argument("--init-trunk", help="stage multiview: a trunk.pt or a mono run's best.pt")
    ap.add_argument("--mono-run", help="stage selection: the mono run dir")
    ap.add_argument("--mv-run", help="stage selection: the multi-view run dir")
    ap.add_argument("--from-model", help="stage selection: a fused model dir whose ONNX graphs are the "
                    "frozen networks (instead of --mono-run / --mv-run)")
    ap.add_argument("--mono-model", help="stage selection, with --from-model: a mono model dir whose "
                    "graph replaces the fused model's mono half (the selection is retrained on it)")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    with open(a.config) as f:
        cfg = json.load(f)
    cache = a.cache or os.path.join(REPO, "data", "train-cache", cfg["name"])
    make_cache(cfg, cache, progress=not a.quiet)
    if a.stage == "multiview":
        run = a.run_dir or os.path.join(REPO, "out", "train", cfg["name"])
        r = train_multiview(cfg, cache, run, progress=not a.quiet, max_iterations=a.max_iterations,
                            init_trunk=a.init_trunk)
    else:
        if not (a.mono_run and a.mv_run) and not a.from_model:
            ap.error("--stage selection needs --mono-run and --mv-run, or --from-model")
        if a.mono_model and not a.from_model:
            ap.error("--mono-model replaces a fused model's mono half: it needs --from-model")
        sel_cfg = dict(cfg, name=cfg["name"] + "-selection",
                       train=dict(cfg["train"], **cfg.get("selection_train", {})))
        run = a.run_dir or os.path.join(REPO, "out", "train", sel_cfg["name"])
        r = train_selection(sel_cfg, cache, run, a.mono_run, a.mv_run, progress=not a.quiet,
                            max_iterations=a.max_iterations, from_model=a.from_model,
                            mono_model=a.mono_model)
    print(json.dumps(r))


if __name__ == "__main__":
    main()
