"""More training data for a run: extra caches of fresh buildings, read as one set.

A config's "extra_train_data" lists caches built from the SAME data section with
another seed, e.g. [{"seed": 2, "cache_name": "floc-mono-s2"}]. The seed picks other
buildings (floc_train.data.shard_specs: seeds base + 1000 * seed + shard), so the
training split grows by new buildings, never by repeated frames. Only the extra
caches' training splits are used: model selection stays on the config's own
validation buildings, comparable with the runs before.
"""
import copy

import numpy as np


def extra_data_configs(cfg):
    """One config per "extra_train_data" entry: 'cfg' with that seed and that cache
    name (and no "cache_name"/"init_*" of its own). Raises ValueError on a bad entry."""
    out, seeds, names = [], {cfg["seed"]}, {cfg.get("cache_name", cfg["name"])}
    for i, e in enumerate(cfg.get("extra_train_data", [])):
        where = f"extra_train_data[{i}]"
        if not isinstance(e, dict) or set(e) != {"seed", "cache_name"}:
            raise ValueError(f"{where}: needs exactly the keys 'seed' and 'cache_name'")
        if not isinstance(e["seed"], int) or isinstance(e["seed"], bool) or e["seed"] < 0:
            raise ValueError(f"{where}.seed: a non-negative integer, got {e['seed']!r}")
        if e["seed"] in seeds:
            raise ValueError(f"{where}.seed: {e['seed']} is already used (the same buildings)")
        if not isinstance(e["cache_name"], str) or not e["cache_name"] or "/" in e["cache_name"]:
            raise ValueError(f"{where}.cache_name: a directory name, got {e['cache_name']!r}")
        if e["cache_name"] in names:
            raise ValueError(f"{where}.cache_name: {e['cache_name']!r} is already used")
        seeds.add(e["seed"])
        names.add(e["cache_name"])
        sub = copy.deepcopy(cfg)
        for k in ("cache_name", "init_model", "init_trunk", "extra_train_data", "train_seed"):
            sub.pop(k, None)
        sub["name"], sub["seed"] = e["cache_name"], e["seed"]
        out.append(sub)
    return out


class _Stacked:
    """Row-indexes a list of arrays (memory-mapped or not) as one array."""

    def __init__(self, parts):
        self.parts = parts
        self.starts = np.cumsum([0] + [len(p) for p in parts])
        if len({p.shape[1:] for p in parts}) != 1 or len({p.dtype for p in parts}) != 1:
            raise ValueError("caches disagree in frame shape or type (another model input?)")

    def __len__(self):
        return int(self.starts[-1])

    def __getitem__(self, idx):
        idx = np.asarray(idx, dtype=np.int64)
        if idx.ndim == 0:
            part = int(np.searchsorted(self.starts, idx, side="right")) - 1
            return self.parts[part][idx - self.starts[part]]
        if idx.size and (idx.min() < 0 or idx.max() >= len(self)):
            raise IndexError("frame index out of range")
        out = np.empty((len(idx),) + self.parts[0].shape[1:], self.parts[0].dtype)
        which = np.searchsorted(self.starts, idx, side="right") - 1
        for p in np.unique(which):
            sel = which == p
            out[sel] = self.parts[p][idx[sel] - self.starts[p]]
        return out


class FrameUnion:
    """Several FrameSets (floc_train.data) read as one, with FrameSet's attributes."""

    def __init__(self, sets):
        if not sets:
            raise ValueError("FrameUnion of no frame sets")
        self.images = _Stacked([s.images for s in sets])
        self.masks = _Stacked([s.masks for s in sets])
        self.depth40 = np.concatenate([s.depth40 for s in sets])
        self.cams = np.concatenate([s.cams for s in sets])
        # Scene names repeat across caches (train000-...): the k-th extra set's get "+k/".
        self.meta = {"frames": [dict(fr, scene=f"+{k}/{fr['scene']}") if k else fr
                                for k, s in enumerate(sets) for fr in s.meta["frames"]],
                     "shards": [sh for s in sets for sh in s.meta["shards"]]}

    def __len__(self):
        return len(self.depth40)
