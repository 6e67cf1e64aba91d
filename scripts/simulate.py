#!/usr/bin/env python3
"""Roll one input sequence across N sampled models of a scenario on the hybrid plant.

Example:
    python scripts/simulate.py --seed 0 --eps 0.2 --models 20 --plot out/simulate.png

The default input is the gravity trim u = (0, 0, -m_bar g, 0) of the expected
model, held open loop: lighter samples rise, heavier ones sink, and off-vertical
starts swing — the spread the planner has to cope with. ``--hold`` closes the
PD feedback law around the start state instead.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from uuv_feedback.law import FeedbackLaw
from uuv_sim.plant import HybridPlant, run_plant
from uuv_sim.model import ModelParams, output_map
from uuv_sim.plotting import trajectory_figure
from uuv_sim.scenario import generate
from uuv_sim.uncertainty import NoiseConfig, sample_models


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="scenario seed (docs/design.md §2 generator)")
    ap.add_argument("--eps", type=float, default=0.2, help="relative parameter uncertainty in [0, 1)")
    ap.add_argument("--models", type=int, default=20, help="number of sampled models")
    ap.add_argument("--duration", type=float, default=None, help="seconds to simulate (default: the scenario's t_f)")
    ap.add_argument("--dt", type=float, default=0.05, help="input hold interval [s]")
    ap.add_argument("--hold", action="store_true", help="PD feedback around the start state instead of open loop")
    ap.add_argument("--no-noise", action="store_true", help="switch process noise off")
    ap.add_argument("--plot", default=None, help="write the trajectory figure to this PNG")
    ap.add_argument("--rng-seed", type=int, default=1, help="seed of the model and noise draws")
    args = ap.parse_args(argv)

    params = ModelParams()
    scenario = generate(args.seed)
    rng = np.random.default_rng(args.rng_seed)
    models = sample_models(rng, args.models, args.eps, scenario.obstacle_array, params)
    noise = NoiseConfig.off() if args.no_noise else NoiseConfig()
    x0 = scenario.initial_state(params)
    duration = scenario.t_f_s if args.duration is None else args.duration
    steps = int(round(duration / args.dt))
    plant = HybridPlant(models, x0, noise, rng)
    law = FeedbackLaw(params=params)
    trim = params.gravity_trim()
    hold = lambda k, x: law(trim, x0, x.T).T  # noqa: E731 - state-major (12, n) -> (4, n)
    states, ev = run_plant(plant, hold if args.hold else lambda k, x: trim, steps, args.dt)
    events = np.stack([ev.slack_onsets, ev.retensions, ev.end_stops])
    y = output_map(states)

    print(f"scenario {args.seed}: start {np.round(scenario.start_y, 2)}  target {np.round(scenario.target_y, 2)}"
          f"  t_f {scenario.t_f_s:.0f} s  obstacle {np.round(scenario.obstacle_array, 2).tolist()}")
    print(f"input: {'PD hold of the start' if args.hold else 'gravity trim, open loop'};  {models.n} models at eps {args.eps};  {duration:.1f} s")
    print(f"{'model':>5} {'m[kg]':>7} {'m_bar':>7} {'c':>7} | {'x_f[m]':>7} {'d_f[m]':>7} {'X_f[m]':>7} | {'slack':>5} {'retens':>6} {'at hull[s]':>10}")
    for i in range(models.n):
        print(f"{i:5d} {models.m[i]:7.1f} {models.m_bar[i]:7.1f} {models.c[i]:7.1f} | "
              f"{y[i, -1, 0]:7.2f} {y[i, -1, 1]:7.2f} {y[i, -1, 2]:7.2f} | {events[0, i]:5d} {events[1, i]:6d} {events[2, i] * plant.physics_dt_s:10.2f}")
    print(f"slack onsets in total: {events[0].sum()}   models that touched the vessel: {(events[2] > 0).sum()}")
    if args.plot:
        title = f"scenario {args.seed}, eps {args.eps}: {'PD hold' if args.hold else 'gravity trim, open loop'}"
        trajectory_figure(args.plot, scenario, y, title, true_obstacles=models.obstacles)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
