#!/usr/bin/env python3
"""Tests of eval/results_doc.py's plan-versus-reality section (pooling of building sets)."""
import json
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import results_doc  # noqa: E402


def row(plan, segments, tracking, false_tracking, rmse=1.0):
    return {"plan": plan, "segments": segments, "single_sr_1m": 0.5, "tracking_sr_1m": tracking,
            "rmse_all_m": rmse, "right_tracking_of_all": 0.4,
            "false_tracking_of_all": false_tracking}


def run(first, rows):
    return {"first_building": first, "wall_s": 1.0, "command": "floc-plan-bench", "rows": rows}


class PlanSectionTest(unittest.TestCase):
    def test_pools_segment_weighted_in_first_run_order(self):
        runs = [run(0, [row("exact", 24, 1.0, 0.0), row("walls-20", 24, 0.75, 0.02, rmse=2.0)]),
                run(2, [row("walls-20", 72, 0.95, 0.0, rmse=0.0), row("exact", 72, 0.5, 0.0)])]
        pooled = results_doc.pool_plan_rows(runs)
        self.assertEqual([p for p, _, _ in pooled], ["exact", "walls-20"])
        plan, walls, per_set = pooled[1]
        self.assertEqual(walls["segments"], 96)
        self.assertAlmostEqual(walls["tracking_sr_1m"], (24 * 0.75 + 72 * 0.95) / 96)
        self.assertAlmostEqual(walls["rmse_all_m"], 0.5)  # mean of segment tail RMSEs
        self.assertAlmostEqual(walls["false_tracking_of_all"], 0.005)
        self.assertEqual(len(per_set), 2)

    def test_section_states_each_goal_against_the_figures(self):
        runs = [run(0, [row("walls-20", 24, 0.875, 0.0)]), run(2, [row("walls-20", 24, 1.0, 0.03)])]
        with tempfile.TemporaryDirectory() as d:
            paths = []
            for k, r in enumerate(runs):
                paths.append(os.path.join(d, "b%d.json" % k))
                with open(paths[-1], "w") as f:
                    json.dump(r, f)
            out = []
            results_doc.plan_section(out.append, paths, [])
        text = "\n".join(out)
        self.assertIn("tracking SR@1m >= 90 %: 93.8 %, reached", text)
        # 1.5 % pooled and 3 % in set 2: both over the 1 % goal.
        self.assertIn("at most 1.50 % pooled (walls-20), not reached", text)
        self.assertIn("most 3.00 % (walls-20, set 2), not reached", text)
        self.assertNotIn("Scale calibration", text)

    def test_scale_rows_count_each_file_and_the_goal_holds_only_if_every_walk_does(self):
        def walk(building, factor, err, resolved, sensor=10.0):
            return {"building": building, "stated_factor": factor, "relative_error": err,
                    "resolved": resolved, "sensor_range_m": sensor}
        good = {"first_building": 0, "scale": [walk("hall-0", 0.8, 0.01, True),
                                               walk("mall-0", 1.25, -0.02, True)]}
        bad = {"first_building": 2, "scale": [walk("hall-2", 0.8, 0.001, True, 15.0),
                                              walk("mall-2", 1.25, -0.04, True, 15.0)]}
        runs = [run(0, [row("walls-20", 24, 0.875, 0.0)])]
        with tempfile.TemporaryDirectory() as d:
            paths, scales = [], []
            for name, obj, dest in (("b0.json", runs[0], paths), ("s-good.json", good, scales),
                                    ("s-bad.json", bad, scales)):
                dest.append(os.path.join(d, name))
                with open(dest[-1], "w") as f:
                    json.dump(obj, f)
            out = []
            results_doc.plan_section(out.append, paths, scales[:1])
            self.assertIn("reached on every walk", "\n".join(out))
            out = []
            results_doc.plan_section(out.append, paths, scales)
        text = "\n".join(out)
        self.assertIn("| 0 | 10 m | true | `s-good.json` | 2 / 2 | -2.0 % (mall-0 x1.25) | 2 / 2 | 0 |",
                      text)
        self.assertIn("| 2 | 15 m | true | `s-bad.json` | 1 / 2 | -4.0 % (mall-2 x1.25) | 2 / 2 | 1 |",
                      text)
        self.assertIn("not reached on every walk", text)

    def test_encoder_matching_label_names_the_overrides(self):
        label = results_doc.encoder_matching_label
        self.assertEqual(label({"command": "floc-plan-bench --encoder m --costs none"}),
                         "the model's manifest")
        self.assertEqual(
            label({"command": "b --encoder m --encoder-cost truncated_l1 --truncation 1 "
                              "--wall-crossing 0.3"}),
            "truncated_l1, cap 1 m, the manifest's scale, crossing 0.3")
        self.assertEqual(label({"command": "b --encoder m --likelihood-scale 2"}),
                         "manifest cost, 2/m")
        self.assertEqual(
            label({"command": "b --encoder m --encoder-cost truncated_l1 --likelihood-scale 1 "
                              "--wall-crossing 0.3 --pass-through 0.3"}),
            "truncated_l1, 1/m, crossing 0.3, pass-through 0.3 m")

    def test_wider_sets_pool_with_the_five_and_decide_the_goals(self):
        five = [run(0, [row("exact", 24, 1.0, 0.0), row("walls-20", 24, 0.75, 0.0),
                        row("walls-shifted", 24, 1.0, 0.0)])]
        wider = [dict(run(10, [row("exact", 24, 1.0, 0.0), row("walls-20", 24, 1.0, 0.02)]),
                      wall_s=70.0),
                 dict(run(12, [row("exact", 24, 1.0, 0.0), row("walls-20", 24, 1.0, 0.0)]),
                      wall_s=80.0)]
        with tempfile.TemporaryDirectory() as d:
            paths = []
            for k, r in enumerate(wider):
                paths.append(os.path.join(d, "plan-bench-wide-b%d.json" % r["first_building"]))
                with open(paths[-1], "w") as f:
                    json.dump(r, f)
            out = []
            results_doc.plan_wide_section(out.append, five, paths)
        text = "\n".join(out)
        self.assertIn("2 more sets", text)
        self.assertIn("`--first-building` 10 to 12", text)
        # walls-20: 18 + 24 + 24 of 72 segments; the plan absent from the wider sets is left out.
        self.assertIn("| walls-20 | 75.0 % / 100.0 % / **91.7 %** | 72 |", text)
        self.assertNotIn("walls-shifted", text)
        self.assertIn("tracking SR@1m >= 90 %: 91.7 % +- 3.3 (72 segments), reached", text)
        # False tracking 2 % in set 10 alone: pooled 0.67 %, one cell over the goal.
        self.assertIn("at most 0.67 % pooled (walls-20), reached; 1 of 6", text)

    def test_wide_section_pools_frames_and_judges_the_pooled_ratio(self):
        def exp(name, frames, sr, groups=None, segments=None):
            e = {"name": name, "single_frame": {
                "refined": {"frames": frames, "sr_1m": sr},
                "refined_by_group": {g: {"frames": f, "sr_1m": r}
                                     for g, (f, r) in (groups or {}).items()}}}
            if segments:
                e["sequences"] = {"refined": {"segments": segments[0],
                                              "success": {"1.0m": segments[1]},
                                              "rmse_all_m": segments[2]}}
            return e
        E = {e["name"]: e for e in (
            exp("oracle", 900, 0.64), exp("mono-l1", 900, 0.47, segments=(36, 1.0, 0.2)),
            exp("mono-chunks", 240, 0.2, {"chunks-f": (120, 0.3), "chunks-g": (120, 0.1)}),
            exp("multi-chunks", 240, 0.1, {"chunks-f": (120, 0.1), "chunks-g": (120, 0.1)}),
            exp("fused-chunks", 240, 0.2, {"chunks-f": (120, 0.25), "chunks-g": (120, 0.15)}))}
        W = {e["name"]: e for e in (
            exp("oracle", 2700, 0.60), exp("mono-l1", 2700, 0.46, segments=(108, 0.9, 0.4)),
            exp("mono-chunks", 960, 0.2, {"chunks-f": (480, 0.3), "chunks-g": (480, 0.1)}),
            exp("multi-chunks", 960, 0.1, {"chunks-f": (480, 0.1), "chunks-g": (480, 0.1)}),
            exp("fused-chunks", 960, 0.2, {"chunks-f": (480, 0.31), "chunks-g": (480, 0.1)}))}
        with tempfile.TemporaryDirectory() as d:
            suite = os.path.join(d, "wide.json")
            with open(suite, "w") as f:
                json.dump({"scenes": [{"name": "hall", "synth_args": ["--seed", "9200003"]}]}, f)
            out = []
            results_doc.wide_section(out.append, E, W, suite, "out/w")
        text = "\n".join(out)
        # Pooled: mono (900 * 0.47 + 2700 * 0.46) / 3600 = 46.25 %, oracle 61 %: 0.758 x.
        self.assertIn("| 46.2 % +- 0.8 (3600) |", text)
        self.assertIn("**0.758 x pooled** (goal: at least 0.75 x; reached", text)
        # Tracking pooled over 144 segments: 92.5 %, RMSE 0.35 m: below 95 %.
        self.assertIn("pooled **92.5 % / 0.350 m** (144", text)
        self.assertIn("0.35 m: not reached", text)
        # chunks-f: fused (120 * 0.25 + 480 * 0.31) / 600 = 29.8 % < mono's 30 %.
        self.assertIn("* chunks-f: fused 29.8 % vs 30.0 %, not reached.", text)
        self.assertIn("* chunks-g: fused 11.0 % vs 10.0 %, reached.", text)

    def test_no_files_no_section(self):
        out = []
        results_doc.plan_section(out.append, [], [])
        self.assertEqual(out, [])


if __name__ == "__main__":
    unittest.main()
