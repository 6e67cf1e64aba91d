#!/usr/bin/env python3
"""How the fast-replans planner's plans compare with the reference's, scenario by scenario.

Two checks on bench.py's five scenarios and the authors' first ``--locations`` locations, at eps 0.2,
N = 10, a cold solve and ``--replans`` replans one second apart along the reference's plans:

* *The same problem.* At every replan the SQP solves the request the reference's IPOPT solved
  (the same samples, start and warm point): its objective against IPOPT's, and whether each is
  feasible.
* *The same plants.* The fast-replans planner (IPOPT's cold solves, the SQP's warm ones, lazy
  final-depth rows) and the reference each replan on the same schedule from
  their own plan in force (an infeasible replan is counted, not flown); where both replans are
  feasible, both plans are validated on the same ``--plants`` fresh plants. The collisions are
  paired plant by plant and McNemar's exact one-sided test asks whether the fast planner's rate is
  higher. Plants of one plan share its fate, so the pooled test leans on the scenarios where plans
  collide at all; the per-scenario counts are written beside it.

Writes one JSON file (``--out``, default docs/data/solver_quality.json) that ``tools/make_docs.py``
renders in docs/planner.md.

    python tools/solver_quality.py --locations 20 --plants 2000
    python tools/solver_quality.py --locations 20 --plants 2000 --common-random-numbers \\
        --out docs/data/solver_quality_crn.json
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import stats
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench import AUTHORS_SCENARIOS, FAST_REPLANS_PLANNER, PLAN_SEEDS, fast_replans_config, write_result  # noqa: E402


def mcnemar_one_sided(worse: int, better: int) -> float:
    """P(at least ``worse`` of the ``worse + better`` discordant pairs go against the candidate | equal
    rates): the exact one-sided McNemar test of "the candidate collides more often"."""
    n = worse + better
    return 1.0 if n == 0 else float(stats.binomtest(worse, n, 0.5, alternative="greater").pvalue)


def state_at(result, t_s: float) -> np.ndarray:
    """The nominal state of a plan at ``t_s`` (on its step grid): where a replan at ``t_s`` starts."""
    plan = result.plan
    return plan.nominal[int(round((t_s - plan.t0_s) / plan.dt_s))]


def compare(name: str, scenario, replans: int, plants: int, common_random_numbers: bool = False) -> dict:
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig, get_problem

    reference = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1))
    fast = Planner(scenario, fast_replans_config(10), 0.2, np.random.default_rng(1),
                   **{**FAST_REPLANS_PLANNER, **({"common_random_numbers": True} if common_random_numbers else {})})
    sqp_config = SaaConfig(warm_solver="sqp")
    row = {"scenario": name, "replans": [], "collisions_reference": 0, "collisions_fast": 0, "worse": 0,
           "better": 0, "plans": 0, "infeasible_replans": [0, 0]}
    ref_result = reference.plan(scenario.initial_state(), 0.0, warm=False)
    fast_result = fast.plan(scenario.initial_state(), 0.0, warm=False)
    row["cold_objective_ratio"] = fast_result.objective / ref_result.objective
    row["cold_feasible"] = [bool(ref_result.feasible), bool(fast_result.feasible)]
    ref_flown, fast_flown = ref_result, fast_result  # the plan in force: an infeasible replan is not flown
    for k in range(replans + 1):
        t = float(k)
        if k > 0:
            if ref_flown.plan is None or fast_flown.plan is None or reference.remaining_steps(t) < 20:
                break
            # each planner replans from its own plan in force, as the node does
            x = state_at(ref_flown, t)
            warm_point = reference.problem.warm_point
            ref_result = reference.plan(x, t, warm=True, measured=True)
            # the SQP on the very request IPOPT solved, from the same warm point
            problem = get_problem(sqp_config, reference.remaining_steps(t))
            problem.restore(warm_point)
            same = problem.solve(reference.solved_request)
            row["replans"].append({"t_s": t, "objective_ratio": same.objective / ref_result.objective,
                                   "feasible": [bool(ref_result.feasible), bool(same.feasible)],
                                   "iterations": [ref_result.iterations, same.iterations]})
            fast_result = fast.plan(state_at(fast_flown, t), t, warm=True, measured=True)
            row["infeasible_replans"][0] += not ref_result.feasible
            row["infeasible_replans"][1] += not fast_result.feasible
        if not (ref_result.feasible and fast_result.feasible):
            continue
        ref_flown, fast_flown = ref_result, fast_result
        seed = 1000 * k + 7
        hit_ref = reference.validate(ref_result, np.random.default_rng(seed), plants).collided
        hit_fast = fast.validate(fast_result, np.random.default_rng(seed), plants).collided
        row["plans"] += 1
        row["collisions_reference"] += int(hit_ref.sum())
        row["collisions_fast"] += int(hit_fast.sum())
        row["worse"] += int(np.sum(hit_fast & ~hit_ref))
        row["better"] += int(np.sum(hit_ref & ~hit_fast))
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--locations", type=int, default=20, help="the authors' first this many locations")
    ap.add_argument("--replans", type=int, default=5, help="replans per scenario, one second apart")
    ap.add_argument("--plants", type=int, default=2000, help="fresh plants each plan is validated on")
    ap.add_argument("--common-random-numbers", action="store_true",
                    help="the fast planner with common random numbers as well")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "data" / "solver_quality.json")
    args = ap.parse_args()
    from uuv_sim.scenario import generate, load_scenarios

    cases = [(f"seed {seed}", generate(seed)) for seed in PLAN_SEEDS]
    cases += [(f"authors {i}", sc) for i, sc in enumerate(load_scenarios(AUTHORS_SCENARIOS)[:args.locations])]
    rows = [compare(name, sc, args.replans, args.plants, args.common_random_numbers)
            for name, sc in tqdm(cases, desc="scenarios")]
    worse, better = sum(r["worse"] for r in rows), sum(r["better"] for r in rows)
    same_problem = [rp for r in rows for rp in r["replans"]]
    summary = {
        "scenarios": len(rows), "replans_compared": len(same_problem),
        "objective_ratio_max": max(rp["objective_ratio"] for rp in same_problem),
        "objective_ratio_median": float(np.median([rp["objective_ratio"] for rp in same_problem])),
        "sqp_infeasible_where_ipopt_feasible": sum(rp["feasible"] == [True, False] for rp in same_problem),
        "ipopt_infeasible_where_sqp_feasible": sum(rp["feasible"] == [False, True] for rp in same_problem),
        "plans_validated": sum(r["plans"] for r in rows), "plants_per_plan": args.plants,
        "infeasible_replans_reference": sum(r["infeasible_replans"][0] for r in rows),
        "infeasible_replans_fast": sum(r["infeasible_replans"][1] for r in rows),
        "collisions_reference": sum(r["collisions_reference"] for r in rows),
        "collisions_fast": sum(r["collisions_fast"] for r in rows),
        "discordant_worse": worse, "discordant_better": better,
        "mcnemar_p_fast_collides_more": mcnemar_one_sided(worse, better),
    }
    write_result(args.out, {"summary": summary, "rows": rows}, "tools/solver_quality.py")
    for key, value in summary.items():
        print(f"{key:40s} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
