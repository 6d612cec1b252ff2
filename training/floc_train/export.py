"""ONNX export of the mono network for OpenCV 4.6's dnn module.

The exported graph has two inputs, "image" (1, 5, H, W) float32 and "mask"
(1, 1, H, W) float32, and one output, "prob" (1, 128, 1, 40): the depth
distribution of each column. Batch size is fixed at 1 (OpenCV 4.6 does not
import dynamic batch). Identity nodes that torch 1.13 emits are removed
because OpenCV's importer rejects them.
"""
import io
import os
import shutil

import onnx
import torch


def strip_identity(model):
    """Removes Identity nodes by rewiring their consumers to their inputs."""
    g = model.graph
    rename = {}
    keep = []
    for node in g.node:
        if node.op_type == "Identity":
            rename[node.output[0]] = node.input[0]
        else:
            keep.append(node)
    def resolve(name):
        while name in rename:
            name = rename[name]
        return name
    graph_outputs = {o.name for o in g.output}
    for node in keep:
        for i, name in enumerate(node.input):
            node.input[i] = resolve(name)
    # An Identity that produced a graph output: rename the producer's output.
    for out_name in graph_outputs:
        if out_name in rename:
            src = resolve(out_name)
            for node in keep:
                for i, name in enumerate(node.output):
                    if name == src:
                        node.output[i] = out_name
    del g.node[:]
    g.node.extend(keep)
    return model


def export_module(module, args, input_names, output_name, path=None, opset=11):
    """Exports 'module' (eval mode) called on 'args' with fixed shapes; strips Identity
    nodes, checks the graph, writes it to 'path' (if given) and returns the bytes.
    output_name: one name, or a list naming each of the module's outputs in order."""
    names = [output_name] if isinstance(output_name, str) else list(output_name)
    buf = io.BytesIO()
    with torch.no_grad():
        torch.onnx.export(module.eval(), args, buf, input_names=input_names,
                          output_names=names, opset_version=opset, do_constant_folding=True)
    model = strip_identity(onnx.load_from_string(buf.getvalue()))
    onnx.checker.check_model(model)
    data = model.SerializeToString()
    if path is not None:
        with open(path, "wb") as f:
            f.write(data)
    return data


def export_onnx(net, path, opset=11):
    """Exports 'net' (a MonoNet) to 'path'; returns the ONNX bytes."""
    image = torch.zeros(1, 5, net.input_h, net.input_w)
    mask = torch.ones(1, 1, net.input_h, net.input_w)
    return export_module(net, (image, mask), ["image", "mask"], "prob", path, opset)


def replace_dir(tmp, out):
    """Moves the finished directory 'tmp' to 'out', replacing any old 'out' (renamed
    aside first, so a reader never sees a half-written model)."""
    old = None
    if os.path.exists(out):
        old = out + ".old"
        shutil.rmtree(old, ignore_errors=True)
        os.rename(out, old)
    os.rename(tmp, out)
    if old:
        shutil.rmtree(old, ignore_errors=True)
