"""Training data: floc-synth shards -> a pre-aligned, pre-resized uint8 cache.

One command (training/make_data.py) renders every shard with floc-synth and
turns it into arrays the training loop reads without decoding:
  <cache>/<split>/images.npy  uint8 (N, H, W, 3)  gravity-aligned, resized RGB
                  masks.npy   uint8 (N, H, W)     alignment validity, 0..255
                  depth40.npy float32 (N, 40)     floorplan column z-depths, m (labels)
                  cams.npy    float32 (N, 6)      fx fy cx cy width height of the render
                  frames.json per-frame building, shard, clutter, hfov (for error breakdowns)
  <cache>/KEY                 hash of the arguments and of the generator's sources
The cache is rebuilt only when KEY changes. Buildings are split by seed:
training shards use seeds [1000, 500000), validation shards [500000, 1000000);
the benchmark suite's seeds start at 9,000,001 and are never generated here.

Shard parameters (style mix, field of view, clutter, tilt, camera height, image
aspect) are drawn from the config's ranges with the config's seed, so a config
fully determines the data.
"""
import hashlib
import json
import os
import random
import shutil
import subprocess
import sys

import cv2
import numpy as np

from . import gravity
from .cache import save_array, split_cache

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def shard_specs(cfg, split):
    """The floc-synth arguments of every shard of 'split' ('train' or 'val')."""
    d = cfg["data"]
    n = d["train_shards"] if split == "train" else d["val_shards"]
    base = 1000 if split == "train" else 500000
    rng = random.Random(f"{cfg['seed']}-{split}")
    specs = []
    for i in range(n):
        aspect = rng.choice(d["aspects"])                     # [w, h]
        hfov = rng.uniform(*d["hfov_deg"])
        clutter = rng.uniform(*d["clutter"])
        tilt = rng.uniform(*d["tilt_sigma_deg"])
        cam_h = rng.uniform(*d["camera_height_m"])
        step = rng.uniform(*d["step_m"])
        traj = rng.choice(d["trajectories"])
        frames = d["frames_per_building"]
        if traj in ("f", "g"):
            frames -= frames % 4
        args = ["--buildings", str(d["buildings_per_shard"]), "--sequences", "1",
                "--frames", str(frames), "--trajectory", traj, "--style", "mix",
                "--seed", str(base + cfg["seed"] * 1000 + i), "--width", str(aspect[0]),
                "--height", str(aspect[1]), "--hfov", f"{hfov:.2f}", "--clutter", f"{clutter:.2f}",
                "--tilt-sigma", f"{tilt:.2f}", "--camera-height", f"{cam_h:.2f}",
                "--step", f"{step:.3f}", "--min-size", str(d["min_size_m"]),
                "--max-size", str(d["max_size_m"]), "--format", "f3loc", "--no-depth-images",
                "--split", "1,0,0", "--quiet"]
        specs.append({"shard": i, "args": args, "hfov": hfov, "clutter": clutter})
    return specs


def _source_hash():
    h = hashlib.sha256()
    for sub in ("sim",):
        for name in sorted(os.listdir(os.path.join(REPO, sub))):
            if name.endswith((".h", ".cc")):
                with open(os.path.join(REPO, sub, name), "rb") as f:
                    h.update(f.read())
    for name in ("data.py", "gravity.py"):
        with open(os.path.join(os.path.dirname(__file__), name), "rb") as f:
            h.update(f.read())
    return h.hexdigest()


def cache_key(cfg):
    blob = json.dumps({"data": cfg["data"], "seed": cfg["seed"], "input": cfg["model"]["input"]},
                      sort_keys=True)
    return hashlib.sha256((blob + _source_hash()).encode()).hexdigest()[:16]


def _read_table(path, cols):
    rows = []
    with open(path) as f:
        for line in f:
            if line.strip() and not line.lstrip().startswith("#"):
                v = [float(t) for t in line.split()]
                if len(v) != cols:
                    raise ValueError(f"{path}: expected {cols} numbers per line, got {len(v)}")
                rows.append(v)
    return np.asarray(rows, dtype=np.float64)


def iter_suite_frames(root, group, stride):
    """The benchmark suite's raw frames of one scene group (data/eval-suite/<group>/f3loc):
    every stride-th frame of each scene as (rgb uint8 RGB, (fx, fy, cx, cy, w, h, gravity),
    depth40 row). Yields nothing when the group is absent."""
    base = os.path.join(root, group, "f3loc")
    if not os.path.isdir(base):
        return
    for scene in sorted(os.listdir(base)):
        sd = os.path.join(base, scene)
        if not os.path.isdir(os.path.join(sd, "rgb")):
            continue
        names = sorted(os.listdir(os.path.join(sd, "rgb")))
        grav = _read_table(os.path.join(sd, "gravity.txt"), 3)
        d40 = _read_table(os.path.join(sd, "depth40.txt"), 40)
        fx, fy, cx, cy, w, h = _read_table(os.path.join(sd, "intrinsics.txt"), 6)[0]
        for j in range(0, len(names), stride):
            bgr = cv2.imread(os.path.join(sd, "rgb", names[j]), cv2.IMREAD_COLOR)
            if bgr is None:
                raise ValueError(f"cannot read {names[j]} in {sd}")
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), (fx, fy, cx, cy, w, h, grav[j]), d40[j]


def read_scene(scene_dir, out_w, out_h):
    """One floc-synth F3Loc scene -> (images, masks, depth40, cams)."""
    names = sorted(os.listdir(os.path.join(scene_dir, "rgb")))
    grav = _read_table(os.path.join(scene_dir, "gravity.txt"), 3)
    d40 = _read_table(os.path.join(scene_dir, "depth40.txt"), 40)
    fx, fy, cx, cy, w, h = _read_table(os.path.join(scene_dir, "intrinsics.txt"), 6)[0]
    if not (len(names) == len(grav) == len(d40)):
        raise ValueError(f"{scene_dir}: {len(names)} images, {len(grav)} gravity, {len(d40)} depth40")
    imgs, masks = [], []
    for name, g in zip(names, grav):
        bgr = cv2.imread(os.path.join(scene_dir, "rgb", name), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError(f"cannot read {name} in {scene_dir}")
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        small, m = gravity.prepare(rgb, fx, fy, cx, cy, g, out_w, out_h)
        imgs.append(small)
        masks.append(np.round(m * 255).astype(np.uint8))
    cams = np.tile(np.array([[fx, fy, cx, cy, w, h]], np.float32), (len(names), 1))
    return np.stack(imgs), np.stack(masks), d40.astype(np.float32), cams


def synth_binary():
    for cand in (os.environ.get("FLOC_SYNTH", ""), os.path.join(REPO, "build", "sim", "floc-synth")):
        if cand and os.path.exists(cand):
            return cand
    raise FileNotFoundError("floc-synth not found: build it (cmake --build build --target floc-synth) "
                            "or set FLOC_SYNTH")


def build_split(cfg, split, out_dir, work_dir, progress=True):
    from tqdm import tqdm
    out_w, out_h = cfg["model"]["input"][1], cfg["model"]["input"][0]
    synth = synth_binary()
    images, masks, depths, cams, frames = [], [], [], [], []
    specs = shard_specs(cfg, split)
    for spec in tqdm(specs, desc=f"{split} shards", disable=not progress):
        raw = os.path.join(work_dir, f"{split}-{spec['shard']:03d}")
        shutil.rmtree(raw, ignore_errors=True)
        subprocess.run([synth, "--out", raw, "--threads", str(cfg["data"].get("threads", 2))]
                       + spec["args"], check=True)
        root = os.path.join(raw, "f3loc")
        for scene in sorted(os.listdir(root)):
            sd = os.path.join(root, scene)
            if not os.path.isdir(sd):
                continue
            im, mk, d40, cm = read_scene(sd, out_w, out_h)
            images.append(im); masks.append(mk); depths.append(d40); cams.append(cm)
            frames += [{"scene": f"{split}{spec['shard']:03d}-{scene}", "clutter": spec["clutter"],
                        "hfov": spec["hfov"]}] * len(d40)
        shutil.rmtree(raw, ignore_errors=True)
    os.makedirs(out_dir, exist_ok=True)
    for name, arr in (("images", images), ("masks", masks), ("depth40", depths), ("cams", cams)):
        save_array(out_dir, name, np.concatenate(arr))
    with open(os.path.join(out_dir, "frames.json"), "w") as f:
        json.dump({"frames": frames, "shards": specs}, f)
    return len(frames)


def make_cache(cfg, cache_dir, progress=True):
    """Builds (or reuses) the cache for 'cfg'; returns its directory."""
    return split_cache(cache_dir, cache_key(cfg),
                       lambda split, out, work: build_split(cfg, split, out, work, progress), "frames")


class FrameSet:
    """The cached arrays of one split, memory-mapped."""

    def __init__(self, split_dir):
        self.images = np.load(os.path.join(split_dir, "images.npy"), mmap_mode="r")
        self.masks = np.load(os.path.join(split_dir, "masks.npy"), mmap_mode="r")
        self.depth40 = np.load(os.path.join(split_dir, "depth40.npy"))
        self.cams = np.load(os.path.join(split_dir, "cams.npy"))
        with open(os.path.join(split_dir, "frames.json")) as f:
            self.meta = json.load(f)
        if not (len(self.images) == len(self.masks) == len(self.depth40) == len(self.cams)):
            raise ValueError(f"{split_dir}: arrays disagree in length")

    def __len__(self):
        return len(self.depth40)
