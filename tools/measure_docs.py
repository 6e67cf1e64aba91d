#!/usr/bin/env python3
"""Measure again the hand-run tables of ``docs/data/measurements.json`` on this checkout.

    .venv/bin/python tools/measure_docs.py                      # every table it knows (about 8 min)
    .venv/bin/python tools/measure_docs.py station_keeping      # one
    .venv/bin/python tools/make_docs.py                         # then rewrite the pages

Each table is measured by running the entry scripts with ``--json``, exactly as its recorded command
says, and is written back with the commit it ran on (``-dirty`` with uncommitted changes). Tables
this tool does not know (the mutation score, which takes an hour) keep their record.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "docs" / "data" / "measurements.json"
SAMPLE_COUNTS = (3, 5, 10, 20, 50)
SAA_DRAWS = (1, 2, 3)  # --rng-seed of the independent SAA draws averaged per N
PLANT_SEEDS = (1, 2, 3, 4, 5)


def run_json(*args: str) -> dict:
    out = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def commit() -> str:
    head = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "-uno", "--", ".", f":!{RECORD.relative_to(ROOT)}"],
                           cwd=ROOT, capture_output=True, text=True)  # the record it writes does not count
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def samples_vs_collision() -> list[list[str]]:
    cells = [(n, d) for n in SAMPLE_COUNTS for d in SAA_DRAWS]
    rates: dict[int, list[float]] = {}
    for n, draw in tqdm(cells, desc="samples vs collision", unit="plan"):
        plan = run_json("scripts/plan.py", "--seed", "17", "--samples", str(n), "--rng-seed", str(draw),
                        "--validate", "1000", "--json")
        rates.setdefault(n, []).append(plan["validation"]["collision_rate"])
    return [["collision rate", *(f"{100 * sum(rates[n]) / len(rates[n]):.1f} %" for n in SAMPLE_COUNTS)]]


def terminal_forms() -> list[list[str]]:
    rows = []
    for form in tqdm(("authors", "paper-squared"), desc="terminal forms", unit="plan"):
        plan = run_json("scripts/plan.py", "--seed", "17", "--validate", "1000", "--terminal", form, "--json")
        v = plan["validation"]
        rows.append([form, f"{plan['terminal_mean_distance']:.3f} m / {plan['terminal_mean_speed']:.2f} m/s",
                     f"{v['terminal_error_mean_m']:.3f} m / {v['terminal_speed_mean_m_s']:.2f} m/s",
                     f"{100 * v['collision_rate']:.1f} %"])
    return rows


def station_keeping() -> list[list[str]]:
    runs = []
    for seed in tqdm(PLANT_SEEDS, desc="station keeping", unit="mission"):
        bag = Path("/tmp") / f"uuv-measure-docs-{seed}-{subprocess.os.getpid()}"
        runs.append(run_json("scripts/mission.py", "--seed", "17", "--plant-seed", str(seed), "--bag", str(bag),
                             "--json")["metrics"])
        subprocess.run(["rm", "-rf", str(bag)])
    return [["error at t_f [m]", *(f"{m['final_error_m']:.3f}" for m in runs)],
            ["error after a 5 s dwell [m]", *(f"{m['final_error_end_m']:.3f}" for m in runs)],
            ["largest drift in the dwell [m]", *(f"{m['dwell_drift_max_m']:.3f}" for m in runs)]]


MEASURES = {"samples_vs_collision": samples_vs_collision, "terminal_forms": terminal_forms,
            "station_keeping": station_keeping}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tables", nargs="*", choices=[[], *MEASURES], help="tables to measure (default: all)")
    args = ap.parse_args(argv)
    record = json.loads(RECORD.read_text())
    for name in args.tables or list(MEASURES):
        rows = MEASURES[name]()
        record["tables"][name].update(rows=rows, commit=commit())
        RECORD.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n")
        print(f"{name}: measured at {record['tables'][name]['commit']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
