"""training/model_card.py: the config a run came from, the scratch comparison read from a
suite run, and the Encoder section of a model fine-tuned from a pretrained trunk."""
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))

import model_card as mc  # noqa: E402


def experiment(name, sr_1m, rmse):
    return {"name": name,
            "single_frame": {"refined": {"sr_1m": sr_1m}},
            "sequences": {"refined": {"rmse_all_m": rmse}}}


class ModelCardTest(unittest.TestCase):
    def setUp(self):
        # model_card reads repository-relative paths, as when run from the repository root.
        self.cwd = os.getcwd()
        os.chdir(REPO)

    def tearDown(self):
        os.chdir(self.cwd)

    def test_config_path_finds_the_config_by_its_name(self):
        self.assertEqual(mc.config_path("floc-mono-v1"), "training/configs/mono.json")
        self.assertIn("<the config named nope>", mc.config_path("nope"))

    def test_a_second_schedule_descends_from_its_parents_trunk(self):
        # mono-3d-24k starts from floc-mono-3d-16k's checkpoint, which was fine-tuned from
        # the GCVI + VSAG trunk: the trunk is found through the parent's config.
        child = {"name": "child", "init_model": "out/train/floc-mono-3d-16k/best.pt"}
        self.assertEqual(mc.parent_run(child), "floc-mono-3d-16k")
        self.assertEqual(mc.pretrained_trunk(child), "out/pretrain/pretrain-gcvi-vsag/trunk.pt")
        self.assertIsNone(mc.pretrained_trunk({"name": "floc-mono-v1"}))
        orphan = {"name": "orphan", "init_model": "out/train/no-such-run/best.pt"}
        self.assertIsNone(mc.pretrained_trunk(orphan))

    def test_the_budget_counts_every_earlier_schedule(self):
        # A run on top of floc-mono-3d-24k (8,000 iterations on top of floc-mono-3d-16k's
        # 16,000): its budget counts all three schedules; a missing link gives None.
        import json
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            def manifest(init):
                with open(os.path.join(d, "manifest.json"), "w") as f:
                    json.dump({"training": {"result": {
                        "iterations_done": 100, "train_frames": 5,
                        "init_model": {"path": init}}}}, f)
            manifest("out/train/floc-mono-3d-24k/best.pt")
            self.assertEqual(mc.training_budget(d), (100 + 8000 + 16000, 5))
            manifest("out/train/no-such-run/best.pt")
            self.assertIsNone(mc.training_budget(d))

    def test_scratch_comparison_needs_both_experiments(self):
        ev = {"experiments": [experiment("mono-l1", 0.40, 0.25),
                              experiment("mono-l1-scratch", 0.36, 0.27)]}
        pair = mc.scratch_comparison(ev)
        self.assertEqual(pair["single"], (0.36, 0.40))  # (scratch, this model)
        self.assertEqual(pair["tracking"], (0.27, 0.25))
        self.assertIsNone(mc.scratch_comparison({"experiments": ev["experiments"][:1]}))
        self.assertIsNone(mc.scratch_comparison(None))

    def test_encoder_section_of_a_pretrained_model_states_the_comparison(self):
        out = []
        pair = {"scratch": "models/scratch", "single": (0.36, 0.40), "tracking": (0.27, 0.25),
                "source": "a suite run"}
        mc.encoder_section(out.append, {"init_trunk": "out/pretrain/pretrain-gcvi-vsag/trunk.pt"}, pair)
        text = "\n".join(out)
        self.assertIn("pretrain-gcvi-vsag", text)
        self.assertIn("36.0 %", text)
        self.assertIn("40.0 %", text)
        self.assertIn("models/scratch", text)


if __name__ == "__main__":
    unittest.main()
