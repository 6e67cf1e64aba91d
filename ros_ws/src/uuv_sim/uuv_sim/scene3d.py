"""Scenes in three dimensions (docs/model3d.md, "Scenes"): obstacles of three kinds, their uncertainty,
a generator, and the authors' planar locations lifted out of their plane.

Obstacles, in ``(x, y, d)`` [m] (``d`` depth, down):

* **spheres** ``(x, y, d, radius)``: litter, rocks, a moored buoy's body;
* **piles** ``(x, y, radius)``: vertical cylinders from the seabed to the surface (a pier's legs);
* a **seabed** plane ``d = depth_m + slope_x x + slope_y y``, sloping.

:func:`penetration_3d` is the paper's collision function ``C`` over all of them (``> 0`` inside,
``-C`` the clearance), written once for floats, numpy rows and CasADi symbols like the planar
:func:`uuv_sim.model.penetration`, which it equals for spheres on the plane ``y = 0``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .model import NUMPY_OPS, SCALAR_OPS, Ops
from .scenario import Scenario, ScenarioRanges


@dataclass(frozen=True)
class Seabed:
    """The sea floor as a plane, ``d = depth_m + slope_x x + slope_y y`` [m, -]."""

    depth_m: float = 20.0
    slope_x: float = 0.0
    slope_y: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.depth_m, self.slope_x, self.slope_y)) or self.depth_m <= 0.0:
            raise ValueError(f"a seabed is a finite depth > 0 and slopes, got {self}")

    def depth_at(self, x, y):
        return self.depth_m + self.slope_x * x + self.slope_y * y


class SeabedRow(NamedTuple):
    """A seabed plane of any entries (floats, numpy rows, CasADi symbols): a sample's floor in the
    planner's problem, read by :func:`penetration_3d` as a :class:`Seabed`."""

    depth_m: Any
    slope_x: Any
    slope_y: Any

    def depth_at(self, x, y):
        return self.depth_m + self.slope_x * x + self.slope_y * y


@dataclass(frozen=True)
class Scene3d:
    """A 3D mission's scene: start, target, horizon and the estimated obstacles.

    Attributes:
        start_y, target_y: ``(x, y, d, X, Y)``: the UUV's position and depth, the vessel's position [m].
        t_f_s: the arrival time [s].
        spheres: rows ``(x, y, d, radius)`` [m]; piles: rows ``(x, y, radius)`` [m].
        seabed: the floor (a :class:`Seabed`), or ``None`` for deep water.
        seed: the generator's seed or the lifted location's index, ``None`` for a hand-made scene.
    """

    start_y: tuple[float, ...]
    target_y: tuple[float, ...]
    t_f_s: float
    spheres: tuple[tuple[float, float, float, float], ...] = ()
    piles: tuple[tuple[float, float, float], ...] = ()
    seabed: Seabed | None = field(default_factory=Seabed)
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("start_y", "target_y"):
            value = getattr(self, name)
            if len(value) != 5 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"Scene3d.{name} must be 5 finite numbers (x, y, d, X, Y), got {value}")
            if value[2] <= 0.0:
                raise ValueError(f"Scene3d.{name}: depth must be > 0 (below the surface), got {value[2]}")
        if not (math.isfinite(self.t_f_s) and self.t_f_s > 0.0):
            raise ValueError(f"Scene3d.t_f_s must be positive, got {self.t_f_s}")
        for rows, width, kind in ((self.spheres, 4, "sphere (x, y, d, radius)"), (self.piles, 3, "pile (x, y, radius)")):
            for row in rows:
                if len(row) != width or not all(math.isfinite(v) for v in row) or row[-1] <= 0.0:
                    raise ValueError(f"a {kind} with radius > 0, got {row}")
        for name in ("start_y", "target_y"):
            if clearance_3d(getattr(self, name)[:3], self) <= 0.0:
                raise ValueError(f"Scene3d.{name} {getattr(self, name)[:3]} is inside an obstacle or the seabed")

    @property
    def sphere_array(self) -> np.ndarray:
        return np.asarray(self.spheres, dtype=float).reshape(-1, 4)

    @property
    def pile_array(self) -> np.ndarray:
        return np.asarray(self.piles, dtype=float).reshape(-1, 3)


def penetration_3d(x, y, d, spheres, piles, seabed: Seabed | SeabedRow | None, ops: Ops):
    """How deep ``(x, y, d)`` is in the nearest obstacle [m]: ``max`` over the spheres'
    ``a - |p - c|``, the piles' ``a - |(x, y) - (x_k, y_k)|`` and the seabed's ``d - d_seabed(x, y)``;
    ``-inf`` with none. Rows of components broadcast against the point's."""
    terms = [a_k - ops.hypot(ops.hypot(x - x_k, y - y_k), d - d_k) for x_k, y_k, d_k, a_k in spheres]
    terms += [a_k - ops.hypot(x - x_k, y - y_k) for x_k, y_k, a_k in piles]
    if seabed is not None:
        terms.append(d - seabed.depth_at(x, y))
    depth = -math.inf
    for k, term in enumerate(terms):
        depth = term if k == 0 else ops.maximum(depth, term)
    return depth


def clearance_3d(point, scene: Scene3d) -> float:
    """Distance from ``point (x, y, d)`` to the nearest surface of ``scene``'s obstacles [m] (< 0 inside)."""
    x, y, d = (float(v) for v in point)
    return -penetration_3d(x, y, d, scene.spheres, scene.piles, scene.seabed, SCALAR_OPS)


def clearance_map_3d(points: np.ndarray, spheres: np.ndarray, piles: np.ndarray, seabed: Seabed | None) -> np.ndarray:
    """Clearance of points ``(..., 3)`` to obstacles given as arrays (true ones, per plant) [m]."""
    points = np.asarray(points, dtype=float)
    return -penetration_3d(points[..., 0], points[..., 1], points[..., 2], np.asarray(spheres).reshape(-1, 4),
                           np.asarray(piles).reshape(-1, 3), seabed, NUMPY_OPS)


def horizon_3d_s(start_y, target_y, ranges: ScenarioRanges = ScenarioRanges()) -> float:
    """The planar horizon rule (docs/design.md §2) on horizontal distances: the slowest of depth, the UUV's
    and the vessel's travel at their nominal speeds, rounded up to even seconds."""
    (x0, y0, d0, X0, Y0), (xd, yd, dd, Xd, Yd) = start_y, target_y
    t = max(math.ceil(abs(dd - d0) / ranges.depth_speed_m_s),
            math.ceil(math.hypot(xd - x0, yd - y0) / ranges.horizontal_speed_m_s),
            math.ceil(math.hypot(Xd - X0, Yd - Y0) / ranges.horizontal_speed_m_s))
    return float(t + (t % 2))


#: the authors' locations are lifted by rotating each target about the vertical through the start by an
#: angle uniform within this [rad] (30°), drawn from a seeded stream per location
LIFT_MAX_ANGLE_RAD = math.radians(30.0)
LIFT_SEED = 20261223


def lift(scenario: Scenario, index: int, seabed: Seabed | None = Seabed()) -> Scene3d:
    """The planar ``scenario`` (location ``index``) as a 3D scene, by the documented rule: the target and
    its vessel position turn about the vertical through the start by ``psi ~ U(-30°, 30°)`` (the stream
    ``default_rng((LIFT_SEED, index))``); depths stay, the obstacles become spheres of their radius on
    the old plane ``y = 0``. The straight line to the target then passes the obstacle off centre or
    beside it, so it can be passed on either side or from above; ``psi = 0`` is the planar problem."""
    psi = float(np.random.default_rng((LIFT_SEED, int(index))).uniform(-LIFT_MAX_ANGLE_RAD, LIFT_MAX_ANGLE_RAD))
    (x0, d0, X0), (xd, dd, Xd) = scenario.start_y, scenario.target_y
    c, s = math.cos(psi), math.sin(psi)
    start = (x0, 0.0, d0, X0, 0.0)
    target = (x0 + (xd - x0) * c, (xd - x0) * s, dd, x0 + (Xd - x0) * c, (Xd - x0) * s)
    spheres = tuple((float(xo), 0.0, float(do), float(a)) for xo, do, a in scenario.obstacles)
    return Scene3d(tuple(float(v) for v in start), tuple(float(v) for v in target),
                   max(scenario.t_f_s, horizon_3d_s(start, target)), spheres, (), seabed, int(index))


def generate_3d(seed: int, ranges: ScenarioRanges = ScenarioRanges(), seabed: Seabed | None = Seabed(8.0, 0.05, -0.03)
                ) -> Scene3d:
    """The 3D scene of ``seed``: start and target in the planar generator's box, a target off the
    start's vertical plane, one sphere beside the straight line between them (its centre 0.3–0.9 radii
    from the line, so the line cuts it off centre), and a sloping seabed; resampled until start and
    target keep the planar generator's clearance."""
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    rng = np.random.default_rng((int(seed), 3))
    while True:
        x0, y0, xd, yd = rng.uniform(*ranges.x_m, size=4)
        d0, dd = rng.uniform(*ranges.depth_m, size=2)
        start, target = np.array([x0, y0, d0]), np.array([xd, yd, dd])
        if np.linalg.norm(target - start) < 2.0 or abs(yd - y0) < 1.0:
            continue
        radius = rng.uniform(*ranges.obstacle_radius_m)
        along = start + rng.uniform(0.4, 0.6) * (target - start)
        line = (target - start) / np.linalg.norm(target - start)
        side = np.cross(line, rng.normal(size=3))
        side /= np.linalg.norm(side)
        centre = along + rng.uniform(0.3, 0.9) * radius * side
        if centre[2] - radius < 0.3:  # keep the sphere under water
            continue
        spheres = ((*(float(v) for v in centre), float(radius)),)
        s_y, t_y = (x0, y0, d0, x0, y0), (xd, yd, dd, xd, yd)
        try:
            scene = Scene3d(tuple(map(float, s_y)), tuple(map(float, t_y)), horizon_3d_s(s_y, t_y), spheres, (),
                            seabed, int(seed))
        except ValueError:
            continue
        if min(clearance_3d(start, scene), clearance_3d(target, scene)) > ranges.min_obstacle_clearance_m:
            return scene


@dataclass(frozen=True)
class ObstacleUncertainty3d:
    """How wrong a 3D obstacle estimate may be: each centre uniform within ± ``position_halfwidth_m`` per
    axis (a pile's two, a sphere's three), each radius within ± ``size_rel`` of the estimate, the seabed's
    depth within ± ``seabed_halfwidth_m`` [m, -, m]. The planar defaults (docs/design.md §2)."""

    position_halfwidth_m: float = 0.30
    size_rel: float = 0.10
    seabed_halfwidth_m: float = 0.30

    def __post_init__(self) -> None:
        if not (math.isfinite(self.position_halfwidth_m) and self.position_halfwidth_m >= 0.0
                and math.isfinite(self.seabed_halfwidth_m) and self.seabed_halfwidth_m >= 0.0):
            raise ValueError("the half-widths must be finite and >= 0")
        if not 0.0 <= self.size_rel < 1.0:
            raise ValueError("size_rel must be in [0, 1)")


def sample_obstacles_3d(rng: np.random.Generator, scene: Scene3d, uncertainty: ObstacleUncertainty3d, n: int
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` draws of the true obstacles: spheres ``(n, K, 4)``, piles ``(n, P, 3)`` and the seabed's depth
    at the origin ``(n,)`` [m]."""
    h, rel = uncertainty.position_halfwidth_m, uncertainty.size_rel
    spheres = np.repeat(scene.sphere_array[None], n, axis=0)
    spheres[..., :3] += rng.uniform(-h, h, spheres[..., :3].shape)
    spheres[..., 3] *= 1.0 + rng.uniform(-rel, rel, spheres[..., 3].shape)
    piles = np.repeat(scene.pile_array[None], n, axis=0)
    piles[..., :2] += rng.uniform(-h, h, piles[..., :2].shape)
    piles[..., 2] *= 1.0 + rng.uniform(-rel, rel, piles[..., 2].shape)
    depth = np.full(n, np.nan if scene.seabed is None else scene.seabed.depth_m)
    if scene.seabed is not None:
        depth += rng.uniform(-uncertainty.seabed_halfwidth_m, uncertainty.seabed_halfwidth_m, n)
    return spheres, piles, depth
