"""Atomic file writes for results, configs and checkpoints.

Each writer puts the whole content in <path>.tmp beside the target and renames it
over the target (os.replace is atomic on one file system), so a reader, or a run
killed half-way, sees the old file or the new one, never a torn one.
"""
import json
import os


def write_text(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def write_json(path, obj, indent=1):
    """json.dump(obj) to 'path' atomically (indent=None: one line)."""
    write_text(path, json.dumps(obj, indent=indent))


def save_torch(obj, path):
    """torch.save(obj) to 'path' atomically (checkpoints, trunks)."""
    import torch
    tmp = path + ".tmp"
    torch.save(obj, tmp)
    os.replace(tmp, path)
