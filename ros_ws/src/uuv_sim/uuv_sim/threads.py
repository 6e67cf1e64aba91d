"""One BLAS thread per process, set once, before the solvers are built.

Why: this machine has two cores, and the work here is already parallel
across processes (the campaign's pool) or across nodes (a mission). The
OpenBLAS that CasADi's IPOPT plugin links (``libcasadi-tp-openblas``) starts
one worker thread per core, and an idle OpenBLAS worker spins in
``sched_yield``: during a planner solve the second core was 45 % busy in the
kernel for no work at all (``getrusage``: 0.28 s system time in a 0.35 s
solve; with one thread, none, and the solve as fast). numpy's OpenBLAS does
the same in the campaign's two workers, each then running three threads on
two cores. The figures are in docs/design.md §5.

:func:`one_blas_thread` sets ``OPENBLAS_NUM_THREADS=1`` for the libraries
loaded later (CasADi loads IPOPT's at the first ``nlpsol``) and tells every
OpenBLAS already loaded (numpy's) through its ``*_set_num_threads`` entry
point. ``UUV_BLAS_THREADS`` overrides the count.
"""
from __future__ import annotations

import ctypes
import os

_SETTERS = ("openblas_set_num_threads", "openblas_set_num_threads64_", "scipy_openblas_set_num_threads64_",
            "scipy_openblas_set_num_threads")


def _loaded_openblas() -> list[str]:
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower() and "/" in line}
    except OSError:  # not Linux: only the environment variable applies
        return []
    return sorted(paths)


def one_blas_thread() -> int:
    """Limit OpenBLAS to ``UUV_BLAS_THREADS`` threads (default 1); returns how many loaded libraries were told."""
    count = os.environ.get("UUV_BLAS_THREADS", "1")
    if not count.isdigit() or int(count) < 1:
        raise ValueError(f"UUV_BLAS_THREADS must be a whole number >= 1, got {count!r}")
    os.environ["OPENBLAS_NUM_THREADS"] = count
    told = 0
    for path in _loaded_openblas():
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SETTERS:
            setter = getattr(library, name, None)
            if setter is not None:
                setter(ctypes.c_int(int(count)))
                told += 1
                break
    return told
