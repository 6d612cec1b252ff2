#!/usr/bin/python3
"""Failure analysis of floc-plan-bench's tracking segments.

Reads the JSON lines `floc-plan-bench --segments-out FILE` writes (one line
per 100-frame segment: per frame the truth, the estimate's error, the status,
whether the plan has the truth's cell free and whether the step from the
previous truth crossed a cell the plan does not have free) and prints, per
experiment, every segment that fails at 1 m (the tail's last 10 frames are
not all within 1 m, as eval/metrics.h), with what it shows:

  wrong-place  the tail is more than 3 m off: another place of the plan won
  near-miss    the tail is 1-3 m off: the right place, a biased or split mode
  crossed      the truth walked through a cell the plan draws as wall or
               unknown (a door drawn closed, a partition that is not there)

and per experiment the counts, and how many frames said "tracking" while
more than 1 m off.

Usage: eval/plan_segments.py SEGMENTS.jsonl [--all]
Units: metres.
"""
import argparse
import collections
import json
import math
import sys

TAIL = 10  # eval/metrics.h kTailFrames


def tail_error(errors):
    tail = errors[-TAIL:]
    return max(float("inf") if e is None else e for e in tail)


def describe(segment):
    fields = segment["frame_fields"]
    col = {name: i for i, name in enumerate(fields)}
    frames = segment["frames"]
    errors = [f[col["error_m"]] for f in frames]
    worst_tail = tail_error(errors)
    crossed = [i for i, f in enumerate(frames) if f[col["crossed_plan_obstacle"]]]
    false_tracking = sum(
        1
        for f in frames
        if f[col["status"]] == "tracking" and (f[col["error_m"]] is None or f[col["error_m"]] > 1)
    )
    statuses = collections.Counter(f[col["status"]] for f in frames[-TAIL:])
    kind = "ok" if worst_tail < 1 else ("near-miss" if worst_tail <= 3 else "wrong-place")
    return {
        "kind": kind,
        "tail_error_m": worst_tail,
        "crossed": crossed,
        "false_tracking": false_tracking,
        "tail_status": statuses.most_common(1)[0][0] if statuses else "",
    }


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("segments", help="floc-plan-bench --segments-out file")
    parser.add_argument("--all", action="store_true", help="list the segments that succeed too")
    args = parser.parse_args(argv)
    per_experiment = collections.OrderedDict()
    try:
        with open(args.segments) as f:
            lines = [json.loads(line) for line in f if line.strip()]
    except (OSError, ValueError) as e:
        sys.exit(f"plan_segments.py: {args.segments}: {e}")
    for s in lines:
        key = (s["variant"], s["cost"])
        per_experiment.setdefault(key, []).append((s, describe(s)))
    for (variant, cost), rows in per_experiment.items():
        counts = collections.Counter(d["kind"] for _, d in rows)
        crossed_failures = sum(1 for _, d in rows if d["kind"] != "ok" and d["crossed"])
        false_frames = sum(d["false_tracking"] for _, d in rows)
        print(
            f"{variant} / {cost}: {len(rows)} segments, {counts['ok']} succeed, "
            f"{counts['near-miss']} near misses, {counts['wrong-place']} at a wrong place; "
            f"{crossed_failures} failures crossed a plan obstacle; "
            f"{false_frames} frames tracking while > 1 m off"
        )
        for s, d in rows:
            if d["kind"] == "ok" and not args.all:
                continue
            err = "inf" if math.isinf(d["tail_error_m"]) else f"{d['tail_error_m']:.2f}"
            print(
                f"  {s['scene']:<12} frames {s['start_frame']:>4}-{s['start_frame'] + 99:<4} "
                f"{d['kind']:<11} tail error {err:>6} m, tail status {d['tail_status']:<10} "
                f"crossed at {d['crossed'] or '-'}, false tracking {d['false_tracking']}"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
