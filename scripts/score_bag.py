#!/usr/bin/env python3
"""Score a recorded mission from its bag alone (docs/design.md §4 metrics and run health).

Example:
    python scripts/score_bag.py out/bag17            # table
    python scripts/score_bag.py out/bag17 --json     # one JSON object on the last line

Uses the ground truth (/uuv/ground_truth) against the true obstacle and the
target recorded on /uuv/mission; slack events from /uuv/sim/status; solve
times from /uuv/planner/status.
"""
from __future__ import annotations

import argparse
import json
import sys

from uuv_msgs_py.bag import read_run
from uuv_planner.evaluation.score import score_run


TRUNCATED = 3  # the exit status of a bag scored whose data ends before t_f


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag folder (metadata.yaml + .mcap)")
    ap.add_argument("--json", action="store_true", help="print the scores as one JSON object on the last line")
    args = ap.parse_args(argv)
    try:
        scores = score_run(read_run(args.bag))
    except (ValueError, FileNotFoundError) as exc:
        print(f"score_bag: cannot score {args.bag}: {exc}", file=sys.stderr)
        return 2
    m = scores["metrics"]
    print(f"final error        {m['final_error_m']:.4f} m at t_f; after a {m['dwell_s']:.1f} s dwell "
          f"{m['final_error_end_m']:.4f} m, largest drift {m['dwell_drift_max_m']:.4f} m")
    print(f"min clearance      {m['min_clearance_m']:.4f} m   collision: {'YES' if m['collision'] else 'no'}")
    print(f"energy             {m['energy_ns']:.6g} N s (∫|f| dt), {m['energy_n2s']:.6g} N^2 s (∫|f|² dt)")
    print(f"slack onsets       {scores['slack_onsets']}   hull stop {scores['hull_stop_s']:.2f} s")
    print(f"replans            {scores['replans_feasible']} feasible of {scores['replans']}, "
          f"solve median {scores['solve_time_median_s']:.3f} s, max {scores['solve_time_max_s']:.3f} s")
    print(f"on a plan          {100 * scores['on_plan_fraction']:.1f} % of the legs' time; plan age median "
          f"{scores['plan_age_median_s']:.2f} s, max {scores['plan_age_max_s']:.2f} s; replans late "
          f"{scores['late_replans']}, budget-limited {scores['budget_replans']}, discarded {scores['discarded_replans']}")
    print(f"commands by mode   {scores['command_modes']}")
    if scores["rejected_messages"] or scores["read_from"] != "rosbags":
        print(f"read from          {scores['read_from']}; skipped messages {scores['rejected_messages']}")
    if args.json:
        print(json.dumps(scores))
    if scores["ends_before_t_f"]:
        print(f"score_bag: the bag's data ends at {scores['data_end_s']:.2f} s, before the last leg's t_f = "
              f"{scores['t_f_s']:.2f} s: the final error above is at the data's end", file=sys.stderr)
        return TRUNCATED
    return 0


if __name__ == "__main__":
    sys.exit(main())
