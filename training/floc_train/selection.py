"""Which held-out frames select a run's checkpoints.

By default a run's best.pt is chosen on its own cache's validation split: 2 shards, i.e.
32 buildings at 2 camera draws (FoV, clutter, tilt), which ranked floc-mono-3d-u24k
first where the benchmark puts it 5.3 points below floc-mono-3d-32k (docs/training.md).
A config's "selection_data" names another config (a path relative to the repository,
e.g. "training/configs/val-wide.json": 24 shards, 384 buildings, 24 camera draws) whose
cache's validation split is used instead; train.val_frames frames of it are drawn at
random for each evaluation. That config must have the same model input (its frames are
cached at that size); its own training split is never read.
"""
import json
import os


def selection_data_config(cfg, repo):
    """The config named by cfg["selection_data"], or None. Raises ValueError when the
    entry is malformed, the file is missing, or its model input differs from cfg's."""
    ref = cfg.get("selection_data")
    if ref is None:
        return None
    if not isinstance(ref, str) or not ref.endswith(".json") or os.path.isabs(ref):
        raise ValueError(f"selection_data: a config path relative to the repository, got {ref!r}")
    path = os.path.join(repo, ref)
    if not os.path.isfile(path):
        raise ValueError(f"selection_data: {ref} does not exist")
    with open(path) as f:
        sel = json.load(f)
    if sel.get("model", {}).get("input") != cfg["model"]["input"]:
        raise ValueError(f"selection_data: {ref} caches frames at {sel.get('model', {}).get('input')}, "
                         f"this run's input is {cfg['model']['input']}")
    if sel.get("name") == cfg.get("cache_name", cfg["name"]):
        raise ValueError(f"selection_data: {ref} is this run's own data")
    return sel


# A run's checkpoints by the names export_mono.py, ray_errors.py and select_checkpoint.py
# take: best.pt's network, last.pt's weights, last.pt's weight average (runs with ema_decay).
CHECKPOINTS = ("best", "last", "last-average")


def checkpoint_state(run_dir, name):
    """(state_dict, checkpoint dict) of checkpoint 'name' (CHECKPOINTS) of a run.
    Raises FileNotFoundError / ValueError naming what is missing."""
    if name not in CHECKPOINTS:
        raise ValueError(f"checkpoint: one of {', '.join(CHECKPOINTS)}, got {name!r}")
    import torch
    path = os.path.join(run_dir, ("last" if name == "last-average" else name) + ".pt")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path} does not exist")
    ck = torch.load(path, map_location="cpu", weights_only=False)
    if name == "last-average":
        if ck.get("ema") is None:
            raise ValueError(f"{path} has no weight average (the run had no ema_decay)")
        return ck["ema"], ck
    return ck["model"], ck
