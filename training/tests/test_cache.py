"""Keyed caches (floc_train.cache): reuse, rebuild on a new key, no KEY after a failed build.

Run: /usr/bin/python3 -m unittest training/tests/test_cache.py (milliseconds).
"""
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np

from floc_train.cache import keyed_cache, read_key, save_array


class KeyedCacheTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = os.path.join(self.tmp.name, "cache")
        self.builds = 0

    def tearDown(self):
        self.tmp.cleanup()

    def build(self, d):
        self.builds += 1
        save_array(d, "x", np.arange(self.builds))

    def test_reuses_a_finished_cache_with_the_same_key(self):
        keyed_cache(self.dir, "k1", self.build)
        keyed_cache(self.dir, "k1", self.build)
        self.assertEqual(self.builds, 1)
        self.assertEqual(read_key(self.dir), "k1")

    def test_rebuilds_when_the_key_changes(self):
        keyed_cache(self.dir, "k1", self.build)
        keyed_cache(self.dir, "k2", self.build)
        self.assertEqual(self.builds, 2)
        self.assertEqual(read_key(self.dir), "k2")
        np.testing.assert_array_equal(np.load(os.path.join(self.dir, "x.npy")), [0, 1])

    def test_a_failed_build_leaves_no_key_and_is_retried(self):
        keyed_cache(self.dir, "k1", self.build)

        def fail(d):
            raise RuntimeError("generator died")

        with self.assertRaises(RuntimeError):
            keyed_cache(self.dir, "k2", fail)
        # The old key is gone too: the directory no longer claims to hold either cache.
        self.assertIsNone(read_key(self.dir))
        keyed_cache(self.dir, "k1", self.build)
        self.assertEqual(self.builds, 2)

    def test_save_array_leaves_no_temporary(self):
        os.makedirs(self.dir)
        save_array(self.dir, "a", np.ones(3, np.float32))
        self.assertEqual(sorted(os.listdir(self.dir)), ["a.npy"])


if __name__ == "__main__":
    unittest.main()
