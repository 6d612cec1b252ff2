"""Exports a trained mono run to a floc model directory (what flocd loads).

Usage: /usr/bin/python3 training/export_mono.py --run-dir out/train/floc-mono-v1 \
           --out models/floc-mono-v1 [--checkpoint best|last|last-average]

Writes, atomically (a temp dir renamed over the target):
  mono.onnx        the network (inputs "image" 1x5xHxW, "mask" 1x1xHxW; output "prob" 1x128x1x40)
  manifest.json    format, name, kind, version (name + ONNX hash), input size and normalisation,
                   depth hypotheses, training summary
  fixtures.json + fixtures/*.png
                   parity fixtures: raw renders (before gravity alignment) with their
                   intrinsics and gravity and the column depths / spreads torch computes for
                   them through the whole pipeline (align, resize, normalise, network), and
                   the aligned image + mask Python computes (for the C++ alignment test)
The C++ tests (core/mono_encoder_test.cc) check OpenCV's results against these.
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

from floc_train import gravity
from floc_train.data import synth_binary, _read_table
from floc_train.export import export_onnx, replace_dir
from floc_train.selection import CHECKPOINTS, checkpoint_state
from floc_train.train import RGB_MEAN, RGB_STD, build_model, normalise

FORMAT = "floc-ray-encoder-v1"
# Fixture cameras: a 4:3 phone-like camera, a wide 16:9 one and F3Loc's Gibson camera,
# all hand-held (tilted), rendered from a validation-range seed.
FIXTURE_CAMERAS = [
    ["--width", "320", "--height", "240", "--hfov", "70", "--tilt-sigma", "5"],
    ["--width", "320", "--height", "180", "--hfov", "100", "--tilt-sigma", "5"],
    ["--gibson-camera", "--tilt-sigma", "4"],
]


def preprocess(rgb, cam, net_h, net_w):
    """Raw RGB uint8 + (fx, fy, cx, cy, w, h) + gravity -> the network's two inputs."""
    fx, fy, cx, cy, w, h, g = cam
    small, m = gravity.prepare(rgb, fx, fy, cx, cy, g, net_w, net_h)
    x = normalise(small[None].astype(np.float32) / 255.0, m[None])
    coords = gravity.ray_channels(fx, fy, cx, cy, w, h, net_w, net_h)[None]
    image = np.concatenate([x, coords], axis=1).astype(np.float32)
    return torch.from_numpy(image), torch.from_numpy(m[None, None].astype(np.float32))


def render_fixtures(out_dir, net, n_per_camera=3):
    synth = synth_binary()
    fixtures = []
    os.makedirs(os.path.join(out_dir, "fixtures"), exist_ok=True)
    with tempfile.TemporaryDirectory() as td:
        for ci, cam_args in enumerate(FIXTURE_CAMERAS):
            raw = os.path.join(td, f"cam{ci}")
            subprocess.run([synth, "--out", raw, "--buildings", "1", "--sequences", "1", "--frames",
                            str(4 * n_per_camera), "--trajectory", "t", "--style", "mix", "--seed",
                            str(990000 + ci), "--format", "f3loc", "--no-depth-images", "--split",
                            "1,0,0", "--quiet", "--clutter", "1.5"] + cam_args, check=True)
            scene = os.path.join(raw, "f3loc", "synth0000_00")
            names = sorted(os.listdir(os.path.join(scene, "rgb")))
            grav = _read_table(os.path.join(scene, "gravity.txt"), 3)
            d40 = _read_table(os.path.join(scene, "depth40.txt"), 40)
            fx, fy, cx, cy, w, h = _read_table(os.path.join(scene, "intrinsics.txt"), 6)[0]
            for j in range(0, len(names), 4):
                bgr = cv2.imread(os.path.join(scene, "rgb", names[j]), cv2.IMREAD_COLOR)
                rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                g = grav[j].tolist()
                cam = (fx, fy, cx, cy, w, h, g)
                image, mask = preprocess(rgb, cam, net.input_h, net.input_w)
                with torch.no_grad():
                    mean, std = net.expectation(net(image, mask))
                aligned, amask = gravity.gravity_align(rgb, fx, fy, cx, cy, g)
                stem = f"fixtures/{ci}_{j:03d}"
                cv2.imwrite(os.path.join(out_dir, stem + "_rgb.png"), bgr)
                cv2.imwrite(os.path.join(out_dir, stem + "_aligned.png"),
                            cv2.cvtColor(aligned, cv2.COLOR_RGB2BGR))
                cv2.imwrite(os.path.join(out_dir, stem + "_mask.png"), amask)
                fixtures.append({"rgb": stem + "_rgb.png", "aligned": stem + "_aligned.png",
                                 "mask": stem + "_mask.png",
                                 "intrinsics": [fx, fy, cx, cy, int(w), int(h)], "gravity": g,
                                 "column_depths": [float(v) for v in mean[0]],
                                 "column_std": [float(v) for v in std[0]],
                                 "label_depth40": [float(v) for v in d40[j]]})
    return fixtures


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run-dir", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--checkpoint", default="best", choices=CHECKPOINTS,
                    help="best.pt, last.pt's weights, or last.pt's weight average (runs with ema_decay)")
    ap.add_argument("--model-card", help="MODEL_CARD.md to copy into the model dir")
    ap.add_argument("--no-fixtures", action="store_true",
                    help="skip the parity fixtures (evaluation-only models, e.g. the ablation's)")
    a = ap.parse_args()
    torch.set_num_threads(2)
    try:
        state, ck = checkpoint_state(a.run_dir, a.checkpoint)
    except (OSError, ValueError) as e:
        sys.exit(f"export_mono: {e}")
    with open(os.path.join(a.run_dir, "config.json")) as f:
        cfg = json.load(f)
    net = build_model(cfg)
    net.load_state_dict(state)
    net.eval()
    parent = os.path.dirname(os.path.abspath(a.out))
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(dir=parent, prefix=".export-")
    try:
        onnx_bytes = export_onnx(net, os.path.join(tmp, "mono.onnx"))
        sha = hashlib.sha256(onnx_bytes).hexdigest()
        fixtures = [] if a.no_fixtures else render_fixtures(tmp, net)
        if fixtures:
            with open(os.path.join(tmp, "fixtures.json"), "w") as f:
                json.dump({"tolerance_rel": 1e-4, "fixtures": fixtures}, f, indent=1)
        result = None
        rp = os.path.join(a.run_dir, "result.json")
        if os.path.exists(rp):
            with open(rp) as f:
                result = json.load(f)
        manifest = {
            "format": FORMAT,
            "name": cfg["name"],
            "kind": "mono",
            "version": f"{cfg['name']}-{sha[:12]}",
            "onnx": "mono.onnx",
            "onnx_sha256": sha,
            "input": {"height": net.input_h, "width": net.input_w, "rgb_mean": RGB_MEAN,
                      "rgb_std": RGB_STD, "resize": "area",
                      "channels": ["r", "g", "b", "x_n", "y_n"], "mask": True},
            "output": {"name": "prob", "columns": 40,
                       "depths_m": [float(d) for d in net.depths]},
            "trunk": cfg["model"]["trunk"],
            "training": {"config": cfg, "checkpoint": a.checkpoint,
                         "iteration": ck.get("iteration"), "validation": ck.get("val"),
                         "result": result},
        }
        with open(os.path.join(tmp, "manifest.json"), "w") as f:
            json.dump(manifest, f, indent=1)
        if a.model_card:
            shutil.copy(a.model_card, os.path.join(tmp, "MODEL_CARD.md"))
        elif os.path.exists(os.path.join(a.out, "MODEL_CARD.md")):
            shutil.copy(os.path.join(a.out, "MODEL_CARD.md"), os.path.join(tmp, "MODEL_CARD.md"))
        replace_dir(tmp, a.out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    print(f"export: {a.out} version {manifest['version']} ({len(onnx_bytes) / 1e6:.1f} MB ONNX, "
          f"{len(fixtures)} fixtures)")


if __name__ == "__main__":
    main()
