"""What the training tests share: a committed config shrunk to a tiny run, and
a test base class that builds that run's data cache once per class in a
temporary directory (floc-synth renders it: seconds)."""
import json
import os
import tempfile
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIGS = os.path.join(os.path.dirname(HERE), "configs")


def shrunk_config(config_file, name, **sections):
    """training/configs/<config_file> renamed 'name', each keyword's dict merged into
    that section ({} replaces it when given empty, e.g. augment={})."""
    with open(os.path.join(CONFIGS, config_file)) as f:
        cfg = json.load(f)
    cfg["name"] = name
    for section, values in sections.items():
        if values:
            cfg[section].update(values)
        else:
            cfg[section] = {}
    return cfg


class TinyRunTest(unittest.TestCase):
    """Subclasses set CONFIG (a function returning the tiny config) and MAKE_CACHE
    (the data module's make_cache); setUpClass leaves cls.cfg, cls.cache, cls.tmp."""

    CONFIG = None
    MAKE_CACHE = None

    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(2)
        cls.tmp = tempfile.TemporaryDirectory()
        cls.cfg = cls.CONFIG()
        cls.cache = cls.MAKE_CACHE(cls.cfg, os.path.join(cls.tmp.name, "cache"), progress=False)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()
