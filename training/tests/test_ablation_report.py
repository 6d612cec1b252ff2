"""training/ablation_report.py on made-up cells: means and spreads, the goal
verdicts, the compute-matched control, and the in-place section update."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import ablation_report as rep  # noqa: E402


def cell(encoder, regime, seed, sr_1m, iterations=1000):
    sf = {"frames": 900, "sr_0_1m": 0.01, "sr_0_5m": 0.1, "sr_1m": sr_1m, "sr_1m_30deg": sr_1m}
    return {"encoder": encoder, "regime": regime, "seed": seed, "finetune_iterations": iterations,
            "matching": {"cost": "l1", "scale": 1.5},
            "suite": {"single_frame": sf,
                      "tracking": {"sr_1m": 0.9, "sr_0_5m": 0.6, "rmse_all_m": 0.4,
                                   "rmse_succ_m": 0.3, "segments": 36},
                      "false_tracking_rate": 0.0}}


class AblationReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.cells = os.path.join(self.tmp.name, "cells")
        os.makedirs(self.cells)
        made = [cell("scratch", "low", s, v) for s, v in ((1, 0.14), (2, 0.12), (3, 0.16))]
        made += [cell("gcvi-vsag", "low", s, v) for s, v in ((1, 0.25), (2, 0.26), (3, 0.27))]
        made += [cell("scratch", "full", s, v) for s, v in ((1, 0.13), (2, 0.13), (3, 0.13))]
        made += [cell("gcvi-vsag", "full", s, v) for s, v in ((1, 0.15), (2, 0.10), (3, 0.20))]
        made += [cell("scratch-long", "low", 1, 0.17, iterations=7000)]
        for c in made:
            with open(os.path.join(self.cells, f"{c['encoder']}-{c['regime']}-s{c['seed']}.json"), "w") as f:
                json.dump(c, f)

    def tearDown(self):
        self.tmp.cleanup()

    def test_rows_verdicts_and_control(self):
        rows = rep.summarise(rep.load(self.cells))
        by = {(r["encoder"], r["regime"]): r for r in rows}
        self.assertAlmostEqual(by[("scratch", "low")]["sr_1m"][0], 14.0)
        self.assertAlmostEqual(by[("scratch", "low")]["sr_1m"][1], 2.0)  # sample std
        self.assertEqual([r["encoder"] for r in rows if r["regime"] == "low"],
                         ["scratch", "gcvi-vsag", "scratch-long"])
        text = rep.results_section(rows, cell_dir=self.cells, matching_manifest="/nonexistent")
        # low: +12 points >= 10; full: +2 points within a spread of 5.
        self.assertIn("single-frame SR@1m +12.0 points (goal at least +10 points): met.", text)
        self.assertIn("+2.0 points against a seed\n  spread (the larger std) of 5.0", text)
        self.assertIn("(goal more than the seed spread): not met.", text)
        self.assertIn("scratch fine-tuned 7,000 iterations", text)
        self.assertIn("GCVI + VSAG is 9.0 points above it", text)
        self.assertIn("| low | scratch, compute-matched | 1 |", text)

    def test_a_control_above_the_priors_is_said_to_be_above(self):
        with open(os.path.join(self.cells, "scratch-long-low-s1.json"), "w") as f:
            json.dump(cell("scratch-long", "low", 1, 0.30, iterations=7000), f)
        text = rep.results_section(rep.summarise(rep.load(self.cells)), cell_dir=self.cells,
                                   matching_manifest="/nonexistent")
        self.assertIn("GCVI + VSAG is 4.0 points below it", text)

    def test_update_doc_replaces_only_the_section(self):
        doc = os.path.join(self.tmp.name, "results.md")
        with open(doc, "w") as f:
            f.write("# r\n\n## Learned\n\n### Column errors\n\nkeep A\n\n" + rep.SECTION +
                    "\n\nold table\n\n### Latency in flocd\n\nkeep B\n")
        rep.update_doc(doc, rep.SECTION + "\n\nnew table\n\n")
        with open(doc) as f:
            text = f.read()
        self.assertIn("keep A", text)
        self.assertIn("new table", text)
        self.assertNotIn("old table", text)
        self.assertTrue(text.endswith("### Latency in flocd\n\nkeep B\n"))


if __name__ == "__main__":
    unittest.main()
