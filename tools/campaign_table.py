#!/usr/bin/env python3
"""Print a campaign's summary.json as a markdown table (tools/make_docs.py draws the docs' tables) (mean ± std over locations, * significant).

    .venv/bin/python tools/campaign_table.py docs/campaign_authors/summary.json
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from uuv_planner.methods import label

COLUMNS = (("final_error_m", "final error [m]", "{:.3f}"), ("collision", "collision rate", "{:.3f}"),
           ("energy_ns", "energy ∫|f| dt [N s]", "{:.4g}"), ("energy_n2s", "energy ∫|f|² dt [N² s]", "{:.3g}"))


def table(summary: dict) -> str:
    lines = ["| method | ε | " + " | ".join(title for _k, title, _f in COLUMNS) + " | infeasible solves |",
             "|---|---|" + "---|" * (len(COLUMNS) + 1)]
    for row in sorted(summary["rows"], key=lambda r: (r["eps"], summary["config"]["methods"].index(r["method"]))):
        cells = []
        for key, _title, fmt in COLUMNS:
            star = "*" if row.get(f"{key}_significant") else ""
            cells.append(f"{fmt.format(row[key + '_mean'])} ± {fmt.format(row[key + '_std'])}{star}")
        rate = row.get("infeasible_rate")
        infeasible = "—" if rate is None else f"{rate:.2f} ({row.get('preplan_retries', 0)} retried)"
        lines.append(f"| {label(row['method'])} | {row['eps']:g} | " + " | ".join(cells) + f" | {infeasible} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(json.loads(Path(sys.argv[1]).read_text())))
