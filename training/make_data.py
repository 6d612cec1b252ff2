"""Renders and caches the training data of a config (one command, cached by its arguments).

Usage: /usr/bin/python3 training/make_data.py --config training/configs/mono.json [--cache DIR]
Default cache: data/train-cache/<config name> (or its "cache_name"), and one per
"extra_train_data" entry and the "selection_data" config's. Needs build/sim/floc-synth (or $FLOC_SYNTH).
"""
import argparse, json, os, sys, time
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from floc_train.cache import default_cache_dir
from floc_train.data import REPO, make_cache
from floc_train.selection import selection_data_config
from floc_train.union import extra_data_configs

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--cache")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    cfg = json.load(open(a.config))
    cache = a.cache or default_cache_dir(REPO, cfg)
    try:
        extra = extra_data_configs(cfg)
        sel = selection_data_config(cfg, REPO)
    except ValueError as e:
        sys.exit(f"make_data: {a.config}: {e}")
    if sel is not None:
        extra.append(sel)
    for c, d in [(cfg, cache)] + [(c, default_cache_dir(REPO, c)) for c in extra]:
        t = time.time()
        make_cache(c, d, progress=not a.quiet)
        print(f"make_data: {d} ready ({time.time() - t:.0f} s)")

if __name__ == "__main__":
    main()
