"""floc_train.selection: a config's "selection_data" entry is checked before any data is made."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from floc_train.data import REPO
from floc_train.selection import selection_data_config
from tiny import CONFIGS


def config(name):
    with open(os.path.join(CONFIGS, name)) as f:
        return json.load(f)


class SelectionDataTest(unittest.TestCase):
    def test_absent_means_the_runs_own_validation_split(self):
        self.assertIsNone(selection_data_config(config("mono-3d-32k.json"), REPO))

    def test_the_wide_set_fits_the_shipped_input_and_holds_out_other_buildings(self):
        cfg = config("mono-3d-32k.json")
        cfg["selection_data"] = "training/configs/val-wide.json"
        sel = selection_data_config(cfg, REPO)
        self.assertEqual(sel["name"], "floc-val-wide")
        self.assertEqual(sel["model"]["input"], cfg["model"]["input"])
        # Validation seeds are 500000 + 1000 * seed + shard: another seed, other buildings.
        self.assertNotIn(sel["seed"], {cfg["seed"]} | {e["seed"] for e in cfg["extra_train_data"]})
        self.assertGreaterEqual(sel["data"]["val_shards"], 12 * cfg["data"]["val_shards"])

    def test_bad_entries_name_what_is_wrong(self):
        cfg = config("mono-3d-32k.json")
        for ref, msg in ((3, "relative to the repository"), ("/etc/x.json", "relative"),
                         ("training/configs/none.json", "does not exist")):
            cfg["selection_data"] = ref
            with self.assertRaisesRegex(ValueError, msg):
                selection_data_config(cfg, REPO)
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "c"))
            other = config("val-wide.json")
            other["model"]["input"] = [96, 128]
            with open(os.path.join(d, "c", "v.json"), "w") as f:
                json.dump(other, f)
            cfg["selection_data"] = "c/v.json"
            with self.assertRaisesRegex(ValueError, "caches frames at"):
                selection_data_config(cfg, d)
            own = config("val-wide.json")
            own["name"] = cfg["cache_name"]
            with open(os.path.join(d, "c", "v.json"), "w") as f:
                json.dump(own, f)
            with self.assertRaisesRegex(ValueError, "own data"):
                selection_data_config(cfg, d)


if __name__ == "__main__":
    unittest.main()
