"""Multi-frame training data: floc-synth 4-frame chunks -> a pre-aligned uint8 cache.

One command (training/make_data.py --multiview, or the first training run)
renders f- and g-style chunks (F3Loc's forward and general 4-frame windows)
and t-style tours (cut into sliding 4-frame windows, as flocd's session window
sees them) with floc-synth and stores, per chunk (frames in time order, the reference
frame last):
  <cache>/<split>/images.npy   uint8 (N, 4, H, W, 3) gravity-aligned, resized RGB
                  masks.npy    uint8 (N, 4, H, W)    alignment validity, 0..255
                  depth160.npy float32 (N, 160)      the reference frame's floorplan
                                                     column z-depths, m (labels)
                  depth40.npy  float32 (N, 40)       the same at 40 columns
                  poses.npy    float32 (N, 4, 3)     ground-truth world poses x y yaw
                  odometry.npy float32 (N, 4, 3)     VIO-drifted poses (odometry frame)
                  cams.npy     float32 (N, 6)        fx fy cx cy width height
                  chunks.json  per-chunk scene and trajectory style
  <cache>/KEY
Poses are in floc's world frame (metres, x right, y up, yaw CCW from +x): the
F3Loc files' mirrored frame is undone as sim/dataset_f3loc.h describes. The
network sees relative poses from the odometry (what a phone's VIO reports),
the labels come from the floorplan. Building seeds and splits follow
floc_train.data (train [1000, 500000), validation [500000, 1000000)), offset
by the config's seed so the multi-frame buildings are not the mono ones.
"""
import hashlib
import json
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np

from . import gravity
from .cache import save_array, split_cache
from .data import REPO, _read_table, _source_hash, shard_specs, synth_binary


def cache_key(cfg):
    blob = json.dumps({"data": cfg["data"], "seed": cfg["seed"], "input": cfg["model"]["input"],
                       "kind": "multiview"}, sort_keys=True)
    h = hashlib.sha256((blob + _source_hash()).encode())
    with open(os.path.abspath(__file__), "rb") as f:
        h.update(f.read())
    return h.hexdigest()[:16]


def f3loc_to_world(p):
    """F3Loc-frame (x, y, yaw) rows -> floc world (x, -y, -yaw)."""
    q = np.array(p, dtype=np.float64)
    q[:, 1] = -q[:, 1]
    q[:, 2] = -q[:, 2]
    return q


def read_chunks(scene_dir, out_w, out_h):
    """One f/g floc-synth scene -> dict of per-chunk arrays (see the module doc)."""
    names = sorted(os.listdir(os.path.join(scene_dir, "rgb")))
    n = len(names)
    tour = bool(names) and "-" not in names[0]
    for i, name in enumerate(names):
        want = f"{i:05d}.png" if tour else f"{i // 4:05d}-{i % 4}.png"
        if name != want:
            raise ValueError(f"{scene_dir}: image {i} is {name}, expected {want}")
    if n % 4 and not tour:
        raise ValueError(f"{scene_dir}: {n} images is not a whole number of 4-frame chunks")
    grav = _read_table(os.path.join(scene_dir, "gravity.txt"), 3)
    d160 = _read_table(os.path.join(scene_dir, "depth160.txt"), 160)
    d40 = _read_table(os.path.join(scene_dir, "depth40.txt"), 40)
    poses = f3loc_to_world(_read_table(os.path.join(scene_dir, "poses.txt"), 3))
    odom = f3loc_to_world(_read_table(os.path.join(scene_dir, "odometry.txt"), 3))
    fx, fy, cx, cy, w, h = _read_table(os.path.join(scene_dir, "intrinsics.txt"), 6)[0]
    if not (n == len(grav) == len(d160) == len(d40) == len(poses) == len(odom)):
        raise ValueError(f"{scene_dir}: tables disagree with the {n} images")
    imgs, masks = [], []
    for name, g in zip(names, grav):
        bgr = cv2.imread(os.path.join(scene_dir, "rgb", name), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError(f"cannot read {name} in {scene_dir}")
        small, m = gravity.prepare(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), fx, fy, cx, cy, g,
                                   out_w, out_h)
        imgs.append(small)
        masks.append(np.round(m * 255).astype(np.uint8))
    # Chunks: f/g scenes are stored as 4-frame chunks; a tour's consecutive frames
    # are cut into windows of 4 (what flocd's sliding window sees), every
    # TOUR_STRIDE frames.
    if tour:
        starts = np.arange(0, n - 3, TOUR_STRIDE)
    else:
        starts = np.arange(0, n, 4)
    sel = (starts[:, None] + np.arange(4)[None]).ravel()
    c = len(starts)
    ref = starts + 3
    imgs, masks = np.stack(imgs)[sel], np.stack(masks)[sel]
    return {"images": imgs.reshape(c, 4, out_h, out_w, 3),
            "masks": masks.reshape(c, 4, out_h, out_w),
            "depth160": d160[ref].astype(np.float32), "depth40": d40[ref].astype(np.float32),
            "poses": poses[sel].reshape(c, 4, 3).astype(np.float32),
            "odometry": odom[sel].reshape(c, 4, 3).astype(np.float32),
            "cams": np.tile(np.array([[fx, fy, cx, cy, w, h]], np.float32), (c, 1))}


# Tour windows start every TOUR_STRIDE frames (overlapping windows share frames).
TOUR_STRIDE = 2


ARRAYS = ("images", "masks", "depth160", "depth40", "poses", "odometry", "cams")


def build_split(cfg, split, out_dir, work_dir, progress=True):
    from tqdm import tqdm
    out_w, out_h = cfg["model"]["input"][1], cfg["model"]["input"][0]
    synth = synth_binary()
    parts = {k: [] for k in ARRAYS}
    chunks = []
    specs = shard_specs(cfg, split)
    for spec in tqdm(specs, desc=f"{split} shards", disable=not progress):
        traj = spec["args"][spec["args"].index("--trajectory") + 1]
        raw = os.path.join(work_dir, f"{split}-{spec['shard']:03d}")
        shutil.rmtree(raw, ignore_errors=True)
        subprocess.run([synth, "--out", raw, "--threads", str(cfg["data"].get("threads", 2))]
                       + spec["args"], check=True)
        root = os.path.join(raw, "f3loc")
        for scene in sorted(os.listdir(root)):
            sd = os.path.join(root, scene)
            if not os.path.isdir(sd):
                continue
            arr = read_chunks(sd, out_w, out_h)
            for k in ARRAYS:
                parts[k].append(arr[k])
            chunks += [{"scene": f"{split}{spec['shard']:03d}-{scene}", "trajectory": traj,
                        "hfov": spec["hfov"], "clutter": spec["clutter"]}] * len(arr["cams"])
        shutil.rmtree(raw, ignore_errors=True)
    os.makedirs(out_dir, exist_ok=True)
    for k in ARRAYS:
        save_array(out_dir, k, np.concatenate(parts[k]))
    with open(os.path.join(out_dir, "chunks.json"), "w") as f:
        json.dump({"chunks": chunks, "shards": specs}, f)
    return len(chunks)


def make_cache(cfg, cache_dir, progress=True):
    """Builds (or reuses) the multi-frame cache for 'cfg'; returns its directory."""
    return split_cache(cache_dir, cache_key(cfg),
                       lambda split, out, work: build_split(cfg, split, out, work, progress), "chunks")


class ChunkSet:
    """The cached arrays of one split (images and masks memory-mapped)."""

    def __init__(self, split_dir):
        for k in ARRAYS:
            mm = "r" if k in ("images", "masks") else None
            setattr(self, k, np.load(os.path.join(split_dir, k + ".npy"), mmap_mode=mm))
        with open(os.path.join(split_dir, "chunks.json")) as f:
            self.meta = json.load(f)
        n = len(self.cams)
        if any(len(getattr(self, k)) != n for k in ARRAYS) or len(self.meta["chunks"]) != n:
            raise ValueError(f"{split_dir}: arrays disagree in length")

    def __len__(self):
        return len(self.cams)


def relative_poses(p):
    """(N, 4, 3) poses -> (N, 3, 3): frames 0..2 in frame 3's body frame
    (core::RelativePose(ref, src) = ref^-1 * src)."""
    p = np.asarray(p, np.float64)
    ref = p[:, 3:4]
    c, s = np.cos(ref[..., 2]), np.sin(ref[..., 2])
    dx, dy = p[:, :3, 0] - ref[..., 0], p[:, :3, 1] - ref[..., 1]
    x = c * dx + s * dy
    y = -s * dx + c * dy
    yaw = np.angle(np.exp(1j * (p[:, :3, 2] - ref[..., 2])))
    return np.stack([x, y, yaw], axis=-1)
