#!/usr/bin/env python3
"""Pretrains the mono network's image encoder with the 3D priors (GCVI and/or VSAG).

Usage: /usr/bin/python3 training/pretrain.py --config training/configs/pretrain-gcvi-vsag.json
       [--cache DIR] [--run-dir DIR] [--max-iterations N] [--quiet]
Builds the label-free data cache first if it is missing (data/pretrain-cache/<key>;
configs with the same pretrain_data share it). Resumes from <run-dir>/last.pt.
The encoder lands in <run-dir>/trunk.pt: fine-tune with
  training/train_mono.py --config ... --init-trunk <run-dir>/trunk.pt
"""
import argparse, json, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
from floc_train.data import REPO
from floc_train.pretrain import pretrain
from floc_train.pretrain_data import cache_key, make_cache


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True)
    ap.add_argument("--cache")
    ap.add_argument("--run-dir")
    ap.add_argument("--max-iterations", type=int)
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    cfg = json.load(open(a.config))
    cache = a.cache or os.path.join(REPO, "data", "pretrain-cache", cache_key(cfg))
    run = a.run_dir or os.path.join(REPO, "out", "pretrain", cfg["name"])
    make_cache(cfg, cache, progress=not a.quiet)
    r = pretrain(cfg, cache, run, progress=not a.quiet, max_iterations=a.max_iterations)
    print(json.dumps(r))


if __name__ == "__main__":
    main()
