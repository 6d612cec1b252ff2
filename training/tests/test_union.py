"""Extra training caches (floc_train.union): the derived configs and their checks, and
several frame sets read as one, row for row as their concatenation.

Run: /usr/bin/python3 -m unittest training/tests/test_union.py (milliseconds).
"""
import json
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

import numpy as np

from floc_train.data import cache_key
from floc_train.union import FrameUnion, extra_data_configs
from tiny import shrunk_config


class FakeSet:
    """A FrameSet's attributes over in-memory arrays."""

    def __init__(self, n, offset, scene="train000-s0"):
        self.images = (np.arange(n * 2 * 3 * 3, dtype=np.uint8).reshape(n, 2, 3, 3) + offset)
        self.masks = np.full((n, 2, 3), offset, np.uint8)
        self.depth40 = np.full((n, 40), float(offset), np.float32)
        self.cams = np.full((n, 6), float(offset), np.float32)
        self.meta = {"frames": [{"scene": scene}] * n, "shards": [{"shard": 0}]}

    def __len__(self):
        return len(self.depth40)


class FrameUnionTest(unittest.TestCase):
    def test_rows_are_the_concatenation_in_any_order(self):
        sets = [FakeSet(5, 0), FakeSet(3, 100), FakeSet(4, 50)]
        u = FrameUnion(sets)
        self.assertEqual(len(u), 12)
        idx = np.array([11, 0, 5, 7, 4, 8, 5])
        np.testing.assert_array_equal(u.images[idx],
                                      np.concatenate([s.images for s in sets])[idx])
        np.testing.assert_array_equal(u.masks[idx], np.concatenate([s.masks for s in sets])[idx])
        np.testing.assert_array_equal(u.depth40[idx][:, 0], [50, 0, 100, 100, 0, 50, 100])
        np.testing.assert_array_equal(u.images[6], sets[1].images[1])
        with self.assertRaises(IndexError):
            u.images[np.array([12])]

    def test_scene_names_stay_distinct_across_caches(self):
        u = FrameUnion([FakeSet(2, 0), FakeSet(2, 1)])
        self.assertEqual(len({fr["scene"] for fr in u.meta["frames"]}), 2)
        self.assertEqual(u.meta["frames"][0]["scene"], "train000-s0")

    def test_sets_of_another_input_size_are_refused(self):
        other = FakeSet(2, 0)
        other.images = np.zeros((2, 4, 3, 3), np.uint8)
        with self.assertRaisesRegex(ValueError, "frame shape"):
            FrameUnion([FakeSet(2, 0), other])


class ExtraDataConfigsTest(unittest.TestCase):
    def cfg(self, extra):
        c = shrunk_config("mono-3d-24k.json", "run")
        c["extra_train_data"] = extra
        return c

    def test_same_data_other_seed_and_cache(self):
        c = self.cfg([{"seed": 7, "cache_name": "more"}])
        (sub,) = extra_data_configs(c)
        self.assertEqual((sub["name"], sub["seed"], sub["data"]), ("more", 7, c["data"]))
        for k in ("cache_name", "init_model", "extra_train_data", "train_seed"):
            self.assertNotIn(k, sub)
        self.assertNotEqual(cache_key(sub), cache_key(c))
        self.assertEqual(extra_data_configs(shrunk_config("mono.json", "plain")), [])

    def test_bad_entries_name_what_is_wrong(self):
        for extra, message in (
                ([{"seed": 7}], "exactly the keys"),
                ([{"seed": "7", "cache_name": "a"}], r"\.seed"),
                ([{"seed": 1, "cache_name": "a"}], "already used"),   # the config's own seed
                ([{"seed": 7, "cache_name": "a"}, {"seed": 7, "cache_name": "b"}], "already used"),
                ([{"seed": 7, "cache_name": "floc-mono-3d-16k"}], r"cache_name.*already used"),
                ([{"seed": 7, "cache_name": "../x"}], r"cache_name")):
            with self.subTest(extra=json.dumps(extra)):
                with self.assertRaisesRegex(ValueError, message):
                    extra_data_configs(self.cfg(extra))

    def test_the_shipped_config_names_a_fresh_cache(self):
        with open(os.path.join(os.path.dirname(HERE), "configs", "mono-3d-32k.json")) as f:
            (sub,) = extra_data_configs(json.load(f))
        self.assertEqual(sub["seed"], 2)


if __name__ == "__main__":
    unittest.main()
