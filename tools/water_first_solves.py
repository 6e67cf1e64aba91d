#!/usr/bin/env python3
"""How often RA-SAA+FB's first solve in waves ends infeasible, by how its samples are drawn.

The water campaign's first solves (``evaluate.py --current 0.2 --waves 0.2``, the authors'
locations), solved again exactly as a campaign cell solves them (the controller's stream of
``(seed, location, eps)``, the mean water told to the planner), with the samples drawn

* ``fresh``: as the campaign draws them (the reference);
* ``stratified``: the samples' wave phases spread evenly over the cycle;
* ``n20``: twice the samples (N = 20);
* ``stratified_n20``: both;
* ``vessel``: as ``fresh``, with the terminal speed read relative to the vessel
  (``TerminalConfig.water_speed``), as the water campaign committed at ``f36d924`` read it;
* ``sqp``, ``sqp_vessel``: ``fresh`` and ``vessel`` solved cold by the SQP (``SaaConfig.solver``);
  ``sqp_n20``: ``sqp`` with N = 20.

A first solve is infeasible when its plan (after the retry from the deterministic plan) misses a
constraint; the campaign then flies that best infeasible plan. Writes one JSON file (``--out``,
default docs/data/water_first_solves.json) that ``tools/make_docs.py`` renders in
docs/environment.md.

    python tools/water_first_solves.py --locations 100
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench import AUTHORS_SCENARIOS, write_result  # noqa: E402

# name -> (N, stratified wave phases, TerminalConfig.water_speed, the cold solver)
VARIANTS = {"fresh": (10, False, "ground", "ipopt"), "stratified": (10, True, "ground", "ipopt"),
            "n20": (20, False, "ground", "ipopt"), "stratified_n20": (20, True, "ground", "ipopt"),
            "vessel": (10, False, "vessel", "ipopt"), "sqp": (10, False, "ground", "sqp"),
            "sqp_vessel": (10, False, "vessel", "sqp"), "sqp_n20": (20, False, "ground", "sqp")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--locations", type=int, default=100)
    ap.add_argument("--current", type=float, default=0.2, help="mean surface current [m/s]")
    ap.add_argument("--waves", type=float, default=0.2, help="mean wave amplitude [m]")
    ap.add_argument("--eps", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=0, help="the campaign's seed")
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"of {', '.join(VARIANTS)}")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "data" / "water_first_solves.json")
    args = ap.parse_args()
    from uuv_planner import methods
    from uuv_planner.evaluation.campaign import _streams
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.environment import environment_of
    from uuv_sim.mission import TerminalConfig
    from uuv_sim.scenario import load_scenarios

    scenarios = load_scenarios(AUTHORS_SCENARIOS)[:args.locations]
    water = environment_of(args.current, args.waves)
    gains = methods.get("ra-saa-fb").gains
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    rows = {v: [] for v in variants}
    for location, scenario in enumerate(tqdm(scenarios, desc="locations")):
        for variant in variants:
            n, stratified, water_speed, solver = VARIANTS[variant]
            rng = _streams(args.seed, location, args.eps)[3]  # the controller's stream, as a cell's
            terminal = dataclasses.replace(TerminalConfig(), water_speed=water_speed)
            config = SaaConfig(n_samples=n, gains=gains, terminal=terminal, solver=solver)
            planner = Planner(scenario, config, args.eps, rng, environment=water, stratified_wave_phase=stratified)
            result = planner.plan(scenario.initial_state(), 0.0, warm=False)
            rows[variant].append({"location": location, "status": result.status, "retry": result.retry,
                                  "solve_time_s": result.solve_time_s, "iterations": result.iterations})
    summary = {v: {"solves": len(r), "infeasible": sum(x["status"] not in ("feasible", "budget") for x in r),
                   "solve_time_median_s": float(np.median([x["solve_time_s"] for x in r]))} for v, r in rows.items()}
    write_result(args.out, {"summary": summary, "rows": rows, "settings": vars(args) | {"out": str(args.out)}},
                 "tools/water_first_solves.py")
    for variant, s in summary.items():
        print(f"{variant:16s} infeasible {s['infeasible']:3d} of {s['solves']}  median solve {s['solve_time_median_s']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
