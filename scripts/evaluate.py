#!/usr/bin/env python3
"""The paper's Monte Carlo evaluation of all methods on identical sampled plants (one command).

Examples:
    python scripts/evaluate.py --locations 2 --models 3 --eps 0.2 --out out/eval-small
    python scripts/evaluate.py --locations 100 --models 20 --eps 0.02,0.05,0.2,0.5 \\
        --methods ra-saa-fb,ra-saa,astar-pid-cbf,mppi --workers 2 --out out/eval-paper
    python scripts/evaluate.py ... --scheduler tcp://127.0.0.1:8786      # on a Dask cluster
    python scripts/evaluate.py --locations 100 --models 20 --eps 0.2 --current 0.2 --waves 0.2 \
        --methods ra-saa-fb,ra-saa-fb-blind,astar-pid-cbf,mppi --out out/eval-water   # in a harbour's water
    python scripts/evaluate.py --model 3d --locations 20 --models 20 --eps 0.2 --out out/eval-3d   # in 3D

Writes in OUT: cells/ (one JSON per method, eps, location: a killed run
continues where it stopped), results.csv (every plant), summary.csv and
summary.json (mean and std over locations, one-sided t-tests of RA-SAA+FB
against each method), result.png (grouped bars with asterisks) and
trajectories.png (the 2x2 panel of --figure-location at the largest eps).
With several waters (``--current 0,0.1,0.2 --waves 0,0.2``) each (current, waves)
is a campaign of its own in OUT/current<c>-waves<w>/, every method on the same
plants in the same water, and OUT/water.png and water.json compare them.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


from uuv_planner import methods as registry
from uuv_planner.evaluation.campaign import (
    CampaignConfig, cell_with_paths, run_campaign, scenario_at, true_obstacles_of_cell,
)
from uuv_planner.evaluation.figures import result_figure, trajectory_panel_figure, water_figure
from uuv_sim.uncertainty import PAPER_ALPHA


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--locations", type=int, default=2, help="N_location: scenario seeds 0..L-1")
    ap.add_argument("--models", type=int, default=3, help="N_model: sampled plants per location")
    ap.add_argument("--eps", default="0.2", help="comma-separated uncertainty levels")
    ap.add_argument("--methods", default=",".join(registry.names(campaign_only=True)),
                    help=f"comma-separated methods of {', '.join(registry.names())}")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes")
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address (runs the cells there)")
    ap.add_argument("--seed", type=int, default=0, help="campaign seed (plants and noise)")
    ap.add_argument("--scenarios", default="", metavar="FILE",
                    help="locations from a scenario file (e.g. data/authors_scenarios/path_100_obs.json; "
                         "location k is its k-th entry, 0-based) instead of the generator (docs/design.md §2)")
    ap.add_argument("--out", type=Path, required=True, help="output folder (reused: finished cells are kept)")
    ap.add_argument("--dwell", type=float, default=0.0, metavar="S",
                    help="run S seconds past t_f (RA-SAA(+FB) keep station); metrics stay at t_f, plus the "
                         "dwell's error and drift")
    ap.add_argument("--current", default="0", help="comma-separated surface currents [m/s]")
    ap.add_argument("--waves", default="0", help="comma-separated wave amplitudes [m]")
    ap.add_argument("--compute-delay", dest="compute_delay_s", type=float, default=0.0, metavar="S",
                    help="the online methods' simulated compute time per replan [s]: each replan plans from the state "
                         "predicted S later and is discarded when late (0: plans apply at once)")
    ap.add_argument("--alpha", type=float, default=PAPER_ALPHA,
                    help="CVaR level of RA-SAA(+FB)'s collision constraint (default the paper's); a sweep is one "
                         "command per level, each with its own --out")
    ap.add_argument("--profile", default=registry.DEFAULT_PROFILE, choices=tuple(registry.PROFILES),
                    help="the comparison's setup: this project's (default) or the authors' code's (noise, gains, "
                         "knots, initial guess, sup over time, MPPI; docs/reproduction.md, \"Two profiles\")")
    ap.add_argument("--figure-location", type=int, default=None, help="location of the 2x2 trajectory figure")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--model", default="planar", choices=registry.MODEL_KINDS,
                    help="the model the plants and the methods fly: the paper's planar one, or the 3D one on the "
                         "authors' locations lifted out of their plane (docs/model3d.md)")
    args = ap.parse_args(argv)
    if args.model == "3d":
        if "," in args.eps:
            ap.error("--model 3d takes one --eps")
        try:
            eps_3d = float(args.eps)
        except ValueError:
            ap.error(f"--eps must be a number, got {args.eps!r}")
        methods_3d = None if args.methods == ",".join(registry.names(campaign_only=True)) else args.methods
        return campaign_3d(ap, methods_3d, args.locations, args.models, eps_3d, args.seed,
                           args.figure_location if args.figure_location is not None else 0, args.out)
    try:
        eps = tuple(float(e) for e in args.eps.split(","))
    except ValueError:
        ap.error(f"--eps must be comma-separated numbers, got {args.eps!r}")
    try:
        currents = tuple(float(c) for c in args.current.split(","))
        waves = tuple(float(w) for w in args.waves.split(","))
    except ValueError:
        ap.error(f"--current and --waves must be comma-separated numbers, got {args.current!r}, {args.waves!r}")
    waters = [(c, w) for c in currents for w in waves]
    if len(set(waters)) != len(waters):
        ap.error("--current and --waves must not repeat a value")
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    try:
        configs = {water: CampaignConfig(args.locations, args.models, eps, methods, args.seed,
                                         scenarios=args.scenarios, dwell_s=args.dwell, current_m_s=water[0],
                                         waves_m=water[1], compute_delay_s=args.compute_delay_s, alpha=args.alpha,
                                         profile=args.profile)
                   for water in waters}
    except ValueError as exc:
        ap.error(str(exc))
    if args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    loc = args.figure_location if args.figure_location is not None else args.locations - 1
    if not 0 <= loc < args.locations:
        ap.error(f"--figure-location must be one of the campaign's locations 0..{args.locations - 1}, got {loc}")
    try:  # an unwritable --out is found now, not after the first cell
        args.out.mkdir(parents=True, exist_ok=True)
        probe = args.out / ".writable"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        ap.error(f"--out {args.out} is not a writable folder: {exc.strerror or exc}")
    summaries = {}
    for water, config in configs.items():
        out = args.out if len(waters) == 1 else args.out / f"current{water[0]:g}-waves{water[1]:g}"
        try:
            summaries[water] = _campaign(config, out, args, loc)
        except KeyboardInterrupt:
            print(f"\ninterrupted: the finished cells are kept in {args.out}; run the same command to continue",
                  file=sys.stderr)
            return 130
    if len(waters) > 1:
        water_figure(str(args.out / "water.png"), summaries)
        (args.out / "water.json").write_text(json.dumps(
            [{"current_m_s": c, "waves_m": w, "rows": summaries[(c, w)]["rows"]} for c, w in waters], indent=2))
        print(f"wrote {args.out}/water.png, water.json", file=sys.stderr)
    return 0


def campaign_3d(ap: argparse.ArgumentParser, methods: str | None, locations: int, plants: int, eps: float, seed: int,
                figure_location: int, out: Path, tool: str = "scripts/evaluate.py") -> int:
    """The campaign in 3D (docs/model3d.md, "The campaign in 3D"): the methods that fly the 3D model on the
    authors' first ``locations`` locations lifted out of their plane, ``plants`` sampled plants each; writes
    OUT/results.json (per plant), OUT/result.png (per method: final error, collision rate, energy) and
    OUT/trajectories_loc<L>.png (location ``figure_location`` from above and from the side), prints a line
    per method."""
    import time

    import numpy as np

    from bench import write_result
    from uuv_planner.evaluation.campaign3d import run_campaign_3d
    from uuv_planner.evaluation.figures import campaign3d_figure
    from uuv_planner.evaluation.stats import clopper_pearson
    from uuv_sim.plotting import scene_figure_3d
    from uuv_sim.scenario import load_scenarios
    from uuv_sim.scene3d import lift

    flying = [n for n in registry.names(campaign_only=True) if "3d" in registry.get(n).models]
    chosen = flying if methods is None else [s.strip() for s in methods.split(",") if s.strip()]
    for name in chosen:
        try:
            registry.make_controller(name, eps, model="3d")
        except ValueError as exc:
            ap.error(str(exc))
    scenarios = load_scenarios(Path(__file__).resolve().parents[1] / "data" / "authors_scenarios" / "path_100_obs.json")
    if not 1 <= locations <= len(scenarios):
        ap.error(f"--locations must be in 1..{len(scenarios)} in 3D (the authors' locations, lifted)")
    if not 0 <= figure_location < locations:
        ap.error(f"--figure-location must be one of the campaign's locations 0..{locations - 1}, got {figure_location}")
    started = time.perf_counter()
    cells, paths = run_campaign_3d(chosen, scenarios, locations, plants, eps, seed, figure_location)
    write_result(out / "results.json", {"eps": eps, "plants": plants, "locations": locations, "seed": seed,
                                        "wall_s": time.perf_counter() - started, "cells": cells}, tool)
    scene = lift(scenarios[figure_location], figure_location)
    per = 5 if len(paths) == 1 else 3
    figure, colors = {}, {}
    for k, (name, p) in enumerate(paths.items()):  # one colour and one legend entry per method
        for i in range(min(per, len(p))):
            key = f"{registry.label(name)} ({min(per, len(p))} plants)" if i == 0 else f"_{name} {i}"
            figure[key], colors[key] = p[i], f"C{k}"
    scene_figure_3d(str(out / f"trajectories_loc{figure_location}.png"), scene, figure,
                    f"lifted location {figure_location}, eps {eps:g}", colors)
    campaign3d_figure(str(out / "result.png"), cells, eps)
    for name, rows in cells.items():
        err = np.concatenate([r["final_error_m"] for r in rows])
        col = np.concatenate([r["collision"] for r in rows])
        rate = clopper_pearson(int(col.sum()), int(col.size))
        print(f"{name}: final error {err.mean():.3f} m, collisions {col.sum()} of {col.size} "
              f"[{100 * rate.low:.1f} %, {100 * rate.high:.1f} %]")
    print(f"wrote {out}/results.json", file=sys.stderr)
    return 0


def _campaign(config: CampaignConfig, out: Path, args, loc: int) -> dict:
    """One water's campaign, its figures and its table; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    e, methods = max(config.eps), config.methods
    summary = run_campaign(config, out, args.workers, args.scheduler, progress=not args.no_progress,
                           keep_paths_at=(e, loc))
    result_figure(str(out / "result.png"), summary)
    cells = {m: cell_with_paths(config, out, m, e, loc) for m in methods[:4]}
    scenario = scenario_at(loc, args.scenarios)
    truth = true_obstacles_of_cell(args.seed, loc, e, args.models, args.scenarios)
    water = "" if config.environment is None else f", current {config.current_m_s:g} m/s, waves {config.waves_m:g} m"
    trajectory_panel_figure(str(out / "trajectories.png"), scenario, cells, truth,
                            f"location {loc}, eps {e:g}, {args.models} sampled plants{water}"
                            + ("" if config.profile == registry.DEFAULT_PROFILE else f", {config.profile} profile"),
                            config.profile)
    if water:
        print(f"[water{water}]")
    print(f"{'method':<24} {'eps':>5} | {'final error [m]':>17} | {'collision rate':>15} | {'energy [N s]':>19} "
          f"| {'energy [N²s]':>19} | infeasible")
    for r in summary["rows"]:
        cols = []
        for metric, fmt in (("final_error_m", "{:.3f}"), ("collision", "{:.3f}"), ("energy_ns", "{:.4g}"),
                            ("energy_n2s", "{:.3g}")):
            star = "*" if r.get(f"{metric}_significant") else " "
            cols.append(f"{fmt.format(r[metric + '_mean'])} ± {fmt.format(r[metric + '_std'])}{star}")
        infeasible = "—" if r.get("infeasible_rate") is None else f"{r['infeasible_rate']:.2f}"
        print(f"{registry.label(r['method'], args.profile):<24} {r['eps']:>5g} | {cols[0]:>17} | {cols[1]:>15} | {cols[2]:>19} "
              f"| {cols[3]:>19} | {infeasible}")
    print(f"wrote {out}/summary.csv, summary.json, results.csv, result.png, trajectories.png", file=sys.stderr)
    return summary


if __name__ == "__main__":
    sys.exit(main())
