"""Quality gates that run with the suite: lint (pinned ruff) over the whole tree."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_no_errors():
    """Pyflakes' errors (unused imports and names, undefined names) and syntax errors fail CI."""
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is pinned in requirements.txt and should be in the venv")
    out = subprocess.run([ruff, "check", "--no-cache", "--select", "F,E9", "ros_ws", "scripts", "tests", "tools"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_readme_reliability_table_has_a_row_for_every_attack_and_every_attack_names_real_tests():
    """The table is rewritten by every full run (conftest.py); a renamed test would silently freeze it."""
    import re

    import reliability

    for attack in reliability.ATTACKS:
        for test in attack.tests:
            path, name = test.split("::")
            assert re.search(rf"^def {name}\(", (ROOT / path).read_text(), re.M), f"{attack.name}: no test {test}"
    text = (ROOT / "README.md").read_text()
    assert text.count(reliability.BEGIN) == 1 and text.count(reliability.END) == 1
    table = text.split(reliability.BEGIN)[1].split(reliability.END)[0].strip().splitlines()
    assert [row.split(" | ")[0].lstrip("| ") for row in table[2:]] == [a.name for a in reliability.ATTACKS]
    assert table[1] == "|---|---|---|---|"
    assert all(row.startswith("| ") and row.endswith(" |") and row.count(" | ") == 3 for row in table[:1] + table[2:])
