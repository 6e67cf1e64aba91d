"""Watching the processes a launcher starts: which exist, and whether they are still alive."""
from __future__ import annotations

import re
import signal
from pathlib import Path


def ctrl_c_default() -> None:
    """``preexec_fn`` for a child a test will Ctrl-C: a shell's background job (``./run-tests &``)
    starts with SIGINT ignored, the child inherits that, and Python then never raises
    ``KeyboardInterrupt``; the test would fail on how it was launched, not on the code."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie is gone but for its exit status)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def children(pid: int) -> list[int]:
    """The live child processes of ``pid``."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            kids.append(int(stat.parent.name))
    return kids


def started_nodes(launcher, count: int = 5) -> dict[str, int]:
    """Role -> pid of the first ``count`` nodes ``mission.py`` reports starting on its stderr."""
    pids = {}
    while len(pids) < count:
        line = launcher.stderr.readline()
        assert line, "the launcher ended before starting its nodes"
        if m := re.match(r"\[mission\] started (\w+) .* pid (\d+)", line):
            pids[m.group(1)] = int(m.group(2))
    return pids


class busy_processes:
    """``n`` processes that each keep a core busy, for as long as the ``with`` block runs; ended by
    pid on the way out, however the block ends. The load a shared CI machine puts beside a test."""

    def __init__(self, n: int = 2):
        self.n, self.pids = n, []
        self._procs = []

    def __enter__(self):
        import subprocess
        import sys

        self._procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(self.n)]
        self.pids = [p.pid for p in self._procs]
        return self

    def __exit__(self, *_exc):
        for p in self._procs:
            p.kill()
        for p in self._procs:
            p.wait(timeout=10)
        return False
