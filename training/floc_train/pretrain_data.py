"""Pretraining data: floc-synth RGB-D scans (ScanNet layout) -> a label-free cache.

No floorplan or ray label is read: only colour, depth, poses, intrinsics and the
building's surface point cloud, as the paper takes them from ScanNet.
  <cache>/images.npy  uint8   (N, H, W, 3)  RGB at the network's input size (rendered so)
          depth.npy   uint16  (N, H, W)     z-depth, mm, 0 = none
          k.npy       float64 (N, 4)        fx fy cx cy, ScanNet's pixel-centre convention
          pose.npy    float64 (N, 4, 4)     camera-to-world
          points.npy  float32 (N, P, 3)     the frame's chunk of the surface cloud, camera frame
          pairs.npy   int64   (M, 2)        GCVI view pairs (same building), overlap in range
          pair_overlap.npy float32 (M,)
          meta.json   per-frame building id and shard, the shard specs
          KEY         hash of the config's data section and of the generator's sources
Chunks follow the paper: the surface points inside the world-axis-aligned box of
the frame's back-projected depth (plus 5 cm), voxelised at 2 cm, then P of them
drawn at random (with replacement only when the chunk has fewer). floc-synth's
PLY is sampled at 2 cm, so the chunk is first thinned to 16 P random points
(density stays uniform) before voxelising, which keeps a big room cheap. They include
points the frame cannot see (behind furniture); VSAG's visibility test sorts
them out.

Seeds: training-side only. Pretraining shards use 200000 + 1000 * seed + i, away
from the fine-tuning shards (1000 + 1000 * seed + i) and from validation
(>= 500000); the benchmark suite (>= 9,000,001) is never generated here.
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

from . import geometry
from .cache import keyed_cache, save_array
from .data import REPO, synth_binary

PLY_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"),
                      ("nz", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1"), ("surface", "<i4")])


def read_ply_xyz(path):
    """floc-synth's binary PLY -> (n, 3) float32 world points."""
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline()
            if not line:
                raise ValueError(f"{path}: no end_header")
            header.append(line.decode("ascii", "replace").strip())
            if header[-1] == "end_header":
                break
        if "format binary_little_endian 1.0" not in header:
            raise ValueError(f"{path}: not a binary little-endian PLY")
        count = [int(h.split()[2]) for h in header if h.startswith("element vertex")]
        props = [h.split()[2] for h in header if h.startswith("property")]
        if not count or props != list(PLY_DTYPE.names[:3]) + ["nx", "ny", "nz", "red", "green",
                                                               "blue", "surface"]:
            raise ValueError(f"{path}: unexpected PLY layout {props}")
        data = np.fromfile(f, dtype=PLY_DTYPE, count=count[0])
    if len(data) != count[0]:
        raise ValueError(f"{path}: truncated ({len(data)} of {count[0]} vertices)")
    return np.stack([data["x"], data["y"], data["z"]], axis=1)


def read_matrix(path, rows=4):
    m = np.loadtxt(path, dtype=np.float64)
    if m.shape != (rows, 4):
        raise ValueError(f"{path}: expected a {rows}x4 matrix")
    return m


def shard_specs(cfg):
    d = cfg["pretrain_data"]
    rng = random.Random(f"{cfg['seed']}-pretrain")
    specs = []
    for i in range(d["shards"]):
        hfov = rng.uniform(*d["hfov_deg"])
        args = ["--buildings", str(d["buildings_per_shard"]), "--sequences", "1",
                "--frames", str(d["frames_per_building"]), "--trajectory", "t", "--style", "mix",
                "--seed", str(200000 + cfg["seed"] * 1000 + i),
                "--width", str(d["input"][1]), "--height", str(d["input"][0]),
                "--hfov", f"{hfov:.2f}", "--clutter", f"{rng.uniform(*d['clutter']):.2f}",
                "--tilt-sigma", f"{rng.uniform(*d['tilt_sigma_deg']):.2f}",
                "--camera-height", f"{rng.uniform(*d['camera_height_m']):.2f}",
                "--step", f"{rng.uniform(*d['step_m']):.3f}",
                "--min-size", str(d["min_size_m"]), "--max-size", str(d["max_size_m"]),
                "--format", "scannet", "--png-color", "--ply-spacing", "0.02",
                "--split", "1,0,0", "--quiet"]
        specs.append({"shard": i, "args": args, "hfov": hfov})
    return specs


def cache_key(cfg):
    h = hashlib.sha256(json.dumps({"d": cfg["pretrain_data"], "seed": cfg["seed"]},
                                  sort_keys=True).encode())
    for name in sorted(os.listdir(os.path.join(REPO, "sim"))):
        if name.endswith((".h", ".cc")):
            with open(os.path.join(REPO, "sim", name), "rb") as f:
                h.update(f.read())
    for name in ("pretrain_data.py", "geometry.py"):
        with open(os.path.join(os.path.dirname(__file__), name), "rb") as f:
            h.update(f.read())
    return h.hexdigest()[:16]


def frame_chunk(world_pts, depth_m, k, pose, num_points, rng, voxel_m=0.02):
    """The frame's chunk of the surface cloud in its camera frame, (num_points, 3).
    world_pts must be sorted by x (read_scan sorts once per building)."""
    box = geometry.frustum_box(depth_m, k, pose)
    if box is None:
        return np.zeros((num_points, 3), np.float32)
    lo, hi = box[0].astype(np.float32), box[1].astype(np.float32)
    a, b = np.searchsorted(world_pts[:, 0], [lo[0], hi[0]])
    cand = world_pts[a:b]
    inside = ((cand[:, 1] >= lo[1]) & (cand[:, 1] <= hi[1]) & (cand[:, 2] >= lo[2]) &
              (cand[:, 2] <= hi[2]))
    cand = cand[inside]
    # The PLY is already sampled every 2 cm on each surface, so a uniform random subset
    # keeps the density uniform; voxelising that subset is then cheap (a big room's
    # chunk holds millions of points).
    if len(cand) > 16 * num_points:
        cand = cand[np.sort(rng.choice(len(cand), 16 * num_points, replace=False))]
    chunk = geometry.voxel_downsample(cand.astype(np.float64), voxel_m)
    if len(chunk) == 0:
        return np.zeros((num_points, 3), np.float32)
    pick = rng.choice(len(chunk), num_points, replace=len(chunk) < num_points)
    cam = geometry.transform(np.linalg.inv(pose), chunk[pick])
    return cam.astype(np.float32)


def view_pairs(depths, ks, poses, window, lo, hi):
    """(i, j, overlap) of frames of one tour whose overlap (i seen by j) is in [lo, hi]."""
    out = []
    for i in range(len(depths)):
        for j in range(i + 1, min(len(depths), i + 1 + window)):
            ov = geometry.overlap(depths[i], ks[i], poses[i], depths[j], ks[j], poses[j])
            if lo <= ov <= hi:
                out.append((i, j, ov))
    return out


def read_scan(scan_dir, world_pts, d, rng):
    world_pts = world_pts[np.argsort(world_pts[:, 0], kind="stable")]
    names = sorted((int(n.split(".")[0]) for n in os.listdir(os.path.join(scan_dir, "color"))))
    kmat = read_matrix(os.path.join(scan_dir, "intrinsic", "intrinsic_color.txt"))
    k = np.array([kmat[0, 0], kmat[1, 1], kmat[0, 2], kmat[1, 2]])
    imgs, depths, poses, chunks = [], [], [], []
    for i in names:
        bgr = cv2.imread(os.path.join(scan_dir, "color", f"{i}.png"), cv2.IMREAD_COLOR)
        dep = cv2.imread(os.path.join(scan_dir, "depth", f"{i}.png"), cv2.IMREAD_UNCHANGED)
        if bgr is None or dep is None or dep.dtype != np.uint16:
            raise ValueError(f"{scan_dir}: cannot read frame {i}")
        pose = read_matrix(os.path.join(scan_dir, "pose", f"{i}.txt"))
        imgs.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        depths.append(dep)
        poses.append(pose)
        chunks.append(frame_chunk(world_pts, dep / 1000.0, k, pose, d["points"], rng))
    return imgs, depths, [k] * len(names), poses, chunks


def make_cache(cfg, cache_dir, progress=True):
    """Builds (or reuses) the pretraining cache; returns its directory."""
    return keyed_cache(cache_dir, cache_key(cfg), lambda d: _build(cfg, d, progress))


def _build(cfg, cache_dir, progress):
    from tqdm import tqdm
    d = cfg["pretrain_data"]
    synth = synth_binary()
    rng = np.random.default_rng(cfg["seed"])
    arrays = {n: [] for n in ("images", "depth", "k", "pose", "points")}
    pairs, overlaps, frames = [], [], []
    work = os.path.join(cache_dir, "raw")
    specs = shard_specs(cfg)
    for spec in tqdm(specs, desc="pretrain shards", disable=not progress):
        raw = os.path.join(work, f"{spec['shard']:03d}")
        shutil.rmtree(raw, ignore_errors=True)
        subprocess.run([synth, "--out", raw, "--threads", str(d.get("threads", 2))] + spec["args"],
                       check=True)
        root = os.path.join(raw, "scannet")
        for scan in sorted(os.listdir(root)):
            sd = os.path.join(root, scan)
            ply = os.path.join(sd, f"{scan}_points.ply")
            if not os.path.isfile(ply):
                continue
            imgs, deps, ks, poses, chunks = read_scan(sd, read_ply_xyz(ply), d, rng)
            base = len(frames)
            dm = [x / 1000.0 for x in deps]
            for i, j, ov in view_pairs(dm, ks, poses, d["pair_window"], *d["pair_overlap"]):
                pairs.append((base + i, base + j))
                overlaps.append(ov)
            for name, vals in (("images", imgs), ("depth", deps), ("k", ks), ("pose", poses),
                               ("points", chunks)):
                arrays[name] += vals
            frames += [{"building": f"{spec['shard']:03d}-{scan}"}] * len(imgs)
        shutil.rmtree(raw, ignore_errors=True)
    dtypes = {"images": np.uint8, "depth": np.uint16, "k": np.float64, "pose": np.float64,
              "points": np.float32}
    for name, vals in arrays.items():
        save_array(cache_dir, name, np.stack(vals).astype(dtypes[name]))
    save_array(cache_dir, "pairs", np.asarray(pairs, np.int64).reshape(-1, 2))
    save_array(cache_dir, "pair_overlap", np.asarray(overlaps, np.float32))
    with open(os.path.join(cache_dir, "meta.json"), "w") as f:
        json.dump({"frames": frames, "shards": specs}, f)
    shutil.rmtree(work, ignore_errors=True)
    print(f"pretrain data: {len(frames)} frames, {len(pairs)} view pairs", file=sys.stderr)


class PretrainSet:
    """The cache, memory-mapped."""

    def __init__(self, cache_dir):
        load = lambda n, mm=None: np.load(os.path.join(cache_dir, n + ".npy"), mmap_mode=mm)
        self.images = load("images", "r")
        self.depth = load("depth", "r")
        self.k, self.pose, self.points = load("k"), load("pose"), load("points", "r")
        self.pairs, self.overlap = load("pairs"), load("pair_overlap")
        n = len(self.images)
        if not (len(self.depth) == len(self.k) == len(self.pose) == len(self.points) == n):
            raise ValueError(f"{cache_dir}: arrays disagree in length")
        if len(self.pairs) == 0:
            raise ValueError(f"{cache_dir}: no view pairs (GCVI needs overlapping views)")

    def depth_m(self, i):
        return self.depth[i].astype(np.float64) / 1000.0
