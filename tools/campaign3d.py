#!/usr/bin/env python3
"""The 3D campaign of the methods that fly in 3D (docs/model3d.md, "The campaign in 3D"): the authors'
locations lifted out of their plane (``uuv_sim.scene3d.lift``), sampled true plants per location
(``uuv_planner.evaluation.campaign3d.run_cell_3d``), per-plant metrics to one JSON file, and a figure of one
location's trajectories from above and from the side.

    .venv/bin/python tools/campaign3d.py --locations 20 --plants 20 --eps 0.2 --out docs/campaign3d

The methods are the registry's campaign methods that fly the 3D model (``uuv_planner.methods``,
``Method.models``): RA-SAA+FB and RA-SAA (``RaSaa3d``), A*+PID+CBF (``AStarPidCbf3d``) and MPPI
(``Mppi3d`` with the ``project`` profile's settings). ``scripts/evaluate.py --model 3d`` runs the same
campaign (``uuv_planner.evaluation.campaign3d.run_campaign_3d``) into any folder.
``tools/make_docs.py`` writes docs/model3d.md's table from ``results.json``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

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
    from evaluate import campaign_3d

    return campaign_3d(ap, args.methods, args.locations, args.plants, args.eps, args.seed, args.figure_location, args.out,
                       "tools/campaign3d.py")


if __name__ == "__main__":
    sys.exit(main())
