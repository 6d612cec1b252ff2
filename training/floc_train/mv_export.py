"""ONNX export of the multi-frame model's two graphs for OpenCV 4.6's dnn module.

  frame.onnx  inputs "image" (1, 5, H, W) and "mask" (1, 1, H, W) float32 (the mono
              network's inputs, prepared the same way); output "features" (1, C, 1, 160)
  cost.onnx   input "cost" (1, C + 1, 128, 160) float32 (core::PlaneSweepCost's
              volume); output "prob" (1, 1, 128, 160): per column a distribution
              over the 128 depth hypotheses (memory order = the mono output's
              (1, 128, 1, 160))
Batch 1 and fixed shapes (OpenCV 4.6 imports no dynamic axes); Identity nodes
stripped (floc_train.export).
"""
import torch

from .export import export_module


def export_graphs(net, frame_path, cost_path):
    """Exports a MultiViewNet (eval mode) as the two graphs; returns their bytes."""
    net = net.eval()
    h, w = net.input_h, net.input_w
    frame = export_module(net.frame, (torch.zeros(1, 5, h, w), torch.ones(1, 1, h, w)),
                          ["image", "mask"], "features", frame_path)
    c = net.cost.inc[0].in_channels
    cost = export_module(net.cost, (torch.zeros(1, c, len(net.depths), net.frame.columns),),
                         ["cost"], "prob", cost_path)
    return frame, cost
