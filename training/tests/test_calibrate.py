"""The matching calibration's choice rule (training/calibrate_matching.py choose / rows_from).

Run: /usr/bin/python3 -m unittest training/tests/test_calibrate.py (ctest runs it as part of
training_python_test). No evaluation runs here: the rows are made up.
"""
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import calibrate_matching as cm  # noqa: E402


def row(name, sr=1.0, rmse=0.2, to_1m=10, reported=20, single=0.3, spacing=10.0, k=1):
    return {"name": name, "tracking_sr_1m": sr, "tracking_rmse_all_m": rmse,
            "median_frames_to_converge_1m": to_1m, "median_frames_to_reported_tracking": reported,
            "single_sr_1m": single, "ray_spacing_deg": spacing, "range_scale_samples": k}


class ChooseTest(unittest.TestCase):
    def test_best_tracking_among_the_cells_that_converge_in_time(self):
        rows = [row("fast", rmse=0.25, to_1m=8, reported=18),
                row("precise", rmse=0.20, to_1m=11, reported=20),
                row("slow", rmse=0.10, to_1m=13, reported=19)]  # 13 > 1.5 x 8
        self.assertEqual(cm.choose(rows)["name"], "precise")

    def test_a_cell_whose_sessions_report_tracking_late_is_not_chosen(self):
        # The estimate converges in time, but the status says "tracking" 1.53 x later
        # than the fastest cell's (the fused model's scale-1 cell, 2026-12-18).
        rows = [row("soft", rmse=0.208, to_1m=11, reported=27.5),
                row("sharper", rmse=0.233, to_1m=9, reported=20.5),
                row("sharpest", rmse=0.251, to_1m=8, reported=18)]
        self.assertEqual(cm.choose(rows)["name"], "sharper")
        # Without that guard the softer cell would win on RMSE.
        for r in rows:
            r["median_frames_to_reported_tracking"] = None
        self.assertEqual(cm.choose(rows)["name"], "soft")

    def test_never_reporting_segments_count_as_longer_than_the_segment(self):
        segs = [{"frames_to_reported_tracking": None, "errors_m": [0.0] * 100},
                {"frames_to_reported_tracking": 12, "errors_m": [0.0] * 100},
                {"frames_to_reported_tracking": None, "errors_m": [0.0] * 100}]
        self.assertEqual(cm._median_frames(segs, "frames_to_reported_tracking"), 101)


if __name__ == "__main__":
    unittest.main()
