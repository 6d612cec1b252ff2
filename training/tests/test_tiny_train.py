"""A tiny end-to-end training run: data from floc-synth, a few iterations whose loss
falls, a resume from the checkpoint, and an export that OpenCV imports and agrees with.

Run: FLOC_SYNTH=build/sim/floc-synth /usr/bin/python3 -m unittest discover -s training/tests
(ctest runs it as training_python_test). Bounded: about a minute on 2 cores.
"""
import json
import os
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import cv2
import numpy as np
import torch

from floc_train.data import REPO, FrameSet, make_cache
from floc_train.onnx_frozen import FrozenMono
from floc_train.onnx_import import mono_state_from_onnx
from floc_train.selection import checkpoint_state
from floc_train.train import build_model, train
from tiny import TinyRunTest, shrunk_config


def tiny_config():
    cfg = shrunk_config(
        "mono.json", "tiny", augment={},
        data={"train_shards": 1, "val_shards": 1, "buildings_per_shard": 1, "frames_per_building": 8,
              "min_size_m": 8, "max_size_m": 10, "aspects": [[160, 120]], "trajectories": ["t"]},
        train={"batch": 4, "lr": 1e-3, "warmup": 1, "iterations": 30, "eval_every": 30,
               "ckpt_every": 10, "log_every": 1, "val_frames": 8})
    cfg["model"]["input"] = [64, 80]
    return cfg


class TinyTrainTest(TinyRunTest):
    CONFIG = staticmethod(tiny_config)
    MAKE_CACHE = staticmethod(make_cache)

    def test_cache_is_consistent_and_reused(self):
        fs = FrameSet(os.path.join(self.cache, "train"))
        self.assertEqual(len(fs), 8)
        self.assertEqual(fs.images.shape[1:], (64, 80, 3))
        self.assertTrue(np.all(fs.depth40 > 0))
        key = open(os.path.join(self.cache, "KEY")).read()
        mtime = os.path.getmtime(os.path.join(self.cache, "train", "images.npy"))
        make_cache(self.cfg, self.cache, progress=False)
        self.assertEqual(open(os.path.join(self.cache, "KEY")).read(), key)
        self.assertEqual(os.path.getmtime(os.path.join(self.cache, "train", "images.npy")), mtime)

    def test_loss_falls_resumes_and_exports(self):
        run = os.path.join(self.tmp.name, "run")
        # Stop after 10 iterations, then resume to 30: the checkpoint carries on.
        r1 = train(self.cfg, self.cache, run, progress=False, max_iterations=10)
        self.assertEqual(r1["iterations_done"], 10)
        r2 = train(self.cfg, self.cache, run, progress=False)
        self.assertEqual(r2["iterations_done"], 30)
        logs = [json.loads(l) for l in open(os.path.join(run, "metrics.jsonl"))]
        its = [l["iteration"] for l in logs if l["kind"] == "train"]
        self.assertEqual(its, list(range(1, 31)))
        loss = [l["loss"] for l in logs if l["kind"] == "train"]
        # A 4-frame batch is noisy: compare the means of the first and last 5 steps.
        self.assertLess(np.mean(loss[-5:]), 0.8 * np.mean(loss[:5]))
        out = os.path.join(self.tmp.name, "model")
        subprocess.run([sys.executable, os.path.join(os.path.dirname(HERE), "export_mono.py"),
                        "--run-dir", run, "--out", out], check=True)
        man = json.load(open(os.path.join(out, "manifest.json")))
        self.assertEqual(man["format"], "floc-ray-encoder-v1")
        self.assertEqual(len(man["output"]["depths_m"]), 128)
        fx = json.load(open(os.path.join(out, "fixtures.json")))
        self.assertGreater(len(fx["fixtures"]), 0)
        net = cv2.dnn.readNetFromONNX(os.path.join(out, "mono.onnx"))
        self.assertFalse(net.empty())

    def test_second_schedule_from_a_checkpoint_with_a_weight_average(self):
        first = os.path.join(self.tmp.name, "first")
        train(self.cfg, self.cache, first, progress=False, max_iterations=10)
        init = os.path.join(first, "last.pt")
        cfg = json.loads(json.dumps(self.cfg))
        cfg["name"] = "tiny-second"
        cfg["train"].update({"iterations": 12, "eval_every": 6, "ema_decay": 0.9})
        run = os.path.join(self.tmp.name, "second")
        # Interrupted after 6 iterations and resumed: the average is restored too.
        train(cfg, self.cache, run, progress=False, max_iterations=6, init_model=init)
        r = train(cfg, self.cache, run, progress=False, init_model=init)
        self.assertEqual(r["iterations_done"], 12)
        self.assertEqual(r["init_model"]["path"], os.path.relpath(init, REPO))
        with open(os.path.join(run, "metrics.jsonl")) as f:
            vals = [v for v in map(json.loads, f) if v["kind"] == "val"]
        self.assertEqual([(v["iteration"], v["weights"]) for v in vals],
                         [(6, "weights"), (6, "average"), (12, "weights"), (12, "average")])
        best = torch.load(os.path.join(run, "best.pt"), map_location="cpu")
        self.assertEqual(best["val"]["val_median_abs_m"],
                         min(v["val_median_abs_m"] for v in vals))
        # The average trails the weights: after 12 steps at decay 0.9 it differs from both
        # the starting checkpoint and the final weights.
        last = torch.load(os.path.join(run, "last.pt"), map_location="cpu")
        start = torch.load(init, map_location="cpu")["model"]
        k = next(k for k, v in last["model"].items() if v.is_floating_point() and v.numel() > 100)
        self.assertFalse(torch.equal(last["ema"][k], last["model"][k]))
        self.assertFalse(torch.equal(last["ema"][k], start[k]))
        # The three exportable checkpoints by name; the first run kept no average.
        self.assertTrue(torch.equal(checkpoint_state(run, "last-average")[0][k], last["ema"][k]))
        self.assertTrue(torch.equal(checkpoint_state(run, "last")[0][k], last["model"][k]))
        self.assertTrue(torch.equal(checkpoint_state(run, "best")[0][k], best["model"][k]))
        with self.assertRaisesRegex(ValueError, "no weight average"):
            checkpoint_state(first, "last-average")

    def test_extra_training_caches_join_the_training_split(self):
        # The same cache twice stands in for a second cache of fresh buildings
        # (test_union.py checks the rows); validation stays on the first cache's.
        n = len(FrameSet(os.path.join(self.cache, "train")))
        run = os.path.join(self.tmp.name, "extra")
        r = train(self.cfg, self.cache, run, progress=False, max_iterations=3,
                  extra_train_dirs=[self.cache])
        self.assertEqual(r["train_frames"], 2 * n)
        self.assertEqual(r["val_frames_total"], len(FrameSet(os.path.join(self.cache, "val"))))
        self.assertEqual(r["train_caches"], ["cache", "cache"])

    def test_selection_data_replaces_the_validation_split(self):
        # Another cache (other buildings: data seed 7, 2 validation shards) selects the
        # checkpoints; the run's own training split is unchanged.
        sel = json.loads(json.dumps(self.cfg))
        sel.update({"name": "sel", "seed": 7})
        sel["data"]["val_shards"] = 2
        sel_dir = make_cache(sel, os.path.join(self.tmp.name, "sel"), progress=False)
        n_val = len(FrameSet(os.path.join(sel_dir, "val")))
        self.assertEqual(n_val, 16)
        run = os.path.join(self.tmp.name, "selected")
        r = train(self.cfg, self.cache, run, progress=False, max_iterations=3, val_dir=sel_dir)
        self.assertEqual(r["val_frames_total"], n_val)
        self.assertEqual(r["val_cache"], "sel")
        self.assertEqual(r["train_frames"], len(FrameSet(os.path.join(self.cache, "train"))))
        # A selection cache of another input size is refused before any training.
        other = json.loads(json.dumps(sel))
        other.update({"name": "other"})
        other["model"]["input"] = [48, 64]
        other_dir = make_cache(other, os.path.join(self.tmp.name, "other"), progress=False)
        with self.assertRaisesRegex(ValueError, "another model input"):
            train(self.cfg, self.cache, os.path.join(self.tmp.name, "refused"), progress=False,
                  max_iterations=1, val_dir=other_dir)

    def test_a_schedule_from_an_exported_graph_starts_where_the_graph_is(self):
        # A run's export is the only thing a later session has; the network rebuilt from
        # its ONNX graph (BatchNorms folded) must compute what the graph computes, and a
        # schedule on top of it keeps those BatchNorms' statistics fixed.
        first = os.path.join(self.tmp.name, "exported-run")
        train(self.cfg, self.cache, first, progress=False, max_iterations=10)
        out = os.path.join(self.tmp.name, "exported")
        subprocess.run([sys.executable, os.path.join(os.path.dirname(HERE), "export_mono.py"),
                        "--run-dir", first, "--checkpoint", "last", "--out", out,
                        "--no-fixtures"], check=True, stdout=subprocess.DEVNULL)
        graph = os.path.join(out, "mono.onnx")
        net = build_model(self.cfg)
        net.load_state_dict(mono_state_from_onnx(graph, net))
        net.eval()
        frozen = FrozenMono(graph, net.depths)
        g = torch.Generator().manual_seed(5)
        image = torch.randn(2, 5, 64, 80, generator=g)
        mask = (torch.rand(2, 1, 64, 80, generator=g) > 0.2).float()
        with torch.no_grad():
            ours = net.expectation(net(image, mask))[0]
        theirs = frozen.expectation(frozen(image, mask))[0]
        self.assertLess(float(((ours - theirs).abs() / theirs).max()), 1e-4)
        # select_checkpoint.py --baseline-model scores the graph as its run's checkpoint.
        import select_checkpoint
        cfg_shipped, state = select_checkpoint.shipped_candidate(out)
        from_graph = select_checkpoint.score(cfg_shipped, state, self.cache)
        from_run = select_checkpoint.score(self.cfg, checkpoint_state(first, "last")[0], self.cache)
        self.assertAlmostEqual(from_graph["shard_median_mean"], from_run["shard_median_mean"],
                               delta=1e-4 * from_run["shard_median_mean"])
        # The folded BatchNorms are identities that batch statistics would break.
        cfg = json.loads(json.dumps(self.cfg))
        cfg["name"] = "tiny-from-graph"
        cfg["train"].update({"iterations": 4, "eval_every": 4})
        with self.assertRaisesRegex(ValueError, "freeze_bn"):
            train(cfg, self.cache, os.path.join(self.tmp.name, "refused-graph"), progress=False,
                  init_onnx=graph)
        cfg["train"]["freeze_bn"] = True
        run = os.path.join(self.tmp.name, "from-graph")
        r = train(cfg, self.cache, run, progress=False, init_onnx=graph)
        self.assertEqual(r["init_onnx"]["path"], os.path.relpath(graph, REPO))
        last = torch.load(os.path.join(run, "last.pt"), map_location="cpu")["model"]
        start = mono_state_from_onnx(graph, build_model(cfg))
        self.assertTrue(torch.equal(last["trunk.bn1.running_var"], start["trunk.bn1.running_var"]))
        self.assertTrue(torch.equal(last["head.norm.running_mean"],
                                    start["head.norm.running_mean"]))
        self.assertFalse(torch.equal(last["trunk.conv1.weight"], start["trunk.conv1.weight"]))


if __name__ == "__main__":
    unittest.main()
