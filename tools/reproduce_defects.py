#!/usr/bin/env python3
"""Run the tests of every catalogued defect (``tests/reliability.py``, ``DEFECTS``) on the code of the commit
the defects were found at, and write what each test did to ``docs/data/defects_at_<commit>.json``.

The commit is checked out in a temporary git worktree and the current ``tests/`` folder is put in it, so the
tests that pass on the current code meet the old packages, scripts and data (``PYTHONPATH`` puts the
worktree's packages before the installed ones; the node executables import them the same way). Each test
function runs in a pytest process of its own, for at most ``--timeout`` seconds: one that outlasts it is
recorded as hung. ``tools/make_docs.py`` writes the table of ``docs/reliability.md`` from the file.

    .venv/bin/python tools/reproduce_defects.py            # about 15 min on the reference machine
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
import reliability  # noqa: E402

PACKAGES = ("uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner", "uuv_bringup")


def clean(text: str) -> str:
    """``text`` without this machine's paths: the worktree's and the repository's become repository-relative,
    pytest's temporary folders ``<tmp>``."""
    text = re.sub(r"/tmp/defects-[^/\s'\"]+/tree/", "", text)
    text = text.replace(f"{ROOT}/", "")
    text = re.sub(r"/tmp/pytest-of-[^/\s]+/pytest-\d+/", "<tmp>/", text)
    return re.sub(r"/tmp/pytest-of-\S*", "<tmp>", text)  # one cut short


def outcome_of(junit: Path) -> str:
    """``passed``, or ``failed: <the first line of the first failure>`` from a pytest JUnit report."""
    cases = ET.parse(junit).getroot().iter("testcase")
    for case in cases:
        for child in case:
            if child.tag in ("failure", "error"):
                message = (child.get("message") or child.text or child.tag).strip().splitlines()
                first = message[0] if message else child.tag
                if first == "collection failure":  # the module did not import: say what it missed
                    errors = [line[1:].strip() for line in (child.text or "").splitlines() if line.startswith("E ")]
                    first = f"collection failure: {errors[-1]}" if errors else first
                return f"failed: {clean(first)[:160]}"
    return "passed"


def run_at(commit: str, tests: list[str], timeout_s: float) -> dict[str, str]:
    work = Path(tempfile.mkdtemp(prefix=f"defects-{commit}-"))
    tree = work / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), commit], cwd=ROOT, check=True,
                   capture_output=True)
    try:
        shutil.rmtree(tree / "tests")
        shutil.copytree(ROOT / "tests", tree / "tests", ignore=shutil.ignore_patterns("__pycache__"))
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([*(str(tree / "ros_ws" / "src" / p) for p in PACKAGES),
                                                            str(tree / "tests")]),
               "UUV_RELIABILITY_RECORD": str(work / "record.json")}
        outcomes = {}
        for test in tqdm(tests, desc=f"defect tests at {commit}", unit="test"):
            junit = work / "junit.xml"
            junit.unlink(missing_ok=True)
            try:
                subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", "-p", "no:cacheprovider",
                                f"--junitxml={junit}", test], cwd=tree, env=env, capture_output=True, text=True,
                               timeout=timeout_s)
                outcomes[test] = outcome_of(junit) if junit.exists() else "failed: pytest wrote no report"
            except subprocess.TimeoutExpired:
                outcomes[test] = f"failed: still running after {timeout_s:g} s (hung)"
        return outcomes
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
        shutil.rmtree(work, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--commit", default=reliability.DEFECTS_FOUND_AT)
    ap.add_argument("--timeout", type=float, default=300.0, help="wall seconds a test function may run [s]")
    ap.add_argument("--out", type=Path, help="default: docs/data/defects_at_<commit>.json")
    ap.add_argument("--missing", action="store_true",
                    help="run only the catalogue's tests that the file does not hold yet, and add them to it")
    args = ap.parse_args(argv)
    out = args.out or ROOT / "docs" / "data" / f"defects_at_{args.commit}.json"
    tests = reliability.defect_tests()
    known = json.loads(out.read_text())["outcomes"] if args.missing and out.exists() else {}
    outcomes = {**known, **run_at(args.commit, [t for t in tests if t not in known], args.timeout)}
    outcomes = {t: clean(outcomes[t]) for t in tests}  # the catalogue's order, none it no longer names
    record = {"commit": args.commit, "date": datetime.datetime.now(datetime.timezone.utc).date().isoformat(),
              "command": "tools/reproduce_defects.py", "outcomes": outcomes}
    out.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    held = sum(v == "passed" for v in outcomes.values())
    print(f"wrote {out}: {len(outcomes) - held} of {len(outcomes)} tests fail at {args.commit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
