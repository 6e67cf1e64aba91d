"""Typed configuration <-> ROS parameters, in one place.

Each node's settings are a frozen dataclass in the core (units in names and
docstrings, ``metadata={"range": (lo, hi)}`` on numeric fields). This module
declares one ROS parameter per field, with a descriptor, its range
(``FloatingPointRange`` / ``IntegerRange``, so out-of-range YAML values raise
at declare time and ``set_parameters`` returns ``successful=False``) and the
field's docstring line, then builds and validates the dataclass. Parameters are
read at start-up; changing one on a running node is refused with a message.
"""
from __future__ import annotations

import dataclasses
import re

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def _doc_lines(cls) -> dict[str, str]:
    """``Attributes:`` entries of the docstring (``name: text``, continued on deeper-indented lines)."""
    out: dict[str, str] = {}
    names, indent = [], 0
    for line in (cls.__doc__ or "").splitlines():
        m = re.match(r"^(\s+)(\w+(?:, \w+)*): (.+)$", line)
        if m:
            names, indent = m.group(2).split(", "), len(m.group(1))
            for name in names:
                out[name] = m.group(3).strip()
        elif names and line.strip() and len(line) - len(line.lstrip()) > indent:
            for name in names:
                out[name] += " " + line.strip()
        else:
            names = []
    return out


def describe(cls) -> list[str]:
    """One line per field of ``cls``: name, type, default, range and the docstring's meaning and unit."""
    docs = _doc_lines(cls)
    lines = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        kind = "bool" if isinstance(default, bool) else type(default).__name__
        if isinstance(default, tuple):
            kind, default = "double[]", list(default)
        lo_hi = f.metadata.get("range")
        bounds = f" in [{lo_hi[0]}, {lo_hi[1]}]" if lo_hi else ""
        lines.append(f"  {f.name} ({kind}, default {default!r}{bounds}): {docs.get(f.name, '')}")
    return lines


def declare_config(node, cls, prefix: str = "", overrides: dict | None = None):
    """Declare ``cls``'s fields as parameters of ``node`` and return the validated instance."""
    docs = _doc_lines(cls)
    values = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        if overrides and f.name in overrides:
            default = overrides[f.name]
        name = prefix + f.name
        # read at start-up only: read_only tells ROS tools so (and rclpy refuses a change before any callback)
        desc = ParameterDescriptor(name=name, description=docs.get(f.name, ""), read_only=True)
        lo_hi = f.metadata.get("range")
        if isinstance(default, bool):
            pass
        elif isinstance(default, int) and lo_hi:
            desc.integer_range = [IntegerRange(from_value=int(lo_hi[0]), to_value=int(lo_hi[1]), step=1)]
        elif isinstance(default, float) and lo_hi:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo_hi[0]), to_value=float(lo_hi[1]),
                                                            step=0.0)]
        if isinstance(default, tuple):
            default = [float(v) for v in default]
        value = node.declare_parameter(name, default, desc).value
        if isinstance(default, list):
            value = tuple(float(v) for v in value)
            if lo_hi and not all(lo_hi[0] <= v <= lo_hi[1] for v in value):
                raise ValueError(f"parameter {name}: every entry must be in [{lo_hi[0]}, {lo_hi[1]}], got {value}")
        values[f.name] = value
    return cls(**values)  # __post_init__ validates relations between fields

