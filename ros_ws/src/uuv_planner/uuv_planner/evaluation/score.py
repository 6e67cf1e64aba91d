"""Score a recorded run from its bag alone (docs/design.md §4 metrics plus run health)."""
from __future__ import annotations

import statistics

import numpy as np

from uuv_sim.environment import Environment
from uuv_sim.metrics import clearance_m, run_metrics
from uuv_sim.model import heave_map
from uuv_sim.mission import Mission, mission_from_dict
from uuv_sim.simulation import obstacles_of_world


def missions_of(run) -> list[Mission]:
    """The mission legs a bag recorded, typed, in order; a recorded document the decoder refuses
    (forged, corrupt) is left out. A ``ValueError`` if none is left."""
    if not run.missions:
        raise ValueError("the bag has no /uuv/mission message: cannot know the target")
    legs = []
    for document in run.missions:
        try:
            legs.append(mission_from_dict(document))
        except ValueError:
            continue
    if not legs:
        raise ValueError(f"none of the bag's {len(run.missions)} /uuv/mission messages is a valid mission")
    return legs


def true_obstacles_of(run) -> np.ndarray:
    """The true obstacles of the last valid /uuv/sim/world document; a ``ValueError`` if there is none."""
    for world in reversed(getattr(run, "worlds", None) or [run.world]):
        try:
            return obstacles_of_world(world)
        except ValueError:
            continue
    raise ValueError("the bag has no valid /uuv/sim/world message: cannot know the true obstacle")


def true_environment_of(run) -> Environment | None:
    """The plant's water of the last /uuv/sim/world document that has one (``None``: still water, or a
    document that says nothing valid about it)."""
    for world in reversed(getattr(run, "worlds", None) or [run.world]):
        if isinstance(world, dict) and "environment_true" in world:
            try:
                return Environment.from_dict(world["environment_true"])
            except (TypeError, ValueError):
                return None
    return None


#: a real-time run that flew less than this share of its legs' time on a plan failed (``mission.py`` exits 1)
MIN_ON_PLAN_FRACTION = 0.5
TRACK, HOLD_TARGET = "track", "hold:target"


def online_report(run, t_f_s: float) -> dict:
    """How the online phase went, from the bag: the share of the legs' time flown on a plan, the age of
    the plan in force when used, and the replans that were late, budget-limited or discarded.

    ``on_plan_fraction``: of the commands up to the last leg's ``t_f_s``, the share in mode ``track``,
    station keeping (``hold:target``, the intended mode between legs and after arrival) left out; NaN
    with no command. ``plan_age_*_s``: over those ``track`` commands, the command's time less the start
    of the plan in force (the feedback's "plan taken" records). ``late_replans``: ready after their
    start (or, without delay compensation, past ``late_after_s``); ``budget_replans``: stopped at their
    budget with their best feasible iterate; ``discarded_replans``: feasible plans not flown (late, or
    uncertified while a certified one covered the tick)."""
    import bisect

    times = np.asarray(run.command_t, dtype=float)
    modes = list(run.command_modes)
    leg = [(t, m) for t, m in zip(times, modes) if t <= t_f_s + 1e-9 and m != HOLD_TARGET]
    on_plan = [t for t, m in leg if m == TRACK]
    starts = [t for t, _ in run.plan_takeovers]
    ages = []
    for t in on_plan:
        k = bisect.bisect_right(starts, t + 1e-9)
        if k:
            ages.append(t - run.plan_takeovers[k - 1][1])
    replans = [v for _t, _m, v in run.planner if "solve_time_s" in v and v.get("phase") != "offline"]

    def flag(v, key):
        return str(v.get(key, "")).lower() in ("true", "1", "1.0")

    late = sum(1 for v in replans if float(v.get("late_by_s", 0.0)) > 0.0 or flag(v, "late"))
    budget = sum(1 for v in replans if v.get("status") == "budget")
    discarded = sum(1 for v in replans if v.get("status") in ("feasible", "budget") and float(v.get("plan_t0_s", -1)) < 0)
    return {"on_plan_fraction": len(on_plan) / len(leg) if leg else float("nan"),
            "plan_age_median_s": float(np.median(ages)) if ages else float("nan"),
            "plan_age_max_s": float(np.max(ages)) if ages else float("nan"),
            "late_replans": late, "budget_replans": budget, "discarded_replans": discarded,
            "accepted_replans": sum(1 for v in replans if float(v.get("plan_t0_s", -1)) >= 0)}


def score_run(run) -> dict:
    """Metrics of a :class:`uuv_msgs_py.bag.Run` against its last leg's target and the true obstacle.

    The final error is taken at the last leg's arrival time, or at the data's end when the bag
    ends before it (``ends_before_t_f``: a killed recorder, a run cut short).
    """
    legs = missions_of(run)
    last = legs[-1]
    obstacles = true_obstacles_of(run)
    if len(run.truth_t) < 2:
        raise ValueError("the bag has fewer than two ground-truth states")
    water = true_environment_of(run)  # in a wave, clearance and error are of the heaving true position
    heave = None if water is None else heave_map(water, run.truth_t)
    metrics = run_metrics(run.truth_t, run.truth, last.scenario.target_y, obstacles, last.scenario.t_f_s, heave)
    solve = [float(v["solve_time_s"]) for _t, _m, v in run.planner if "solve_time_s" in v]
    feasible = sum(1 for _t, _m, v in run.planner if v.get("status") == "feasible")
    certified = [(v["certification"], float(v["certified_collision_bound"])) for _t, _m, v in run.planner
                 if "certification" in v and "certified_collision_bound" in v]
    bounds = [b for _c, b in certified]
    last_sim = run.sim[-1][2] if run.sim else {}
    modes: dict[str, int] = {}
    for mode in run.command_modes:
        modes[mode] = modes.get(mode, 0) + 1
    return {
        "metrics": metrics.as_dict(),
        "final_error_m": metrics.final_error_m, "collision": bool(metrics.collision),
        **online_report(run, last.scenario.t_f_s),
        "slack_onsets": int(float(last_sim.get("slack_onsets", 0))),
        "hull_stop_s": float(last_sim.get("hull_stop_s", 0.0)),
        "command_timeouts": int(float(last_sim.get("command_timeouts", 0))),
        "replans": len(solve), "replans_feasible": feasible,
        "solve_time_median_s": statistics.median(solve) if solve else float("nan"),
        "solve_time_max_s": max(solve) if solve else float("nan"),
        "replans_certified": sum(1 for c, _b in certified if c == "certified"),
        "replans_uncertified": sum(1 for c, _b in certified if c != "certified"),
        "certified_bound_median": statistics.median(bounds) if bounds else float("nan"),
        "certified_bound_max": max(bounds) if bounds else float("nan"),
        "plans": len(run.plans), "command_modes": modes, "messages": dict(run.counts),
        "legs": len(legs), "ignored_missions": len(run.missions) - len(legs),
        "rejected_messages": dict(run.rejected), "read_from": run.source,
        # the data ends before the last leg's arrival (a killed recorder): the error is not the one at t_f
        "ends_before_t_f": bool(run.truth_t[-1] < last.scenario.t_f_s - 1e-6),
        "data_end_s": float(run.truth_t[-1]), "t_f_s": float(last.scenario.t_f_s),
        "collision_modes": collision_modes(run, obstacles, heave),
        # simulated seconds per wall second since the clock started, as the simulator last said (a bag of
        # every mode, processes included; NaN from a bag older than the figure)
        "sim_rtf": (float(last_sim["t_s"]) / float(last_sim["wall_s"])
                    if float(last_sim.get("wall_s", 0.0)) > 0.0 and "t_s" in last_sim else float("nan")),
    }


def collision_modes(run, obstacles, heave=None) -> dict:
    """How many ground-truth states inside a true obstacle the vehicle spent in each command mode: the
    mode of the last command at or before each (``hold:no-plan``: it collided holding, with no plan)."""
    inside = clearance_m(run.truth, obstacles, heave) < 0.0
    if not inside.any() or not len(run.command_t):
        return {}
    at = np.searchsorted(run.command_t, run.truth_t[inside], side="right") - 1
    modes: dict[str, int] = {}
    for k in at:
        mode = run.command_modes[k] if k >= 0 else "none yet"
        modes[mode] = modes.get(mode, 0) + 1
    return modes
