#!/usr/bin/env python3
"""Two water campaigns of RA-SAA+FB on the same plants, compared plant by plant.

Reads each campaign's per-plant ``results.csv`` and ``summary.json`` (``scripts/evaluate.py
--out DIR``), keeps a gzipped copy of each CSV beside the output (``--keep``, so the comparison
can be recomputed from committed data), and writes one JSON file (``--out``, default
docs/data/water_arrival.json) that ``tools/make_docs.py`` renders in docs/environment.md:

* collisions: each run's count, the discordant plants, McNemar's exact test (two-sided, and
  one-sided for "the candidate collides more");
* final error and energy: each run's mean, the mean paired difference with its 95 % t interval,
  and the paired t-test's p;
* the share of locations whose first solve ended infeasible (from each run's summary).

    python tools/water_arrival.py --reference out/eval-water-ref --candidate out/eval-water-ground-sqp
"""
from __future__ import annotations

import argparse
import csv
import gzip
import json
import shutil
import sys
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench import write_result  # noqa: E402
from solver_quality import mcnemar_one_sided  # noqa: E402


def plants(results_csv: Path) -> dict:
    """``(location, model) -> row`` of one campaign's per-plant results."""
    opener = gzip.open if results_csv.suffix == ".gz" else open
    with opener(results_csv, "rt", newline="") as f:
        return {(int(r["location"]), int(r["model"])): r for r in csv.DictReader(f)}


def shown(path: Path) -> str:
    """``path`` as the docs cite it: from the repository's root when it is inside it."""
    path = path.resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def paired(reference: np.ndarray, candidate: np.ndarray) -> dict:
    """Means, the mean difference (candidate - reference) with its 95 % t interval, the paired t p."""
    d = candidate - reference
    half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
    return {"reference_mean": float(reference.mean()), "candidate_mean": float(candidate.mean()),
            "difference_mean": float(d.mean()), "difference_ci95": [float(d.mean() - half), float(d.mean() + half)],
            "paired_t_p": float(stats.ttest_rel(candidate, reference).pvalue)}


def compare(reference: dict, candidate: dict) -> dict:
    keys = sorted(reference)
    if sorted(candidate) != keys:
        raise ValueError("the two campaigns did not fly the same plants")
    collided = {name: np.array([float(run[k]["collision"]) > 0.5 for k in keys])
                for name, run in (("reference", reference), ("candidate", candidate))}
    worse = int(np.sum(collided["candidate"] & ~collided["reference"]))
    better = int(np.sum(collided["reference"] & ~collided["candidate"]))
    discordant = worse + better
    mcnemar = {"two_sided_p": float(stats.binomtest(worse, discordant, 0.5).pvalue) if discordant else 1.0,
               "candidate_more_p": mcnemar_one_sided(worse, better)}
    column = {name: {c: np.array([float(run[k][c]) for k in keys]) for c in ("final_error_m", "energy_ns")}
              for name, run in (("reference", reference), ("candidate", candidate))}
    return {"plants": len(keys), "locations": len({k[0] for k in keys}),
            "collisions": {"reference": int(collided["reference"].sum()), "candidate": int(collided["candidate"].sum()),
                           "candidate_only": worse, "reference_only": better, **mcnemar},
            "final_error_m": paired(column["reference"]["final_error_m"], column["candidate"]["final_error_m"]),
            "energy_ns": paired(column["reference"]["energy_ns"], column["candidate"]["energy_ns"])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, required=True, help="the reference campaign's folder")
    ap.add_argument("--candidate", type=Path, required=True, help="the candidate campaign's folder")
    ap.add_argument("--keep", type=Path, default=ROOT / "docs" / "data" / "water_arrival",
                    help="where the per-plant CSVs are kept, gzipped")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "data" / "water_arrival.json")
    args = ap.parse_args()
    runs, summaries = {}, {}
    args.keep.mkdir(parents=True, exist_ok=True)
    for name, folder in (("reference", args.reference), ("candidate", args.candidate)):
        kept = args.keep / f"{name}.csv.gz"
        with open(folder / "results.csv", "rb") as src, open(kept, "wb") as raw, \
                gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as dst:  # mtime 0: the same bytes for the same data
            shutil.copyfileobj(src, dst)
        runs[name] = plants(kept)
        summary = json.loads((folder / "summary.json").read_text())
        summaries[name] = {"method": summary["rows"][0]["method"], "infeasible_rate": summary["rows"][0]["infeasible_rate"],
                           "offline_time_s_mean": summary["rows"][0]["offline_time_s_mean"], "config": summary["config"]}
    result = {**compare(runs["reference"], runs["candidate"]), "runs": summaries,
              "kept": {name: shown(args.keep / f"{name}.csv.gz") for name in runs}}
    write_result(args.out, result, "tools/water_arrival.py")
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
