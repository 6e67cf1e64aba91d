#!/usr/bin/env python3
"""Run a full online mission: mission, simulator, planner and feedback nodes, recorded to an MCAP bag.

The mission is the generator's scenario --seed flown by --method at --eps,
or a mission YAML (--mission FILE; examples in ros_ws/src/uuv_bringup/uuv_bringup/missions/).

This is the launch file (there is no ros2 launch here). By default all nodes
share one process, each role (the sim-feedback loop, the planner's intake)
on an executor and a thread of its own (rclpy's EventsExecutor; see
uuv_msgs_py.executors), the recorder in a process of its own; --processes
starts one OS process per node from a params YAML. Lockstep by default (deterministic);
--realtime paces to the wall clock.

Examples:
    python scripts/mission.py --seed 17 --eps 0.2 --bag out/bag17 --plot out/mission17.png
    python scripts/mission.py --seed 17 --processes --bag out/bag17p
    python scripts/mission.py --seed 17 --realtime --bag out/bag17rt
    python scripts/mission.py --seed 17 --certify --bag out/bag17c --plot out/mission17c.png
    python scripts/mission.py --mission ros_ws/src/uuv_bringup/uuv_bringup/missions/harbour_two_obstacles.yaml \
        --bag out/harbour --plot out/harbour.png
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from uuv_planner import methods
from uuv_planner.planner import COLD_STARTS
from uuv_bringup.mission_nodes import (InProcessRun, MissionOptions, ProcessesRun, free_domain_id, mission_of,
                                       node_parameters, run_in_process, run_processes)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mission", dest="mission_file", type=Path, default=None,
                    help="a mission YAML (instead of --seed, --eps and --method)")
    ap.add_argument("--seed", type=int, default=None, help="scenario seed (docs/design.md §2 generator; default 17)")
    ap.add_argument("--eps", type=float, default=None, help="relative model uncertainty of plant and planner (0.2)")
    ap.add_argument("--alpha", type=float, default=None,
                    help="CVaR level of the planner's collision constraint (0.02, the paper's); a mission file "
                         "holds its own (its key alpha)")
    ap.add_argument("--method", default=None, choices=methods.names(),
                    help="a method of the registry (uuv_planner.methods; default ra-saa-fb); "
                         "the planning ones run as planner + feedback")
    ap.add_argument("--current", dest="current_m_s", type=float, default=0.0,
                    help="surface current of the seeded mission [m/s] (default still water)")
    ap.add_argument("--waves", dest="waves_m", type=float, default=0.0,
                    help="wave amplitude of the seeded mission [m] (default a flat surface)")
    ap.add_argument("--samples", type=int, default=10, help="sampled models per solve")
    ap.add_argument("--plant-seed", type=int, default=1, help="seed of the true plant and its noise")
    ap.add_argument("--planner-seed", type=int, default=1, help="seed of the planner's samples")
    ap.add_argument("--realtime", action="store_true", help="pace to the wall clock instead of lockstep")
    ap.add_argument("--processes", action="store_true", help="one OS process per node (console scripts)")
    ap.add_argument("--bag", type=Path, required=True, help="output bag folder (must not exist)")
    ap.add_argument("--plot", default=None, help="write the run's figure to this PNG")
    ap.add_argument("--domain-id", type=int, default=None, help="ROS domain (default: $ROS_DOMAIN_ID if set, else a free one)")
    ap.add_argument("--latency", type=float, default=0.3, help="lockstep: the simulated compute delay of a replan [sim s]")
    ap.add_argument("--delay-compensation", dest="delay_compensation", action=argparse.BooleanOptionalAction,
                    default=None, help="the two-phase online mode: the first plan before the clock, each replan "
                                       "from the state predicted at its start (default: on in real time only)")
    ap.add_argument("--period", type=float, default=1.0, help="replanning period [sim s]")
    ap.add_argument("--state-rate", type=float, default=200.0, help="state / feedback rate [Hz]")
    ap.add_argument("--physics-rate", type=float, default=1000.0, help="physics substep rate [Hz]")
    ap.add_argument("--dwell", dest="dwell_s", type=float, default=5.0,
                    help="after t_f, hold the target this long (station keeping, hold:target) [s]")
    ap.add_argument("--command-timeout", type=float, default=10.0,
                    help="lockstep: the sim presumes a feedback dead that is silent this long: no command and no "
                         "heartbeat [wall s]")
    ap.add_argument("--peer-timeout", dest="peer_timeout_s", type=float, default=MissionOptions.peer_timeout_s,
                    help="the sim waits this long after the mission for the graph, and longer while the planner "
                         "says it is still building its problems [wall s]")
    ap.add_argument("--kill-planner-at", type=float, default=None,
                    help="fault injection: kill the planner at this sim time (in-process) / wall time (--processes)")
    ap.add_argument("--wall-timeout", type=float, default=600.0, help="give up after this long [wall s]")
    ap.add_argument("--no-compile", action="store_true", help="planner without codegen")
    ap.add_argument("--recorder-in-process", dest="recorder_process", action="store_false",
                    help="record from this process too (default: the recorder runs as a process of its own)")
    ap.add_argument("--executor", choices=("events", "single"), default="events",
                    help="rclpy executor of every node (see uuv_msgs_py.executors)")
    ap.add_argument("--namespace", default="/uuv",
                    help="the graph's namespace: topics <ns>/state, ...; another than /uuv also moves /clock "
                         "to <ns>/clock, so two missions share a ROS domain")
    ap.add_argument("--foxglove", dest="foxglove_port", type=int, nargs="?", const=8765, default=0, metavar="PORT",
                    help="live view: serve every topic to Foxglove on ws://127.0.0.1:PORT (default 8765); "
                         "layout: ros_ws/src/uuv_bringup/uuv_bringup/config/foxglove_layout.json")
    ap.add_argument("--goal", dest="goals", nargs=3, type=float, action="append", default=[],
                    metavar=("T", "X", "DEPTH"),
                    help="operator: at sim time T, send the vehicle on to (X, DEPTH) [s, m, m]; repeatable")
    ap.add_argument("--certify", action="store_true",
                    help="the planner certifies every plan on fresh samples before it is flown")
    ap.add_argument("--risk-target", type=float, default=MissionOptions.risk_target,
                    help="with --certify: the P(collision) to certify")
    ap.add_argument("--cold-start", choices=COLD_STARTS, default=MissionOptions.cold_start,
                    help="where the planner's first solve starts: the gravity trim, or the deterministic N = 1 "
                         "plan (fewer iterations in a blocked scene)")
    ap.add_argument("--fast-replans", action="store_true",
                    help="replans by the SQP, with lazy final-depth rows "
                         "(docs/planner.md, \"Solvers\")")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON on the last line")
    args = ap.parse_args(argv)
    given = [f"--{k}" for k in ("seed", "eps", "alpha", "method") if getattr(args, k) is not None]
    if args.mission_file is not None and given:
        ap.error(f"--mission describes the whole mission; drop {', '.join(given)}")
    for key, default in (("seed", 17), ("eps", 0.2), ("alpha", MissionOptions.alpha), ("method", "ra-saa-fb")):
        if getattr(args, key) is None:
            setattr(args, key, default)
    args.goals = tuple((t, (x, d)) for t, x, d in args.goals)
    options = MissionOptions(**{k: getattr(args, k) for k in MissionOptions.__dataclass_fields__})
    try:
        mission = mission_of(options)
    except ValueError as exc:
        ap.error(str(exc))

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain_from = "--domain-id"
    if args.domain_id is None and os.environ.get("ROS_DOMAIN_ID", "").strip():
        domain_from = "ROS_DOMAIN_ID"
        try:
            args.domain_id = int(os.environ["ROS_DOMAIN_ID"])
        except ValueError:
            ap.error(f"ROS_DOMAIN_ID must be a whole number, got {os.environ['ROS_DOMAIN_ID']!r}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        ap.error(f"{domain_from} must be in 0..232 (the DDS port range allows no more), got {args.domain_id}")
    if args.domain_id is None:
        domain_from = "free: ROS_DOMAIN_ID is not set"
        args.domain_id = free_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if args.bag.exists():
        ap.error(f"bag folder {args.bag} exists; choose a new one")
    args.bag.parent.mkdir(parents=True, exist_ok=True)
    params = node_parameters(options)
    mode = "processes" if args.processes else "in-process"
    print(f"[mission] {mission.name or 'mission'}, eps {mission.eps}, alpha {mission.alpha:g}, {mission.method}, "
          f"{'real time' if args.realtime else 'lockstep'}, {mode}, domain {args.domain_id} ({domain_from}), bag {args.bag}",
          file=sys.stderr)
    try:
        live = run_processes(options, params) if args.processes else run_in_process(options, params)
    except KeyboardInterrupt:  # the launchers' cleanup has stopped the nodes and closed the bag
        print(f"[mission] interrupted: the nodes are stopped and the bag {args.bag} is closed", file=sys.stderr)
        return 130

    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    died = dict(live.died)
    if live.death_at is not None:  # the run ended at the death; what was recorded is scored below
        first = next(iter(died))
        print(f"[mission] the {first} died (exit {died[first]}); the launcher stopped the graph and closed the bag "
              f"{time.monotonic() - live.death_at:.2f} s later", file=sys.stderr)
    if live.start_failure:
        print(f"[mission] {live.start_failure}; the bag {args.bag} is closed", file=sys.stderr)
        return 1
    if args.kill_planner_at is not None:
        died.pop("planner", None)  # the fault asked for
    dead = ", ".join(f"{k} (exit {v})" for k, v in died.items())
    try:
        run = read_run(args.bag)
        scored = score_run(run)
    except (OSError, ValueError) as exc:
        print(f"[mission] the run cannot be scored: {exc}" + (f"; node(s) died during the run: {dead}" if died else "")
              + (f"; the wall-clock timeout ({args.wall_timeout:g} s) stopped the run" if live.wall_timed_out else ""),
              file=sys.stderr)
        return 1
    summary = {"mode": mode, "realtime": args.realtime, "wall_s": live.wall_s, **scored,
               "mission_answers": [message for _t, _level, message in live.mission_answers],
               **({"wall_timed_out": args.wall_timeout} if live.wall_timed_out else {}),
               **({"start_failure": live.start_failure} if live.start_failure else {})}
    if isinstance(live, ProcessesRun):
        summary["launched_from"] = live.launched_from
    if isinstance(live, InProcessRun):
        from uuv_sim.environment import Environment
        from uuv_sim.metrics import run_metrics
        from uuv_sim.model import heave_map

        last = live.mission
        water = live.world.get("environment_true")
        heave = None if water is None else heave_map(Environment.from_dict(water), live.history_t)
        inproc = run_metrics(live.history_t, live.history_x, last.scenario.target_y,
                             np.array(live.world["obstacles_true"]).reshape(-1, 3), last.scenario.t_f_s, heave)
        summary["in_process_metrics"] = inproc.as_dict()
        summary["feedback_latency_p99_ms"] = float(np.percentile(live.feedback_latencies_s, 99) * 1e3)
        summary["feedback_modes"] = live.modes
        summary["rtf"] = live.t_end_s / live.sim_wall_s if live.sim_wall_s > 0 else float("nan")
        summary["sim_t_end_s"], summary["clock_stalled_wall_s"] = live.t_end_s, live.clock_stalled_wall_s
    if died:
        summary["died"] = died
    failure = (f"node(s) died during the run: {dead}" if died
               else flight_failure(summary, args.realtime, methods.get(mission.method).publishes_plan))
    summary["result"] = failure or "ok"
    print_summary(summary)
    warning = pacing_warning(summary, args.realtime)
    if warning:
        print(f"[mission] warning: {warning}", file=sys.stderr)
    if args.plot:
        from uuv_planner.evaluation.figures import mission_figure

        mission_figure(args.plot, run, f"{mission.name or 'mission'}, eps {mission.eps}, {mission.method} ({mode})")
        print(f"wrote {args.plot}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary, default=float))
    if died:
        print(f"[mission] {failure}; the bag is closed and scored above", file=sys.stderr)
        return 1
    if failure:
        print(f"[mission] {failure}", file=sys.stderr)
        return 1
    return 0


MIN_REALTIME_FACTOR = 0.9  # below this a real-time run is said to have fallen behind
STALLED_CLOCK_WALL_S = 10.0  # a wall timeout with the clock still this long before it: a stalled clock


def pacing_warning(summary: dict, realtime: bool) -> str:
    """What to say of a real-time run that fell behind the wall clock (empty: it kept up, or it was lockstep)."""
    rtf = summary.get("rtf", summary.get("sim_rtf", 1.0))  # in process the launcher's, else the simulator's
    if not realtime or not rtf < MIN_REALTIME_FACTOR:
        return ""
    return (f"the simulator fell behind the wall clock ({rtf:.2f} simulated s per wall s): the machine is too "
            "busy for real time; the figures above are of a slower run")


def flight_failure(summary: dict, realtime: bool, planning: bool) -> str:
    """Why a run failed although every node lived (empty: it did not): the clock never started, the wall
    timeout (a stalled clock said so), data that ends before ``t_f``, a planning method that collided while
    holding without a plan or flew no plan at all, and on the wall clock one that flew less than
    ``MIN_ON_PLAN_FRACTION`` of its legs' time on a plan."""
    from uuv_feedback.tracker import HOLD_NO_PLAN
    from uuv_planner.evaluation.score import MIN_ON_PLAN_FRACTION

    if summary.get("start_failure"):
        return summary["start_failure"]
    if "wall_timed_out" in summary:
        stalled = summary.get("clock_stalled_wall_s", 0.0)
        return (f"the wall-clock timeout ({summary['wall_timed_out']:g} s) stopped the run after "
                f"{summary['metrics']['duration_s']:.2f} s of simulated time, before its end"
                + (f": the simulated clock had stalled at {summary['sim_t_end_s']:.2f} s for {stalled:.1f} s "
                   "of wall time" if stalled >= STALLED_CLOCK_WALL_S else ""))
    if summary.get("ends_before_t_f"):
        return (f"the bag's data ends at {summary['data_end_s']:.2f} s, before the last leg's t_f = "
                f"{summary['t_f_s']:.2f} s: the run was cut short")
    holding = summary.get("collision_modes", {}).get(HOLD_NO_PLAN, 0)
    if planning and holding:
        return (f"the vehicle collided while holding without a plan ({holding} states inside the true obstacle "
                f"on {HOLD_NO_PLAN}): the planner gave it none to fly")
    fraction = summary.get("on_plan_fraction", float("nan"))
    if planning and not fraction > 0.0:
        return "the vehicle flew no plan: every command was a hold; see the replans above"
    if realtime and planning and not fraction >= MIN_ON_PLAN_FRACTION:
        flown = "no plan" if not fraction > 0 else f"a plan for only {100 * fraction:.0f} % of the legs' time"
        return (f"the vehicle flew {flown} (at least {100 * MIN_ON_PLAN_FRACTION:.0f} % is required on the wall "
                f"clock): the planner was too late; see the late and discarded replans above")
    return ""


def print_summary(s: dict) -> None:
    m = s["metrics"]
    rows = [
        ("final error |y(t_f) - y_d|", f"{m['final_error_m']:.3f} m"),
        (f"after a {m['dwell_s']:.1f} s dwell: error / largest drift",
         f"{m['final_error_end_m']:.3f} m / {m['dwell_drift_max_m']:.3f} m"),
        ("min clearance to the true obstacle", f"{m['min_clearance_m']:.3f} m"),
        ("collision", "YES" if m["collision"] else "no"),
        ("energy ∫|f| dt / ∫|f|² dt", f"{m['energy_ns']:.4g} N·s / {m['energy_n2s']:.4g} N²s"),
        ("tether slack onsets", f"{s['slack_onsets']}"),
        ("replans (feasible / total)", f"{s['replans_feasible']} / {s['replans']}"),
        ("on a plan / plan age median, max", f"{100 * s['on_plan_fraction']:.1f} % / {s['plan_age_median_s']:.2f}, "
                                             f"{s['plan_age_max_s']:.2f} s"),
        ("replans late / budget-limited / discarded",
         f"{s['late_replans']} / {s['budget_replans']} / {s['discarded_replans']}"),
        ("planner solve time median / max", f"{s['solve_time_median_s']:.3f} / {s['solve_time_max_s']:.3f} s"),
        ("feedback modes", ", ".join(f"{k} {v}" for k, v in s.get("feedback_modes", s["command_modes"]).items())),
        ("wall time", f"{s['wall_s']:.1f} s"),
    ]
    tail = [("result", "ok" if s.get("result", "ok") == "ok" else f"FAILED: {s['result']}")]
    if s.get("replans_certified", 0) + s.get("replans_uncertified", 0):
        rows.append(("replans certified / uncertified", f"{s['replans_certified']} / {s['replans_uncertified']}"))
        rows.append(("certified P(collision) bound median / max",
                     f"{s['certified_bound_median']:.4f} / {s['certified_bound_max']:.4f}"))
    if "rtf" in s:
        rows.append(("simulated s per wall s", f"{s['rtf']:.2f}"))
        rows.append(("feedback latency p99 (in process)", f"{s['feedback_latency_p99_ms']:.2f} ms"))
    rows += tail
    width = max(len(r[0]) for r in rows)
    print("-" * (width + 20))
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    print("-" * (width + 20))


if __name__ == "__main__":
    sys.exit(main())
