#!/usr/bin/env python3
"""Re-judge each mutmut survivor alone, outside mutmut (run from the stage, ``tools/mutation.sh --confirm``).

Why: a ``mutmut run`` that re-tests several named mutants at once reported
survivors that the same tests kill when the mutant runs alone (measured:
``FeedbackLaw.__call__`` with the batch's integral dropped survived in a
batch of 131 and was killed alone). A survivor is only a survivor if it
survives by itself.

For each survivor of the last run: its diff (``mutmut show``) is applied to
a fresh copy of ``src`` with ``patch``, and pytest runs the tests mutmut
mapped to the mutated function (``mutants/mutmut-stats.json``), and every test
written since that map, against that copy, in its own process (``-x``, compiling off, as mutmut runs them). Prints
``killed`` or ``survived`` per mutant, then every confirmed survivor's diff;
the exit code is 0.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from mutation_report import results  # this folder: the one reading of mutmut's results


def survivors() -> list[str]:
    return [name for name, status in results() if status == "survived"]


def apply_function_diff(root: Path, body: str, function: str) -> bool:
    """Apply ``mutmut show``'s diff to the file under ``root``.

    mutmut diffs the function alone, dedented, with line numbers counted
    from the function's start, so ``patch`` cannot place it. The hunk's
    context and removed lines are matched by their stripped text inside the
    mutated function (``def <name>(``), then replaced at the file's indentation.
    """
    lines = body.splitlines()
    if len(lines) < 3 or not lines[0].startswith("--- "):
        return False
    path = root / lines[0][4:].strip()
    hunk = [line for line in lines[2:] if line[:1] in (" ", "-", "+") and not line.startswith("@@")]
    old = [line[1:] for line in hunk if line[0] in " -"]
    new = [line[1:] for line in hunk if line[0] in " +"]
    # the shift from mutmut's dedent to the file is read off the first removed line: docstring context
    # lines are dedented differently from code
    first = sum(1 for line in hunk[:next(k for k, line in enumerate(hunk) if line[0] == "-")] if line[0] == " ")
    text = path.read_text().splitlines()
    name = function.rsplit("ǁ", 1)[-1].split(".")[-1].removeprefix("x_")
    starts = [i for i, line in enumerate(text) if line.lstrip().startswith(f"def {name}(")]
    key = [line.strip() for line in old]
    for start in starts:
        for i in range(max(start - 3, 0), len(text) - len(old) + 1):  # from its decorators on
            if [line.strip() for line in text[i:i + len(old)]] == key:
                shift = (len(text[i + first]) - len(text[i + first].lstrip())) - (len(old[first]) - len(old[first].lstrip()))
                text[i:i + len(old)] = [(" " * shift + line) if line.strip() else line for line in new]
                path.write_text("\n".join(text) + "\n")
                return True
    return False


def collected_tests() -> set[str]:
    """The stage's fast test functions, as ``file::name``."""
    env = {**os.environ, "UUV_COMPILE": "0", "UUV_MUTATION": "1"}
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                          "-m", "not slow", "-o", "addopts=", "tests"], capture_output=True, text=True, env=env).stdout
    return {line.split("[", 1)[0] for line in out.splitlines() if "::" in line}


def judge(name: str, tests_by_function: dict, scratch_root: Path, collected: set,
          extra: set = frozenset()) -> tuple[str, str, str]:
    """``(name, verdict, diff)``: ``killed``, ``survived``, ``no tests`` or ``patch failed``. Runs the mapped
    tests that still exist (``collected``) and ``extra``."""
    diff = subprocess.run(["mutmut", "show", name], capture_output=True, text=True).stdout
    body = diff[diff.index("--- "):] if "--- " in diff else ""
    function = name.rsplit("__mutmut_", 1)[0]
    # whole test functions: a parametrized id such as ``[0.0--0.1]`` is refused on the command line
    mapped = {test.split("[", 1)[0] for test in tests_by_function.get(function, ())}
    tests = sorted((mapped & collected) | set(extra))
    if not tests:
        return name, "no tests", body
    work = Path(tempfile.mkdtemp(prefix="mutant-", dir=scratch_root))
    try:
        shutil.copytree("src", work / "src", ignore=shutil.ignore_patterns("__pycache__"))
        if not apply_function_diff(work, body, function):
            return name, "patch failed", body
        env = {**os.environ, "PYTHONPATH": str(work / "src"), "UUV_COMPILE": "0", "UUV_MUTATION": "1"}
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m", "not slow",
                               "-o", "addopts=", *tests], env=env, capture_output=True, text=True, timeout=1800)
        verdict = "survived" if proc.returncode == 0 else "killed" if proc.returncode == 1 else f"error {proc.returncode}"
        return name, verdict, body
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    """Judge the survivors of the last run, or the mutants named on the command line."""
    stats = json.loads(Path("mutants/mutmut-stats.json").read_text())
    tests_by_function = stats["tests_by_mangled_function_name"]
    names = sys.argv[1:] or survivors()
    workers = int(os.environ.get("MUTMUT_CHILDREN", "2"))
    collected = collected_tests()
    extra = collected - {test.split("[", 1)[0] for test in stats["duration_by_test"]}  # newer than the map
    print(f"re-judging {len(names)} survivors alone, {workers} at a time; {len(extra)} tests newer than mutmut's "
          f"map run for every one: {', '.join(sorted(t.split('::')[-1] for t in extra)) or 'none'}", flush=True)
    confirmed = []
    with tempfile.TemporaryDirectory(prefix="confirm-") as tmp, ThreadPoolExecutor(workers) as pool:
        for name, verdict, body in pool.map(lambda n: judge(n, tests_by_function, Path(tmp), collected, extra), names):
            print(f"{verdict:12s} {name}", flush=True)
            if verdict != "killed":
                confirmed.append((name, verdict, body))
    print(f"\n{len(names) - len(confirmed)} of {len(names)} killed alone; {len(confirmed)} confirmed")
    for name, verdict, body in confirmed:
        lines = [line for line in body.splitlines() if line[:1] in "+-" and line[:3] not in ("+++", "---")]
        print(f"\n--- {verdict}: {name}\n" + "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
