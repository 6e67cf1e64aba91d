#!/usr/bin/env python3
"""Project benchmarks: prints a table; with --json the last line is one JSON object of all figures.

Examples:
    python scripts/bench.py                      # everything
    python scripts/bench.py --only rollout --json
    python scripts/bench.py --out out/bench.json

Each benchmark is one function registered with @benchmark(name); it returns
{figure_name: value}. Targets (from the issues) are checked and shown.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Callable

import numpy as np

BENCHMARKS: dict[str, Callable[[argparse.Namespace], dict]] = {}
# figure -> (comparison, target); the issue that asked for each is named in its benchmark.
TARGETS: dict[str, tuple[str, float]] = {
    "rollout_state_steps_per_s": (">=", 5e6),
    "rollout_batch_s": ("<=", 0.040),
}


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
    """Issue 2: 1000 sampled models x 200 Euler–Maruyama steps (dt 0.05 s), process noise on.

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

    figures = {}
    for key, run in (("rollout", open_loop), ("rollout_closed_loop", closed)):
        result = run()  # warm-up: first touch of the output arrays
        assert np.all(np.isfinite(result.xs)), f"{key} diverged"
        best = statistics.median(timed(run, args.repeat))
        figures[f"{key}_batch_s"] = best
        figures[f"{key}_state_steps_per_s"] = n * steps / best
    return figures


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
    meta = {"machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version()}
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
