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
