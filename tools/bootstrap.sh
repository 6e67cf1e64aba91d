#!/usr/bin/env bash
# Create .venv in the repository root if absent and install the pinned
# dependencies and the five ament_python packages (editable) into it, then
# build the interface packages (uuv_interfaces; tf2_msgs, which has no wheel)
# into it with CMake (tools/ros_wheels.py: rebuilt only when their sources change).
# Idempotent: a stamp of requirements.txt and the package manifests skips the
# install when nothing changed. Sourced by ./run-mission and ./run-tests.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PYTHON_BIN="${PYTHON:-python3}"
PACKAGES=(uuv_msgs_py uuv_sim uuv_feedback uuv_planner uuv_bringup)

stamp="$(cd "$ROOT" && cat requirements.txt ros_ws/src/*/setup.py ros_ws/src/*/setup.cfg ros_ws/src/*/package.xml | sha256sum | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ]; then
  echo "[bootstrap] creating $VENV" >&2
  "$PYTHON_BIN" -m venv "$VENV"
fi
if [ "$(cat "$VENV/.bootstrap-stamp" 2>/dev/null || true)" != "$stamp" ]; then
  echo "[bootstrap] installing pinned dependencies (requirements.txt)" >&2
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$ROOT/requirements.txt" 2> >(grep -v "is ignored: it is neither a file nor a directory" >&2)
  editable=()
  for p in "${PACKAGES[@]}"; do editable+=(-e "$ROOT/ros_ws/src/$p"); done
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation "${editable[@]}"
  echo "$stamp" > "$VENV/.bootstrap-stamp"
fi
"$VENV/bin/python" "$ROOT/tools/ros_wheels.py" --prefix "$VENV"
# Keep DDS traffic on this machine (docs/design.md §7).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
export PATH="$VENV/bin:$PATH"
