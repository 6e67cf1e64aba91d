"""Score a recorded run from its bag alone (SPEC §4 metrics plus run health)."""
from __future__ import annotations

import statistics

import numpy as np

from uuv_sim.metrics import run_metrics


def score_run(run) -> dict:
    """Metrics of a :class:`uuv_msgs_py.bag.Run` against the true obstacle it recorded."""
    info = run.mission
    if not info:
        raise ValueError("the bag has no /uuv/mission message: cannot know target and true obstacle")
    if len(run.truth_t) < 2:
        raise ValueError("the bag has fewer than two ground-truth states")
    metrics = run_metrics(run.truth_t, run.truth, info["target_y"], np.array(info["obstacles_true"]), info["t_f_s"])
    solve = [float(v["solve_time_s"]) for _t, _m, v in run.planner if "solve_time_s" in v]
    feasible = sum(1 for _t, _m, v in run.planner if v.get("status") == "feasible")
    last_sim = run.sim[-1][2] if run.sim else {}
    modes: dict[str, int] = {}
    for mode in run.command_modes:
        modes[mode] = modes.get(mode, 0) + 1
    return {
        "metrics": metrics.as_dict(),
        "slack_onsets": int(float(last_sim.get("slack_onsets", 0))),
        "hull_stop_s": float(last_sim.get("hull_stop_s", 0.0)),
        "command_timeouts": int(float(last_sim.get("command_timeouts", 0))),
        "replans": len(solve), "replans_feasible": feasible,
        "solve_time_median_s": statistics.median(solve) if solve else float("nan"),
        "solve_time_max_s": max(solve) if solve else float("nan"),
        "plans": len(run.plans), "command_modes": modes, "messages": dict(run.counts),
    }
