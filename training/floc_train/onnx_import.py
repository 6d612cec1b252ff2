"""A trainable MonoNet from a shipped mono model's ONNX graph.

Training checkpoints are not committed, the exported graphs are (models/<name>/mono.onnx).
A later schedule that starts from a shipped model (config "init_onnx_model") therefore
rebuilds the torch network from the graph. The export folded every BatchNorm that
follows a convolution into that convolution (weight and bias), so the rebuilt network
holds the folded convolution and an identity BatchNorm after it: weight 1, bias = the
folded bias, running mean 0 and running variance 1 - eps. In eval mode that is exactly
the exported function; in train mode a BatchNorm would renormalise with batch statistics
and change it, which is why such a schedule trains with its BatchNorms frozen
(train.freeze_bn: running statistics fixed, scale and shift still learned).

Parameters the graph keeps under their own names (the head's attention, position codes,
its last BatchNorm and output conv) are copied as they are. Every parameter of the
network must be accounted for; anything else is a ValueError naming it.
"""
import onnx
import torch
import torch.nn as nn
from onnx import numpy_helper


def _module_path(node_name):
    """'/trunk/layer1/layer1.0/conv1/Conv' -> 'trunk.layer1.0.conv1' (torch's export scopes:
    a child of a container is written 'container.index')."""
    parts = node_name.strip("/").split("/")[:-1]
    if not parts:
        raise ValueError(f"ONNX node {node_name!r} has no module scope")
    return ".".join(p.rsplit(".", 1)[-1] for p in parts)


def _following_batchnorm(conv_path):
    """The torch name of the BatchNorm that the export folded into conv 'conv_path':
    convK -> bnK in the same module (ResNet blocks and stem), index i -> i + 1 in a
    Sequential (downsample, the head's reduce and mlp)."""
    parent, _, leaf = conv_path.rpartition(".")
    if leaf.startswith("conv"):
        bn = "bn" + leaf[len("conv"):]
    elif leaf.isdigit():
        bn = str(int(leaf) + 1)
    else:
        raise ValueError(f"no rule for the BatchNorm after {conv_path}")
    return f"{parent}.{bn}" if parent else bn


def mono_state_from_onnx(onnx_path, net):
    """A state dict for 'net' (a MonoNet of the graph's architecture) that computes what
    the graph at 'onnx_path' computes, in eval mode. Raises ValueError on any mismatch."""
    model = onnx.load(onnx_path)
    inits = {i.name: torch.from_numpy(numpy_helper.to_array(i).copy())
             for i in model.graph.initializer}
    state = {k: v.clone() for k, v in net.state_dict().items()}
    modules = dict(net.named_modules())
    set_keys = set()

    def put(key, value):
        if key not in state:
            raise ValueError(f"{onnx_path}: {key} is not a parameter of the network")
        if tuple(state[key].shape) != tuple(value.shape):
            raise ValueError(f"{onnx_path}: {key} has shape {tuple(value.shape)}, the network "
                             f"{tuple(state[key].shape)}")
        state[key] = value.to(state[key].dtype)
        set_keys.add(key)

    for name, value in inits.items():
        if name in state:
            put(name, value)
    for node in model.graph.node:
        if node.op_type != "Conv" or node.input[1] in state:
            continue
        conv_path = _module_path(node.name)
        bn_path = _following_batchnorm(conv_path)
        conv, bn = modules.get(conv_path), modules.get(bn_path)
        if not isinstance(conv, nn.Conv2d):
            raise ValueError(f"{onnx_path}: node {node.name} is not a conv of the network")
        if not isinstance(bn, nn.BatchNorm2d):
            raise ValueError(f"{onnx_path}: {bn_path} (after {conv_path}) is not a BatchNorm2d")
        if len(node.input) < 3:
            raise ValueError(f"{onnx_path}: node {node.name} has no folded bias")
        put(f"{conv_path}.weight", inits[node.input[1]])
        bias = inits[node.input[2]]
        if conv.bias is not None:  # its own bias is inside the folded one
            put(f"{conv_path}.bias", torch.zeros_like(bias))
        put(f"{bn_path}.weight", torch.ones_like(bias))
        put(f"{bn_path}.bias", bias)
        put(f"{bn_path}.running_mean", torch.zeros_like(bias))
        put(f"{bn_path}.running_var", torch.full_like(bias, 1.0 - bn.eps))
    # Counters and fixed buffers are not part of the function.
    missing = [k for k in state if k not in set_keys and not k.endswith("num_batches_tracked")
               and k != "depths"]
    if missing:
        raise ValueError(f"{onnx_path}: the graph does not give {', '.join(missing[:5])}"
                         f"{' ...' if len(missing) > 5 else ''}")
    return state


def freeze_batchnorm(net):
    """Puts every BatchNorm of 'net' in eval mode (running statistics fixed; their affine
    scale and shift still train). Call after each net.train()."""
    for m in net.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            m.eval()
    return net
