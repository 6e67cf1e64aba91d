"""Seeded mission scenarios (docs/design.md §2, from the paper authors' code).

The same seed gives the same scenario on every machine: one
``numpy.random.default_rng(seed)`` (PCG64) drawn in a fixed order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import SCALAR_OPS, ModelParams, penetration, rest_state


@dataclass(frozen=True)
class ScenarioRanges:
    """Sampling ranges of the generator (docs/design.md §2) [m, m/s]."""

    x_m: tuple[float, float] = (-3.0, 3.0)
    depth_m: tuple[float, float] = (1.0, 6.0)
    obstacle_depth_m: tuple[float, float] = (2.0, 6.0)
    obstacle_radius_m: tuple[float, float] = (0.5, 2.0)
    min_start_target_distance_m: float = 1.0
    min_obstacle_clearance_m: float = 0.8
    depth_speed_m_s: float = 0.3
    horizontal_speed_m_s: float = 0.5


@dataclass(frozen=True)
class Scenario:
    """A mission: start, target, horizon and estimated obstacles.

    Attributes:
        start_y: ``(x0, d0, X0)`` UUV horizontal position, depth, USV position [m].
        target_y: ``(xd, dd, Xd)`` [m].
        t_f_s: mission horizon [s].
        obstacles: estimated obstacles, rows ``(x_O, d_O, a_O)`` [m] (centre, radius).
        seed: the generator seed, or ``None`` for a hand-made scenario.
    """

    start_y: tuple[float, float, float]
    target_y: tuple[float, float, float]
    t_f_s: float
    obstacles: tuple[tuple[float, float, float], ...]
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("start_y", "target_y"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"Scenario.{name} must be 3 finite numbers (x, d, X), got {value}")
            if value[1] <= 0.0:
                raise ValueError(f"Scenario.{name}: depth must be > 0 (below the surface), got {value[1]}")
        if not (math.isfinite(self.t_f_s) and self.t_f_s > 0.0):
            raise ValueError(f"Scenario.t_f_s must be positive, got {self.t_f_s}")
        for ob in self.obstacles:
            if len(ob) != 3 or not all(math.isfinite(v) for v in ob) or ob[2] <= 0.0:
                raise ValueError(f"an obstacle is (x, d, radius > 0), got {ob}")

    @property
    def obstacle_array(self) -> np.ndarray:
        """Obstacles as a ``(K, 3)`` array."""
        return np.asarray(self.obstacles, dtype=float).reshape(-1, 3)

    def initial_state(self, params: ModelParams = ModelParams()) -> np.ndarray:
        """The start at rest, tether taut, forces at gravity trim ``(12,)``."""
        return rest_state(self.start_y, params)

    def steps(self, dt_s: float) -> int:
        """Number of ``dt_s`` steps in the horizon."""
        return int(round(self.t_f_s / dt_s))


def horizon_s(start_y, target_y, ranges: ScenarioRanges = ScenarioRanges()) -> float:
    """``t_f`` of docs/design.md §2: the slowest axis at its nominal speed, rounded up to even seconds."""
    (x0, d0, X0), (xd, dd, Xd) = start_y, target_y
    t = max(
        math.ceil(abs(dd - d0) / ranges.depth_speed_m_s),
        math.ceil(abs(xd - x0) / ranges.horizontal_speed_m_s),
        math.ceil(abs(Xd - X0) / ranges.horizontal_speed_m_s),
    )
    return float(t + (t % 2))


def clearance_m(point, obstacle) -> float:
    """Distance from ``point (x, d)`` to the obstacle's surface [m] (negative inside)."""
    return -penetration(point[0], point[1], [obstacle], SCALAR_OPS)


def generate(seed: int, n_obstacles: int = 1, ranges: ScenarioRanges = ScenarioRanges()) -> Scenario:
    """The scenario of ``seed`` (docs/design.md §2): resampled until its constraints hold."""
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    if n_obstacles < 0:
        raise ValueError("n_obstacles must be >= 0")
    rng = np.random.default_rng(int(seed))
    while True:
        x0, xd, X0 = rng.uniform(*ranges.x_m, size=3)
        d0, dd = rng.uniform(*ranges.depth_m, size=2)
        if math.hypot(x0 - xd, d0 - dd) > ranges.min_start_target_distance_m:
            break
    start, target = (x0, d0, X0), (xd, dd, xd)
    obstacles = []
    while len(obstacles) < n_obstacles:
        ob = (
            rng.uniform(*ranges.x_m),
            rng.uniform(*ranges.obstacle_depth_m),
            rng.uniform(*ranges.obstacle_radius_m),
        )
        if min(clearance_m(start[:2], ob), clearance_m(target[:2], ob)) > ranges.min_obstacle_clearance_m:
            obstacles.append(ob)
    as_floats = lambda v: tuple(float(a) for a in v)  # noqa: E731
    return Scenario(
        start_y=as_floats(start),
        target_y=as_floats(target),
        t_f_s=horizon_s(start, target, ranges),
        obstacles=tuple(as_floats(ob) for ob in obstacles),
        seed=int(seed),
    )


def load_scenarios(path) -> tuple[Scenario, ...]:
    """The scenarios of a JSON file ``{"scenarios": [{start_y, target_y, t_f_s, obstacles[, index]}, ...]}``
    (``data/authors_scenarios/path_100_obs.json``: the authors' 100), in file order; a
    ``ValueError`` names the file and the entry that is wrong."""
    import json
    from pathlib import Path

    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"scenario file {path}: {exc}") from None
    entries = data.get("scenarios") if isinstance(data, dict) else None
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"scenario file {path}: needs a non-empty list 'scenarios'")
    out = []
    for k, entry in enumerate(entries):
        try:
            out.append(Scenario(tuple(float(v) for v in entry["start_y"]), tuple(float(v) for v in entry["target_y"]),
                                float(entry["t_f_s"]), tuple(tuple(float(v) for v in ob) for ob in entry["obstacles"]),
                                None))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"scenario file {path}, entry {k}: {exc}") from None
    return tuple(out)
