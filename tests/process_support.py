"""Watching the processes a launcher starts (which exist, whether they are still alive), and waiting for
them on a machine that may be busy: every bound scales with a unit of work measured when it is needed."""
from __future__ import annotations

import re
import signal
import statistics
import time
from pathlib import Path

#: the wall time of :func:`work_unit_s`'s piece of work on the reference machine, idle [s]
REFERENCE_WORK_UNIT_S = 0.0116


def work_unit_s() -> float:
    """The wall time of a fixed CPU-bound piece of work now (the median of five) [s]: on a machine shared
    with other processes it grows with their load."""
    times = []
    for _ in range(5):
        started = time.perf_counter()
        sum(i * i for i in range(200_000))
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def load_scale() -> float:
    """How much slower than the idle reference machine this one runs now (at least 1)."""
    return max(1.0, work_unit_s() / REFERENCE_WORK_UNIT_S)


def budget_s(idle_s: float) -> float:
    """A wall-time bound for what needs at most ``idle_s`` on the idle reference machine, scaled by the
    load measured now: a safety net against a hang, never a claim about speed."""
    return idle_s * load_scale()


def wait_until(done, what: str, idle_s: float, step=None) -> None:
    """Call ``step`` (default: sleep 50 ms) until ``done()``; fail naming ``what`` once the wait has outlasted
    ``idle_s`` scaled by the load, which is measured again before the wait is given up."""
    step = step or (lambda: time.sleep(0.05))
    started, scale = time.monotonic(), load_scale()
    while not done():
        if time.monotonic() - started > idle_s * scale:
            scale = max(scale, load_scale())
            assert time.monotonic() - started <= idle_s * scale, (
                f"{what}: not within {idle_s * scale:.0f} s ({idle_s:g} s on the idle reference machine, "
                f"x {scale:.1f} for the load)")
        step()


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
