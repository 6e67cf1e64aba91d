"""Compile the planner's CasADi NLPs (and the functions that read their solutions) to C once and reuse them.

``nlpsol.generate_dependencies`` writes C for the NLP's functions and their
derivatives (f, g, grad_f, jac_g); gcc turns it into a shared object that
IPOPT loads directly — 3.6x faster than CasADi's virtual machine on
these rollouts (cold N = 10 solve: 0.36 s against 1.63 s, scripts/bench.py). The cache (content-addressed, atomic, ``$UUV_CACHE_DIR``,
``UUV_COMPILE=0`` to turn it off) is :mod:`uuv_sim.codegen`'s.
"""
from __future__ import annotations

import os
import tempfile
import threading
from pathlib import Path

from uuv_sim.codegen import build_shared, cache_dir, compile_enabled, function_code  # noqa: F401 - re-exported

_CHDIR_LOCK = threading.Lock()


def compiled_nlp(solver, name: str) -> str | None:
    """Path of the compiled NLP functions of ``solver`` (built on first use), or ``None``."""
    if not compile_enabled():
        return None
    with tempfile.TemporaryDirectory() as tmp, _CHDIR_LOCK:
        here = os.getcwd()
        os.chdir(tmp)  # generate_dependencies writes into the working folder
        try:
            solver.generate_dependencies(f"{name}.c")
        finally:
            os.chdir(here)
        code = Path(tmp, f"{name}.c").read_bytes()
    return build_shared(code, name)


def compiled_function(function):
    """``function`` compiled to C and loaded (built on first use), or ``function`` itself when
    compiling is off or fails: the same operations in the same order, so the same numbers."""
    import casadi as ca

    if not compile_enabled():
        return function
    path = build_shared(function_code(function), function.name())
    return function if path is None else ca.external(function.name(), path)
