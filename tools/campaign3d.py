#!/usr/bin/env python3
"""The 3D campaign of the methods that fly in 3D (docs/model3d.md, "The campaign in 3D"): the authors'
locations lifted out of their plane (``uuv_sim.scene3d.lift``), sampled true plants per location
(``uuv_planner.evaluation.campaign3d.run_cell_3d``), per-plant metrics to one JSON file, and a figure of one
location's trajectories from above and from the side.

    .venv/bin/python tools/campaign3d.py --locations 20 --plants 20 --eps 0.2 --out docs/campaign3d

The methods are the registry's campaign methods that fly the 3D model (``uuv_planner.methods``,
``Method.models``): so far ``mppi`` (``Mppi3d`` with the ``project`` profile's MPPI settings).
``tools/make_docs.py`` writes docs/model3d.md's table from ``results.json``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--locations", type=int, default=20)
    ap.add_argument("--plants", type=int, default=20)
    ap.add_argument("--eps", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figure-location", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "campaign3d")
    ap.add_argument("--methods", default=None, help="comma-separated; default: the campaign's methods that fly in 3D")
    args = ap.parse_args(argv)
    from uuv_planner import methods

    flying = [n for n in methods.names(campaign_only=True) if "3d" in methods.get(n).models]
    chosen = flying if args.methods is None else [s.strip() for s in args.methods.split(",") if s.strip()]
    for name in chosen:
        try:
            methods.make_controller(name, args.eps, model="3d")
        except ValueError as exc:
            ap.error(str(exc))
    from bench import write_result
    from uuv_planner.evaluation.campaign3d import run_cell_3d
    from uuv_sim.plotting import scene_figure_3d
    from uuv_sim.scenario import load_scenarios
    from uuv_sim.scene3d import lift

    scenarios = load_scenarios(ROOT / "data" / "authors_scenarios" / "path_100_obs.json")
    if not 1 <= args.locations <= len(scenarios):
        ap.error(f"--locations must be in 1..{len(scenarios)}")
    cells, paths = {}, {}
    started = time.perf_counter()
    for name in chosen:
        rows = []
        for location in tqdm(range(args.locations), desc=f"{name} in 3D", unit="location"):
            scene = lift(scenarios[location], location)
            controller = methods.make_controller(name, args.eps, model="3d")
            cell = run_cell_3d(controller, scene, args.eps, args.plants, seed=args.seed * 1000 + location)
            if location == args.figure_location:
                paths[name] = cell["paths_y"]
            rows.append({"location": location, **{k: v for k, v in cell.items() if k != "paths_y"}})
        cells[name] = rows
    args.out.mkdir(parents=True, exist_ok=True)
    write_result(args.out / "results.json", {"eps": args.eps, "plants": args.plants, "locations": args.locations,
                                             "seed": args.seed, "wall_s": time.perf_counter() - started,
                                             "cells": cells}, "tools/campaign3d.py")
    scene = lift(scenarios[args.figure_location], args.figure_location)
    figure = {f"{name}, plant {i}": p[i] for name, p in paths.items() for i in range(min(5, len(p)))}
    scene_figure_3d(str(args.out / f"trajectories_loc{args.figure_location}.png"), scene, figure,
                    f"lifted location {args.figure_location}, eps {args.eps:g}")
    for name, rows in cells.items():
        err = np.concatenate([r["final_error_m"] for r in rows])
        col = np.concatenate([r["collision"] for r in rows])
        print(f"{name}: final error {err.mean():.3f} m, collisions {col.sum()} of {col.size}")
    print(f"wrote {args.out}/results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
