"""floc_train.atomic: a write replaces the whole file or nothing."""
import json
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import torch  # noqa: E402

from floc_train.atomic import save_torch, write_json, write_text  # noqa: E402


class AtomicWriteTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.tmp.name, "result.json")

    def tearDown(self):
        self.tmp.cleanup()

    def test_json_round_trips_and_leaves_no_temporary(self):
        write_json(self.path, {"sr_1m": 0.25, "seeds": [1, 2]})
        with open(self.path) as f:
            self.assertEqual(json.load(f), {"sr_1m": 0.25, "seeds": [1, 2]})
        self.assertEqual(os.listdir(self.tmp.name), ["result.json"])

    def test_a_failed_write_keeps_the_old_file(self):
        write_text(self.path, "old\n")
        with self.assertRaises(TypeError):
            write_json(self.path, {"not serialisable": object()})
        with open(self.path) as f:
            self.assertEqual(f.read(), "old\n")
        self.assertEqual(os.listdir(self.tmp.name), ["result.json"])

    def test_torch_checkpoint_replaces_the_old_one(self):
        path = os.path.join(self.tmp.name, "last.pt")
        save_torch({"iteration": 1}, path)
        save_torch({"iteration": 2}, path)
        self.assertEqual(torch.load(path)["iteration"], 2)
        self.assertEqual(os.listdir(self.tmp.name), ["last.pt"])


if __name__ == "__main__":
    unittest.main()
