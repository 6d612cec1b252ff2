"""The mono network's training loop: plain PyTorch, resumable, logged as JSON lines.

run_dir layout:
  config.json        the run's config (copied at start; a resumed run must match it)
  metrics.jsonl      one JSON object per logged step ("train") or validation ("val")
  last.pt            checkpoint: model, optimiser, iteration, RNG state, best score
  best.pt            the checkpoint with the lowest validation median column error
  result.json        the final summary (written when the run finishes)
"""
import hashlib
import json
import math
import os
import time

import numpy as np
import torch

from . import gravity
from .atomic import save_torch, write_json
from .data import REPO, FrameSet
from .union import FrameUnion
from .model import D_MAX, D_MIN, MonoNet, depth_loss
from .onnx_import import freeze_batchnorm, mono_state_from_onnx

RGB_MEAN = [0.5, 0.5, 0.5]
RGB_STD = [0.25, 0.25, 0.25]


def set_threads(n):
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    torch.set_num_threads(n)


def build_model(cfg):
    m = cfg["model"]
    return MonoNet(m["input"][0], m["input"][1], m["trunk"], m.get("head_channels", 128))


class Batcher:
    """Turns cached frames into network inputs, with augmentation for training."""

    def __init__(self, frames: FrameSet, cfg, augment: bool):
        self.f = frames
        self.h, self.w = cfg["model"]["input"]
        self.aug = cfg.get("augment", {}) if augment else {}
        self._coords = {}

    def coords(self, cam):
        key = tuple(float(c) for c in cam)
        if key not in self._coords:
            fx, fy, cx, cy, w, h = key
            self._coords[key] = gravity.ray_channels(fx, fy, cx, cy, w, h, self.w, self.h)
        return self._coords[key]

    def make(self, idx, rng):
        n = len(idx)
        img = self.f.images[idx].astype(np.float32) / 255.0           # (n, H, W, 3)
        mask = self.f.masks[idx].astype(np.float32) / 255.0           # (n, H, W)
        depth = self.f.depth40[idx].copy()
        coords = np.stack([self.coords(self.f.cams[i]) for i in idx])  # (n, 2, H, W)
        a = self.aug
        if a:
            img = colour_jitter(img, a, rng)
            flip = rng.random(n) < a.get("flip", 0)
            if flip.any():
                img[flip] = img[flip][:, :, ::-1]
                mask[flip] = mask[flip][:, :, ::-1]
                depth[flip] = depth[flip][:, ::-1]
                cf = coords[flip][:, :, :, ::-1].copy()
                cf[:, 0] = -cf[:, 0]
                coords[flip] = cf
        x = normalise(img, mask)
        image = np.concatenate([x, coords], axis=1)
        return (torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32)),
                torch.from_numpy(np.ascontiguousarray(mask[:, None], dtype=np.float32)),
                torch.from_numpy(np.clip(depth, D_MIN, D_MAX).astype(np.float32)),
                torch.from_numpy(depth.astype(np.float32)))


def colour_jitter(img, a, rng):
    """Per-image brightness, contrast, saturation, tint and pixel noise (config 'augment'
    keys) on (n, H, W, 3) floats in [0, 1]; returns the jittered copy, clipped."""
    n = len(img)
    b = rng.uniform(1 - a.get("brightness", 0), 1 + a.get("brightness", 0), (n, 1, 1, 1))
    c = rng.uniform(1 - a.get("contrast", 0), 1 + a.get("contrast", 0), (n, 1, 1, 1))
    s = rng.uniform(1 - a.get("saturation", 0), 1 + a.get("saturation", 0), (n, 1, 1, 1))
    tint = rng.uniform(1 - a.get("tint", 0), 1 + a.get("tint", 0), (n, 1, 1, 3))
    grey = img.mean(axis=3, keepdims=True)
    img = grey + (img - grey) * s
    mean = img.mean(axis=(1, 2, 3), keepdims=True)
    img = (img - mean) * c + mean
    img = img * b * tint
    if a.get("noise", 0) > 0:
        img = img + rng.normal(0, a["noise"], img.shape).astype(np.float32)
    return np.clip(img, 0, 1)


def normalise(img, mask):
    """(n, H, W, 3) in [0, 1] + (n, H, W) mask -> (n, 3, H, W): (x - mean) / std, times the mask."""
    x = (img - np.array(RGB_MEAN, np.float32)) / np.array(RGB_STD, np.float32)
    return x.transpose(0, 3, 1, 2) * mask[:, None]


def bin_nll(prob, target, depths):
    """-log of the probability mass around the label (linear split between its two
    neighbouring hypotheses), averaged over columns: makes the distribution, not only
    its mean, meaningful (ray uncertainties come from its spread)."""
    p = prob[:, :, 0, :].clamp_min(1e-8)                               # (B, D, 40)
    t = target.clamp(depths[0], depths[-1])
    hi = torch.searchsorted(depths, t.contiguous()).clamp(1, len(depths) - 1)
    lo = hi - 1
    w_hi = (t - depths[lo]) / (depths[hi] - depths[lo])
    p_lo = p.gather(1, lo.unsqueeze(1)).squeeze(1)
    p_hi = p.gather(1, hi.unsqueeze(1)).squeeze(1)
    return -((1 - w_hi) * torch.log(p_lo) + w_hi * torch.log(p_hi)).mean()


def lr_at(it, cfg):
    t = cfg["train"]
    base, warm, total = t["lr"], t["warmup"], t["iterations"]
    if it < warm:
        return base * (it + 1) / warm
    frac = (it - warm) / max(1, total - warm)
    return base * (t.get("final_lr_fraction", 0.05) + (1 - t.get("final_lr_fraction", 0.05)) *
                   0.5 * (1 + math.cos(math.pi * min(1.0, frac))))


@torch.no_grad()
def evaluate(net, batcher, indices, batch=32):
    """Validation: L1 of the expected depth, median abs error and median relative
    error over all columns (labels clipped to the hypotheses' range). Each module's
    train/eval mode is restored afterwards (a schedule with frozen BatchNorms keeps them)."""
    modes = [(m, m.training) for m in net.modules()]
    net.eval()
    errs, rels = [], []
    for s in range(0, len(indices), batch):
        idx = indices[s:s + batch]
        image, mask, target, _ = batcher.make(idx, None)
        d, _ = net.expectation(net(image, mask))
        e = (d - target).abs()
        errs.append(e.numpy().ravel())
        rels.append((e / target).numpy().ravel())
    for m, mode in modes:
        m.train(mode)
    e = np.concatenate(errs)
    r = np.concatenate(rels)
    return {"val_l1": float(e.mean()), "val_median_abs_m": float(np.median(e)),
            "val_median_rel": float(np.median(r)), "val_frames": len(indices)}


def evaluate_state(net, state, batcher, indices):
    """evaluate() with 'state' loaded into 'net', which is left as it was."""
    if state is None:
        return evaluate(net, batcher, indices)
    own = {k: v.clone() for k, v in net.state_dict().items()}
    net.load_state_dict(state)
    try:
        return evaluate(net, batcher, indices)
    finally:
        net.load_state_dict(own)


def file_provenance(path):
    """{"path": repository-relative path, "sha256": the file's hash}."""
    with open(path, "rb") as f:
        return {"path": os.path.relpath(path, REPO), "sha256": hashlib.sha256(f.read()).hexdigest()}


def init_run_dir(run_dir, cfg):
    """Creates run_dir with its config.json, or checks that a resumed run has the same config."""
    os.makedirs(run_dir, exist_ok=True)
    cfg_path = os.path.join(run_dir, "config.json")
    if os.path.exists(cfg_path):
        with open(cfg_path) as f:
            if json.load(f) != cfg:
                raise ValueError(f"{run_dir} holds a run with another config; use a new run dir")
    else:
        write_json(cfg_path, cfg)


def save_checkpoint(path, net, opt, step, rng, elapsed_s, **extra):
    """The resumable state: model, optimiser, iteration, both RNGs, wall time, extras."""
    save_torch(dict({"model": net.state_dict(), "opt": opt.state_dict(), "iteration": step,
                "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                "elapsed_s": elapsed_s}, **extra), path)


def resume_checkpoint(path, net, opt, rng):
    """Restores what save_checkpoint wrote (model, optimiser, RNGs) if 'path' exists;
    returns the checkpoint dict, or None for a fresh run."""
    if not os.path.exists(path):
        return None
    ck = torch.load(path, map_location="cpu")
    net.load_state_dict(ck["model"])
    opt.load_state_dict(ck["opt"])
    rng.bit_generator.state = ck["rng"]
    torch.set_rng_state(ck["torch_rng"])
    return ck


class WeightAverage:
    """An exponential moving average of a network's parameters and buffers (BatchNorm
    statistics included), updated after every optimiser step: late in a schedule the
    weights still wander between evaluations (validation error swings by 15 % from one
    evaluation to the next at the end of floc-mono-3d-16k's), and their average sits
    nearer the middle of where they wander. Integer buffers are copied."""

    def __init__(self, net, decay):
        self.decay = decay
        self.state = {k: v.detach().clone() for k, v in net.state_dict().items()}

    @torch.no_grad()
    def update(self, net):
        for k, v in net.state_dict().items():
            if v.is_floating_point():
                self.state[k].mul_(self.decay).add_(v.detach(), alpha=1 - self.decay)
            else:
                self.state[k].copy_(v)


def train(cfg, cache_dir, run_dir, progress=True, max_iterations=None, init_trunk=None,
          init_model=None, extra_train_dirs=(), val_dir=None, init_onnx=None):
    """Trains (or resumes) one run. Returns the result dict (also written to result.json).
    init_trunk starts the trunk from a pretraining run's weights; init_model the whole
    network from an earlier run's checkpoint (a second, shorter schedule on top of it);
    init_onnx the whole network from a shipped model's graph (models/<name>/mono.onnx, via
    floc_train.onnx_import: its BatchNorms are folded, so the config needs train.freeze_bn).
    train.freeze_bn keeps every BatchNorm's running statistics fixed (eval mode) while
    training.
    Config train.ema_decay > 0 keeps a WeightAverage; each evaluation then scores both
    the weights and their average, and best.pt keeps whichever scored lower.
    extra_train_dirs: more caches (floc_train.union) whose training splits join this one's.
    val_dir: a cache whose validation split selects the checkpoints instead of this one's
    (a config's "selection_data", e.g. the wide held-out set of training/configs/val-wide.json)."""
    from tqdm import tqdm
    t = cfg["train"]
    set_threads(t.get("threads", 2))
    init_run_dir(run_dir, cfg)

    # "seed" keys the data (floc_train.data); "train_seed", when given, the training RNG
    # and the low-label subset, so runs that differ only in it share one data cache.
    seed = cfg.get("train_seed", cfg["seed"])
    torch.manual_seed(seed)
    train_set = FrameSet(os.path.join(cache_dir, "train"))
    if extra_train_dirs:
        train_set = FrameUnion([train_set] + [FrameSet(os.path.join(d, "train"))
                                              for d in extra_train_dirs])
    val_set = FrameSet(os.path.join(val_dir or cache_dir, "val"))
    frame_shape = tuple(np.shape(train_set.images[0]))
    if tuple(val_set.images.shape[1:]) != frame_shape:
        raise ValueError(f"validation frames {tuple(val_set.images.shape[1:])} differ from the "
                         f"training frames {frame_shape} (another model input?)")
    if t.get("train_fraction", 1.0) < 1.0:
        # Low-label regime: a fixed subset of the training BUILDINGS.
        scenes = sorted({fr["scene"] for fr in train_set.meta["frames"]})
        keep_n = max(1, int(round(len(scenes) * t["train_fraction"])))
        keep = set(np.random.default_rng(seed).permutation(scenes)[:keep_n].tolist())
        train_idx = np.array([i for i, fr in enumerate(train_set.meta["frames"]) if fr["scene"] in keep])
    else:
        train_idx = np.arange(len(train_set))
    rng_val = np.random.default_rng(12345)
    val_idx = np.sort(rng_val.permutation(len(val_set))[:t.get("val_frames", 1000)])
    tb, vb = Batcher(train_set, cfg, augment=True), Batcher(val_set, cfg, augment=False)

    net = build_model(cfg)
    if init_trunk is not None:
        net.trunk.load_state_dict(torch.load(init_trunk, map_location="cpu"), strict=True)
    if init_model is not None:
        net.load_state_dict(torch.load(init_model, map_location="cpu")["model"], strict=True)
    if init_onnx is not None:
        if not t.get("freeze_bn", False):
            raise ValueError("init_onnx: the graph's BatchNorms are folded into its convolutions; "
                             "set train.freeze_bn (batch statistics would change the function)")
        net.load_state_dict(mono_state_from_onnx(init_onnx, net), strict=True)
    opt = torch.optim.AdamW(net.parameters(), lr=t["lr"], weight_decay=t.get("weight_decay", 1e-4))
    start_it, best, rng = 0, None, np.random.default_rng(seed)
    last = os.path.join(run_dir, "last.pt")
    elapsed_before = 0.0
    ck = resume_checkpoint(last, net, opt, rng)
    ema = WeightAverage(net, t["ema_decay"]) if t.get("ema_decay", 0) > 0 else None
    if ck is not None:
        start_it, best = ck["iteration"], ck["best"]
        elapsed_before = ck.get("elapsed_s", 0.0)
        if ema is not None:
            ema.state = ck["ema"]
    total = t["iterations"] if max_iterations is None else min(t["iterations"], max_iterations)
    log = open(os.path.join(run_dir, "metrics.jsonl"), "a")
    t0 = time.time()
    net.train()
    if t.get("freeze_bn", False):
        freeze_batchnorm(net)
    bar = tqdm(range(start_it, total), initial=start_it, total=total, disable=not progress,
               desc=os.path.basename(run_dir.rstrip("/")))
    run_loss = None
    it = start_it
    for it in bar:
        for g in opt.param_groups:
            g["lr"] = lr_at(it, cfg)
        idx = np.sort(rng.choice(train_idx, t["batch"], replace=False))
        image, mask, target, _ = tb.make(idx, rng)
        prob = net(image, mask)
        d, _ = net.expectation(prob)
        loss, l1 = depth_loss(d, target, t.get("shape_weight", 20.0))
        if t.get("nll_weight", 0) > 0:
            loss = loss + t["nll_weight"] * bin_nll(prob, target, net.depths)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if t.get("clip_grad", 0) > 0:
            torch.nn.utils.clip_grad_norm_(net.parameters(), t["clip_grad"])
        opt.step()
        if ema is not None:
            ema.update(net)
        run_loss = loss.item() if run_loss is None else 0.98 * run_loss + 0.02 * loss.item()
        bar.set_postfix(loss=f"{run_loss:.3f}", l1=f"{l1.item():.2f}")
        step = it + 1
        elapsed = elapsed_before + time.time() - t0
        if step % t.get("log_every", 25) == 0:
            log.write(json.dumps({"kind": "train", "iteration": step, "loss": loss.item(),
                                  "l1": l1.item(), "lr": opt.param_groups[0]["lr"],
                                  "elapsed_s": round(elapsed, 1)}) + "\n")
            log.flush()
        is_eval = step % t.get("eval_every", 500) == 0 or step == total
        if is_eval:
            candidates = [("weights", None)]
            if ema is not None:
                candidates.append(("average", ema.state))
            for kind, state in candidates:
                v = evaluate_state(net, state, vb, val_idx)
                v.update({"kind": "val", "iteration": step, "elapsed_s": round(elapsed, 1)})
                if ema is not None:
                    v["weights"] = kind
                log.write(json.dumps(v) + "\n")
                log.flush()
                if best is None or v["val_median_abs_m"] < best["val_median_abs_m"]:
                    best = v
                    save_torch({"model": net.state_dict() if state is None else state,
                                "iteration": step, "val": v, "config": cfg},
                               os.path.join(run_dir, "best.pt"))
        if is_eval or step % t.get("ckpt_every", 250) == 0:
            extra = {"ema": ema.state} if ema is not None else {}
            save_checkpoint(last, net, opt, step, rng, elapsed, best=best, **extra)
    log.close()
    result = {"name": cfg["name"], "iterations_done": it + 1 if total > start_it else start_it,
              "iterations_planned": t["iterations"], "best": best,
              "train_frames": int(len(train_idx)), "val_frames_total": int(len(val_set)),
              "elapsed_s": round(elapsed_before + time.time() - t0, 1)}
    if val_dir is not None:
        result["val_cache"] = os.path.basename(os.path.normpath(val_dir))
    if extra_train_dirs:
        result["train_caches"] = [os.path.basename(os.path.normpath(d))
                                  for d in (cache_dir, *extra_train_dirs)]
    # Provenance: which pretrained trunk or earlier checkpoint the run started from.
    for key, path in (("init_model", init_model), ("init_trunk", init_trunk),
                      ("init_onnx", init_onnx)):
        if path is not None:
            result[key] = file_provenance(path)
    if result["iterations_done"] >= t["iterations"]:
        write_json(os.path.join(run_dir, "result.json"), result)
    return result
