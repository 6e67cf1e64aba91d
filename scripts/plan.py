#!/usr/bin/env python3
"""Plan one scenario with RA-SAA+FB (or RA-SAA) and report, plot or dump the plan.

Examples:
    python scripts/plan.py --seed 17 --eps 0.2 --samples 10 --plot out/plan.png
    python scripts/plan.py --seed 17 --method ra-saa --json | tail -1 | python -m json.tool
    python scripts/plan.py --seed 17 --validate 1000      # out-of-sample check
    python scripts/plan.py --seed 34 --certify --json     # certified collision bound, tightened if needed

With --json the last line is one JSON object: status, reason, solve_time_s,
iterations, objective, cvar, terminal_mean_sq_error, terminal_mean_distance, obstacle_margin_m,
with --certify certification (certified / uncertified), certified_collision_bound,
validation_collision_rate, margin_m, n_samples_used, certification_rounds,
certification_time_s, certification_beta and risk_target, dt_s, u (one
[u_theta, u_r, u_l, u_X] per dt step), nominal (one 12-state list per dt step,
starting with the initial state), obstacle ([x_O, d_O, a_O] of the expected
obstacle), target ([xd, dd, Xd]), t_f_s, and validation when asked for.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from uuv_planner import methods
from uuv_planner.certify import CertifyConfig
from uuv_planner.planner import Planner
from uuv_planner.saa import SaaConfig
from uuv_sim.mission import TERMINAL_FORMS, TerminalConfig
from uuv_sim.model import output_map
from uuv_sim.plotting import trajectory_figure
from uuv_sim.scenario import generate
from uuv_sim.uncertainty import PAPER_ALPHA


def finite_or_none(value: float):
    return value if math.isfinite(value) else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=17, help="scenario seed (docs/design.md §2 generator)")
    ap.add_argument("--eps", type=float, default=0.2, help="relative parameter uncertainty in [0, 1)")
    ap.add_argument("--samples", type=int, default=10, help="sampled models N in the SAA problem")
    ap.add_argument("--alpha", type=float, default=PAPER_ALPHA,
                    help="CVaR level of the collision constraint: the mean of the worst alpha share of the "
                         "samples must clear the obstacle (default the paper's)")
    ap.add_argument("--method", choices=methods.names(planning_only=True), default="ra-saa-fb")
    ap.add_argument("--rng-seed", type=int, default=1, help="seed of the sampled models and noise")
    ap.add_argument("--validate", type=int, default=0, metavar="N", help="roll the plan on N fresh samples")
    ap.add_argument("--certify", action="store_true",
                    help="certify the plan: validate on fresh samples, tighten until the bound meets the target")
    ap.add_argument("--risk-target", type=float, default=CertifyConfig.risk_target,
                    help="with --certify: the collision probability to certify")
    ap.add_argument("--certify-samples", type=int, default=CertifyConfig.validation_samples,
                    help="with --certify: fresh samples per validation round")
    ap.add_argument("--budget", type=float, default=CertifyConfig.budget_s,
                    help="with --certify: wall time for all rounds [s] (default: none, the rounds end it)")
    ap.add_argument("--no-compile", action="store_true", help="use CasADi's interpreter (no gcc codegen)")
    ap.add_argument("--json", action="store_true", help="print the plan as one JSON object on the last line")
    ap.add_argument("--plot", default=None, help="write the trajectory figure to this PNG")
    ap.add_argument("--terminal", choices=TERMINAL_FORMS, default="authors",
                    help="terminal constraint: the authors' code (mean distance and speed, every sample below "
                         "1 cm) or the paper's printed mean squared error")
    args = ap.parse_args(argv)
    # every argument is checked before the solve: a bad one costs nothing and names itself
    if args.seed < 0 or args.rng_seed < 0:
        ap.error(f"--seed and --rng-seed must be >= 0, got {args.seed} and {args.rng_seed}")
    if args.validate < 0:
        ap.error(f"--validate must be a number of samples >= 0, got {args.validate}")
    if args.plot is not None:
        plot = Path(args.plot)
        if plot.suffix.lower() != ".png":
            ap.error(f"--plot must name a .png file, got {args.plot}")
        if not plot.resolve().parent.is_dir() or not os.access(plot.resolve().parent, os.W_OK):
            ap.error(f"--plot: cannot write into {plot.resolve().parent}")
    try:
        scenario = generate(args.seed)
        config = SaaConfig(n_samples=args.samples, gains=methods.get(args.method).gains, compile=not args.no_compile,
                           terminal=TerminalConfig(form=args.terminal), alpha=args.alpha)
        planner = Planner(scenario, config, args.eps, np.random.default_rng(args.rng_seed))
        certify = CertifyConfig(validation_samples=args.certify_samples, risk_target=args.risk_target,
                                budget_s=args.budget) if args.certify else None
    except ValueError as exc:
        ap.error(str(exc))
    result = planner.plan(scenario.initial_state(), 0.0, warm=False)
    if certify is not None and result.plan is not None:
        result = planner.certify(result, np.random.default_rng(args.rng_seed + 2000), certify)
        c = result.certification
        print(f"  certification: {c.status}, P(collision) <= {c.certified_collision_bound:.4f} at "
              f"{100 * (1 - c.beta):.0f} % confidence (target {c.risk_target}); validation rate "
              f"{c.validation_collision_rate:.4f}, margin {c.margin_m:.3f} m, {c.rounds} rounds, {c.time_s:.2f} s",
              file=sys.stderr)
    print(f"scenario {args.seed}: t_f {scenario.t_f_s:.0f} s, target {np.round(scenario.target_y, 2).tolist()}, "
          f"obstacle {np.round(scenario.obstacle_array[0], 2).tolist()}", file=sys.stderr)
    print(f"{args.method} N={args.samples} eps={args.eps} alpha={config.alpha:g}: {result.status} {result.reason}".rstrip(),
          file=sys.stderr)
    print(f"  solve {result.solve_time_s:.3f} s, {result.iterations} iterations "
          f"(problem build {planner.problem.build_time_s:.2f} s, compiled: {planner.problem.compiled})", file=sys.stderr)
    print(f"  objective {result.objective:.1f}, CVaR {result.cvar_m:.4f} m (exact max {result.cvar_exact_m:.4f} m), "
          f"terminal ({args.terminal}): mean distance {result.terminal_mean_distance_m:.3f} m, mean speed "
          f"{result.terminal_mean_speed_m_s:.3f} m/s, mean squared error {result.terminal_mean_sq_error_m2:.3f} m²",
          file=sys.stderr)
    payload = {
        **{k: (finite_or_none(v) if isinstance(v, float) else v) for k, v in result.summary().items()},
        "dt_s": config.dt_s,
        "alpha": config.alpha,
        "t_f_s": scenario.t_f_s,
        "target": list(scenario.target_y),
        "obstacle": scenario.obstacle_array[0].tolist() if len(scenario.obstacles) else None,
        "u": result.plan.u.tolist() if result.plan is not None else [],
        "nominal": result.plan.nominal.tolist() if result.plan is not None else [],
    }
    if args.validate and result.plan is not None:
        validation = planner.validate(result, np.random.default_rng(args.rng_seed + 1000), args.validate)
        summary = {k: v for k, v in dataclasses.asdict(validation).items() if k != "collided"}  # per plant: not in the JSON
        payload["validation"] = {**summary, "collision_rate": validation.collision_rate,
                                 "collision_bound_95": validation.collision_bound(0.05)}
        print(f"  validation on {validation.n} fresh samples: collision rate {validation.collision_rate:.3f} "
              f"({validation.collisions}; P(collision) <= {validation.collision_bound(0.05):.3f} at 95 % confidence), "
              f"CVaR {validation.cvar_m:.3f} m, mean terminal error {validation.terminal_error_mean_m:.3f} m "
              f"(speed {validation.terminal_speed_mean_m_s:.3f} m/s), "
              f"spread {validation.spread_m:.3f} m", file=sys.stderr)
    if args.plot and result.samples is not None:
        title = f"{args.method}, scenario {args.seed}, eps {args.eps}, N {args.samples}: {result.status}"
        trajectory_figure(args.plot, scenario, output_map(result.samples), title,
                          nominal=output_map(result.plan.nominal))
        print(f"wrote {args.plot}", file=sys.stderr)
    if args.json:
        print(json.dumps(payload))
    return 0 if result.status != "failed" else 1


if __name__ == "__main__":
    sys.exit(main())
