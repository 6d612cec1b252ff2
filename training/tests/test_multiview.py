"""The multi-frame model: plane-sweep geometry against brute force, the flip
augmentation's consistency, the folded selection MLP, a few training steps that
lower the loss on a tiny floc-synth chunk cache, and the ONNX graphs against
OpenCV's dnn. Bounded: well under a minute on 2 cores."""
import json
import math
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import cv2
import numpy as np
import torch

from floc_train import multiview as mv
from floc_train.model import depth_hypotheses
from floc_train.mv_data import ChunkSet, make_cache, relative_poses
from floc_train.mv_train import ChunkBatcher, build_multiview, load_trunk_prefix
from tiny import TinyRunTest, shrunk_config


def camera_point(pose, x_cam, z_cam):
    """World point of upright-camera coordinates (x right, z forward) seen from pose."""
    x, y, yaw = pose
    bx, by = z_cam, -x_cam
    return np.array([x + math.cos(yaw) * bx - math.sin(yaw) * by,
                     y + math.sin(yaw) * bx + math.cos(yaw) * by])


def in_camera(pose, p):
    x, y, yaw = pose
    dx, dy = p[0] - x, p[1] - y
    bx = math.cos(yaw) * dx + math.sin(yaw) * dy
    by = -math.sin(yaw) * dx + math.cos(yaw) * dy
    return -by, bx  # x_cam, z_cam


def tiny_config():
    return shrunk_config(
        "multiview.json", "tiny-mv",
        data={"train_shards": 1, "val_shards": 1, "buildings_per_shard": 1, "frames_per_building": 16,
              "min_size_m": 8, "max_size_m": 10, "aspects": [[160, 120]], "trajectories": ["g"]},
        train={"batch": 2, "lr": 1e-3, "warmup": 1, "iterations": 12, "eval_every": 12,
               "ckpt_every": 6, "log_every": 1, "val_chunks": 4})


class SweepGeometryTest(unittest.TestCase):
    def setUp(self):
        self.rng = np.random.default_rng(3)
        self.cams = torch.tensor([[200.0, 200.0, 161.0, 120.0, 320.0, 240.0]])
        self.xn = mv.column_xn(self.cams, 160)

    def test_column_xn_matches_pixel_centres(self):
        fx, _, cx, _, w, _ = self.cams[0].tolist()
        for k in (0, 37, 159):
            self.assertAlmostEqual(float(self.xn[0, k]), ((k + 0.5) * w / 160 - cx) / fx, places=6)

    def test_sweep_lands_where_the_world_point_projects(self):
        # Brute force: for random reference and source poses, the world point of
        # reference column k at depth d projects into the source at column pos.
        fx, _, cx, _, w, _ = self.cams[0].tolist()
        depths = depth_hypotheses()
        for _ in range(5):
            ref = (self.rng.uniform(-3, 3), self.rng.uniform(-3, 3), self.rng.uniform(-3, 3))
            srcs = [(ref[0] + self.rng.uniform(-0.6, 0.6), ref[1] + self.rng.uniform(-0.6, 0.6),
                     ref[2] + self.rng.uniform(-0.4, 0.4)) for _ in range(3)]
            poses = np.array([srcs + [ref]])
            rel = torch.tensor(relative_poses(poses), dtype=torch.float32)
            pos, valid = mv.sweep_coordinates(self.xn, rel, depths)
            checked = 0
            for s in range(3):
                for di in (5, 40, 90, 127):
                    for k in (3, 80, 150):
                        d = float(depths[di])
                        p = camera_point(ref, float(self.xn[0, k]) * d, d)
                        xc, zc = in_camera(srcs[s], p)
                        col = (fx * xc / zc + cx) * 160 / w - 0.5 if zc > 0 else -1
                        expect_valid = zc > 0.01 and 0 <= col <= 159
                        self.assertEqual(bool(valid[0, s, di, k]), expect_valid)
                        if expect_valid:
                            self.assertAlmostEqual(float(pos[0, s, di, k]), col, delta=2e-3)
                            checked += 1
            self.assertGreater(checked, 0)

    def test_cost_volume_against_a_loop(self):
        torch.manual_seed(0)
        c, w = 4, 160
        ref_f = torch.randn(1, c, 1, w)
        src_f = torch.randn(1, 3, c, 1, w)
        rel = torch.tensor([[[-0.3, 0.05, 0.1], [-0.2, -0.1, -0.05], [-0.1, 0.0, 0.02]]])
        depths = depth_hypotheses()[::16].contiguous()
        cost = mv.plane_sweep(ref_f, src_f, self.xn, rel, depths)
        pos, valid = mv.sweep_coordinates(self.xn, rel, depths)
        for di in range(len(depths)):
            for k in (0, 17, 100, 159):
                views = [ref_f[0, :, 0, k].double()]
                for s in range(3):
                    if valid[0, s, di, k]:
                        p = float(pos[0, s, di, k])
                        lo = int(math.floor(p)); hi = min(lo + 1, w - 1); t = p - lo
                        views.append(src_f[0, s, :, 0, lo].double() * (1 - t)
                                     + src_f[0, s, :, 0, hi].double() * t)
                v = torch.stack(views)
                var = v.var(dim=0, unbiased=False)
                np.testing.assert_allclose(cost[0, :c, di, k].numpy(), var.numpy(), atol=1e-5)
                self.assertAlmostEqual(float(cost[0, c, di, k]), (len(views) - 1) / 3, places=6)

    def test_resize_columns_is_linear_between_centres(self):
        p = torch.arange(40, dtype=torch.float32).view(1, 1, 1, 40)
        r = mv.resize_columns(p, 160)[0, 0, 0]
        self.assertAlmostEqual(float(r[0]), 0.0)
        self.assertAlmostEqual(float(r[-1]), 39.0)
        self.assertAlmostEqual(float(r[81]), (81 + 0.5) / 4 - 0.5, places=5)

    def test_hard_rule(self):
        still = torch.zeros(1, 4, 2)
        moved = torch.tensor([[[0.0, 0], [0.1, 0], [0.2, 0], [0.3, 0]]])
        self.assertTrue(bool(mv.hard_rule_uses_mono(still)[0]))
        self.assertFalse(bool(mv.hard_rule_uses_mono(moved)[0]))


class SelectionTest(unittest.TestCase):
    def test_folded_weights_reproduce_eval_forward(self):
        torch.manual_seed(1)
        sel = mv.SelectionNet()
        sel.train()
        for _ in range(3):  # non-trivial running statistics
            sel(torch.randn(32, 11) * 2 + 1)
        sel.eval()
        x = torch.randn(5, 11)
        with torch.no_grad():
            want = sel(x).double()
        h = x.double()
        layers = sel.folded()
        for i, l in enumerate(layers):
            h = (h @ torch.tensor(l["weight"], dtype=torch.float64).T
                 + torch.tensor(l["bias"], dtype=torch.float64))
            if i + 1 < len(layers):
                h = h.clamp_min(0)
        np.testing.assert_allclose(torch.softmax(h, 1).numpy(), want.numpy(), atol=1e-6)


class TinyMultiViewTest(TinyRunTest):
    CONFIG = staticmethod(tiny_config)
    MAKE_CACHE = staticmethod(make_cache)

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.chunks = ChunkSet(os.path.join(cls.cache, "train"))

    def test_cache_shapes_and_reference_label(self):
        h, w = self.cfg["model"]["input"]
        self.assertEqual(len(self.chunks), 4)
        self.assertEqual(self.chunks.images.shape[1:], (4, h, w, 3))
        self.assertTrue(np.all(self.chunks.depth160 > 0))
        # The label's 40-column version agrees with depth160 at the same bearings
        # (both are floorplan ray casts of the reference frame).
        d160 = self.chunks.depth160[0]
        d40 = self.chunks.depth40[0]
        mid = 0.5 * (d160[1::4] + d160[2::4])  # columns 4m+1, 4m+2 straddle 40-column m
        self.assertLess(np.median(np.abs(mid - d40) / d40), 0.05)

    def test_tours_are_cut_into_sliding_windows(self):
        import subprocess
        from floc_train.data import synth_binary
        from floc_train.mv_data import TOUR_STRIDE, read_chunks
        raw = os.path.join(self.tmp.name, "tour")
        subprocess.run([synth_binary(), "--out", raw, "--buildings", "1", "--frames", "10",
                        "--trajectory", "t", "--width", "160", "--height", "120", "--seed", "501",
                        "--format", "f3loc", "--no-depth-images", "--quiet"], check=True)
        h, w = self.cfg["model"]["input"]
        arr = read_chunks(os.path.join(raw, "f3loc", "synth0000_00"), w, h)
        self.assertEqual(len(arr["cams"]), len(range(0, 10 - 3, TOUR_STRIDE)))
        np.testing.assert_array_equal(arr["images"][1, 0], arr["images"][0, TOUR_STRIDE])
        np.testing.assert_array_equal(arr["poses"][1, 0], arr["poses"][0, TOUR_STRIDE])

    def test_flip_mirrors_the_world(self):
        cfg = dict(self.cfg, augment={"flip": 1.0})
        b0 = ChunkBatcher(self.chunks, self.cfg, False).make([0], None)
        b1 = ChunkBatcher(self.chunks, cfg, True).make([0], np.random.default_rng(0))
        np.testing.assert_allclose(b1["target"][0].numpy(), b0["target"][0].flip(0).numpy())
        np.testing.assert_allclose(b1["rel"][0, :, 0], b0["rel"][0, :, 0])
        np.testing.assert_allclose(b1["rel"][0, :, 1:], -b0["rel"][0, :, 1:])
        # x_n channel of the flipped image is the mirrored, negated original.
        np.testing.assert_allclose(b1["image"][0, 0, 3].numpy(),
                                   -b0["image"][0, 0, 3].flip(1).numpy(), atol=1e-5)
        xn0 = mv.column_xn(b0["cams"])[0]
        xn1 = mv.column_xn(b1["cams"])[0]
        np.testing.assert_allclose(xn1.numpy(), -xn0.flip(0).numpy(), atol=1e-5)

    def test_a_few_steps_lower_the_loss(self):
        torch.manual_seed(0)
        net = build_multiview(self.cfg)
        b = ChunkBatcher(self.chunks, self.cfg, False).make([0, 1], None)
        opt = torch.optim.Adam(net.parameters(), 1e-3)
        losses = []
        for _ in range(8):
            d, _ = net.expectation(net(b["image"], b["mask"], b["cams"], b["rel"]))
            loss, _ = mv.mv_loss(d, b["target"])
            opt.zero_grad(); loss.backward(); opt.step()
            losses.append(loss.item())
        self.assertLess(losses[-1], losses[0])

    def test_shared_trunk_model_runs_one_trunk(self):
        """model.shared_trunk: the multi-view network trains on the mono run's trunk,
        frozen, and exports a fused model whose frame graph also gives the mono
        distribution (one trunk pass per fused frame); the C++ encoder matches torch on
        its fixtures when the core test binary is at hand (FLOC_CORE_TEST)."""
        import subprocess
        from floc_train.mv_train import frozen_networks, train_multiview, train_selection
        from floc_train.train import build_model
        td = os.path.join(self.tmp.name, "shared")
        os.makedirs(td)
        torch.manual_seed(4)
        h, w = self.cfg["model"]["input"]
        mono_cfg = {"name": "tiny-mono", "seed": 1,
                    "model": {"input": [h, w], "trunk": "layer3", "head_channels": 32}}
        mono = build_model(mono_cfg).train()
        b = ChunkBatcher(self.chunks, self.cfg, False).make([0, 1], None)
        with torch.no_grad():  # BatchNorm statistics off their defaults
            mono(b["image"][:, -1], b["mask"][:, -1])
        mono_run = os.path.join(td, "mono")
        os.makedirs(mono_run)
        with open(os.path.join(mono_run, "config.json"), "w") as f:
            json.dump(mono_cfg, f)
        torch.save({"model": mono.state_dict()}, os.path.join(mono_run, "best.pt"))
        cfg = dict(self.cfg, name="tiny-mv-shared",
                   model=dict(self.cfg["model"], shared_trunk=True),
                   train=dict(self.cfg["train"], iterations=4, eval_every=4, ckpt_every=4))
        with self.assertRaises(ValueError):  # sharing needs the mono run's trunk
            train_multiview(cfg, self.cache, os.path.join(td, "no-trunk"), progress=False)
        mv_run = os.path.join(td, "mv")
        r = train_multiview(cfg, self.cache, mv_run, progress=False,
                            init_trunk=os.path.join(mono_run, "best.pt"))
        self.assertTrue(r["shared_trunk"])
        trained = torch.load(os.path.join(mv_run, "last.pt"), map_location="cpu")["model"]
        start = build_multiview(cfg).state_dict()
        for k, v in mono.trunk.state_dict().items():
            if not k.startswith("layer3."):  # frozen: still the mono trunk, statistics too
                self.assertTrue(torch.equal(trained["frame.trunk." + k], v), k)
        self.assertFalse(torch.equal(trained["frame.lat2.weight"], start["frame.lat2.weight"]))
        sel_cfg = dict(cfg, name="tiny-mv-shared-selection",
                       train=dict(cfg["train"], iterations=4, eval_every=4, ckpt_every=4,
                                  batch=2, bank_windows=4))
        sel_run = os.path.join(td, "sel")
        r = train_selection(sel_cfg, self.cache, sel_run, mono_run=mono_run, mv_run=mv_run,
                            progress=False)
        self.assertTrue(r["shared_trunk"])
        out = os.path.join(td, "model")
        subprocess.run([sys.executable, os.path.join(os.path.dirname(HERE), "export_multiview.py"),
                        "--selection-run", sel_run, "--out", out], check=True,
                       stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "manifest.json")) as f:
            man = json.load(f)
        self.assertEqual(man["multiview"]["frame_mono_output"], "prob")
        # The frame graph's mono output is the mono graph's.
        img, msk = b["image"][0, 3:4].numpy(), b["mask"][0, 3:4].numpy()
        nets = {}
        for name in ("mono.onnx", "frame.onnx"):
            nets[name] = cv2.dnn.readNetFromONNX(os.path.join(out, name))
            nets[name].setInput(img, "image")
            nets[name].setInput(msk, "mask")
        want = nets["mono.onnx"].forward("prob")
        got = nets["frame.onnx"].forward(["prob", "features"])
        np.testing.assert_allclose(got[0], want, atol=1e-6)
        self.assertEqual(got[1].shape, (1, 32, 1, 160))
        # A mono run whose trunk changed since is refused: one trunk could not serve both.
        mono.trunk.conv1.weight.data += 0.01
        torch.save({"model": mono.state_dict()}, os.path.join(mono_run, "best.pt"))
        with self.assertRaises(ValueError):
            frozen_networks(mono_run=mono_run, mv_run=mv_run)
        core_test = os.environ.get("FLOC_CORE_TEST")
        if core_test:
            run = subprocess.run([core_test, "--gtest_filter=MultiFrameEncoderTest.*"],
                                 env=dict(os.environ, FLOC_FUSED_MODEL_DIR=out),
                                 capture_output=True, text=True)
            self.assertEqual(run.returncode, 0, run.stdout[-3000:])
            self.assertNotIn("SKIPPED", run.stdout)
            self.assertIn("PASSED", run.stdout)

    def test_mono_trunk_weights_load_strictly(self):
        from floc_train.model import MonoNet
        mono = MonoNet(128, 160, "layer3")
        net = build_multiview(self.cfg)
        load_trunk_prefix(net.frame.trunk, mono.trunk.state_dict())
        for k, v in net.frame.trunk.state_dict().items():
            self.assertTrue(torch.equal(v, mono.trunk.state_dict()[k]), k)
        bad = dict(mono.trunk.state_dict())
        bad.pop("layer1.0.conv1.weight")
        with self.assertRaises(ValueError):
            load_trunk_prefix(net.frame.trunk, bad)

    def test_onnx_graphs_match_opencv(self):
        from floc_train.mv_export import export_graphs
        torch.manual_seed(0)
        net = build_multiview(self.cfg)
        b = ChunkBatcher(self.chunks, self.cfg, False).make([0, 1], None)
        net.train()
        for _ in range(2):  # move BatchNorm statistics off their defaults
            net(b["image"], b["mask"], b["cams"], b["rel"])
        net.eval()
        with tempfile.TemporaryDirectory() as td:
            frame_bytes, cost_bytes = export_graphs(net, os.path.join(td, "frame.onnx"),
                                                    os.path.join(td, "cost.onnx"))
            fnet = cv2.dnn.readNetFromONNX(os.path.join(td, "frame.onnx"))
            cnet = cv2.dnn.readNetFromONNX(os.path.join(td, "cost.onnx"))
        img, msk = b["image"][0, 3:4], b["mask"][0, 3:4]
        with torch.no_grad():
            want = net.frame(img, msk).numpy()
            vol = torch.rand(1, net.cost.inc[0].in_channels, 128, 160)
            want_p = net.cost(vol).numpy()
        fnet.setInput(img.numpy(), "image"); fnet.setInput(msk.numpy(), "mask")
        got = fnet.forward("features")
        np.testing.assert_allclose(got, want, rtol=1e-3, atol=1e-4)
        cnet.setInput(vol.numpy(), "cost")
        got_p = cnet.forward("prob")
        np.testing.assert_allclose(got_p, want_p, atol=1e-5)

    def test_frozen_onnx_networks_match_torch(self):
        """floc_train.onnx_frozen runs an exported fused model's graphs (cv2.dnn) with the
        plane sweep between them: the torch networks' outputs, batch by batch."""
        import hashlib
        from floc_train.export import export_onnx
        from floc_train.model import MonoNet
        from floc_train.mv_export import export_graphs
        from floc_train.onnx_frozen import load_fused_model
        torch.manual_seed(1)
        net = build_multiview(self.cfg).eval()
        h, w = self.cfg["model"]["input"]
        mono = MonoNet(h, w, "layer3").eval()
        b = ChunkBatcher(self.chunks, self.cfg, False).make([0, 1, 2], None)
        with tempfile.TemporaryDirectory() as td:
            export_graphs(net, os.path.join(td, "frame.onnx"), os.path.join(td, "cost.onnx"))
            export_onnx(mono, os.path.join(td, "mono.onnx"))
            sha = {}
            for n in ("mono.onnx", "frame.onnx", "cost.onnx"):
                with open(os.path.join(td, n), "rb") as f:
                    sha[n] = hashlib.sha256(f.read()).hexdigest()
            man = {"kind": "fused", "onnx": "mono.onnx", "onnx_sha256": sha["mono.onnx"],
                   "input": {"height": h, "width": w}, "output": {"depths_m": net.depths.tolist()},
                   "multiview": {"frame_onnx": "frame.onnx", "frame_onnx_sha256": sha["frame.onnx"],
                                 "cost_onnx": "cost.onnx", "cost_onnx_sha256": sha["cost.onnx"]}}
            with open(os.path.join(td, "manifest.json"), "w") as f:
                json.dump(man, f)
            f_mono, f_mv, _ = load_fused_model(td)
            with torch.no_grad():
                want_mono = mono(b["image"][:, -1], b["mask"][:, -1])
                want_mv = net(b["image"], b["mask"], b["cams"], b["rel"])
            got_mono = f_mono(b["image"][:, -1], b["mask"][:, -1])
            got_mv = f_mv(b["image"], b["mask"], b["cams"], b["rel"])
            self.assertEqual(tuple(got_mono.shape), tuple(want_mono.shape))
            self.assertEqual(tuple(got_mv.shape), tuple(want_mv.shape))
            np.testing.assert_allclose(got_mono.numpy(), want_mono.numpy(), atol=1e-5)
            np.testing.assert_allclose(f_mono.expectation(got_mono)[0].numpy(),
                                       mono.expectation(want_mono)[0].numpy(), rtol=1e-4)
            np.testing.assert_allclose(got_mv.numpy(), want_mv.numpy(), atol=1e-5)
            d_got, _ = f_mv.expectation(got_mv)
            d_want, _ = net.expectation(want_mv)
            np.testing.assert_allclose(d_got.numpy(), d_want.numpy(), rtol=1e-4)
            # Without the training runs, the selection trains on the model's graphs and
            # exports a fused model that keeps them (only the selection is new).
            import subprocess
            from floc_train.mv_train import train_selection
            man.update({"format": "floc-ray-encoder-v1", "name": "tiny-fused", "version": "tiny-v0",
                        "trunk": "layer3", "matching": {"cost": "l1", "scale": 1.5}})
            man["input"].update({"rgb_mean": [0.5] * 3, "rgb_std": [0.25] * 3, "resize": "area",
                                 "channels": ["r", "g", "b", "x_n", "y_n"], "mask": True})
            man["output"].update({"name": "prob", "columns": 40})
            man["multiview"].update({"features_output": "features", "feature_channels": 32,
                                     "columns": 160, "cost_input": "cost", "cost_output": "prob"})
            with open(os.path.join(td, "manifest.json"), "w") as f:
                json.dump(man, f)
            sel_cfg = dict(self.cfg, name="tiny-mv-selection",
                           train=dict(self.cfg["train"], iterations=4, eval_every=4, ckpt_every=4,
                                      batch=2, bank_windows=4))
            run = os.path.join(td, "sel")
            r = train_selection(sel_cfg, self.cache, run, progress=False, from_model=td)
            self.assertEqual(r["from_model"], td)
            self.assertEqual(r["iterations_done"], 4)

            def export(selection_run, out):
                """export_multiview.py on a selection run; the exported manifest."""
                subprocess.run([sys.executable, os.path.join(os.path.dirname(HERE), "export_multiview.py"),
                                "--selection-run", selection_run, "--out", out], check=True,
                               stdout=subprocess.DEVNULL)
                with open(os.path.join(out, "manifest.json")) as f:
                    return json.load(f)

            out = os.path.join(td, "exported")
            exported = export(run, out)
            self.assertEqual(exported["onnx_sha256"], sha["mono.onnx"])
            self.assertEqual(exported["multiview"]["cost_onnx_sha256"], sha["cost.onnx"])
            self.assertEqual(exported["matching"], man["matching"])
            self.assertEqual(exported["training"]["from_model"], td)
            self.assertEqual(len(exported["multiview"]["selection"]), 3)
            self.assertNotEqual(exported["version"], man["version"])
            load_fused_model(out)
            # Another mono model replaces the mono half (--mono-model): the selection is
            # retrained on its outputs and the export carries its graph, the rest kept.
            torch.manual_seed(2)
            other = os.path.join(td, "other-mono")
            os.makedirs(other)
            export_onnx(MonoNet(h, w, "layer3").eval(), os.path.join(other, "mono.onnx"))
            with open(os.path.join(other, "mono.onnx"), "rb") as f:
                other_sha = hashlib.sha256(f.read()).hexdigest()
            mono_man = {"kind": "mono", "name": "other-mono", "version": "other-mono-v0",
                        "onnx": "mono.onnx", "onnx_sha256": other_sha, "input": man["input"],
                        "output": man["output"], "trunk": "layer3"}
            with open(os.path.join(other, "manifest.json"), "w") as f:
                json.dump(mono_man, f)
            run2 = os.path.join(td, "sel2")
            r = train_selection(sel_cfg, self.cache, run2, progress=False, from_model=td,
                                mono_model=other)
            self.assertEqual(r["mono_model_version"], "other-mono-v0")
            out2 = os.path.join(td, "exported2")
            swapped = export(run2, out2)
            self.assertEqual(swapped["onnx_sha256"], other_sha)
            self.assertNotEqual(other_sha, sha["mono.onnx"])
            self.assertEqual(swapped["multiview"]["frame_onnx_sha256"], sha["frame.onnx"])
            self.assertEqual(swapped["training"]["mono_model"], other)
            load_fused_model(out2)
            # A mono model whose depth hypotheses differ cannot stand in.
            from floc_train.onnx_frozen import check_mono_fits
            bad = dict(mono_man, output=dict(man["output"], depths_m=[d * 1.1 for d in man["output"]["depths_m"]]))
            with self.assertRaisesRegex(ValueError, "depth hypotheses"):
                check_mono_fits(bad, man)
            # A graph that is not the manifest's is refused.
            man["multiview"]["cost_onnx_sha256"] = "0" * 64
            with open(os.path.join(td, "manifest.json"), "w") as f:
                json.dump(man, f)
            with self.assertRaisesRegex(ValueError, "SHA-256"):
                load_fused_model(td)


if __name__ == "__main__":
    unittest.main()
