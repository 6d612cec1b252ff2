#!/usr/bin/env python3
"""Exports a trained multi-frame model (mono + multi-view + selection) to a floc model dir.

Usage: /usr/bin/python3 training/export_multiview.py \
           --selection-run out/train/floc-mv-v1-selection --out models/floc-fused-v1 \
           [--mono-model models/floc-mono-v1] [--name floc-fused-v1]

The selection run's checkpoint names the mono and multi-view runs it was trained on, or the
fused model whose graphs it was trained on (train_multiview.py --from-model): then the three
graphs are copied from that model, and its input, trunk and matching are carried over; when
the selection ran on another mono model's graph (--mono-model), that graph replaces mono.onnx.
A multi-view run trained on the mono run's trunk, frozen (config model.shared_trunk), exports
a shared-trunk model: frame.onnx also outputs the mono distribution (multiview
frame_mono_output), so flocd runs the trunk once per fused frame.
Writes, atomically (a temp dir renamed over the target):
  mono.onnx, frame.onnx, cost.onnx   the three graphs (floc_train.export, mv_export)
  manifest.json   kind "fused": the mono model's input / output / matching, plus a
                  "multiview" section (graphs, their hashes, shapes, the selection MLP
                  with BatchNorm folded)
  fixtures.json + fixtures/*.png
                  parity fixtures: short tours of raw renders with intrinsics, gravity
                  and the relative motions a client would send, and what torch computes
                  for every frame (the window as flocd keeps it): mono depths, multi-view
                  depths, selection weights and fused depths
core/multiframe_encoder_test.cc checks OpenCV + the C++ sweep against these.
"""
import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cv2
import numpy as np
import torch

from export_mono import preprocess
from floc_train.data import _read_table, synth_binary
from floc_train.export import export_onnx, replace_dir
from floc_train.multiview import fuse, resize_columns, selection_features
from floc_train.mv_data import f3loc_to_world, relative_poses
from floc_train.mv_export import export_graphs
from floc_train.mv_train import frozen_networks

FIXTURE_CAMERAS = [
    ["--width", "320", "--height", "240", "--hfov", "70", "--tilt-sigma", "4"],
    ["--width", "320", "--height", "180", "--hfov", "100", "--tilt-sigma", "4"],
]
FIXTURE_FRAMES = 6


def _read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def relative_motion(a, b):
    """core::RelativePose(a, b) of two world poses (x, y, yaw)."""
    r = relative_poses(np.array([[b, b, b, a]]))[0, 0]
    return [float(v) for v in r]


def render_fixtures(out_dir, mono, mv, sel):
    fixtures = []
    os.makedirs(os.path.join(out_dir, "fixtures"), exist_ok=True)
    with tempfile.TemporaryDirectory() as td:
        for ci, cam_args in enumerate(FIXTURE_CAMERAS):
            raw = os.path.join(td, f"cam{ci}")
            subprocess.run([synth_binary(), "--out", raw, "--buildings", "1", "--frames",
                            str(FIXTURE_FRAMES), "--trajectory", "t", "--step", "0.3",
                            "--seed", str(991000 + ci), "--format", "f3loc", "--no-depth-images",
                            "--quiet", "--clutter", "1.0"] + cam_args, check=True)
            scene = os.path.join(raw, "f3loc", "synth0000_00")
            names = sorted(os.listdir(os.path.join(scene, "rgb")))
            grav = _read_table(os.path.join(scene, "gravity.txt"), 3)
            odom = f3loc_to_world(_read_table(os.path.join(scene, "odometry.txt"), 3))
            fx, fy, cx, cy, w, h = _read_table(os.path.join(scene, "intrinsics.txt"), 6)[0]
            cam = torch.tensor([[fx, fy, cx, cy, w, h]], dtype=torch.float32)
            inputs, frames = [], []
            for j, name in enumerate(names):
                bgr = cv2.imread(os.path.join(scene, "rgb", name), cv2.IMREAD_COLOR)
                image, mask = preprocess(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB),
                                         (fx, fy, cx, cy, w, h, grav[j].tolist()),
                                         mv.input_h, mv.input_w)
                inputs.append((image, mask))
                stem = f"fixtures/mv{ci}_{j:03d}_rgb.png"
                cv2.imwrite(os.path.join(out_dir, stem), bgr)
                fr = {"rgb": stem, "gravity": grav[j].tolist(),
                      "relative_motion": relative_motion(odom[j - 1], odom[j]) if j else [0, 0, 0]}
                with torch.no_grad():
                    p_mono = mono(image, mask)
                    fr["mono_depths"] = [float(v) for v in mono.expectation(p_mono)[0][0]]
                    if j >= 3:
                        imgs = torch.stack([inputs[i][0][0] for i in range(j - 3, j + 1)])[None]
                        msks = torch.stack([inputs[i][1][0] for i in range(j - 3, j + 1)])[None]
                        rel = torch.tensor(relative_poses(odom[None, j - 3:j + 1]),
                                           dtype=torch.float32)
                        p_mv = mv(imgs, msks, cam, rel)
                        p_mono160 = resize_columns(p_mono)
                        p_mv = p_mv.reshape(p_mono160.shape)
                        m_mono, _ = mv.expectation(p_mono160)
                        m_mv, _ = mv.expectation(p_mv)
                        wts = sel(selection_features(rel, m_mono, m_mv))
                        fr["multi_depths"] = [float(v) for v in m_mv[0]]
                        fr["selection_weights"] = [float(v) for v in wts[0]]
                        fr["fused_depths"] = [float(v) for v in mv.expectation(
                            fuse(wts, p_mono160, p_mv))[0][0]]
                frames.append(fr)
            fixtures.append({"intrinsics": [fx, fy, cx, cy, int(w), int(h)], "frames": frames})
    return fixtures


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--selection-run", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--mono-model", default=None,
                    help="the exported mono model whose matching calibration to carry over")
    ap.add_argument("--name", default=None)
    a = ap.parse_args()
    torch.set_num_threads(2)
    sel_ck = torch.load(os.path.join(a.selection_run, "best.pt"), map_location="cpu")
    from_model = sel_ck.get("from_model")
    mono_model = sel_ck.get("mono_model")  # the selection ran on this mono graph instead
    mono, mv, source = frozen_networks(sel_ck.get("mono_run"), sel_ck.get("mv_run"), from_model,
                                       mono_model)
    with open(os.path.join(a.selection_run, "config.json")) as f:
        sel_cfg = json.load(f)
    from floc_train.multiview import SelectionNet
    sel = SelectionNet()
    sel.load_state_dict(sel_ck["model"])
    sel.eval()
    base = {}
    # The input, trunk and matching come from --mono-model, else (a selection
    # trained on a fused model's graphs) from that model.
    if a.mono_model or from_model:
        with open(os.path.join(a.mono_model or from_model, "manifest.json")) as f:
            base = json.load(f)
    parent = os.path.dirname(os.path.abspath(a.out))
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(dir=parent, prefix=".export-")
    try:
        if from_model:  # the graphs stay the model's; only the selection is new
            with open(os.path.join(from_model, "manifest.json")) as f:
                fused = json.load(f)
            mono_src = os.path.join(from_model, fused["onnx"])
            if mono_model:
                with open(os.path.join(mono_model, "manifest.json")) as f:
                    mono_src = os.path.join(mono_model, json.load(f)["onnx"])
            srcs = [mono_src, os.path.join(from_model, fused["multiview"]["frame_onnx"]),
                    os.path.join(from_model, fused["multiview"]["cost_onnx"])]
            for src, dst in zip(srcs, ("mono.onnx", "frame.onnx", "cost.onnx")):
                shutil.copyfile(src, os.path.join(tmp, dst))
            mono_bytes, frame_bytes, cost_bytes = (
                _read_bytes(os.path.join(tmp, n)) for n in ("mono.onnx", "frame.onnx", "cost.onnx"))
            feature_channels = fused["multiview"]["feature_channels"]
            columns = fused["multiview"]["columns"]
        else:
            mono_bytes = export_onnx(mono, os.path.join(tmp, "mono.onnx"))
            frame_bytes, cost_bytes = export_graphs(
                mv, os.path.join(tmp, "frame.onnx"), os.path.join(tmp, "cost.onnx"),
                shared_mono=mono if source.get("shared_trunk") else None)
            feature_channels, columns = mv.frame.channels, mv.frame.columns
        sha = {k: hashlib.sha256(b).hexdigest() for k, b in
               (("mono", mono_bytes), ("frame", frame_bytes), ("cost", cost_bytes))}
        fixtures = render_fixtures(tmp, mono, mv, sel)
        with open(os.path.join(tmp, "fixtures.json"), "w") as f:
            json.dump({"tolerance_rel": 1e-4, "sequences": fixtures}, f, indent=1)
        name = a.name or sel_cfg["name"].replace("-selection", "").replace("-mv-", "-fused-")
        combined = hashlib.sha256((sha["mono"] + sha["frame"] + sha["cost"] +
                                   json.dumps(sel.folded())).encode()).hexdigest()
        manifest = {
            "format": "floc-ray-encoder-v1", "name": name, "kind": "fused",
            "version": f"{name}-{combined[:12]}",
            "onnx": "mono.onnx", "onnx_sha256": sha["mono"],
            "input": base.get("input") or {
                "height": mv.input_h, "width": mv.input_w, "rgb_mean": [0.5] * 3,
                "rgb_std": [0.25] * 3, "resize": "area",
                "channels": ["r", "g", "b", "x_n", "y_n"], "mask": True},
            "output": {"name": "prob", "columns": 40, "depths_m": [float(d) for d in mono.depths]},
            "trunk": base.get("trunk", ""),
            "multiview": {
                "frame_onnx": "frame.onnx", "frame_onnx_sha256": sha["frame"],
                "features_output": "features", "feature_channels": feature_channels,
                "cost_onnx": "cost.onnx", "cost_onnx_sha256": sha["cost"],
                "cost_input": "cost", "cost_output": "prob", "columns": columns,
                "sources": 3, "hard_rule_position_variance_m2": 0.005,
                "selection": sel.folded()},
            "training": dict({"selection": sel_cfg, "selection_val": sel_ck.get("val")}, **source),
        }
        if source.get("shared_trunk"):
            # frame.onnx is SharedFrameGraph: its "prob" is mono.onnx's, one trunk pass.
            manifest["multiview"]["frame_mono_output"] = "prob"
        if "matching" in base:
            manifest["matching"] = base["matching"]
        if base.get("input") and (base["input"]["height"], base["input"]["width"]) != (mv.input_h, mv.input_w):
            raise SystemExit("the mono model and the multi-view network take different input sizes")
        with open(os.path.join(tmp, "manifest.json"), "w") as f:
            json.dump(manifest, f, indent=1)
        replace_dir(tmp, a.out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    size = sum(len(b) for b in (mono_bytes, frame_bytes, cost_bytes)) / 1e6
    print(f"export: {a.out} version {manifest['version']} ({size:.1f} MB ONNX, "
          f"{len(fixtures)} fixture sequences)")


if __name__ == "__main__":
    main()
