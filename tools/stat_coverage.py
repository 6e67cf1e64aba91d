#!/usr/bin/env python3
"""How often do the campaign's bounds on a collision rate hold? Coverage on simulated campaigns.

A campaign flies ``--locations`` locations of ``--plants`` plants each. Collisions cluster: a
location's plants share its obstacle and its plan, so some locations collide often and most never.
Each simulated campaign draws every location's collision probability from a beta law of mean
``p`` and intra-location correlation ``rho`` (``rho`` 0: independent plants), then its plants'
collisions from it (a beta-binomial), and bounds the rate from above at 95 %, one-sided, in two
ways:

- *exact*: Clopper–Pearson on the pooled count, which takes the plants as independent;
- *clustered*: :func:`uuv_planner.evaluation.stats.clustered_rate_interval`, a bootstrap over the
  locations (``--resamples`` resamples).

The coverage is the share of ``--campaigns`` simulated campaigns whose bound is at least ``p``.
Writes one JSON file (``--out``, default docs/data/stat_coverage.json) that ``tools/make_docs.py``
renders in docs/reproduction.md, "Statistics".

    python tools/stat_coverage.py
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench import write_result  # noqa: E402

BETA = 0.05  # the bounds are one-sided at 1 - BETA, as the online report's


def location_rates(rng: np.random.Generator, p: float, rho: float, locations: int) -> np.ndarray:
    """Each location's collision probability: a beta law of mean ``p`` whose intra-location correlation
    is ``rho`` (``a + b = 1 / rho - 1``); ``rho`` 0: every location at ``p``."""
    if rho == 0.0:
        return np.full(locations, p)
    total = 1.0 / rho - 1.0
    return rng.beta(p * total, (1.0 - p) * total, size=locations)


def coverage(p: float, rho: float, locations: int, plants: int, campaigns: int, resamples: int,
             rng: np.random.Generator) -> dict:
    """One setting's coverage of both bounds over ``campaigns`` simulated campaigns."""
    from uuv_planner.certify import clopper_pearson_upper
    from uuv_planner.evaluation.stats import clustered_rate_interval

    exact = clustered = 0
    widths = []
    for _ in range(campaigns):
        hits = rng.binomial(plants, location_rates(rng, p, rho, locations))
        upper_exact = clopper_pearson_upper(int(hits.sum()), plants * locations, BETA)
        upper_clustered = clustered_rate_interval(hits, np.full(locations, plants), rng, 1.0 - 2.0 * BETA,
                                                  resamples).high
        exact += upper_exact >= p
        clustered += upper_clustered >= p
        widths.append(upper_clustered / upper_exact if upper_exact > 0 else np.nan)
    return {"p": p, "rho": rho, "exact": exact / campaigns, "clustered": clustered / campaigns,
            "clustered_over_exact_median": float(np.nanmedian(widths))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--locations", type=int, default=100)
    ap.add_argument("--plants", type=int, default=20)
    ap.add_argument("--campaigns", type=int, default=2000)
    ap.add_argument("--resamples", type=int, default=2000)
    ap.add_argument("--rates", default="0.007,0.02", help="comma-separated true mean rates p")
    ap.add_argument("--correlations", default="0,0.05,0.2", help="comma-separated intra-location correlations rho")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "data" / "stat_coverage.json")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    settings = [(float(p), float(r)) for p in args.rates.split(",") for r in args.correlations.split(",")]
    rows = [coverage(p, rho, args.locations, args.plants, args.campaigns, args.resamples, rng)
            for p, rho in tqdm(settings, desc="settings")]
    for r in rows:
        print(r, flush=True)
    write_result(args.out, {"locations": args.locations, "plants": args.plants, "campaigns": args.campaigns,
                            "resamples": args.resamples, "beta": BETA, "seed": args.seed, "rows": rows},
                 "tools/stat_coverage.py")
    return 0


if __name__ == "__main__":
    sys.exit(main())
