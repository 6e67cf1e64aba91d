"""Quality gates that run with the suite: lint (pinned ruff), the words of the tracked files, the reliability catalogue."""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_no_errors():
    """Pyflakes' errors (unused imports and names, undefined names) and syntax errors fail CI."""
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is pinned in requirements.txt and should be in the venv")
    out = subprocess.run([ruff, "check", "--no-cache", "--select", "F,E9", "ros_ws", "scripts", "tests", "tools"],
                         cwd=ROOT, capture_output=True, text=True, timeout=budget_s(120))
    assert out.returncode == 0, out.stdout + out.stderr


# Words that tell how the work went rather than what the software does. A tracked file may not use them;
# these lines (each marked) are the only exception, and so is pytest's own end-of-run hook with its argument.
PROCESS_PATTERNS = (
    r"\b(this|last|next|first|second|third|[a-z]+th) stop\b",  # process-word pattern
    r"\bsessions?\b",  # process-word pattern
    r"\bissues? [0-9]+",  # process-word pattern
    r"\btoday\b",  # process-word pattern
    r"\bused to be\b",  # process-word pattern
    r"\bthis machine was\b",  # process-word pattern
    r"\buntil the (first|second|third|[a-z]+th)\b",  # process-word pattern
)
PYTEST_SESSION = re.compile(r"pytest_session|session\.config|\(session")


def process_words(path: str, text: str) -> list[str]:
    """The lines of ``text`` that speak of the development process, as ``path:line: text``."""
    pattern = re.compile("|".join(PROCESS_PATTERNS), re.I)
    return [f"{path}:{n}: {line.strip()[:120]}" for n, line in enumerate(text.splitlines(), 1)
            if pattern.search(line) and "# process-word pattern" not in line and not PYTEST_SESSION.search(line)]


def test_no_tracked_file_speaks_of_the_development_process():
    """README, docs, code, tests and data speak of the software, not of how the work on it went."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout.split(b"\0")
    hits = []
    for name in filter(None, (f.decode() for f in files)):
        path = ROOT / name
        if not path.is_file() or path.suffix in {".png", ".gz", ".lock"}:
            continue
        data = path.read_bytes()
        if b"\0" not in data[:4096]:
            hits += process_words(name, data.decode("utf-8", "replace"))
    assert not hits, "development-process words:\n" + "\n".join(hits[:40])


def test_the_process_word_check_finds_what_it_must_and_spares_the_rest():
    words = ("fif" + "th stop", "Iss" + "ue 14", "sess" + "ions of to" + "day")  # spelt apart: this file is grepped too
    found = process_words("x.md", "as measured at the {}\nsee {}\nthe {}\n".format(*words)
                                  + "def pytest_sessionfinish(session, exitstatus):\nthe vehicle stops at the target\n")
    assert [f.split(":")[1] for f in found] == ["1", "2", "3"]


def test_the_reliability_catalogue_names_real_tests_and_renders_every_attack():
    """A renamed test would leave its attack class untested without anyone noticing."""
    import reliability

    rows = [(a.name, a.tests) for a in reliability.ATTACKS] + [(f"defect {d.number}", d.tests)
                                                                for d in reliability.DEFECTS]
    for row, tests in rows:
        for test in tests:
            path, name = test.split("::")
            assert re.search(rf"^def {name}\(", (ROOT / path).read_text(), re.M), f"{row}: no test {test}"
    assert [d.number for d in reliability.DEFECTS] == list(range(1, len(reliability.DEFECTS) + 1))
    outcomes = {t: "passed" for a in reliability.ATTACKS for t in a.tests}
    outcomes.update({t: "passed" for t in reliability.defect_tests()})
    assert reliability.complete(outcomes)
    defects = reliability.render_defects(reliability.observed(outcomes), {"outcomes": {}}).splitlines()
    assert len(defects) == 2 + len(reliability.DEFECTS) and all("held" in row for row in defects[2:])
    record = reliability.observed(outcomes)
    table = reliability.render(record).splitlines()
    assert [row.split(" | ")[0].lstrip("| ") for row in table[2:]] == [a.name for a in reliability.ATTACKS]
    assert all("held" in row for row in table[2:])
    first = reliability.ATTACKS[0].tests[0]
    failed = reliability.render(reliability.observed({**outcomes, first: "failed"})).splitlines()[2]
    assert "**FAILED** (1 of" in failed


def test_a_full_run_writes_its_record_to_a_temporary_file_not_the_repository(tmp_path, monkeypatch):
    import reliability

    monkeypatch.setenv("UUV_RELIABILITY_RECORD", str(tmp_path / "record.json"))
    outcomes = {t: "passed" for a in reliability.ATTACKS for t in a.tests}
    outcomes.update({t: "passed" for t in reliability.defect_tests()})
    path = reliability.write_record(outcomes)
    assert path == tmp_path / "record.json"
    assert json.loads(path.read_text()) == reliability.observed(outcomes)
