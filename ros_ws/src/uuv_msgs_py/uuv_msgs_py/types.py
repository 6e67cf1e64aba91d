"""Value objects that cross the wire (ROS-free): the plan the feedback tracks.

``Plan`` is what ``/uuv/plan`` carries: a nominal trajectory and a
feedforward input on a uniform grid, from an absolute start time. It follows
ros2_control's JointTrajectoryController conventions (docs/design.md §7): strictly
increasing times, effort = feedforward.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .layout import N_INPUT, N_INPUT_3D, N_STATE, N_STATE_3D

#: the (inputs, states) of a plan of each model kind: the planar model's and the 3D model's
PLAN_SHAPES = {"planar": (N_INPUT, N_STATE), "3d": (N_INPUT_3D, N_STATE_3D)}


@dataclass(frozen=True)
class Plan:
    """A timed plan.

    Attributes:
        t0_s: absolute (simulated) time of the first point [s].
        dt_s: grid step [s].
        u: feedforward input held over each step, ``(S, 4)`` [N] (the 3D model's: ``(S, 6)``).
        nominal: nominal states at the grid points, ``(S + 1, 12)`` (3D: ``(S + 1, 18)``).
    """

    t0_s: float
    dt_s: float
    u: np.ndarray
    nominal: np.ndarray

    def __post_init__(self) -> None:
        u = np.asarray(self.u, dtype=float)
        nominal = np.asarray(self.nominal, dtype=float)
        if not (math.isfinite(self.t0_s) and math.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ValueError(f"plan times must be finite with dt_s > 0 (t0 {self.t0_s}, dt {self.dt_s})")
        if u.ndim != 2 or u.shape[1] not in (N_INPUT, N_INPUT_3D) or u.shape[0] < 1:
            raise ValueError(f"plan u must have shape (S >= 1, 4), or (S >= 1, 6) in 3D, got {u.shape}")
        n_state = N_STATE if u.shape[1] == N_INPUT else N_STATE_3D
        if nominal.shape != (u.shape[0] + 1, n_state):
            raise ValueError(f"plan nominal must have shape {(u.shape[0] + 1, n_state)}, got {nominal.shape}")
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(nominal))):
            raise ValueError("plan contains NaN or inf")
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "nominal", nominal)

    @property
    def model_kind(self) -> str:
        """``planar`` or ``3d``: the model whose inputs and states it holds (:data:`PLAN_SHAPES`)."""
        return "planar" if self.u.shape[1] == N_INPUT else "3d"

    @property
    def steps(self) -> int:
        return int(self.u.shape[0])

    @property
    def t_end_s(self) -> float:
        return self.t0_s + self.steps * self.dt_s

    @property
    def times_s(self) -> np.ndarray:
        """Absolute times of the ``S + 1`` nominal points [s]."""
        return self.t0_s + self.dt_s * np.arange(self.steps + 1)

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(u_ff, x_nom)`` at absolute time ``t_s``.

        ``u`` is piecewise constant (zero-order hold, as planned); ``x_nom`` is
        interpolated linearly. Outside the plan both are held at the ends.
        """
        tau = (t_s - self.t0_s) / self.dt_s
        if tau <= 0.0:
            return self.u[0].copy(), self.nominal[0].copy()
        if tau >= self.steps:
            return self.u[-1].copy(), self.nominal[-1].copy()
        k = int(tau)
        w = tau - k
        return self.u[k].copy(), (1.0 - w) * self.nominal[k] + w * self.nominal[k + 1]

    def shifted_inputs(self, t_s: float, steps: int) -> np.ndarray:
        """The feedforward on a new grid of ``steps`` steps from ``t_s`` (for warm starts), ``(steps, 4)``."""
        times = t_s + self.dt_s * (np.arange(steps) + 0.5)
        idx = np.clip(((times - self.t0_s) / self.dt_s).astype(int), 0, self.steps - 1)
        return self.u[idx]


@dataclass(frozen=True)
class ObstacleEstimate:
    """Estimated obstacles ``(K, 3)`` (x, d, radius) [m] and their uncertainty.

    ``next_update_s`` is the sim time of the next estimate (inf: none is
    scheduled): this one is the estimate in force over [stamp, next_update_s),
    which lets a reader pick the estimate for a given instant by stamps, not
    by the order in which messages of different topics happen to arrive.
    """

    obstacles: np.ndarray
    position_halfwidth_m: float
    size_rel: float
    next_update_s: float = math.inf


@dataclass(frozen=True)
class TickAnswer:
    """The planner's answer to one replan tick: the lockstep handshake (ROS-free).

    Attributes:
        tick_s: the tick answered [s, sim time]; negative for the offline plan, which answers a tick
            as far before the clock starts as a replan's compute delay.
        next_tick_s: the next tick the planner will answer, or ``None`` (no more) [s].
        plan_t0_s: the start of the plan published for this tick, or ``None`` (none) [s].
    """

    tick_s: float
    next_tick_s: float | None = None
    plan_t0_s: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.tick_s, (int, float)) and math.isfinite(self.tick_s)):
            raise ValueError(f"TickAnswer.tick_s must be a finite time, got {self.tick_s!r}")
        for name in ("next_tick_s", "plan_t0_s"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f"TickAnswer.{name} must be a finite time >= 0 or None, got {value!r}")


class StampGuard:
    """The stream's time, kept by consecutive states: one forged or corrupt stamp cannot move it.

    A state whose stamp is within ``max_jump_s`` of the last accepted one is
    accepted. One that jumps further (forward or back) is held as a
    candidate and refused; it is accepted once the next state agrees with it
    (within ``max_jump_s``), so a genuine jump (a restarted simulator) costs
    one state, while a lone 1e6 s stamp changes nothing.

    A stamp outside the ``window`` (``[earliest, latest]`` s: the node's mission sets it with
    :meth:`limit_to`, docs/reliability.md "Stamps") is refused and held as no candidate, so a
    stream forged far from the mission's time cannot capture the guard however consistent it is.
    A consistent forged stream inside the window can: nothing authenticates a message here.
    """

    def __init__(self, max_jump_s: float = 1.0):
        self.max_jump_s = float(max_jump_s)
        self.t_s: float | None = None
        self._candidate: float | None = None
        self.window: tuple[float, float] = (-math.inf, math.inf)

    def limit_to(self, earliest_s: float, latest_s: float) -> None:
        """Refuse every stamp outside ``[earliest_s, latest_s]`` from now on."""
        if not earliest_s <= latest_s:
            raise ValueError(f"an empty stamp window [{earliest_s}, {latest_s}]")
        self.window = (float(earliest_s), float(latest_s))

    def forget(self) -> None:
        """Start afresh (the window stays): for a listener that was away from the stream."""
        self.t_s = self._candidate = None

    def accept(self, t_s: float) -> bool:
        """Whether the state stamped ``t_s`` [s] belongs to the stream (and, if so, advance to it)."""
        if not math.isfinite(t_s) or not self.window[0] <= t_s <= self.window[1]:
            return False
        if self.t_s is None or abs(t_s - self.t_s) <= self.max_jump_s:
            self.t_s, self._candidate = t_s, None
            return True
        if self._candidate is not None and abs(t_s - self._candidate) <= self.max_jump_s:
            self.t_s, self._candidate = t_s, None
            return True
        self._candidate = t_s
        return False
