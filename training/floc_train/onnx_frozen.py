"""Frozen networks from an exported model directory, run by OpenCV's dnn module
(the runtime flocd uses), behind the call signatures of the torch networks.

A stage that needs frozen networks (the selection net's bank, the column-error
report) can then start from a shipped model (models/floc-fused-v3) when the
training runs' checkpoints are gone, e.g. on a fresh machine: training
checkpoints are not committed, the ONNX graphs are.

  FrozenMono(onnx_path)(image (B, 5, H, W), mask (B, 1, H, W)) -> (B, 128, 1, 40)
  FrozenMultiView(frame_path, cost_path, depths)(images (B, 4, 5, H, W),
      masks (B, 4, 1, H, W), cams (B, 6), rel_poses (B, 3, 3)) -> (B, 1, 128, 160)
      and .expectation(prob) as MultiViewNet's.
The inputs are what the batchers make (floc_train.mv_train.ChunkBatcher), i.e.
what the graphs were exported for; the plane sweep between the two multi-view
graphs is floc_train.multiview.plane_sweep (the torch reference C++ mirrors).
No gradients: these are for frozen use only.

Frames and units: as floc_train.multiview (depths in metres, planar poses in
the upright camera's body frame).
"""
import hashlib
import json
import os

import cv2
import numpy as np
import torch

from .model import MonoNet
from .multiview import MultiViewNet, column_xn, plane_sweep


class OnnxGraph:
    """One ONNX graph in cv2.dnn, batch 1 (the export's fixed shapes)."""

    def __init__(self, path, inputs, output):
        self.net = cv2.dnn.readNetFromONNX(path)
        self.inputs, self.output = inputs, output

    def __call__(self, *arrays):
        for name, a in zip(self.inputs, arrays):
            self.net.setInput(np.ascontiguousarray(a, dtype=np.float32), name)
        return self.net.forward(self.output)


def _per_sample(graph, *tensors):
    """Runs 'graph' on each sample of the batch and stacks the outputs."""
    outs = [graph(*(t[i:i + 1].numpy() for t in tensors)) for i in range(tensors[0].shape[0])]
    return torch.from_numpy(np.concatenate(outs, axis=0))


class FrozenMono:
    def __init__(self, onnx_path, depths):
        self.graph = OnnxGraph(onnx_path, ["image", "mask"], "prob")
        self.depths = torch.as_tensor(depths, dtype=torch.float32)

    def __call__(self, image, mask):
        return _per_sample(self.graph, image, mask)

    def expectation(self, prob):
        return MonoNet.expectation(self, prob)


class FrozenMultiView:
    def __init__(self, frame_path, cost_path, depths, input_hw):
        self.frame = OnnxGraph(frame_path, ["image", "mask"], "features")
        self.cost = OnnxGraph(cost_path, ["cost"], "prob")
        self.depths = torch.as_tensor(depths, dtype=torch.float32)
        self.input_h, self.input_w = input_hw

    def __call__(self, images, masks, cams, rel_poses):
        b, n = images.shape[:2]
        feats = _per_sample(self.frame, images.flatten(0, 1), masks.flatten(0, 1))
        feats = feats.view(b, n, *feats.shape[1:])
        xn = column_xn(cams, feats.shape[-1])
        cost = plane_sweep(feats[:, -1], feats[:, :-1], xn, rel_poses, self.depths)
        return _per_sample(self.cost, cost)

    def expectation(self, prob):
        return MultiViewNet.expectation(self, prob)


def checked_path(model_dir, name, sha256):
    path = os.path.join(model_dir, name)
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    if sha256 and digest != sha256:
        raise ValueError(f"{path}: SHA-256 {digest} is not the manifest's {sha256}")
    return path


def load_fused_model(model_dir):
    """(FrozenMono, FrozenMultiView, manifest) of a fused model directory; the graphs'
    hashes are checked against the manifest, as core::LoadRayEncoder does."""
    with open(os.path.join(model_dir, "manifest.json")) as f:
        man = json.load(f)
    if man.get("kind") != "fused" or "multiview" not in man:
        raise ValueError(f"{model_dir}: not a fused model (manifest kind {man.get('kind')!r})")
    mv = man["multiview"]
    depths = man["output"]["depths_m"]
    mono = FrozenMono(checked_path(model_dir, man["onnx"], man.get("onnx_sha256")), depths)
    multi = FrozenMultiView(checked_path(model_dir, mv["frame_onnx"], mv.get("frame_onnx_sha256")),
                            checked_path(model_dir, mv["cost_onnx"], mv.get("cost_onnx_sha256")),
                            depths, (man["input"]["height"], man["input"]["width"]))
    return mono, multi, man


def mono_graph(model_dir):
    """(manifest, graph path) of a mono model directory, the graph hash-checked against
    the manifest. Raises ValueError for another kind of model, OSError for missing files."""
    with open(os.path.join(model_dir, "manifest.json")) as f:
        man = json.load(f)
    if man.get("kind") != "mono":
        raise ValueError(f"{model_dir}: not a mono model (manifest kind {man.get('kind')!r})")
    return man, checked_path(model_dir, man["onnx"], man.get("onnx_sha256"))


def load_mono_model(model_dir):
    """(FrozenMono, manifest) of a mono model directory, its graph hash-checked."""
    man, graph = mono_graph(model_dir)
    return FrozenMono(graph, man["output"]["depths_m"]), man


def check_mono_fits(mono_man, fused_man):
    """Raises ValueError unless the mono model can stand in for the fused model's mono half:
    the same input (size, normalisation, channels), columns and depth hypotheses (the
    selection blends the two networks' distributions bin by bin)."""
    for key in ("input", "trunk"):
        if mono_man.get(key) != fused_man.get(key):
            raise ValueError(f"mono model {mono_man.get('name')}: its {key} differs from "
                             f"{fused_man.get('name')}'s")
    a, b = mono_man["output"], fused_man["output"]
    if a["columns"] != b["columns"] or len(a["depths_m"]) != len(b["depths_m"]) or any(
            abs(x - y) > 1e-6 * max(1.0, abs(y)) for x, y in zip(a["depths_m"], b["depths_m"])):
        raise ValueError(f"mono model {mono_man.get('name')}: its columns or depth hypotheses "
                         f"differ from {fused_man.get('name')}'s")
