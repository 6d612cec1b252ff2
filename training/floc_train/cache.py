"""Keyed on-disk caches shared by the mono, multi-frame and pretraining data.

A cache directory holds arrays (.npy) and a KEY file: the hash of everything that
decides its contents (the config's data section and the generator's sources). The
KEY is written last, after every array is in place, so a generation that is killed
half-way leaves a cache without KEY, which the next run rebuilds instead of reading.
"""
import os
import shutil
import sys

import numpy as np


def read_key(cache_dir):
    """The KEY a finished cache was built with, or None."""
    try:
        with open(os.path.join(cache_dir, "KEY")) as f:
            return f.read().strip()
    except FileNotFoundError:
        return None


def keyed_cache(cache_dir, key, build):
    """Returns cache_dir, first running build(cache_dir) unless the cache there was
    finished with this key. An old KEY is removed before building, so a build that
    fails never leaves a directory that claims to be complete."""
    if read_key(cache_dir) == key:
        return cache_dir
    os.makedirs(cache_dir, exist_ok=True)
    key_path = os.path.join(cache_dir, "KEY")
    if os.path.exists(key_path):
        os.remove(key_path)
    build(cache_dir)
    tmp = key_path + ".tmp"
    with open(tmp, "w") as f:
        f.write(key + "\n")
    os.replace(tmp, key_path)
    return cache_dir


def split_cache(cache_dir, key, build_split, unit):
    """keyed_cache for data made of a "train" and a "val" split: build_split(split,
    out_dir, work_dir) renders one split into <cache>/<split> (scratch in
    <cache>/raw, removed afterwards) and returns its size in 'unit's."""
    def build(d):
        work = os.path.join(d, "raw")
        for split in ("train", "val"):
            n = build_split(split, os.path.join(d, split), work)
            print(f"data: {split}: {n} {unit}", file=sys.stderr)
        shutil.rmtree(work, ignore_errors=True)

    return keyed_cache(cache_dir, key, build)


def default_cache_dir(repo, cfg):
    """<repo>/data/train-cache/<name>, or the cache of the config named by "cache_name"
    (a run that trains again on another run's data; the cache's KEY still has to match
    this config's data, or it is rebuilt)."""
    return os.path.join(repo, "data", "train-cache", cfg.get("cache_name", cfg["name"]))


def save_array(directory, name, arr):
    """Writes <directory>/<name>.npy atomically (write a temporary, then rename)."""
    tmp = os.path.join(directory, name + ".tmp.npy")
    np.save(tmp, arr)
    os.replace(tmp, os.path.join(directory, name + ".npy"))
