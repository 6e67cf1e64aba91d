"""CasADi functions compiled to C once and reused: a content-addressed cache.

gcc turns generated C into a shared object; the key is the SHA-256 of the
code (plus compiler, flags and CasADi version), so any change to the model
or problem yields a new object and a stale one is never loaded. Writes are
atomic, and one process builds each object while the others wait for it
(a lock file beside it), so parallel workers share the cache. The planner's NLPs
(``uuv_planner.codegen``) and the simulator's plant step
(:class:`NativeFunction`) both build through :func:`build_shared`.

Cache folder: ``$UUV_CACHE_DIR`` or ``~/.cache/uuv_usv``. Set
``UUV_COMPILE=0`` to use CasADi's interpreter instead.
"""
from __future__ import annotations

import ctypes
import fcntl
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

LOG = logging.getLogger(__name__)
CFLAGS = ("-O2", "-fPIC", "-shared")


def compile_enabled() -> bool:
    return os.environ.get("UUV_COMPILE", "1") not in ("0", "false", "no") and shutil.which("gcc") is not None


def cache_dir() -> Path:
    root = os.environ.get("UUV_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "uuv_usv")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def function_code(function) -> bytes:
    """The C of one CasADi function (and what it calls), as :func:`build_shared` takes it."""
    import casadi

    gen = casadi.CodeGenerator(f"{function.name()}.c")
    gen.add(function)
    return gen.dump().encode()


def build_shared(code: bytes, name: str) -> str | None:
    """Path of the shared object compiled from C ``code`` (built on first use), or ``None``."""
    import casadi

    if not compile_enabled():
        return None
    try:
        key = hashlib.sha256(code + " ".join(CFLAGS).encode() + casadi.__version__.encode()).hexdigest()[:20]
        target = cache_dir() / f"{name}_{key}.so"
        if target.exists():
            return str(target)
        # one builder per object: a parallel worker (pytest-xdist, the campaign's pool) that needs the
        # same one waits for it instead of compiling it again
        with open(target.with_suffix(".lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if target.exists():
                return str(target)
            with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
                src = Path(tmp, f"{name}.c")
                src.write_bytes(code)
                out = Path(tmp, "out.so")
                LOG.info("compiling %s (%d kB of C) into %s", name, len(code) // 1024, target)
                subprocess.run(["gcc", *CFLAGS, str(src), "-o", str(out), "-lm"], check=True,
                               capture_output=True, timeout=600)
                os.replace(out, target)  # atomic: a reader never sees half a file
        return str(target)
    except (OSError, subprocess.SubprocessError) as exc:
        LOG.warning("could not compile %s (%s); using CasADi's interpreter", name, exc)
        return None


class NativeFunction:
    """A small dense CasADi function, compiled, called through ctypes *holding* the GIL.

    CasADi's own Python call releases the GIL; in the simulator's 200 Hz
    loop every release hands the interpreter to another thread and costs a
    round trip several times the evaluation itself. For a function that
    runs in microseconds, keeping the GIL is the faster choice.

    ``fn(*inputs)`` takes arrays of each input's dense shape and returns
    fresh ``(rows, cols)`` arrays (column-major, as CasADi stores them).
    Falls back to CasADi's call when compiling is off or fails.
    """

    def __init__(self, fn) -> None:
        self.fn = fn
        self._in_shapes = [(fn.size1_in(i), fn.size2_in(i)) for i in range(fn.n_in())]
        self._out_shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        for i, shape in enumerate(self._in_shapes):
            if fn.nnz_in(i) != shape[0] * shape[1]:
                raise ValueError(f"{fn.name()}: input {i} must be dense")
        path = build_shared(function_code(fn), fn.name())
        self.native = path is not None
        if not self.native:
            return
        lib = ctypes.PyDLL(path)  # PyDLL: the call keeps the GIL
        if lib[f"{fn.name()}_casadi_int_size"]() != ctypes.sizeof(ctypes.c_longlong):
            raise RuntimeError("generated code uses an unexpected casadi_int")
        self._call = lib[fn.name()]
        self._call.restype = ctypes.c_int
        self._inputs = [np.zeros(shape, order="F") for shape in self._in_shapes]
        self._outputs = [np.zeros(shape, order="F") for shape in self._out_shapes]
        ptr = ctypes.POINTER(ctypes.c_double)
        self._arg = (ptr * max(fn.sz_arg(), 1))(*(a.ctypes.data_as(ptr) for a in self._inputs))
        self._res = (ptr * max(fn.sz_res(), 1))(*(r.ctypes.data_as(ptr) for r in self._outputs))
        self._iw = (ctypes.c_longlong * max(fn.sz_iw(), 1))()
        self._w = (ctypes.c_double * max(fn.sz_w(), 1))()

    def __call__(self, *inputs) -> list[np.ndarray]:
        if not self.native:
            return [np.asarray(v, dtype=float).reshape(shape, order="F")
                    for v, shape in zip(self.fn.call(list(inputs)), self._out_shapes)]
        for buf, value in zip(self._inputs, inputs):
            buf[...] = np.reshape(value, buf.shape, order="F")
        if self._call(self._arg, self._res, self._iw, self._w, 0) != 0:
            raise RuntimeError(f"{self.fn.name()} failed")
        return [r.copy(order="F") for r in self._outputs]
