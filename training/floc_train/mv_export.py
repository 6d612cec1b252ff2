"""ONNX export of the multi-frame model's two graphs for OpenCV 4.6's dnn module.

  frame.onnx  inputs "image" (1, 5, H, W) and "mask" (1, 1, H, W) float32 (the mono
              network's inputs, prepared the same way); output "features" (1, C, 1, 160)
  cost.onnx   input "cost" (1, C + 1, 128, 160) float32 (core::PlaneSweepCost's
              volume); output "prob" (1, 1, 128, 160): per column a distribution
              over the 128 depth hypotheses (memory order = the mono output's
              (1, 128, 1, 160))
A shared-trunk model (the multi-view network trained on the mono trunk, frozen) has
one frame.onnx for both networks (multiview.SharedFrameGraph): outputs "prob" (the
mono network's (1, 128, 1, 40)) and "features", so a fused frame runs the trunk once.
Batch 1 and fixed shapes (OpenCV 4.6 imports no dynamic axes); Identity nodes
stripped (floc_train.export).
"""
import torch

from .export import export_module
from .multiview import SharedFrameGraph


def export_graphs(net, frame_path, cost_path, shared_mono=None):
    """Exports a MultiViewNet (eval mode) as the two graphs; returns their bytes.
    shared_mono: the MonoNet whose trunk net's trunk is (a shared-trunk model): frame.onnx
    is then SharedFrameGraph(shared_mono, net.frame), outputs "prob" and "features"."""
    net = net.eval()
    h, w = net.input_h, net.input_w
    frame_args = (torch.zeros(1, 5, h, w), torch.ones(1, 1, h, w))
    if shared_mono is None:
        frame = export_module(net.frame, frame_args, ["image", "mask"], "features", frame_path)
    else:
        frame = export_module(SharedFrameGraph(shared_mono.eval(), net.frame), frame_args,
                              ["image", "mask"], ["prob", "features"], frame_path)
    c = net.cost.inc[0].in_channels
    cost = export_module(net.cost, (torch.zeros(1, c, len(net.depths), net.frame.columns),),
                         ["cost"], "prob", cost_path)
    return frame, cost
