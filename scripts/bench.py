#!/usr/bin/env python3
"""Project benchmarks: prints a table; with --json the last line is one JSON object of all figures.

Examples:
    python scripts/bench.py                      # everything
    python scripts/bench.py --only rollout --json
    python scripts/bench.py --out out/bench.json

Each benchmark is one function registered with @benchmark(name); it returns
{figure_name: value}. Targets (the project's aims) are checked and shown.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

BENCHMARKS: dict[str, Callable[[argparse.Namespace], dict]] = {}
# figure -> (comparison, target): the project's aims, checked and shown beside each figure
TARGETS: dict[str, tuple[str, float]] = {
    "rollout_state_steps_per_s": (">=", 5e6),
    "rollout_batch_s": ("<=", 0.040),
    "plan3d_cold_ratio": ("<=", 2.5),  # a 3D solve within 2.5x the planar one, measured alternately
    "plan3d_warm_ratio": ("<=", 2.5),
    "plan_cold_median_s": ("<=", 0.12),
    "plan_warm_median_s": ("<=", 0.05),
    "plan_cold_median_s_n50": ("<=", 0.6),
    "plan_warm_median_s_n50": ("<=", 0.25),
    # the fast-replans planner against the reference, measured alternately (bench_solvers)
    "plan_cold_speedup": (">=", 1.6),
    "plan_warm_speedup": (">=", 3.0),
    "plan_warm_chain_speedup": (">=", 3.0),
    "plan_cold_speedup_n50": (">=", 1.5),
    "plan_warm_speedup_n50": (">=", 2.5),
    "plan_warm_speedup_water": (">=", 3.0),
    "plan_warm_median_s_water_fast": ("<=", 0.3),
    "certify_median_s_fast": ("<=", 0.5),
    "certify_replan_median_s_fast": ("<=", 0.5),
    "plan_iteration_over_eval_ratio": ("<=", 5.0),
    "certify_median_s": ("<=", 0.25),
    "plan_peak_rss_mb": ("<=", 1500.0),
    "mission_lockstep_rtf": (">=", 5.0),
    "mission_realtime_wall_over_sim": ("<=", 1.2),  # the old test: within 20 % of the wall clock
    "feedback_latency_p99_ms": ("<=", 2.0),
    "mppi_strong_rate_hz": (">=", 20.0),
    "campaign_paper_scale_estimate_s": ("<=", 3600.0),
    "campaign_online_paper_scale_estimate_s": ("<=", 3600.0),  # both online methods, 600 cells each
    "campaign_worker_peak_rss_mb": ("<=", 1024.0),
    "realtime_on_plan_fraction_loaded": (">=", 0.95),
    "realtime_final_error_m_loaded": ("<=", 0.35),
    "realtime_accepted_replans_loaded": (">=", 7.0),
    "realtime_plan_age_max_s_loaded": ("<=", 2.0),
    "realtime_on_plan_fraction_water_loaded": (">=", 0.9),
    "realtime_collisions_water_loaded": ("<=", 0.0),
    "realtime_on_plan_fraction_loaded2": (">=", 0.9),
    "realtime_collisions_loaded2": ("<=", 0.0),
}
# Scenarios whose obstacle lies on or near the straight start-target
# line, so that the collision CVaR is active (t_f 10-12 s, 200-240 steps).
PLAN_SEEDS = (6, 17, 34, 46, 51)
AUTHORS_SCENARIOS = ROOT / "data" / "authors_scenarios" / "path_100_obs.json"


def benchmark(name: str):
    def register(fn):
        BENCHMARKS[name] = fn
        return fn

    return register


def timed(fn, repeat: int) -> list[float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


@benchmark("rollout")
def bench_rollout(args) -> dict:
    """1000 sampled models x 200 Euler–Maruyama steps (dt 0.05 s), process noise on.

    ``rollout_state_steps_per_s``: the integrator alone, each model held open
    loop at its own gravity trim from an upright start (stays finite).
    ``rollout_closed_loop_state_steps_per_s``: the same batch with the PD
    feedback law in the loop around a swinging start (what the Monte Carlo pays).
    """
    from uuv_feedback.law import FeedbackLaw
    from uuv_sim.integrate import rollout
    from uuv_sim.model import NUMPY_OPS, ModelParams, rest_state
    from uuv_sim.scenario import generate
    from uuv_sim.uncertainty import NoiseConfig, sample_models

    n, steps, dt = 1000, 200, 0.05
    params = ModelParams()
    scenario = generate(0)
    rng = np.random.default_rng(0)
    models = sample_models(rng, n, 0.2, scenario.obstacle_array, params)
    increments = NoiseConfig().process_increments(rng, steps, n, dt)
    own_trim = np.stack([np.zeros(n), np.zeros(n), -models.m_bar * params.g, np.zeros(n)])
    upright = rest_state((0.0, 3.0, 0.0), params)
    open_loop = lambda: rollout(upright, lambda k, x: own_trim, models, dt, steps, increments)  # noqa: E731

    law = FeedbackLaw(params=params)
    x0 = scenario.initial_state(params)
    x_ref = [np.full(n, v) for v in x0]
    u_ff = [np.full(n, v) for v in params.gravity_trim()]
    closed = lambda: rollout(  # noqa: E731
        x0, lambda k, x: law.components(u_ff, x_ref, x, NUMPY_OPS), models, dt, steps, increments)

    # the same closed loop in a harbour's water (every model its own current and wave)
    from uuv_sim.environment import Environment, sample_environments

    wet = models.with_environment(sample_environments(rng, n, Environment(0.2, 0.0, 0.2)))
    closed_water = lambda: rollout(  # noqa: E731
        x0, lambda k, x: law.components(u_ff, x_ref, x, NUMPY_OPS), wet, dt, steps, increments)

    figures = {}
    for key, run in (("rollout", open_loop), ("rollout_closed_loop", closed), ("rollout_closed_loop_water", closed_water)):
        result = run()  # warm-up: first touch of the output arrays
        assert np.all(np.isfinite(result.xs)), f"{key} diverged"
        best = statistics.median(timed(run, args.repeat))
        figures[f"{key}_batch_s"] = best
        figures[f"{key}_state_steps_per_s"] = n * steps / best
    return figures


@benchmark("rollout3d")
def bench_rollout_3d(args) -> dict:
    """The 3D model's closed-loop rollout against the planar one, in the same run, alternating: 1000 sampled
    models x 200 Euler–Maruyama steps with the PD law in the loop, process noise on.

    ``rollout3d_cost_ratio``: the median over the pairs of the 3D batch's time over the planar one's.
    """
    from uuv_feedback.law import FeedbackLaw
    from uuv_sim.integrate import rollout, rollout_3d
    from uuv_sim.model import NUMPY_OPS, ModelParams
    from uuv_sim.model3d import ModelParams3d, param_view_3d, rest_state_3d
    from uuv_sim.scenario import generate
    from uuv_sim.uncertainty import NoiseConfig, sample_models

    n, steps, dt = 1000, 200, 0.05
    params, params3 = ModelParams(), ModelParams3d()
    scenario = generate(0)
    rng = np.random.default_rng(0)
    models = sample_models(rng, n, 0.2, scenario.obstacle_array, params)
    increments = NoiseConfig().process_increments(rng, steps, n, dt)
    increments3 = np.concatenate([increments, increments[:, :2]], axis=1)  # the out-of-plane joints' own draws
    law, law3 = FeedbackLaw(params=params), FeedbackLaw(params=params3)
    x0 = scenario.initial_state(params)
    (x_0, d_0, X_0) = scenario.start_y
    x0_3 = rest_state_3d((x_0, 0.5, d_0, X_0, 0.0), params3)
    ref, ref3 = [np.full(n, v) for v in x0], [np.full(n, v) for v in rest_state_3d((x_0, 0.0, d_0, X_0, 0.0))]
    u_ff, u_ff3 = [np.full(n, v) for v in params.gravity_trim()], [np.full(n, v) for v in params3.gravity_trim()]
    view3 = param_view_3d(params3, m=models.m, m_bar=models.m_bar, c=models.c)
    planar = lambda: rollout(x0, lambda k, x: law.components(u_ff, ref, x, NUMPY_OPS), models, dt, steps,  # noqa: E731
                             increments)
    three_d = lambda: rollout_3d(x0_3, lambda k, x: np.stack(law3.components(u_ff3, ref3, list(x), NUMPY_OPS)),  # noqa: E731
                                 view3, n, dt, steps, increments3)
    assert np.all(np.isfinite(planar().xs)) and np.all(np.isfinite(three_d().xs))  # warm-up, finite
    pairs = [(timed(planar, 1)[0], timed(three_d, 1)[0]) for _ in range(args.repeat)]
    planar_s = statistics.median(p for p, _ in pairs)
    three_d_s = statistics.median(t for _, t in pairs)
    return {"rollout3d_planar_state_steps_per_s": n * steps / planar_s,
            "rollout3d_state_steps_per_s": n * steps / three_d_s,
            "rollout3d_cost_ratio": statistics.median(t / p for p, t in pairs)}


@benchmark("plan3d")
def bench_plan_3d(args) -> dict:
    """RA-SAA+FB's 3D solve against the planar one, in the same run, alternating: PLAN_SEEDS' scenarios
    and the same scenarios lifted out of their plane (``uuv_sim.scene3d.lift``), N = 10, eps 0.2, the
    gains of ``ra-saa-fb``, each problem built and compiled before it is timed.

    Cold: from the start at rest. Warm: from the first plan's nominal state at 1 s over the horizon
    left, from the plan's shifted inputs and the cold solve's primal-dual point, on fresh samples.
    ``plan3d_cold_ratio`` / ``plan3d_warm_ratio``: the median over the scenarios of the 3D solve's
    time over the planar one's.
    """
    from uuv_planner import methods
    from uuv_planner.saa import SaaConfig, SolveRequest, draw_samples, draw_samples_3d, get_problem
    from uuv_sim.model import ModelParams
    from uuv_sim.model3d import ModelParams3d, rest_state_3d
    from uuv_sim.scenario import generate
    from uuv_sim.scene3d import lift

    config = SaaConfig(gains=methods.gains("ra-saa-fb"))
    rows = {"planar": [], "3d": []}
    for seed in PLAN_SEEDS:
        scenario = generate(seed)
        scene = lift(scenario, seed)
        steps = scenario.steps(config.dt_s)
        later = steps - 20

        def planar(rng):
            problem = get_problem(config, steps, ModelParams())
            draws = [draw_samples(rng, config.n_samples, 0.2, scenario.obstacle_array, k, config.dt_s)
                     for k in (steps, later)]
            return problem, draws, scenario.initial_state(), scenario.target_y, scenario.obstacle_array

        def three_d(rng):
            cfg = dataclasses.replace(config, n_obstacles=len(scene.spheres))
            problem = get_problem(cfg, steps, ModelParams3d())
            draws = [draw_samples_3d(rng, cfg.n_samples, 0.2, scene, k, cfg.dt_s) for k in (steps, later)]
            return problem, draws, rest_state_3d(scene.start_y), scene.target_y, np.zeros((0, 3))

        for kind, setup in (("planar", planar), ("3d", three_d)):
            problem, (first_samples, later_samples), x0, target, expected = setup(np.random.default_rng(seed))
            problem.restore(None)
            first = problem.solve(SolveRequest(x0, target, steps, first_samples, expected))
            again = None
            if first.plan is not None:
                again = problem.solve(SolveRequest(first.plan.nominal[20], target, later, later_samples, expected,
                                                   initial_u=first.plan.u[20:], warm=True, t0_s=1.0))
            rows[kind].append((first.solve_time_s, first.feasible, first.iterations,
                               math.nan if again is None else again.solve_time_s))
    figures = {}
    for kind, suffix in (("planar", "_planar"), ("3d", "")):
        figures[f"plan3d_cold_median_s{suffix}"] = statistics.median(r[0] for r in rows[kind])
        figures[f"plan3d_warm_median_s{suffix}"] = statistics.median(r[3] for r in rows[kind])
        figures[f"plan3d_feasible_of_5{suffix}"] = sum(r[1] for r in rows[kind])
        figures[f"plan3d_cold_iterations_median{suffix}"] = statistics.median(r[2] for r in rows[kind])
    figures["plan3d_cold_ratio"] = statistics.median(t[0] / p[0] for p, t in zip(rows["planar"], rows["3d"]))
    figures["plan3d_warm_ratio"] = statistics.median(t[3] / p[3] for p, t in zip(rows["planar"], rows["3d"]))
    return figures


@benchmark("plan")
def bench_plan(args) -> dict:
    """RA-SAA+FB solve times on PLAN_SEEDS at eps 0.2, dt 0.05 s, 25 knots.

    Cold: from the start at rest, no warm start (the problem already built and
    compiled; build times reported separately). Warm: the state advanced 1 s
    along the first plan, horizon shrunk by 1 s, warm-started from the shifted
    plan and the previous primal-dual point.
    """
    import subprocess

    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import generate

    from uuv_planner.certify import CertifyConfig

    figures = {}
    for n in (10, 20, 50):
        cold, warm, cold_it, warm_it, builds, feasible = [], [], [], [], [], 0
        ratios, certify_s, certified = [], [], 0
        for seed in PLAN_SEEDS:
            scenario = generate(seed)
            planner = Planner(scenario, SaaConfig(n_samples=n), 0.2, np.random.default_rng(1))
            builds.append(planner.problem.build_time_s)  # graph + NLP + (cached) compiled object
            first = planner.plan(scenario.initial_state(), 0.0, warm=False)
            cold.append(first.solve_time_s)
            cold_it.append(first.iterations)
            feasible += first.feasible
            stats = planner.problem.last_stats
            # one forward evaluation of all rollouts: a call of the rows g (the objective is their bound)
            forward_s = stats["t_wall_nlp_g"] / max(stats["n_call_nlp_g"], 1)
            ratios.append(first.solve_time_s / max(first.iterations, 1) / forward_s)
            # a replan at 1 s, from a state the vehicle measured (as the node and the campaign replan)
            again = planner.plan(first.plan.nominal[20], 1.0, warm=True, measured=True)
            warm.append(again.solve_time_s)
            warm_it.append(again.iterations)
            if n == 10 and again.plan is not None:  # certify the replan: 2 000 fresh plants per round, rounds alone (no wall budget)
                kept = planner.certify(again, np.random.default_rng(seed), CertifyConfig())
                certify_s.append(kept.certification.time_s)
                certified += kept.certification.certified
        suffix = "" if n == 10 else f"_n{n}"
        figures[f"plan_cold_median_s{suffix}"] = statistics.median(cold)
        figures[f"plan_warm_median_s{suffix}"] = statistics.median(warm)
        figures[f"plan_cold_max_s{suffix}"] = max(cold)
        figures[f"plan_cold_iterations_median{suffix}"] = statistics.median(cold_it)
        figures[f"plan_warm_iterations_median{suffix}"] = statistics.median(warm_it)
        figures[f"plan_build_median_s{suffix}"] = statistics.median(builds)
        figures[f"plan_feasible_of_5{suffix}"] = feasible
        figures[f"plan_iteration_over_eval_ratio{suffix}"] = statistics.median(ratios)
        if certify_s:
            figures["certify_median_s"] = statistics.median(certify_s)
            figures["certified_of_5"] = certified
    # the N = 10 problem in a harbour's water (0.2 m/s, 0.2 m waves), its samples' water drawn
    from uuv_sim.environment import Environment

    cold, warm, feasible = [], [], 0
    for seed in PLAN_SEEDS:
        scenario = generate(seed)
        planner = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1), environment=Environment(0.2, 0.0, 0.2))
        first = planner.plan(scenario.initial_state(), 0.0, warm=False)
        cold.append(first.solve_time_s)
        feasible += first.feasible
        if first.plan is not None:
            warm.append(planner.plan(first.plan.nominal[20], 1.0, warm=True).solve_time_s)
    figures["plan_cold_median_s_water"] = statistics.median(cold)
    figures["plan_warm_median_s_water"] = statistics.median(warm) if warm else math.nan
    figures["plan_feasible_of_5_water"] = feasible
    probe = (
        "import resource, numpy as np\n"
        "from uuv_planner.planner import Planner\nfrom uuv_planner.saa import SaaConfig\n"
        "from uuv_sim.scenario import generate\n"
        "sc = generate(17)\np = Planner(sc, SaaConfig(n_samples=50), 0.2, np.random.default_rng(1))\n"
        "r = p.plan(sc.initial_state(), 0.0)\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True)
    figures["plan_peak_rss_mb"] = float(out.stdout.strip().splitlines()[-1])
    # one-off cost of a structure never seen on this machine: codegen + gcc
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        compile_probe = (
            "import time\nfrom uuv_planner.saa import SaaConfig, SaaProblem\n"
            "t = time.perf_counter(); SaaProblem(SaaConfig(), 200); print(time.perf_counter() - t)\n"
        )
        out = subprocess.run([sys.executable, "-c", compile_probe], check=True, capture_output=True, text=True,
                             env={**os.environ, "UUV_CACHE_DIR": cache})
        figures["plan_first_build_with_compile_s"] = float(out.stdout.strip().splitlines()[-1])
    # what the codegen buys: the same cold solves in CasADi's interpreter
    interpreted = []
    for seed in PLAN_SEEDS:
        scenario = generate(seed)
        planner = Planner(scenario, SaaConfig(compile=False), 0.2, np.random.default_rng(1))
        interpreted.append(planner.plan(scenario.initial_state(), 0.0, warm=False).solve_time_s)
    figures["plan_cold_median_s_interpreted"] = statistics.median(interpreted)
    return figures


# the Planner options of the fast-replans planner, beside its SaaConfig (fast_replans_config)
FAST_REPLANS_PLANNER: dict = {}  # common random numbers cost final error in missions (docs/planner.md)


def fast_replans_certify():
    """The certification of ``mission.py --fast-replans`` in lockstep (``MissionOptions.fast_replans``'s
    planner parameters, ``certify_search: step`` among them)."""
    from uuv_bringup.mission_nodes import FAST_REPLANS
    from uuv_planner.online import OnlineConfig

    return OnlineConfig(**FAST_REPLANS).certify_config()


def fast_replans_config(n: int, **kw):
    """The problem of ``mission.py --fast-replans`` (``MissionOptions.fast_replans``): IPOPT's cold solves,
    the SQP's warm ones, the final-depth rows lazy; its ``Planner`` takes ``FAST_REPLANS_PLANNER``."""
    from uuv_planner.saa import SaaConfig

    return SaaConfig(n_samples=n, warm_solver="sqp", lazy_rows=("final_depth_m",), **kw)


@benchmark("solvers")
def bench_solvers(args) -> dict:
    """The fast-replans planner against the reference (IPOPT, every row, fresh draws), alternately.

    On PLAN_SEEDS at eps 0.2: the cold solve, the replan at 1 s from the first plan's nominal (as
    bench_plan), its certification (N = 10), and the median of it and four more replans a second
    apart (``plan_warm_chain_median_s``). Each (seed, planner) runs ``--repeat`` times,
    alternating which planner goes first; a figure is the median over the seeds of each seed's
    minimum; ``..._speedup`` is the reference's figure over the fast planner's. ``_fast`` and
    ``_reference`` name the two.
    """
    from uuv_planner.certify import CertifyConfig
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.environment import Environment
    from uuv_sim.scenario import generate

    figures = {}
    cases = [(10, None, ""), (50, None, "_n50"), (10, Environment(0.2, 0.0, 0.2), "_water")]
    for n, water, suffix in cases:
        profiles = {"reference": (SaaConfig(n_samples=n), {}), "fast": (fast_replans_config(n), FAST_REPLANS_PLANNER)}
        certify_configs = {"reference": CertifyConfig(), "fast": fast_replans_certify()}
        phases = ("cold", "warm", "warm_chain", "certify", "certify_replan")
        times = {name: {seed: {phase: [] for phase in phases} for seed in PLAN_SEEDS} for name in profiles}
        info = {name: {"cold_it": [], "warm_it": [], "feasible": 0, "warm_feasible": 0, "certified": 0,
                       "replans_certified": 0, "replans_certifying": 0} for name in profiles}
        for name, (config, options) in profiles.items():  # built and compiled before the clock
            Planner(generate(PLAN_SEEDS[0]), config, 0.2, np.random.default_rng(1), environment=water,
                    **options).prepare_horizons()
        for rep in range(max(1, args.repeat // 2)):
            for seed in PLAN_SEEDS:
                scenario = generate(seed)
                order = list(profiles) if (rep + seed) % 2 == 0 else list(profiles)[::-1]
                for name in order:
                    config, options = profiles[name]
                    planner = Planner(scenario, config, 0.2, np.random.default_rng(1), environment=water, **options)
                    first = planner.plan(scenario.initial_state(), 0.0, warm=False)
                    row = times[name][seed]
                    row["cold"].append(first.solve_time_s)
                    if first.plan is None:
                        continue
                    again = planner.plan(first.plan.nominal[20], 1.0, warm=True, measured=True)
                    row["warm"].append(again.solve_time_s)
                    if rep == 0:
                        info[name]["cold_it"].append(first.iterations)
                        info[name]["warm_it"].append(again.iterations)
                        info[name]["feasible"] += first.feasible
                        info[name]["warm_feasible"] += again.feasible
                    latest = again
                    certifying = n == 10 and water is None
                    if certifying and again.plan is not None:
                        latest = planner.certify(again, np.random.default_rng(seed), certify_configs[name])
                        row["certify"].append(latest.certification.time_s)
                        if rep == 0:
                            info[name]["certified"] += latest.certification.certified
                    # four more replans a second apart, each from the last (certified) plan with its margin,
                    # and certified in turn: what a leg's later replans and certifications cost
                    chain, chain_certify = [again.solve_time_s], []
                    for k in range(2, 6):
                        if latest.plan is None:
                            break
                        latest = planner.plan(latest.plan.nominal[20], float(k), warm=True, measured=True)
                        chain.append(latest.solve_time_s)
                        if certifying and latest.feasible:
                            latest = planner.certify(latest, np.random.default_rng([seed, k]), certify_configs[name])
                            chain_certify.append(latest.certification.time_s)
                            if rep == 0:
                                info[name]["replans_certified"] += latest.certification.certified
                                info[name]["replans_certifying"] += 1
                    row["warm_chain"].append(statistics.median(chain))
                    if chain_certify:
                        row["certify_replan"].append(statistics.median(chain_certify))
        for phase in phases:
            medians = {}
            for name in profiles:
                mins = [min(v[phase]) for v in times[name].values() if v[phase]]
                if mins:
                    medians[name] = statistics.median(mins)
            if len(medians) < 2:
                continue
            key = f"{phase}_median_s" if phase.startswith("certify") else f"plan_{phase}_median_s{suffix}"
            figures[f"{key}_fast"] = medians["fast"]
            figures[f"{key}_reference"] = medians["reference"]
            figures[f"{key.replace('_median_s', '_speedup')}"] = medians["reference"] / medians["fast"]
        for name in profiles:
            figures[f"plan_cold_iterations_median{suffix}_{name}"] = statistics.median(info[name]["cold_it"])
            figures[f"plan_warm_iterations_median{suffix}_{name}"] = statistics.median(info[name]["warm_it"])
            figures[f"plan_feasible_of_5{suffix}_{name}"] = info[name]["feasible"]
            figures[f"plan_warm_feasible_of_5{suffix}_{name}"] = info[name]["warm_feasible"]
            if n == 10 and water is None:
                figures[f"certified_of_5_{name}"] = info[name]["certified"]
                figures[f"certified_replans_{name}"] = info[name]["replans_certified"]
                figures[f"certifying_replans_{name}"] = info[name]["replans_certifying"]
    return figures


@benchmark("mission")
def bench_mission(args) -> dict:
    """Full lockstep missions (seed 17, plant seed 3), all nodes in one process.

    ``mission_lockstep_rtf``: simulated seconds per wall second of the
    simulator's stepping loop, without the wall time the loop stood waiting
    for the planner's answers (in lockstep the latency model stands in for
    the planner's compute: the feedback holds state ``tick + latency`` until
    the tick's plan is in, and that hold is what is taken out). Median of 3
    missions; ``_single_executor`` is the same on rclpy's
    SingleThreadedExecutor. ``mission_lockstep_rtf_with_planner`` keeps the
    wait in. ``feedback_latency_p99_ms``: state in to command out inside the
    feedback node (conversion, law, publish). ``planner_replan_median_s``:
    solve time per tick in the node. ``mission_realtime_wall_over_sim``: wall
    seconds per simulated second of a real-time mission (seed 5); 1.0 is exact.
    """
    import tempfile
    from pathlib import Path

    from uuv_bringup.mission_nodes import MissionOptions, free_domain_id, run_in_process

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ["ROS_DOMAIN_ID"] = str(free_domain_id())

    def missions(executor: str, count: int) -> list[dict]:
        out = []
        for i in range(count):
            with tempfile.TemporaryDirectory() as tmp:
                out.append(run_in_process(MissionOptions(bag=Path(tmp) / "bag", seed=17, plant_seed=3,
                                                         executor=executor)))
        return out

    def rtf(live) -> float:
        return live.t_end_s / (live.sim_wall_s - live.planner_wait_s)

    runs = missions("events", 3)
    single = missions("single", 1)
    with tempfile.TemporaryDirectory() as tmp:  # real time: how closely the wall clock is kept
        realtime = run_in_process(MissionOptions(bag=Path(tmp) / "bag", seed=5, plant_seed=3, realtime=True))
    live = runs[0]
    solves = np.concatenate([r.planner_solve_times_s for r in runs])
    latencies = np.concatenate([r.feedback_latencies_s for r in runs])
    return {
        "mission_lockstep_rtf": float(np.median([rtf(r) for r in runs])),
        "mission_lockstep_rtf_min": float(np.min([rtf(r) for r in runs])),
        "mission_lockstep_rtf_single_executor": rtf(single[0]),
        "mission_lockstep_rtf_with_planner": float(np.median([r.t_end_s / r.sim_wall_s for r in runs])),
        "mission_planner_wait_s": float(np.median([r.planner_wait_s for r in runs])),
        "mission_sim_s": live.t_end_s,
        "feedback_latency_p99_ms": float(np.percentile(latencies, 99) * 1e3),
        "feedback_latency_median_ms": float(np.median(latencies) * 1e3),
        "planner_replan_median_s": float(np.median(solves)),
        "planner_replan_max_s": float(np.max(solves)),
        "mission_realtime_wall_over_sim": realtime.sim_wall_s / realtime.t_end_s,
    }


REALTIME_RUNS = 3  # each real-time figure is the median of this many runs
WATER_MISSION = ROOT / "ros_ws" / "src" / "uuv_bringup" / "uuv_bringup" / "missions" / "seed17_current_waves.yaml"


@benchmark("realtime")
def bench_realtime(args) -> dict:
    """Missions on the wall clock (the two-phase online mode), alone and beside busy processes.

    The default mission (seed 17) and the water mission (``missions/seed17_current_waves.yaml``), each
    with nothing else running (``_alone``/``_water_alone``) and beside one process that keeps a core
    busy (``_loaded``/``_water_loaded``); the default mission also beside two (``_loaded2``: both cores).
    The busy processes are started and ended by the bench, by pid. Per case, medians of
    ``REALTIME_RUNS`` runs of: ``realtime_on_plan_fraction`` (the legs' time flown on a plan),
    ``realtime_final_error_m``, ``realtime_accepted_replans`` (answers that published a plan, the offline
    one included, of 10), ``realtime_late_replans`` and ``realtime_plan_age_max_s``; and
    ``realtime_collisions`` (runs that collided, of ``REALTIME_RUNS``).
    """
    import subprocess
    import tempfile

    from uuv_bringup.mission_nodes import MissionOptions, free_domain_id, run_in_process
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ["ROS_DOMAIN_ID"] = str(free_domain_id())
    cases = (("_alone", None, 0), ("_loaded", None, 1), ("_water_alone", WATER_MISSION, 0),
             ("_water_loaded", WATER_MISSION, 1), ("_loaded2", None, 2))
    figures: dict[str, float] = {}
    for suffix, mission_file, busy in cases:
        rows = []
        for _ in range(REALTIME_RUNS):
            burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
            try:
                with tempfile.TemporaryDirectory() as tmp:
                    run_in_process(MissionOptions(bag=Path(tmp) / "bag", realtime=True, mission_file=mission_file))
                    run = read_run(Path(tmp) / "bag")
                    scores = score_run(run)
            finally:
                for burner in burners:
                    burner.kill()
                    burner.wait()
            published = sum(1 for _t, _m, v in run.planner if "solve_time_s" in v and float(v.get("plan_t0_s", -1)) >= 0)
            rows.append({"on_plan_fraction": scores["on_plan_fraction"], "final_error_m": scores["final_error_m"],
                         "accepted_replans": published, "late_replans": scores["late_replans"],
                         "plan_age_max_s": scores["plan_age_max_s"], "collision": float(scores["collision"])})
        for key in ("on_plan_fraction", "final_error_m", "accepted_replans", "late_replans", "plan_age_max_s"):
            figures[f"realtime_{key}{suffix}"] = float(np.median([r[key] for r in rows]))
        figures[f"realtime_collisions{suffix}"] = float(sum(r["collision"] for r in rows))
    return figures


@benchmark("mppi")
def bench_mppi(args) -> dict:
    """The control rate of MPPI for one plant (strong: 1000 x 200; campaign: 64 x 100 per plant)."""
    from uuv_planner.baselines.mppi import Mppi, MppiConfig
    from uuv_sim.scenario import generate

    scenario = generate(17)
    out = {}
    for key, cfg in (("mppi_strong_rate_hz", MppiConfig.strong()), ("mppi_campaign_rate_hz", MppiConfig(64, 100)),
                     ("mppi_authors_rate_hz", MppiConfig.authors())):
        ctrl = Mppi(cfg)
        ctrl.reset(scenario, 1, np.random.default_rng(0))
        x = scenario.initial_state()[None]
        ctrl.command(0, 0.0, x)
        times = timed(lambda: ctrl.command(0, 0.0, x), max(args.repeat, 10))
        out[key] = 1.0 / statistics.median(times)
    return out


CAMPAIGN_SAMPLE_LOCATIONS = (10, 30, 50, 70, 90)  # evenly spaced through the authors' 100 (0-based)


@benchmark("campaign")
def bench_campaign(args) -> dict:
    """The paper-scale campaign (100 locations x 20 models x 6 eps x 4 methods) extrapolated.

    Measured: 5 of the authors' locations, evenly spaced through their file
    (``CAMPAIGN_SAMPLE_LOCATIONS``), x 20 models x their 6 eps x 4 methods, on 2
    worker processes. Every eps is sampled because the cost depends on it
    (RA-SAA's solves go infeasible and run to their iteration limit as eps
    grows). The estimate splits the measured wall time in two: the cells'
    compute (their summed ``cell_time_s`` over the workers), scaled to the 2 400
    cells, and what is paid once (worker start-up, solver builds), counted
    once. Scaling the whole wall time counted the builds 20 times over. The
    locations' costs differ (40-180 s per location in the complete run of
    on the authors' locations), so five of them estimate the mean to about 15 %.
    ``campaign_worker_peak_rss_mb`` is the largest peak RSS of any worker.
    The locations come from ``data/authors_scenarios/path_100_obs.json``; a
    missing file is an error, never a silent substitute.

    ``campaign_online_paper_scale_estimate_s``: the online methods
    ``ra-saa-fb-online`` and ``ra-saa-fb-certified`` (1 Hz replanning per
    plant) on locations 10, 50 and 90 at eps 0.2, 20 plants, their cells'
    compute scaled to 600 cells each on the 2 workers.
    """
    import json
    import tempfile

    from uuv_planner.evaluation.campaign import CampaignConfig, cell_file, run_campaign

    authors = AUTHORS_SCENARIOS
    workers = 2
    with tempfile.TemporaryDirectory() as out:
        cfg = CampaignConfig(locations=len(CAMPAIGN_SAMPLE_LOCATIONS), models=20,
                             eps=(0.01, 0.02, 0.05, 0.1, 0.2, 0.5),
                             scenarios=_subset(authors, CAMPAIGN_SAMPLE_LOCATIONS, out))
        t0 = time.perf_counter()
        run_campaign(cfg, Path(out) / "run", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        cells = [json.loads(cell_file(Path(out) / "run", cfg, *c).read_text()) for c in cfg.cells()]
    per_method = {}
    for c in cells:
        per_method[c["method"]] = per_method.get(c["method"], 0.0) + c["cell_time_s"]
    compute = sum(per_method.values()) / workers
    once = max(wall - compute, 0.0)
    scale = (100 * 6) / (cfg.locations * len(cfg.eps))  # 100 locations x the authors' 6 eps: 2 400 cells
    figures = {
        "campaign_paper_scale_estimate_s": once + compute * scale,
        "campaign_on_authors_scenarios": float(bool(cfg.scenarios)),
        "campaign_measured_subset_wall_s": wall,
        "campaign_paid_once_s": once,
        "campaign_worker_peak_rss_mb": max(c["worker_peak_rss_mb"] for c in cells),
    }
    for m, t in per_method.items():
        figures[f"campaign_cell_s_{m}"] = t / (cfg.locations * len(cfg.eps))
    # the online methods (replanning at 1 Hz per plant), 3 of the 5 locations at eps 0.2; their
    # cost hardly depends on eps (RA-SAA+FB stays feasible), so it is scaled to the 600 cells of each
    online = ("ra-saa-fb-online", "ra-saa-fb-certified")
    with tempfile.TemporaryDirectory() as out:
        ocfg = CampaignConfig(locations=3, models=20, eps=(0.2,), methods=online,
                              scenarios=_subset(authors, CAMPAIGN_SAMPLE_LOCATIONS[::2], out))
        t0 = time.perf_counter()
        run_campaign(ocfg, Path(out) / "run", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        cells = [json.loads(cell_file(Path(out) / "run", ocfg, *c).read_text()) for c in ocfg.cells()]
    per_online = {m: sum(c["cell_time_s"] for c in cells if c["method"] == m) / ocfg.locations for m in online}
    compute = sum(per_online.values()) * 600 / workers
    figures["campaign_online_paper_scale_estimate_s"] = max(wall - sum(c["cell_time_s"] for c in cells) / workers,
                                                            0.0) + compute
    for m, t in per_online.items():
        figures[f"campaign_cell_s_{m}"] = t
    return figures


def _subset(authors: Path, locations, out: str) -> str:
    """A scenario file of the authors' ``locations`` in ``out``."""
    import json

    if not authors.exists():
        raise FileNotFoundError(f"{authors}: the authors' scenario file is missing (it is part of the repository)")
    data = json.loads(authors.read_text())
    data["scenarios"] = [data["scenarios"][k] for k in locations]
    path = Path(out) / "sample_scenarios.json"
    path.write_text(json.dumps(data))
    return str(path)


def machine_record() -> dict:
    """Where and when the figures were measured: commit, UTC date, CPU model, cores, Python."""
    import datetime
    import subprocess

    def git(*cmd: str) -> str:
        out = subprocess.run(["git", *cmd], cwd=ROOT, capture_output=True, text=True)
        return out.stdout.strip() if out.returncode == 0 else "unknown"

    cpu = "unknown"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor() or "unknown"
    # dirty: code or data differ from the commit (pages and docs do not change a figure)
    dirty = bool(git("status", "--porcelain", "-uno", "--", ".", ":!docs", ":!*.md"))
    return {"commit": git("rev-parse", "--short=7", "HEAD"), "dirty": dirty,
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "cpu_model": cpu, "cpus": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version()}


def write_result(path: Path, payload: dict, tool: str) -> None:
    """Write a measuring tool's JSON (``tools/*.py``) with where it was measured and how it was called
    (``_meta``: :func:`machine_record` and the command line), for ``tools/make_docs.py`` to cite."""
    meta = {**machine_record(), "command": " ".join([f"python {tool}", *sys.argv[1:]])}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**payload, "_meta": meta}, indent=1) + "\n")


def check(name: str, value: float) -> str:
    if name not in TARGETS:
        return ""
    op, target = TARGETS[name]
    ok = value >= target if op == ">=" else value <= target
    return f"{'ok ' if ok else 'MISS'} ({op} {target:g})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default=None, help=f"comma-separated subset of: {', '.join(BENCHMARKS)}")
    ap.add_argument("--repeat", type=int, default=5, help="repetitions of each timed run (median reported)")
    ap.add_argument("--json", action="store_true", help="print all figures as one JSON object on the last line")
    ap.add_argument("--out", default=None, help="also write the JSON to this file")
    args = ap.parse_args(argv)
    names = list(BENCHMARKS) if args.only is None else [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        ap.error(f"unknown benchmark(s) {unknown}; choose from {list(BENCHMARKS)}")
    meta = {**machine_record(), "repeat": args.repeat}  # the code as it was when the run began
    figures: dict[str, float] = {}
    for name in names:
        t0 = time.perf_counter()
        result = BENCHMARKS[name](args)
        figures.update(result)
        print(f"[{name}] done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    width = max(len(k) for k in figures)
    print(f"{'figure':<{width}}  {'value':>14}  target")
    for key, value in figures.items():
        print(f"{key:<{width}}  {value:>14.6g}  {check(key, value)}")
    payload = {**figures, "_meta": meta}
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as fh:
            json.dump(payload, fh, indent=2)
    if args.json:
        print(json.dumps(payload))
    return 0


if __name__ == "__main__":
    sys.exit(main())
