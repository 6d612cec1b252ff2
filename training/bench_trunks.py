"""Measures the candidate trunks: training throughput and OpenCV inference time.

Usage: OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 training/bench_trunks.py [--out FILE]
Prints one JSON line per candidate (images/s for forward+backward+Adam at batch
16, OpenCV dnn ms per frame at batch 1, parameter count, parity with torch).
"""
import argparse, json, os, sys, tempfile, time
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np
import torch
import cv2
from floc_train.model import MonoNet, depth_loss
from floc_train.atomic import write_json
from floc_train.export import export_onnx

def bench(trunk, h, w, iters=12, batch=16):
    torch.manual_seed(0)
    net = MonoNet(h, w, trunk)
    opt = torch.optim.Adam(net.parameters(), 1e-4)
    x = torch.randn(batch, 5, h, w); m = torch.ones(batch, 1, h, w); y = torch.rand(batch, 40) * 10 + 0.5
    times = []
    for i in range(iters):
        t = time.perf_counter()
        p = net(x, m); d, _ = net.expectation(p); loss, _ = depth_loss(d, y)
        opt.zero_grad(); loss.backward(); opt.step()
        times.append(time.perf_counter() - t)
    ips = batch / np.median(times[2:])
    net.eval()
    with tempfile.TemporaryDirectory() as td:
        path = os.path.join(td, "m.onnx"); export_onnx(net, path)
        cvnet = cv2.dnn.readNetFromONNX(path)
        xi = torch.randn(1, 5, h, w); mi = torch.ones(1, 1, h, w); mi[..., :10, :] = 0
        cvnet.setInput(xi.numpy(), "image"); cvnet.setInput(mi.numpy(), "mask")
        out = cvnet.forward("prob")
        with torch.no_grad(): ref = net(xi, mi).numpy()
        rel = float(np.abs(out - ref).max() / np.abs(ref).max())
        ts = []
        for i in range(15):
            t = time.perf_counter(); cvnet.setInput(xi.numpy(), "image"); cvnet.setInput(mi.numpy(), "mask"); cvnet.forward("prob"); ts.append(time.perf_counter() - t)
    return dict(trunk=trunk, input=f"{h}x{w}", params=sum(p.numel() for p in net.parameters()),
                train_images_per_s=round(float(ips), 1), opencv_ms=round(1000 * float(np.median(ts[3:])), 2),
                parity_max_rel=rel)

if __name__ == "__main__":
    ap = argparse.ArgumentParser(); ap.add_argument("--out"); ap.add_argument("--only")
    a = ap.parse_args()
    torch.set_num_threads(2); cv2.setNumThreads(2)
    cands = [("layer2", 120, 160), ("layer3d", 120, 160), ("layer3", 128, 160), ("layer3", 96, 128)]
    rows = []
    for c in cands:
        if a.only and c[0] + f"@{c[1]}x{c[2]}" not in a.only.split(","): continue
        r = bench(*c); print(json.dumps(r), flush=True); rows.append(r)
    if a.out:
        meta = {"command": "OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 training/bench_trunks.py --out " + a.out,
                "machine": f"{os.cpu_count()} cores, 2 torch threads; batch 16 forward+backward+AdamW on random "
                           "inputs; OpenCV dnn batch 1, median of 12", "candidates": rows}
        write_json(a.out, meta)
