"""The 3D-prior pretraining: correspondences, PointInfoNCE, PointNet++ pieces, a tiny run.

Run: FLOC_SYNTH=build/sim/floc-synth /usr/bin/python3 -m unittest training/tests/test_pretrain.py
(ctest runs every test here as training_python_test). Bounded: well under a minute.
"""
import json
import math
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np
import torch

from floc_train import geometry
from floc_train.model import MonoNet
from floc_train.pointnet2 import ball_query, farthest_point_sample, three_nn_interpolate
from floc_train.pretrain import pretrain
from floc_train.pretrain_data import PretrainSet, make_cache
from floc_train.pretrain_model import point_info_nce
from tiny import TinyRunTest, shrunk_config


def tiny_config():
    return shrunk_config(
        "pretrain-gcvi-vsag.json", "tiny-pretrain", augment={},
        pretrain_data={"shards": 1, "buildings_per_shard": 1, "frames_per_building": 12,
                       "input": [64, 80], "min_size_m": 8, "max_size_m": 10, "step_m": [0.3, 0.3],
                       "points": 256, "pair_window": 6},
        pretrain={"batch_pairs": 2, "samples": 64, "lr": 1e-3, "warmup": 1, "iterations": 40,
                  "eval_every": 40, "ckpt_every": 20, "log_every": 1, "val_buildings_fraction": 0.0})


class SyntheticGeometryTest(unittest.TestCase):
    """Known answers: a fronto-parallel wall 2 m ahead."""

    K = np.array([50.0, 50.0, 39.5, 29.5])  # 80 x 60, pixel-centre convention

    def wall(self, z=2.0):
        return np.full((60, 80), z)

    def test_sideways_step_shifts_pixels_by_f_b_over_z(self):
        pose_i = np.eye(4)
        pose_j = np.eye(4)
        pose_j[0, 3] = 0.2  # camera j 0.2 m to the right
        uv_i, uv_j = geometry.pixel_correspondences(self.wall(), self.K, pose_i, self.wall(),
                                                    self.K, pose_j)
        self.assertGreater(len(uv_i), 0.8 * 60 * 75)
        np.testing.assert_allclose(uv_j[:, 0], uv_i[:, 0] - 50.0 * 0.2 / 2.0, atol=1e-9)
        np.testing.assert_allclose(uv_j[:, 1], uv_i[:, 1], atol=1e-9)

    def test_depth_disagreement_rejects_the_match(self):
        pose_j = np.eye(4)
        pose_j[0, 3] = 0.2
        far = self.wall(2.05)  # view j sees something 5 cm behind: not the same point
        uv_i, _ = geometry.pixel_correspondences(self.wall(), self.K, np.eye(4), far, self.K, pose_j)
        self.assertEqual(len(uv_i), 0)

    def test_occluded_points_are_not_visible(self):
        front = geometry.backproject(np.array([[10.0, 10.0], [40.0, 30.0]]), np.array([2.0, 2.0]),
                                     self.K)
        behind = front * 1.5  # the same pixels, 3 m away: hidden by the wall
        idx, uv = geometry.point_pixel_correspondences(np.vstack([front, behind]), self.wall(),
                                                       self.K)
        self.assertEqual(idx.tolist(), [0, 1])
        np.testing.assert_allclose(uv, [[10.0, 10.0], [40.0, 30.0]], atol=1e-9)

    def test_voxel_downsample_keeps_one_point_per_voxel(self):
        p = np.array([[0.001, 0.001, 0.001], [0.005, 0.002, 0.0], [0.03, 0.0, 0.0]])
        np.testing.assert_array_equal(geometry.voxel_downsample(p, 0.02), p[[0, 2]])


class InfoNceTest(unittest.TestCase):
    def test_hand_computed_value(self):
        a = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
        # logits = [[2, 0], [0, 2]] at tau 0.5: each row -log(e^2 / (e^2 + 1)).
        want = math.log(1 + math.exp(-2.0))
        self.assertAlmostEqual(point_info_nce(a, a.clone(), tau=0.5).item(), want, places=6)

    def test_identity_pairing_is_minimal(self):
        g = torch.Generator().manual_seed(3)
        a = torch.randn(16, 8, generator=g)
        base = point_info_nce(a, a, 0.07).item()
        for s in range(5):
            perm = torch.randperm(16, generator=torch.Generator().manual_seed(s + 10))
            if torch.equal(perm, torch.arange(16)):
                continue
            self.assertGreater(point_info_nce(a, a[perm], 0.07).item(), base)


class PointNetPiecesTest(unittest.TestCase):
    def setUp(self):
        self.xyz = torch.rand(2, 200, 3, generator=torch.Generator().manual_seed(1))

    def test_ball_query_matches_brute_force(self):
        centres = self.xyz[:, :10]
        got = ball_query(self.xyz, centres, 0.3, 8)
        for b in range(2):
            for m in range(10):
                d = ((self.xyz[b] - centres[b, m]) ** 2).sum(-1)
                inside = [i for i in range(200) if d[i] <= 0.09][:8]
                want = inside + [inside[0]] * (8 - len(inside))
                self.assertEqual(got[b, m].tolist(), want)

    def test_three_nn_matches_brute_force(self):
        coarse = self.xyz[:, :20]
        feat = torch.rand(2, 4, 20, generator=torch.Generator().manual_seed(2))
        got = three_nn_interpolate(self.xyz, coarse, feat)
        for b in range(2):
            for n in (0, 50, 199):
                d2 = ((coarse[b] - self.xyz[b, n]) ** 2).sum(-1)
                nn_idx = sorted(range(20), key=lambda i: float(d2[i]))[:3]
                w = torch.tensor([1.0 / (float(d2[i]) + 1e-8) for i in nn_idx])
                w = w / w.sum()
                want = sum(w[t] * feat[b, :, i] for t, i in enumerate(nn_idx))
                torch.testing.assert_close(got[b, :, n], want, rtol=1e-4, atol=1e-5)

    def test_farthest_point_sampling_is_greedy_farthest(self):
        idx = farthest_point_sample(self.xyz, 12)
        for b in range(2):
            chosen = [0]
            for _ in range(11):
                d = torch.stack([((self.xyz[b] - self.xyz[b, c]) ** 2).sum(-1) for c in chosen])
                chosen.append(int(d.min(0)[0].argmax()))
            self.assertEqual(idx[b].tolist(), chosen)


class RenderedPairTest(TinyRunTest):
    """On floc-synth renders: correspondences agree in 3D; a tiny run learns and exports a trunk."""

    CONFIG = staticmethod(tiny_config)
    MAKE_CACHE = staticmethod(make_cache)

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.data = PretrainSet(cls.cache)

    def world(self, f, uv, z):
        return geometry.transform(self.data.pose[f], geometry.backproject(uv, z, self.data.k[f]))

    def test_pairs_are_in_the_overlap_range(self):
        self.assertGreater(len(self.data.pairs), 3)
        lo, hi = self.cfg["pretrain_data"]["pair_overlap"]
        self.assertTrue(np.all((self.data.overlap >= lo) & (self.data.overlap <= hi)))

    def test_a_pixel_and_its_match_are_the_same_3d_point(self):
        i, j = self.data.pairs[0]
        di, dj = self.data.depth_m(i), self.data.depth_m(j)
        uv_i, uv_j = geometry.pixel_correspondences(di, self.data.k[i], self.data.pose[i], dj,
                                                    self.data.k[j], self.data.pose[j])
        self.assertGreater(len(uv_i), 100)
        zi = di[uv_i[:, 1].astype(int), uv_i[:, 0].astype(int)]
        zj = geometry.sample_depth(dj, uv_j)
        gap = np.linalg.norm(self.world(i, uv_i, zi) - self.world(j, uv_j, zj), axis=1)
        # |z_j - D_j| <= 2 cm along j's ray; the ray's length per metre of z is <= 1.6 here.
        self.assertLess(gap.max(), 0.02 * 1.6)
        self.assertLess(np.median(gap), 0.005)

    def test_a_point_projects_onto_the_pixel_that_sees_it(self):
        f = int(self.data.pairs[0, 0])
        pts = np.asarray(self.data.points[f], np.float64)
        idx, uv = geometry.point_pixel_correspondences(pts, self.data.depth_m(f), self.data.k[f])
        self.assertGreater(len(idx), 10)
        self.assertLess(len(idx), len(pts))  # the chunk holds points this view cannot see
        z = geometry.sample_depth(self.data.depth_m(f), uv)
        seen = geometry.backproject(uv, z, self.data.k[f])
        self.assertLess(np.linalg.norm(seen - pts[idx], axis=1).max(), 0.02 * 1.6)

    def test_a_few_iterations_lower_the_loss_and_the_trunk_loads_strictly(self):
        run = os.path.join(self.tmp.name, "run")
        r = pretrain(self.cfg, self.cache, run, progress=False)
        self.assertEqual(r["iterations_done"], 40)
        with open(os.path.join(run, "metrics.jsonl")) as f:
            rows = [json.loads(line) for line in f]
        train_rows = [x for x in rows if x["kind"] == "train"]
        first = np.mean([x["loss"] for x in train_rows[:8]])
        last = np.mean([x["loss"] for x in train_rows[-8:]])
        self.assertLess(last, 0.9 * first)
        self.assertTrue(all("gcvi" in x and "vsag" in x for x in train_rows))
        trunk = torch.load(os.path.join(run, "trunk.pt"))
        net = MonoNet(64, 80, "layer3")
        missing = net.trunk.load_state_dict(trunk, strict=True)
        self.assertEqual((missing.missing_keys, missing.unexpected_keys), ([], []))
        for k, v in net.trunk.state_dict().items():
            self.assertTrue(torch.equal(v, trunk[k]), k)
        # Resume: a finished run does nothing more and reports the same count.
        self.assertEqual(pretrain(self.cfg, self.cache, run, progress=False)["iterations_done"], 40)


if __name__ == "__main__":
    unittest.main()
