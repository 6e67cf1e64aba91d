#!/usr/bin/env python3
"""The cold-start probe: a mission's first solve from the gravity trim (what ``Planner.plan``
does) against one started from the deterministic N = 1 plan (the preplan that by default only retries
a cold solve that ends infeasible). Prints iterations, wall time and objective of each.

    python tools/cold_start_probe.py                 # the harbour mission and the bench's 5 seeds
    python tools/cold_start_probe.py --seeds 3 8     # other seeded missions
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from uuv_bringup import missions
from uuv_planner.methods import make_online_planner
from uuv_planner.online import OnlineConfig

HARBOUR = Path(__file__).resolve().parents[1] / "ros_ws/src/uuv_bringup/uuv_bringup/missions/harbour_two_obstacles.yaml"


def from_trim(mission) -> tuple[int, float, float]:
    planner = make_online_planner(OnlineConfig(), mission)
    t0 = time.perf_counter()
    result = planner.plan(mission.scenario.initial_state(mission.model), 0.0)
    return result.iterations, time.perf_counter() - t0, result.objective


def from_preplan(mission) -> tuple[int, int, float, float]:
    """The same samples as :func:`from_trim` (a planner of the same seed), started from the N = 1 plan."""
    planner = make_online_planner(OnlineConfig(cold_start="preplan"), mission)
    x0 = mission.scenario.initial_state(mission.model)
    t0 = time.perf_counter()
    result = planner.plan(x0, 0.0)
    wall = time.perf_counter() - t0
    preplan = planner._deterministic_plan(x0, 0.0, planner.remaining_steps(0.0))  # solved again, for its count
    return preplan.iterations, result.iterations, wall, result.objective


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="*", default=[6, 17, 34, 46, 51], help="seeded missions (eps 0.2)")
    args = ap.parse_args(argv)
    print(f"{'mission':<24} {'from the trim':>28} | {'from the preplan':>34}")
    for name, mission in [("harbour", missions.load(HARBOUR))] + [(f"seed {s}", missions.seeded(s)) for s in args.seeds]:
        it, wall, objective = from_trim(mission)
        pre_it, it2, wall2, objective2 = from_preplan(mission)
        print(f"{name:<24} {it:>5} it. {wall:6.2f} s obj {objective:7.1f} | {pre_it:>4} + {it2:>3} it. {wall2:6.2f} s "
              f"obj {objective2:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
