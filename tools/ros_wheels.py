#!/usr/bin/env python3
"""Make the ROS 2 wheels in a venv able to build interface packages, then build them into it.

    python tools/ros_wheels.py            # fix the paths, build uuv_interfaces (and tf2_msgs if absent)

The Jazzy wheels ship CMake exports written on the wheel builder: 20 of them name its Python and
numpy include folders (``/opt/python/cp311-cp311/...``), which CMake refuses at generate time.
:func:`fix_exported_paths` rewrites those to this interpreter's (idempotent). Then each package of
:data:`PACKAGES` is configured, built and installed with CMake into the venv's own prefix, where
the wheels' messages already are: its Python module lands in site-packages, its libraries in
``lib`` (on the loader path the wheels set up), its ``.msg`` files and ament index entries in
``share``. ``tf2_msgs`` has no wheel; the one message the suite needs (``TFMessage``) is built
from ``ros_ws/vendor/tf2_msgs`` unless the interpreter already imports a ``tf2_msgs``.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the interface packages, in build order: (source folder, import name)
PACKAGES = (("ros_ws/src/uuv_interfaces", "uuv_interfaces"), ("ros_ws/vendor/tf2_msgs", "tf2_msgs"))
# what the wheel builder wrote: its Python headers and its numpy headers
_BUILDER_PYTHON = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
_BUILDER_NUMPY = re.compile(r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include")


def fix_exported_paths(share: Path, python_include: str, numpy_include: str) -> list[Path]:
    """Rewrite the wheel builder's include folders in ``share/*/cmake/*.cmake``; the files changed."""
    changed = []
    for path in sorted(share.glob("*/cmake/*.cmake")):
        text = path.read_text()
        if "/opt/python/" not in text:
            continue
        fixed = _BUILDER_NUMPY.sub(numpy_include, _BUILDER_PYTHON.sub(python_include, text))
        if fixed != text:
            path.write_text(fixed)
            changed.append(path)
    return changed


def source_digest(folder: Path) -> str:
    """A digest of a package's sources: a rebuild is needed when it changes."""
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(path.relative_to(folder).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _imports(name: str) -> bool:
    probe = subprocess.run([sys.executable, "-c", f"import {name}.msg"], capture_output=True)
    return probe.returncode == 0


def missing_compilers(env: dict | None = None) -> list[str]:
    """The C and C++ compilers CMake would look for that are not there (``CC``/``CXX``, else ``cc``/``c++``)."""
    env = os.environ if env is None else env
    wanted = (env.get("CC") or "cc", env.get("CXX") or "c++")
    return [name for name in wanted if shutil.which(name.split()[0]) is None]


def build(source: Path, prefix: Path, build_root: Path, jobs: int = 2) -> None:
    """Configure, build and install one CMake package into ``prefix``; raises with CMake's output."""
    import numpy  # noqa: F401  (the generated Python typesupport compiles against it)

    missing = missing_compilers()
    if missing:
        raise RuntimeError(f"building the message type support needs a C and a C++ compiler; not found: "
                           f"{', '.join(missing)} (install gcc and g++, or set CC and CXX)")

    work = build_root / source.name
    shutil.rmtree(work, ignore_errors=True)
    cmake = shutil.which("cmake", path=f"{prefix / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}") or "cmake"
    env = {**os.environ, "CMAKE_PREFIX_PATH": str(prefix), "AMENT_PREFIX_PATH": str(prefix)}
    steps = ([cmake, "-S", str(source), "-B", str(work), f"-DCMAKE_INSTALL_PREFIX={prefix}",
              f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF", "-DCMAKE_BUILD_TYPE=Release"],
             [cmake, "--build", str(work), "-j", str(jobs)],
             [cmake, "--install", str(work)])
    for step in steps:
        run = subprocess.run(step, env=env, capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"{source.name}: {' '.join(step[:2])} failed ({run.returncode}):\n"
                               + (run.stdout + run.stderr)[-4000:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--prefix", type=Path, default=Path(sys.prefix), help="the venv to build into")
    ap.add_argument("--force", action="store_true", help="rebuild even when the sources did not change")
    args = ap.parse_args(argv)
    import numpy

    fixed = fix_exported_paths(args.prefix / "share", sysconfig.get_paths()["include"], numpy.get_include())
    if fixed:
        print(f"[interfaces] pointed {len(fixed)} CMake exports at this interpreter's include folders", file=sys.stderr)
    build_root = args.prefix / "build"
    for folder, name in PACKAGES:
        source = ROOT / folder
        stamp = build_root / f"{source.name}.stamp"
        digest = source_digest(source)
        installed = (args.prefix / "share" / name / "package.xml").exists()
        if not args.force and installed and stamp.exists() and stamp.read_text() == digest:
            continue
        if name == "tf2_msgs" and not installed and _imports(name):
            continue  # a ROS installation's own tf2_msgs
        print(f"[interfaces] building {name} into {args.prefix}", file=sys.stderr)
        try:
            build(source, args.prefix, build_root)
        except RuntimeError as exc:
            print(f"[interfaces] {exc}", file=sys.stderr)
            return 1
        stamp.write_text(digest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
