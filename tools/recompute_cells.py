#!/usr/bin/env python3
"""Run stored campaign cells again with this checkout's code and compare them field by field.

A long run (``results/paper-online``) is carried over several runs; a change to the code may
carry it on only if it reproduces the cells already stored. This says so, cell by cell: every
field but the machine's times and memory must be equal, bit for bit.

    python tools/recompute_cells.py results/paper-online \\
        --scenarios data/authors_scenarios/path_100_obs.json --models 20 \\
        ra-saa-fb-certified:0.01:42 ra-saa-fb:0.02:9
    python tools/recompute_cells.py results/paper-online --scenarios ... --models 20 --random 4

Exit status 1 if any cell differs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from uuv_planner.evaluation.campaign import CampaignConfig, recompute_cell


def stored_cells(out: Path, run_name: str) -> list[tuple[str, float, int]]:
    return sorted((path.parent.parent.name, float(path.parent.name[3:]), int(path.stem[3:]))
                  for path in (out / "cells" / run_name).glob("*/eps*/loc*.json"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", type=Path, help="the campaign's output folder")
    parser.add_argument("cells", nargs="*", help="method:eps:location, e.g. ra-saa-fb-certified:0.01:42")
    parser.add_argument("--scenarios", default="", help="the run's scenario file (as given to evaluate.py)")
    parser.add_argument("--models", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="the campaign's seed")
    parser.add_argument("--random", type=int, default=0, help="also this many stored cells drawn at random")
    parser.add_argument("--draw-seed", type=int, default=0, help="seed of --random's draw")
    args = parser.parse_intermixed_args()
    base = CampaignConfig(models=args.models, seed=args.seed, scenarios=args.scenarios)
    cells = [(m, float(e), int(loc)) for m, e, loc in (spec.split(":") for spec in args.cells)]
    if args.random:
        pool = stored_cells(args.out, base.run_name)
        picks = np.random.default_rng(args.draw_seed).choice(len(pool), size=min(args.random, len(pool)), replace=False)
        cells += [pool[i] for i in sorted(picks)]
    if not cells:
        parser.error("no cells: name some, or --random K")
    failed = 0
    for method, eps, location in cells:
        config = CampaignConfig(locations=location + 1, models=args.models, eps=(eps,), methods=(method,),
                                seed=args.seed, scenarios=args.scenarios)
        stored, fresh, differ = recompute_cell(config, args.out, method, eps, location)
        failed += bool(differ)
        verdict = "identical" if not differ else "DIFFERS in " + ", ".join(differ)
        print(f"{method} eps {eps:g} location {location}: {verdict} "
              f"({fresh['cell_time_s']:.0f} s, stored {stored['cell_time_s']:.0f} s)", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
