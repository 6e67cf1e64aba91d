#!/usr/bin/env python3
"""Score of the last mutmut run, per module, and the surviving mutants' diffs (run from the stage)."""
from __future__ import annotations

import subprocess
import sys
from collections import Counter, defaultdict


def results() -> list[tuple[str, str]]:
    """``(mutant name, status)`` of every mutant of the last run."""
    out = subprocess.run(["mutmut", "results", "--all", "true"], capture_output=True, text=True, check=True).stdout
    rows = (line.strip().rpartition(": ") for line in out.splitlines())
    return [(name, status) for name, _, status in rows if name]


def main() -> int:
    by_module: dict[str, Counter] = defaultdict(Counter)
    survivors = []
    for name, status in results():
        module = name.split(".x_")[0].split(".xǁ")[0]
        by_module[module][status] += 1
        if status in ("survived", "no tests"):
            survivors.append((name, status))
    total = Counter()
    print(f"{'module':40s} {'mutants':>7s} {'killed':>7s} {'survived':>8s} {'other':>6s} {'score':>6s}")
    for module, c in sorted(by_module.items()):
        total += c
        print(_row(module, c))
    print(_row("all", total))
    for name, status in survivors:
        diff = subprocess.run(["mutmut", "show", name], capture_output=True, text=True).stdout
        print(f"\n--- {status}: {name}\n" + "\n".join(l for l in diff.splitlines() if l[:1] in "+-" and l[:3] not in ("+++", "---")))
    return 0


def _row(module: str, c: Counter) -> str:
    n = sum(c.values())
    dead = c["killed"] + c["timeout"]
    other = n - dead - c["survived"]
    score = 100.0 * dead / n if n else 0.0
    return f"{module:40s} {n:7d} {dead:7d} {c['survived']:8d} {other:6d} {score:5.1f}%"


if __name__ == "__main__":
    sys.exit(main())
