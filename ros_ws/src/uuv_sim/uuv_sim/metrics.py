"""The docs/design.md §4 metrics of a plant trajectory, one function each.

Plant-level facts (clearance, collision, energy, final error), so they live
with the plant: the planner's validation, the Monte Carlo and ``score_bag``
all score through them.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .model import NUMPY_OPS, output_map, penetration
from .model3d import output_map_3d
from .scene3d import clearance_map_3d


def world_outputs(states: np.ndarray, heave_m=None) -> np.ndarray:
    """``y = (x, d, X)`` of states ``(..., 12)``, ``d`` below the mean surface: a wave's pivot heave
    ``z_p`` [m] (``(...)``, up positive; ``None``: flat water) lifts the UUV with the vessel."""
    y = output_map(states)
    if heave_m is not None:
        y[..., 1] -= np.asarray(heave_m, dtype=float)
    return y


def final_error_m(states: np.ndarray, target_y, heave_m=None) -> float:
    """``|y(t_f) - y_d|`` of the last state [m] (``heave_m``: the heave along ``states``, or ``None``)."""
    y = world_outputs(states[-1], None if heave_m is None else np.asarray(heave_m)[-1])
    return float(np.linalg.norm(y - np.asarray(target_y)))


def signed_clearance(y: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Signed distance into the nearest obstacle, ``max_k (a_k - |p - p_k|)`` (> 0 inside) [m].

    ``y (..., >=2)`` positions (x, d, ...); ``obstacles (..., K, 3)`` rows
    (x, d, radius), broadcast against ``y``'s leading axes. This is the
    paper's C of the collision constraint; ``-C`` is the clearance.
    """
    y = np.asarray(y)
    ob = np.asarray(obstacles)
    if ob.shape[-2] == 0:
        return np.full(y.shape[:-1], -math.inf)
    rows = [(ob[..., k, 0], ob[..., k, 1], ob[..., k, 2]) for k in range(ob.shape[-2])]
    return np.asarray(penetration(y[..., 0], y[..., 1], rows, NUMPY_OPS))


def clearance_m(states: np.ndarray, obstacles: np.ndarray, heave_m=None) -> np.ndarray:
    """Distance of the UUV to the nearest obstacle surface at every state ``(T,)`` [m] (< 0 inside)."""
    return -signed_clearance(world_outputs(states, heave_m), np.asarray(obstacles, dtype=float).reshape(-1, 3))


PLANAR_FORCES = slice(8, 12)
FORCES_3D = slice(12, 18)  # uuv_sim.model3d's state


def energy_n2s(times_s: np.ndarray, states: np.ndarray, forces: slice = PLANAR_FORCES) -> float:
    """``∫ |f|² dt`` of the actuator forces (left Riemann sum on the samples) [N² s]: the paper's text.
    ``forces``: where the state holds them (the 3D model's: :data:`FORCES_3D`)."""
    f2 = np.sum(states[:-1, forces] ** 2, axis=1)
    return float(np.sum(f2 * np.diff(times_s)))


def energy_ns(times_s: np.ndarray, states: np.ndarray, forces: slice = PLANAR_FORCES) -> float:
    """``∫ |f| dt`` of the actuator forces, Euclidean norm (left Riemann sum) [N s]: the authors'
    figure (``energyEvaluation.m``)."""
    f = np.linalg.norm(states[:-1, forces], axis=1)
    return float(np.sum(f * np.diff(times_s)))


@dataclass(frozen=True)
class RunMetrics:
    """One run scored against its true obstacle (docs/design.md §4), up to ``t_f``, and over the dwell after it.

    Attributes:
        final_error_m: ``|y(t_f) - y_d|``, ``y = (x, d, X)`` [m].
        min_clearance_m: smallest distance to the true obstacle up to ``t_f`` (< 0: inside) [m].
        collision: the UUV entered the true obstacle up to ``t_f``.
        energy_n2s: ``∫ |f|² dt`` up to ``t_f`` [N² s].
        energy_ns: ``∫ |f| dt`` up to ``t_f`` [N s].
        duration_s: from the first state to ``t_f`` [s].
        dwell_s: how long the run went on after ``t_f`` (0: no dwell) [s].
        final_error_end_m: ``|y - y_d|`` at the end of the dwell (= ``final_error_m`` without one) [m].
        dwell_drift_max_m: the UUV's largest distance, in ``(x, d)``, from where it was at ``t_f``,
            during the dwell (0 without one) [m].
    """

    final_error_m: float
    min_clearance_m: float
    collision: bool
    energy_n2s: float
    energy_ns: float
    duration_s: float
    dwell_s: float = 0.0
    final_error_end_m: float = math.nan
    dwell_drift_max_m: float = 0.0

    def as_dict(self) -> dict:
        return asdict(self)


def run_metrics(times_s: np.ndarray, states: np.ndarray, target_y, true_obstacles: np.ndarray,
                t_f_s: float | None = None, heave_m=None) -> RunMetrics:
    """Metrics of a trajectory up to ``t_f_s`` (default: all of it), and of the dwell after it;
    ``heave_m``: the pivot's heave at each time ``(T,)`` [m] in a wave (``None``: flat water), so that
    clearance and error are of the true position."""
    times_s = np.asarray(times_s, dtype=float)
    states = np.asarray(states, dtype=float)
    all_heave = None if heave_m is None else np.broadcast_to(np.asarray(heave_m, float), times_s.shape)
    all_times, all_states, heave = times_s, states, all_heave
    if t_f_s is not None:
        keep = times_s <= t_f_s + 1e-9
        times_s, states = times_s[keep], states[keep]
        heave = None if all_heave is None else all_heave[keep]
    if len(times_s) < 2:
        raise ValueError("a run needs at least two states to be scored")
    clearance = clearance_m(states, true_obstacles, heave)
    after = all_times >= times_s[-1] - 1e-9
    y_dwell = world_outputs(all_states[after], None if all_heave is None else all_heave[after])
    drift = np.linalg.norm(y_dwell[:, :2] - y_dwell[0, :2], axis=1)
    return RunMetrics(final_error_m(states, target_y, heave), float(clearance.min()), bool(clearance.min() < 0.0),
                      energy_n2s(times_s, states), energy_ns(times_s, states), float(times_s[-1] - times_s[0]),
                      float(all_times[after][-1] - times_s[-1]), final_error_m(all_states, target_y, all_heave),
                      float(drift.max()))


def run_metrics_3d(times_s: np.ndarray, states: np.ndarray, target_y, spheres: np.ndarray, piles: np.ndarray,
                   seabed, t_f_s: float | None = None) -> RunMetrics:
    """:func:`run_metrics` of a 3D trajectory (``states (T, 18)``, :mod:`uuv_sim.model3d`) against its true
    obstacles (spheres ``(K, 4)``, piles ``(P, 3)``, a :class:`~uuv_sim.scene3d.Seabed` or ``None``); the
    error is over ``y = (x, y, d, X, Y)``, the dwell's drift over ``(x, y, d)``."""
    times_s, states = np.asarray(times_s, dtype=float), np.asarray(states, dtype=float)
    all_times, all_states = times_s, states
    if t_f_s is not None:
        keep = times_s <= t_f_s + 1e-9
        times_s, states = times_s[keep], states[keep]
    if len(times_s) < 2:
        raise ValueError("a run needs at least two states to be scored")
    y = output_map_3d(states)
    clearance = clearance_map_3d(y[:, :3], spheres, piles, seabed)
    after = all_times >= times_s[-1] - 1e-9
    y_dwell = output_map_3d(all_states[after])
    target = np.asarray(target_y, dtype=float)
    return RunMetrics(float(np.linalg.norm(y[-1] - target)), float(clearance.min()), bool(clearance.min() < 0.0),
                      energy_n2s(times_s, states, FORCES_3D), energy_ns(times_s, states, FORCES_3D),
                      float(times_s[-1] - times_s[0]), float(all_times[after][-1] - times_s[-1]),
                      float(np.linalg.norm(y_dwell[-1] - target)),
                      float(np.linalg.norm(y_dwell[:, :3] - y_dwell[0, :3], axis=1).max()))

