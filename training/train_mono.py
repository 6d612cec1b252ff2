"""Trains the mono network of a config (resumes when the run dir has a checkpoint).

Usage: OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 training/train_mono.py --config training/configs/mono.json
       [--run-dir out/train/<name>] [--cache data/train-cache/<name>] [--max-iterations N]
       [--init-trunk trunk.pt]
A config's "init_trunk" (a path relative to the repository, e.g. a pretraining run's
trunk.pt) starts the trunk from those weights; --init-trunk overrides it. "init_model"
(e.g. out/train/<run>/best.pt) starts the whole network from an earlier run, for a
second schedule on top of it; "init_onnx_model" (e.g. models/floc-mono-3d-u24k) from a
shipped model's graph, when the run that trained it is gone (its BatchNorms are folded, so
such a config sets train.freeze_bn; floc_train.onnx_import). "cache_name" shares another config's data cache
(data/train-cache/<cache_name>; its data section and seed must be the same).
"extra_train_data" adds the training splits of caches of fresh buildings (the same
data section under other seeds; floc_train.union). Builds the data caches first
when they are missing (training/make_data.py).
"""
import argparse, json, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
from floc_train.cache import default_cache_dir
from floc_train.data import REPO, make_cache
from floc_train.train import train
from floc_train.selection import selection_data_config
from floc_train.union import extra_data_configs
from floc_train.onnx_frozen import mono_graph

def shipped_mono_graph(model_dir, cfg):
    """The hash-checked ONNX path of a shipped mono model whose input matches cfg's."""
    man, graph = mono_graph(model_dir)
    size = [man["input"]["height"], man["input"]["width"]]
    if size != list(cfg["model"]["input"]):
        raise ValueError(f"{model_dir}: input {size}, the config's {cfg['model']['input']}")
    return graph

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--run-dir")
    ap.add_argument("--cache")
    ap.add_argument("--max-iterations", type=int)
    ap.add_argument("--init-trunk")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    cfg = json.load(open(a.config))
    cache = a.cache or default_cache_dir(REPO, cfg)
    run = a.run_dir or os.path.join(REPO, "out", "train", cfg["name"])
    init_trunk = a.init_trunk
    if init_trunk is None and cfg.get("init_trunk"):
        init_trunk = os.path.join(REPO, cfg["init_trunk"])
    if init_trunk is not None and not os.path.exists(init_trunk):
        sys.exit(f"train_mono: init trunk {init_trunk} missing (run training/pretrain.py first)")
    init_model = os.path.join(REPO, cfg["init_model"]) if cfg.get("init_model") else None
    if init_model is not None and not os.path.exists(init_model):
        sys.exit(f"train_mono: init model {init_model} missing (train the run it names first)")
    init_onnx = None
    if cfg.get("init_onnx_model"):
        try:
            init_onnx = shipped_mono_graph(os.path.join(REPO, cfg["init_onnx_model"]), cfg)
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"train_mono: init_onnx_model: {e}")
    try:
        extra_cfgs = extra_data_configs(cfg)
        sel_cfg = selection_data_config(cfg, REPO)
    except ValueError as e:
        sys.exit(f"train_mono: {a.config}: {e}")
    make_cache(cfg, cache, progress=not a.quiet)
    extra = [make_cache(c, default_cache_dir(REPO, c), progress=not a.quiet) for c in extra_cfgs]
    val_dir = (make_cache(sel_cfg, default_cache_dir(REPO, sel_cfg), progress=not a.quiet)
               if sel_cfg is not None else None)
    r = train(cfg, cache, run, progress=not a.quiet, max_iterations=a.max_iterations,
              init_trunk=init_trunk, init_model=init_model, extra_train_dirs=extra,
              val_dir=val_dir, init_onnx=init_onnx)
    print(json.dumps(r))

if __name__ == "__main__":
    main()
