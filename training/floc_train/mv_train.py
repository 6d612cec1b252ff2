"""Training loops of the multi-frame model: the multi-view network, then the selection net.

Two stages, each a resumable run dir as the mono loop's (floc_train.train):
  * "multiview": MultiViewNet on 4-frame chunks; the trunk starts from the mono
    model's trunk (or a 3D-prior pretrained trunk), loss = the mono loss over 160
    columns of the reference frame.
  * "selection": SelectionNet on the frozen mono and multi-view networks; loss =
    the same loss on the fused expected depth.
Relative poses come from the VIO-drifted odometry (what the server gets), plus
optional extra noise (config "augment.pose_noise": [metres, radians] sigma).
"""
import json
import os
import time

import numpy as np
import torch

from .atomic import save_torch, write_json
from .model import D_MAX, D_MIN
from .multiview import (MultiViewNet, SelectionNet, fuse, mv_loss, resize_columns,
                        selection_features, trunk_prefix_mismatch)
from .mv_data import ChunkSet, relative_poses
from .train import (Batcher, build_model, colour_jitter, init_run_dir, lr_at, normalise,
                    resume_checkpoint, save_checkpoint, set_threads)


def build_multiview(cfg):
    m = cfg["model"]
    return MultiViewNet(m["input"][0], m["input"][1], m.get("channels", 32), m.get("cost_width", 16))


def load_trunk_prefix(trunk, state):
    """Loads a (possibly deeper) trunk's weights into 'trunk': every parameter and buffer
    of 'trunk' must be in 'state' with the same shape; only the deeper stages ('layer3.*',
    which a layer2 trunk lacks) may be left over. Raises on anything else."""
    own = trunk.state_dict()
    missing = [k for k in own if k not in state]
    extra = [k for k in state if k not in own and not k.startswith("layer3.")]
    bad = [k for k in own if k in state and state[k].shape != own[k].shape]
    if missing or extra or bad:
        raise ValueError(f"trunk weights do not match: missing {missing[:5]}, unexpected "
                         f"{extra[:5]}, wrong shape {bad[:5]}")
    trunk.load_state_dict({k: state[k] for k in own}, strict=True)


def trunk_state_from(path):
    """A trunk state dict from a trunk.pt (pretraining) or a mono run checkpoint."""
    ck = torch.load(path, map_location="cpu")
    if "model" in ck:
        return {k[len("trunk."):]: v for k, v in ck["model"].items() if k.startswith("trunk.")}
    return ck


class ChunkBatcher(Batcher):
    """Cached chunks -> network inputs, with augmentation for training (the ray-channel
    cache and augmentation settings are the mono Batcher's)."""

    def __init__(self, chunks: ChunkSet, cfg, augment: bool):
        super().__init__(chunks, cfg, augment)
        self.c = chunks

    def make(self, idx, rng):
        n = len(idx)
        img = self.c.images[idx].astype(np.float32) / 255.0           # (n, 4, H, W, 3)
        mask = self.c.masks[idx].astype(np.float32) / 255.0           # (n, 4, H, W)
        d160 = self.c.depth160[idx].copy()
        cams = self.c.cams[idx].copy()
        rel = relative_poses(self.c.odometry[idx])                    # (n, 3, 3)
        a = self.aug
        if a:
            img = colour_jitter(img.reshape(n * 4, self.h, self.w, 3), a, rng).reshape(img.shape)
            if a.get("pose_noise"):
                sxy, syaw = a["pose_noise"]
                rel[..., :2] += rng.normal(0, sxy, rel[..., :2].shape)
                rel[..., 2] += rng.normal(0, syaw, rel[..., 2].shape)
            flip = rng.random(n) < a.get("flip", 0)
            if flip.any():
                # A mirrored world: images and labels left-right, cx -> width - cx,
                # poses y -> -y, yaw -> -yaw.
                img[flip] = img[flip][:, :, :, ::-1]
                mask[flip] = mask[flip][:, :, :, ::-1]
                d160[flip] = d160[flip][:, ::-1]
                cams[flip, 2] = cams[flip, 4] - cams[flip, 2]
                rel[flip, :, 1:] = -rel[flip, :, 1:]
        x = normalise(img.reshape(n * 4, self.h, self.w, 3), mask.reshape(n * 4, self.h, self.w))
        coords = np.stack([self.coords(c) for c in cams])                # (n, 2, H, W)
        coords = np.repeat(coords[:, None], 4, axis=1).reshape(n * 4, 2, self.h, self.w)
        image = np.concatenate([x, coords], axis=1).reshape(n, 4, 5, self.h, self.w)
        t = lambda v: torch.from_numpy(np.ascontiguousarray(v, dtype=np.float32))
        return {"image": t(image), "mask": t(mask[:, :, None]), "cams": t(cams),
                "rel": t(rel), "target": t(np.clip(d160, D_MIN, D_MAX)),
                "positions": t(self.c.poses[idx][..., :2])}


def split_indices(cfg, chunks: ChunkSet, seed):
    t = cfg["train"]
    idx = np.arange(len(chunks))
    rng_val = np.random.default_rng(12345)
    return idx, np.sort(rng_val.permutation(len(chunks))[:t.get("val_chunks", 500)])


@torch.no_grad()
def evaluate(fn, batcher, indices, batch=16):
    """Median / mean abs and median relative column error of fn(batch) -> (B, 160) depths."""
    errs, rels = [], []
    for s in range(0, len(indices), batch):
        b = batcher.make(indices[s:s + batch], None)
        d = fn(b)
        e = (d - b["target"]).abs()
        errs.append(e.numpy().ravel())
        rels.append((e / b["target"]).numpy().ravel())
    e, r = np.concatenate(errs), np.concatenate(rels)
    return {"val_l1": float(e.mean()), "val_median_abs_m": float(np.median(e)),
            "val_median_rel": float(np.median(r)), "val_chunks": len(indices)}


def _loop(cfg, run_dir, net, params, step_fn, eval_fn, progress, max_iterations, extra=None):
    """The shared resumable loop: AdamW on 'params', lr_at schedule, logging, checkpoints."""
    from tqdm import tqdm
    t = cfg["train"]
    seed = cfg.get("train_seed", cfg["seed"])
    opt = torch.optim.AdamW(params, lr=t["lr"], weight_decay=t.get("weight_decay", 1e-4))
    rng = np.random.default_rng(seed)
    last = os.path.join(run_dir, "last.pt")
    start_it, best, elapsed_before = 0, None, 0.0
    ck = resume_checkpoint(last, net, opt, rng)
    if ck is not None:
        start_it, best, elapsed_before = ck["iteration"], ck["best"], ck.get("elapsed_s", 0.0)
    total = t["iterations"] if max_iterations is None else min(t["iterations"], max_iterations)
    log = open(os.path.join(run_dir, "metrics.jsonl"), "a")
    t0 = time.time()
    bar = tqdm(range(start_it, total), initial=start_it, total=total, disable=not progress,
               desc=os.path.basename(run_dir.rstrip("/")))
    it = start_it
    for it in bar:
        for g in opt.param_groups:
            g["lr"] = lr_at(it, cfg)
        loss, l1 = step_fn(rng)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if t.get("clip_grad", 0) > 0:
            torch.nn.utils.clip_grad_norm_(params, t["clip_grad"])
        opt.step()
        bar.set_postfix(loss=f"{loss.item():.3f}", l1=f"{l1.item():.2f}")
        step = it + 1
        elapsed = elapsed_before + time.time() - t0
        if step % t.get("log_every", 25) == 0:
            log.write(json.dumps({"kind": "train", "iteration": step, "loss": loss.item(),
                                  "l1": l1.item(), "lr": opt.param_groups[0]["lr"],
                                  "elapsed_s": round(elapsed, 1)}) + "\n")
            log.flush()
        is_eval = step % t.get("eval_every", 500) == 0 or step == total
        if is_eval:
            v = eval_fn()
            v.update({"kind": "val", "iteration": step, "elapsed_s": round(elapsed, 1)})
            log.write(json.dumps(v) + "\n")
            log.flush()
            if best is None or v["val_median_abs_m"] < best["val_median_abs_m"]:
                best = v
                save_torch(dict({"model": net.state_dict(), "iteration": step, "val": v,
                            "config": cfg}, **(extra or {})), os.path.join(run_dir, "best.pt"))
        if is_eval or step % t.get("ckpt_every", 250) == 0:
            save_checkpoint(last, net, opt, step, rng, elapsed, best=best)
    log.close()
    done = it + 1 if total > start_it else start_it
    result = {"name": cfg["name"], "iterations_done": done, "iterations_planned": t["iterations"],
              "best": best, "elapsed_s": round(elapsed_before + time.time() - t0, 1)}
    return result


def _finish(run_dir, cfg, result):
    if result["iterations_done"] >= cfg["train"]["iterations"]:
        write_json(os.path.join(run_dir, "result.json"), result)
    return result


def train_multiview(cfg, cache_dir, run_dir, progress=True, max_iterations=None, init_trunk=None):
    """Stage 1. init_trunk: a trunk.pt or a mono run checkpoint (best.pt)."""
    t = cfg["train"]
    set_threads(t.get("threads", 2))
    init_run_dir(run_dir, cfg)
    seed = cfg.get("train_seed", cfg["seed"])
    torch.manual_seed(seed)
    train_set = ChunkSet(os.path.join(cache_dir, "train"))
    val_set = ChunkSet(os.path.join(cache_dir, "val"))
    train_idx, _ = split_indices(cfg, train_set, seed)
    _, val_idx = split_indices(cfg, val_set, seed)
    tb, vb = ChunkBatcher(train_set, cfg, True), ChunkBatcher(val_set, cfg, False)
    net = build_multiview(cfg)
    shared = bool(cfg["model"].get("shared_trunk", False))
    if shared and init_trunk is None:
        raise ValueError("model.shared_trunk: the multi-view network shares the mono model's "
                         "trunk, so it needs init_trunk (that mono run's best.pt)")
    if init_trunk is not None:
        load_trunk_prefix(net.frame.trunk, trunk_state_from(init_trunk))
    if shared:
        net.frame.freeze_trunk()
    net.train()

    def step(rng):
        b = tb.make(np.sort(rng.choice(train_idx, t["batch"], replace=False)), rng)
        d, _ = net.expectation(net(b["image"], b["mask"], b["cams"], b["rel"]))
        return mv_loss(d, b["target"], t.get("shape_weight", 20.0))

    def ev():
        net.eval()
        r = evaluate(lambda b: net.expectation(net(b["image"], b["mask"], b["cams"], b["rel"]))[0],
                     vb, val_idx)
        net.train()
        return r

    params = [p for p in net.parameters() if p.requires_grad]
    result = _loop(cfg, run_dir, net, params, step, ev, progress, max_iterations)
    result.update({"stage": "multiview", "train_chunks": int(len(train_idx)),
                   "init_trunk": init_trunk, "shared_trunk": shared})
    return _finish(run_dir, cfg, result)


def checked_shared_trunk(mono, mv, mv_cfg):
    """The mono network whose trunk a shared-trunk multi-view network (mv_cfg's
    model.shared_trunk) uses, or None for a network with its own trunk. Raises
    ValueError when the multi-view trunk is not that mono network's: a fused model then
    cannot run one trunk for both."""
    if not mv_cfg["model"].get("shared_trunk", False):
        return None
    bad = trunk_prefix_mismatch(mono.trunk, mv.frame.trunk)
    if bad:
        raise ValueError(f"the multi-view network was trained on another mono trunk "
                         f"({len(bad)} tensors differ, first {bad[:3]})")
    return mono


def load_frozen(cfg_path_or_run, builder):
    run = cfg_path_or_run
    with open(os.path.join(run, "config.json")) as f:
        cfg = json.load(f)
    net = builder(cfg)
    net.load_state_dict(torch.load(os.path.join(run, "best.pt"), map_location="cpu")["model"])
    net.eval()
    for p in net.parameters():
        p.requires_grad_(False)
    return net


def mono_on_reference(mono, b):
    """The mono network on each chunk's reference frame, resized to 160 columns."""
    return resize_columns(mono(b["image"][:, -1], b["mask"][:, -1]))


def _bank(mono, mv, batcher, indices, batch=16):
    """The frozen networks' outputs for 'indices': what the selection net trains on
    (p_mono resized to 160 columns, p_mv, relative poses, labels)."""
    parts = {"p_mono": [], "p_mv": [], "rel": [], "target": []}
    with torch.no_grad():
        for s in range(0, len(indices), batch):
            b = batcher.make(indices[s:s + batch], None)
            p_mono = mono_on_reference(mono, b)
            parts["p_mono"].append(p_mono)
            parts["p_mv"].append(mv(b["image"], b["mask"], b["cams"], b["rel"]).reshape(p_mono.shape))
            parts["rel"].append(b["rel"])
            parts["target"].append(b["target"])
    return {k: torch.cat(v) for k, v in parts.items()}


def frozen_networks(mono_run=None, mv_run=None, from_model=None, mono_model=None):
    """The frozen mono and multi-view networks, and where they came from: the two
    training runs' best checkpoints, or an exported fused model's ONNX graphs
    (floc_train.onnx_frozen) when the runs are gone. mono_model (with from_model): an
    exported mono model whose graph replaces the fused model's mono half."""
    if from_model:
        from .onnx_frozen import check_mono_fits, load_fused_model, load_mono_model
        mono, mv, man = load_fused_model(from_model)
        shared = bool(man["multiview"].get("frame_mono_output"))
        source = {"from_model": from_model, "from_model_version": man.get("version"),
                  "shared_trunk": shared}
        if mono_model and shared:
            raise ValueError(f"{from_model} runs one trunk for both networks: its mono half "
                             "cannot be replaced by another mono model's")
        if mono_model:
            mono, mono_man = load_mono_model(mono_model)
            check_mono_fits(mono_man, man)
            source.update(mono_model=mono_model, mono_model_version=mono_man.get("version"))
        return mono, mv, source
    if mono_model:
        raise ValueError("mono_model replaces a fused model's mono half: it needs from_model")
    if not (mono_run and mv_run):
        raise ValueError("frozen networks need mono_run and mv_run, or from_model")
    mono, mv = load_frozen(mono_run, build_model), load_frozen(mv_run, build_multiview)
    with open(os.path.join(mv_run, "config.json")) as f:
        shared = checked_shared_trunk(mono, mv, json.load(f)) is not None
    return mono, mv, {"mono_run": mono_run, "mv_run": mv_run, "shared_trunk": shared}


def train_selection(cfg, cache_dir, run_dir, mono_run=None, mv_run=None, progress=True,
                    max_iterations=None, from_model=None, mono_model=None):
    """Stage 2: the selection net on frozen networks (mono_run / mv_run: run dirs, or
    from_model: a fused model directory whose graphs stand in for them; mono_model: a
    mono model directory whose graph replaces from_model's mono half).
    The frozen networks run once over a bank of training windows (config
    train.bank_windows, default 480) and the validation windows; the MLP then trains
    on those outputs (it sees no augmentation; the networks are frozen anyway)."""
    t = cfg["train"]
    set_threads(t.get("threads", 2))
    init_run_dir(run_dir, cfg)
    torch.manual_seed(cfg.get("train_seed", cfg["seed"]))
    train_set = ChunkSet(os.path.join(cache_dir, "train"))
    val_set = ChunkSet(os.path.join(cache_dir, "val"))
    train_idx, _ = split_indices(cfg, train_set, 0)
    _, val_idx = split_indices(cfg, val_set, 0)
    mono, mv, source = frozen_networks(mono_run, mv_run, from_model, mono_model)
    bank_idx = np.sort(np.random.default_rng(cfg["seed"]).permutation(train_idx)[:t.get("bank_windows", 480)])
    bank = _bank(mono, mv, ChunkBatcher(train_set, cfg, False), bank_idx)
    vbank = _bank(mono, mv, ChunkBatcher(val_set, cfg, False), val_idx)
    sel = SelectionNet()
    sel.train()

    def fused_depth(bk, rows):
        p_mono, p_mv = bk["p_mono"][rows], bk["p_mv"][rows]
        with torch.no_grad():
            m_mono, _ = mv.expectation(p_mono)
            m_mv, _ = mv.expectation(p_mv)
        w = sel(selection_features(bk["rel"][rows], m_mono, m_mv))
        return mv.expectation(fuse(w, p_mono, p_mv))[0]

    def step(rng):
        rows = torch.from_numpy(np.sort(rng.choice(len(bank_idx), t["batch"], replace=False)))
        return mv_loss(fused_depth(bank, rows), bank["target"][rows], t.get("shape_weight", 20.0))

    def ev():
        sel.eval()
        with torch.no_grad():
            rows = torch.arange(len(val_idx))
            e = (fused_depth(vbank, rows) - vbank["target"]).abs()
            r = (e / vbank["target"]).numpy().ravel()
            e = e.numpy().ravel()
        sel.train()
        return {"val_l1": float(e.mean()), "val_median_abs_m": float(np.median(e)),
                "val_median_rel": float(np.median(r)), "val_chunks": int(len(val_idx))}

    result = _loop(cfg, run_dir, sel, list(sel.parameters()), step, ev, progress, max_iterations,
                   extra=source)
    result.update(dict(source, stage="selection", bank_windows=int(len(bank_idx))))
    return _finish(run_dir, cfg, result)
