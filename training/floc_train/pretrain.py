"""The 3D-prior pretraining loop (GCVI + VSAG), plain PyTorch, resumable.

One step takes B view pairs (2B frames): the UNet runs on the 2B images,
PointNet++ on their 2B surface chunks; GCVI pools up to S pixel
correspondences per pair, VSAG up to S pixel-point correspondences per frame,
and each loss is PointInfoNCE over everything the batch pooled. Either weight
may be 0 (the ablation's GCVI-only and VSAG-only encoders); that branch is then
not computed at all.

run_dir layout: config.json, metrics.jsonl, last.pt (resume), trunk.pt (the
encoder's state_dict, for train_mono.py --init-trunk), result.json.
Held-out buildings (a fixed fraction, by building) give the validation losses
and the diagnostic the issue asks for: top-1 retrieval of the true match among
a pair's sampled correspondences (GCVI) or a frame's visible points (VSAG).
"""
import json
import os
import time

import numpy as np
import torch

from . import geometry, gravity
from .atomic import save_torch, write_json
from .pretrain_data import PretrainSet
from .pretrain_model import PretrainNet, point_info_nce, sample_features
from .train import (colour_jitter, init_run_dir, normalise, resume_checkpoint,
                    save_checkpoint, set_threads)


def split_pairs(data: PretrainSet, meta, fraction, seed):
    """(train pair indices, val pair indices), split by building."""
    buildings = [f["building"] for f in meta["frames"]]
    names = sorted(set(buildings))
    n_val = max(1, int(round(len(names) * fraction))) if fraction > 0 else 0
    val = set(np.random.default_rng(seed).permutation(names)[:n_val].tolist())
    is_val = np.array([buildings[i] in val for i in data.pairs[:, 0]])
    return np.nonzero(~is_val)[0], np.nonzero(is_val)[0]


class PairBatcher:
    """View pairs -> network inputs and correspondences."""

    def __init__(self, data: PretrainSet, cfg, augment):
        self.d = data
        self.h, self.w = cfg["pretrain_data"]["input"]
        self.aug = cfg.get("augment", {}) if augment else {}
        self.samples = cfg["pretrain"]["samples"]
        self.points = cfg["pretrain"].get("points_per_chunk", 1024)
        self._coords = {}

    def coords(self, k):
        key = tuple(float(v) for v in k)
        if key not in self._coords:
            fx, fy, cx, cy = key
            # ray_channels takes floc's corner-origin principal point.
            self._coords[key] = gravity.ray_channels(fx, fy, cx + 0.5, cy + 0.5, self.w, self.h,
                                                     self.w, self.h)
        return self._coords[key]

    def make(self, pair_idx, rng, gcvi=True, vsag=True):
        frames = self.d.pairs[pair_idx].reshape(-1)            # i0 j0 i1 j1 ...
        img = self.d.images[frames].astype(np.float32) / 255.0
        if self.aug:
            img = colour_jitter(img, self.aug, rng)
        mask = np.ones(img.shape[:3], np.float32)
        coords = np.stack([self.coords(self.d.k[f]) for f in frames])
        x = np.concatenate([normalise(img, mask), coords], axis=1)
        batch = {"image": torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32))}
        depth = {f: self.d.depth_m(f) for f in set(frames.tolist())}
        if gcvi:
            batch["gcvi"] = []
            for p in range(len(pair_idx)):
                i, j = frames[2 * p], frames[2 * p + 1]
                uv_i, uv_j = geometry.pixel_correspondences(
                    depth[i], self.d.k[i], self.d.pose[i], depth[j], self.d.k[j], self.d.pose[j],
                    stride=2)
                pick = _pick(len(uv_i), self.samples, rng)
                batch["gcvi"].append((torch.from_numpy(uv_i[pick]).float(),
                                      torch.from_numpy(uv_j[pick]).float()))
        if vsag:
            # A random subset of each cached chunk per step (the first points when
            # rng is None, for validation): the network's cost is in the points.
            total = self.d.points.shape[1]
            keep = min(self.points, total)
            pts = []
            for f in frames:
                sub = (np.sort(rng.choice(total, keep, replace=False)) if rng is not None
                       else np.arange(keep))
                pts.append(np.asarray(self.d.points[f])[sub])
            batch["points"] = torch.from_numpy(np.ascontiguousarray(np.stack(pts), dtype=np.float32))
            batch["vsag"] = []
            for n, f in enumerate(frames):
                idx, uv = geometry.point_pixel_correspondences(pts[n], depth[f], self.d.k[f])
                pick = _pick(len(idx), self.samples, rng)
                batch["vsag"].append((torch.from_numpy(idx[pick]),
                                      torch.from_numpy(uv[pick]).float()))
        return batch


def _pick(n, k, rng):
    if rng is None:
        return np.arange(min(n, k))
    return np.sort(rng.choice(n, min(n, k), replace=False)) if n else np.zeros(0, np.int64)


def losses(net, batch, hw, tau, gcvi=True, vsag=True):
    """{'gcvi': loss, 'vsag': loss, 'gcvi_top1': ..., 'vsag_top1': ...} for one batch."""
    feats = net.unet(batch["image"])
    out = {}
    if gcvi:
        fa, fb = [], []
        for p, (uv_i, uv_j) in enumerate(batch["gcvi"]):
            fa.append(sample_features(feats[2 * p], uv_i, hw))
            fb.append(sample_features(feats[2 * p + 1], uv_j, hw))
        a, b = torch.cat(fa), torch.cat(fb)
        if len(a) >= 2:
            out["gcvi"] = point_info_nce(a, b, tau)
            out["gcvi_top1"] = _top1(fa, fb)
    if vsag:
        pf = net.points(batch["points"])                          # (2B, Dp, P)
        pa, pb = [], []
        for n, (idx, uv) in enumerate(batch["vsag"]):
            x = net.pix_proj(sample_features(feats[n], uv, hw))
            y = net.pt_proj(pf[n][:, idx].t())
            pa.append(x)
            pb.append(y)
        a, b = torch.cat(pa), torch.cat(pb)
        if len(a) >= 2:
            out["vsag"] = point_info_nce(a, b, tau)
            out["vsag_top1"] = _top1(pa, pb)
    return out


@torch.no_grad()
def _top1(fa, fb):
    """Fraction of rows whose nearest (cosine) candidate within its own group is its match."""
    hit = tot = 0
    for a, b in zip(fa, fb):
        if len(a) < 2:
            continue
        s = torch.nn.functional.normalize(a, dim=1) @ torch.nn.functional.normalize(b, dim=1).t()
        hit += int((s.argmax(1) == torch.arange(len(a))).sum())
        tot += len(a)
    return hit / tot if tot else float("nan")


def lr_at(it, p):
    """Warm-up, then the paper's step decay (x gamma every decay_every steps)."""
    if it < p.get("warmup", 0):
        return p["lr"] * (it + 1) / p["warmup"]
    return p["lr"] * p.get("gamma", 1.0) ** (it // max(1, p.get("decay_every", 1000)))


@torch.no_grad()
def evaluate(net, batcher, val_pairs, hw, tau, gcvi, vsag, max_pairs=64, batch_pairs=4):
    net.eval()
    acc = {}
    for s in range(0, min(len(val_pairs), max_pairs), batch_pairs):
        b = batcher.make(val_pairs[s:s + batch_pairs], None, gcvi, vsag)
        for k, v in losses(net, b, hw, tau, gcvi, vsag).items():
            acc.setdefault(k, []).append(float(v))
    net.train()
    return {"val_" + k: float(np.nanmean(v)) for k, v in acc.items()}


def pretrain(cfg, cache_dir, run_dir, progress=True, max_iterations=None):
    """Runs (or resumes) one pretraining run; returns the result dict."""
    from tqdm import tqdm
    p = cfg["pretrain"]
    set_threads(p.get("threads", 2))
    init_run_dir(run_dir, cfg)
    gcvi, vsag = p["gcvi_weight"] > 0, p["vsag_weight"] > 0
    if not (gcvi or vsag):
        raise ValueError("pretrain: gcvi_weight and vsag_weight are both 0")
    torch.manual_seed(cfg["seed"])
    data = PretrainSet(cache_dir)
    with open(os.path.join(cache_dir, "meta.json")) as f:
        meta = json.load(f)
    train_pairs, val_pairs = split_pairs(data, meta, p.get("val_buildings_fraction", 0.05),
                                         cfg["seed"])
    if len(train_pairs) == 0:
        raise ValueError("pretrain: no training view pairs")
    hw = tuple(cfg["pretrain_data"]["input"])
    m = cfg["model"]
    net = PretrainNet(m["trunk"], m.get("feat_dim", 64))
    opt = torch.optim.Adam(net.parameters(), lr=p["lr"])
    tb, vb = PairBatcher(data, cfg, True), PairBatcher(data, cfg, False)
    start, rng, elapsed_before = 0, np.random.default_rng(cfg["seed"]), 0.0
    last = os.path.join(run_dir, "last.pt")
    ck = resume_checkpoint(last, net, opt, rng)
    if ck is not None:
        start, elapsed_before = ck["iteration"], ck.get("elapsed_s", 0.0)
    total = p["iterations"] if max_iterations is None else min(p["iterations"], max_iterations)
    log = open(os.path.join(run_dir, "metrics.jsonl"), "a")
    t0 = time.time()
    net.train()
    bar = tqdm(range(start, total), initial=start, total=total, disable=not progress,
               desc=os.path.basename(run_dir.rstrip("/")))
    last_val = None
    for it in bar:
        for g in opt.param_groups:
            g["lr"] = lr_at(it, p)
        pick = rng.choice(train_pairs, p["batch_pairs"], replace=False)
        out = losses(net, tb.make(pick, rng, gcvi, vsag), hw, p.get("tau", 0.07), gcvi, vsag)
        loss = sum(p[k + "_weight"] * out[k] for k in ("gcvi", "vsag") if k in out)
        if not torch.is_tensor(loss):
            continue  # no correspondences at all in this batch (rare): skip the step
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if p.get("clip_grad", 0) > 0:
            torch.nn.utils.clip_grad_norm_(net.parameters(), p["clip_grad"])
        opt.step()
        step = it + 1
        elapsed = elapsed_before + time.time() - t0
        bar.set_postfix(loss=f"{loss.item():.3f}")
        if step % p.get("log_every", 10) == 0:
            rec = {"kind": "train", "iteration": step, "loss": loss.item(),
                   "lr": opt.param_groups[0]["lr"], "elapsed_s": round(elapsed, 1)}
            rec.update({k: float(v) for k, v in out.items()})
            log.write(json.dumps(rec) + "\n")
            log.flush()
        is_eval = step % p.get("eval_every", 250) == 0 or step == total
        if is_eval and len(val_pairs):
            last_val = evaluate(net, vb, val_pairs, hw, p.get("tau", 0.07), gcvi, vsag)
            last_val.update({"kind": "val", "iteration": step, "elapsed_s": round(elapsed, 1)})
            log.write(json.dumps(last_val) + "\n")
            log.flush()
        if is_eval or step % p.get("ckpt_every", 100) == 0:
            save_checkpoint(last, net, opt, step, rng, elapsed)
    log.close()
    done = max(start, total)
    save_torch(net.trunk.state_dict(), os.path.join(run_dir, "trunk.pt"))
    result = {"name": cfg["name"], "iterations_done": done, "iterations_planned": p["iterations"],
              "gcvi_weight": p["gcvi_weight"], "vsag_weight": p["vsag_weight"],
              "frames": int(len(data.images)), "train_pairs": int(len(train_pairs)),
              "val_pairs": int(len(val_pairs)), "val": last_val,
              "elapsed_s": round(elapsed_before + time.time() - t0, 1)}
    if done >= p["iterations"]:
        write_json(os.path.join(run_dir, "result.json"), result)
    return result
