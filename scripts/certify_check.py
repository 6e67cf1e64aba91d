#!/usr/bin/env python3
"""Does the certified bound hold? Plan and certify on held-out scenarios, then fly 5 000 fresh plants.

For each scenario (the generator (docs/design.md §2)'s seeds ``--first`` .. ``--first + --count - 1``,
which no test uses), RA-SAA+FB plans at ``--eps`` with N = ``--samples``, the
plan is certified (``uuv_planner.certify``: fresh validation samples, tightened
by an obstacle margin, within its rounds), and then the kept plan is flown
in closed loop on ``--fresh`` further plants drawn independently of the
planner and of the certification (their own seed). The bound holds on a
scenario when the realized collision rate is at most the certified bound.
The plan is flown twice: on the validation's own rollouts (the taut model at
the plan's step), and on the simulator's plant as the campaign flies it (the
hybrid tether at 0.01 s, states sensed with noise): ``plant_collision_rate``,
``bound_holds_on_plant``. Only the second is independent of the model the
certificate was computed on.

With ``--scenarios FILE`` the scenarios are that file's entries ``--first`` ..
(default 0: e.g. the authors' first 20 locations, the large-sample check).

Examples:
    python scripts/certify_check.py --out out/certify_check   # 20 scenarios, ~2 min
    python scripts/certify_check.py --scenarios data/authors_scenarios/path_100_obs.json \
        --fresh 1000 --out out/certify_check_authors                # their locations 0-19, 1 000 plants each
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from uuv_planner.baselines.ra_saa import RaSaa
from uuv_planner.certify import CertifyConfig
from uuv_planner.evaluation.campaign import fly
from uuv_planner.planner import Planner
from uuv_planner.saa import PlanResult, SaaConfig
from uuv_sim.metrics import signed_clearance, world_outputs
from uuv_sim.scenario import Scenario, generate, load_scenarios
from uuv_sim.uncertainty import NoiseConfig, sample_models


def plant_collision_rate(result: PlanResult, scenario: Scenario, config: SaaConfig, eps: float, n: int,
                         seed: list) -> float:
    """The share of ``n`` of the simulator's plants that collide flying ``result``'s plan under its feedback.

    The plants are the campaign's (:func:`uuv_planner.evaluation.campaign.fly`): the hybrid tether
    model (slack and re-tension) at 0.01 s with sensed states, not the taut rollouts at the plan's
    ``dt_s`` that the SAA and the validation fly. Parameters, obstacles and noise come from
    generators seeded ``seed + [0..2]``, apart from the planner's and the certification's."""
    plants = sample_models(np.random.default_rng(seed + [0]), n, eps, scenario.obstacle_array)
    tracker = RaSaa(config.gains, eps, config)
    tracker.track(result, scenario)
    states = fly(tracker, scenario, plants, NoiseConfig(), np.random.default_rng(seed + [1]),
                 np.random.default_rng(seed + [2]), result.plan.steps, result.plan.dt_s)
    sup_c = signed_clearance(world_outputs(states[:, 1:]), plants.obstacles[:, None]).max(axis=1)
    return float(np.mean(sup_c > 0.0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--first", type=int, default=None,
                    help="first generator seed (default 1000: held out, no test uses 1000+), or first entry of "
                         "--scenarios (default 0)")
    ap.add_argument("--scenarios", default="", metavar="FILE", help="scenarios from this file instead of the generator")
    ap.add_argument("--count", type=int, default=20, help="scenarios")
    ap.add_argument("--eps", type=float, default=0.2, help="relative model uncertainty")
    ap.add_argument("--samples", type=int, default=10, help="sampled models N of the SAA")
    ap.add_argument("--risk-target", type=float, default=0.02, help="P(collision) to certify")
    ap.add_argument("--budget", type=float, default=CertifyConfig.budget_s,
                    help="certification wall time per plan [s] (default: none, the rounds end it: reproducible)")
    ap.add_argument("--fresh", type=int, default=5000, help="independent plants flown per kept plan")
    ap.add_argument("--out", type=Path, required=True, help="output folder (JSON and figure)")
    args = ap.parse_args(argv)
    if args.count < 1 or args.fresh < 1:
        ap.error("--count and --fresh must be >= 1")
    try:
        certify = CertifyConfig(risk_target=args.risk_target, budget_s=args.budget)
        config = SaaConfig(n_samples=args.samples)
    except ValueError as exc:
        ap.error(str(exc))
    if args.first is None:
        args.first = 0 if args.scenarios else 1000
    try:
        listed = load_scenarios(args.scenarios) if args.scenarios else None
    except (OSError, ValueError) as exc:
        ap.error(f"--scenarios {args.scenarios}: {exc}")
    if listed is not None and not 0 <= args.first <= args.first + args.count <= len(listed):
        ap.error(f"--first {args.first} --count {args.count} is outside the file's {len(listed)} scenarios")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in tqdm(range(args.first, args.first + args.count), desc="scenarios", file=sys.stderr):
        scenario = listed[seed] if listed is not None else generate(seed)
        planner = Planner(scenario, config, args.eps, np.random.default_rng([seed, 1]))
        result = planner.plan(scenario.initial_state(), 0.0, warm=False)
        row = {"seed": seed, "status": result.status}
        if result.plan is not None:
            kept = planner.certify(result, np.random.default_rng([seed, 2]), certify)
            realized = planner.validate(kept, np.random.default_rng([seed, 3]), args.fresh)
            c = kept.certification
            row.update(c.summary())
            on_plant = plant_collision_rate(kept, scenario, config, args.eps, args.fresh, [seed, 4])
            row.update({"realized_collision_rate": realized.collision_rate, "fresh_plants": realized.n,
                        "holds": realized.collision_rate <= c.certified_collision_bound,
                        "plant_collision_rate": on_plant, "holds_on_plant": on_plant <= c.certified_collision_bound,
                        "uncertified_plan_rate": planner.validate(result, np.random.default_rng([seed, 3]),
                                                                  args.fresh).collision_rate,
                        "objective_increase": kept.objective / result.objective - 1.0})
        rows.append(row)
    judged = [r for r in rows if "holds" in r]
    summary = {
        "scenarios": len(rows), "planned": len(judged),
        "bound_holds": sum(r["holds"] for r in judged),
        "bound_holds_on_plant": sum(r["holds_on_plant"] for r in judged),
        "certified": sum(r["certification"] == "certified" for r in judged),
        "certify_time_median_s": float(np.median([r["certification_time_s"] for r in judged])) if judged else None,
        "settings": vars(args) | {"out": str(args.out)}, "rows": rows,
    }
    (args.out / "certify_check.json").write_text(json.dumps(summary, indent=2, default=float))
    if judged:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
        x = np.arange(len(judged))
        ax.bar(x - 0.2, [r["uncertified_plan_rate"] for r in judged], 0.4, color="0.7", label="SAA plan, realized")
        ax.bar(x + 0.2, [r["realized_collision_rate"] for r in judged], 0.4, color="tab:blue",
               label="certified plan, realized")
        ax.plot(x + 0.2, [r["plant_collision_rate"] for r in judged], "o", color="tab:orange", ms=4,
                label="certified plan, realized on the simulator's plant")
        ax.plot(x + 0.2, [r["certified_collision_bound"] for r in judged], "k_", ms=14, mew=2,
                label="certified bound (95 %)")
        ax.axhline(args.risk_target, color="tab:red", ls=":", label="risk target")
        ax.set_xticks(x, [str(r["seed"]) for r in judged], rotation=90, fontsize=7)
        ax.set_xlabel("scenario (file entry)" if listed is not None else "scenario (generator seed)")
        ax.set_ylabel(f"P(collision) over {args.fresh} fresh plants")
        ax.set_title(f"eps {args.eps}, N {args.samples}: bound holds on {summary['bound_holds']} of {len(judged)} "
                     f"({summary['bound_holds_on_plant']} on the plant)", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.out / "certify_check.png")
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
