"""Time integration of the UUV–USV model.

* :func:`em_step` — one Euler–Maruyama step of the taut model, backend-generic:
  the batched numpy rollouts here, MPPI and the planner's CasADi problem all
  take this same step.
* :func:`rollout` — many sampled models at once (vectorised numpy, no Python
  loop over samples), with a policy called once per step on the whole batch.
* :func:`rk4_step` — fixed-step RK4 of any right-hand side.

The simulator's hybrid plant (slack and taut tether, RK4 substeps) is
:mod:`uuv_sim.plant`; it takes :func:`rk4_step` and :func:`add_process_noise`
from here.

Numpy batches are held "state-major", ``(12, n)``, so each state component is
a contiguous ``(n,)`` row; public results are ``(n, steps + 1, 12)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from uuv_msgs_py.layout import N_INPUT_3D, N_STATE_3D

from .model import (
    N_INPUT, N_STATE, NUMPY_OPS, PLANAR_TETHER, TETHER_3D, ModelParams, Ops, TetherIndex, check_state, hull_stop, output,
    output_velocity, taut_rhs, wave_heave,
)
from .model3d import taut_rhs_3d
from .uncertainty import ModelBatch

Policy = Callable[[int, np.ndarray], np.ndarray]
"""``policy(k, x) -> u``: step index and state-major batch ``(12, n)`` to inputs ``(4, n)`` [N]."""


def add_process_noise(s: list, dW: Sequence, slack, ops: Ops, at: TetherIndex = PLANAR_TETHER) -> list:
    """Add ``D dW`` (one component per joint rate: theta_dot, r_dot, l_dot, X_dot, and in 3D phi_dot,
    Y_dot) to a state.

    While taut the winch moves with the UUV, so ``l_dot`` takes ``r_dot``'s
    increment and ``l = r`` is preserved exactly; slack, it has its own.
    """
    winch = ops.where(slack, dW[2], dW[1])
    out = list(s)
    for joint, increment in enumerate(dW):
        out[at.rates + joint] = s[at.rates + joint] + (winch if joint == 2 else increment)
    return out


def em_step(s: Sequence, u: Sequence, p, dt_s: float, dW: Sequence | None, ops: Ops,
            min_radius_m: float = ModelParams.min_radius_m, t=0.0) -> list:
    """One Euler–Maruyama step of the taut model, ``x + dt b(x, u, t) + D dW``, stopped at the hull
    (``t`` [s]: the step's start, read only by a wave)."""
    dx = taut_rhs(s, u, p, ops, t)
    nxt = [s[i] + dt_s * dx[i] for i in range(N_STATE)]
    if dW is not None:
        nxt = add_process_noise(nxt, dW, False, ops)
    nxt, _ = hull_stop(nxt, min_radius_m, ops)
    nxt[2], nxt[6] = nxt[1], nxt[5]  # taut: the winch moves with the UUV
    return nxt


def em_step_3d(s: Sequence, u: Sequence, p, dt_s: float, dW: Sequence | None, ops: Ops,
               min_radius_m: float = ModelParams.min_radius_m) -> list:
    """:func:`em_step` of the 3D model (:mod:`uuv_sim.model3d`): ``dW`` has one component per joint rate
    ``(theta, r, l, X, phi, Y)``, the winch's taking the UUV's while taut, as in the planar step."""
    dx = taut_rhs_3d(s, u, p, ops)
    nxt = [s[i] + dt_s * dx[i] for i in range(len(s))]
    if dW is not None:
        nxt = add_process_noise(nxt, dW, False, ops, TETHER_3D)
    nxt, _ = hull_stop(nxt, min_radius_m, ops, TETHER_3D)
    nxt[2], nxt[8] = nxt[1], nxt[7]  # taut: the winch moves with the UUV
    return nxt


def rk4_step(rhs: Callable[..., list], s: Sequence, h: float, t=None) -> list:
    """Classical RK4 for ``s_dot = rhs(s)`` over one step ``h`` (component lists);
    with a start time ``t`` [s], for ``s_dot = rhs(s, t)``."""
    f = (lambda z, _t: rhs(z)) if t is None else rhs
    t = 0.0 if t is None else t
    k1 = f(s, t)
    k2 = f([a + 0.5 * h * b for a, b in zip(s, k1)], t + 0.5 * h)
    k3 = f([a + 0.5 * h * b for a, b in zip(s, k2)], t + 0.5 * h)
    k4 = f([a + h * b for a, b in zip(s, k3)], t + h)
    return [a + (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]


@dataclass(frozen=True)
class Rollout:
    """Result of a batched rollout, held state-major.

    Attributes:
        dt_s: step [s].
        xs: ``(steps + 1, 12, n)`` states; ``xs[0]`` is the initial state.
        us: ``(steps, 4, n)`` applied inputs [N] (held over each step).
        heave_m, heave_rate_m_s: ``(steps + 1, n)``, each model's pivot heave and
            its rate at each state (a wave), or ``None`` (flat water).
    """

    dt_s: float
    xs: np.ndarray
    us: np.ndarray
    heave_m: np.ndarray | None = None
    heave_rate_m_s: np.ndarray | None = None

    @property
    def states(self) -> np.ndarray:
        """``(n, steps + 1, 12)`` view."""
        return self.xs.transpose(2, 0, 1)

    @property
    def inputs(self) -> np.ndarray:
        """``(n, steps, 4)`` view [N]."""
        return self.us.transpose(2, 0, 1)

    @property
    def times_s(self) -> np.ndarray:
        return self.dt_s * np.arange(self.xs.shape[0])

    @property
    def outputs(self) -> np.ndarray:
        """``y = (x, d, X)`` along each trajectory, ``(n, steps + 1, 3)`` [m] (``d`` below the mean surface)."""
        heave = 0.0 if self.heave_m is None else self.heave_m.T
        return np.stack(output(list(self.xs.transpose(1, 2, 0)), NUMPY_OPS, heave), axis=-1)

    @property
    def final_output_velocity(self) -> np.ndarray:
        """``dy/dt`` at the last state, ``(n, 3)`` [m/s]."""
        rate = 0.0 if self.heave_rate_m_s is None else self.heave_rate_m_s[-1]
        return np.stack(output_velocity(list(self.xs[-1]), NUMPY_OPS, rate), axis=-1)


def open_loop(u: np.ndarray) -> Policy:
    """A policy that plays a fixed sequence ``(steps, 4)`` or ``(steps, 4, n)``."""
    u = np.asarray(u, dtype=float)

    def policy(k: int, x: np.ndarray) -> np.ndarray:
        uk = u[k]
        return np.broadcast_to(uk.reshape(N_INPUT, -1), (N_INPUT, x.shape[1]))

    return policy


def rollout(
    x0: np.ndarray,
    policy: Policy,
    models: ModelBatch,
    dt_s: float,
    steps: int,
    increments: np.ndarray | None = None,
    t0_s: float = 0.0,
) -> Rollout:
    """Euler–Maruyama rollout of ``models.n`` sampled taut models at once.

    Args:
        x0: initial state ``(12,)`` (shared) or ``(n, 12)``.
        policy: called once per step with the whole batch.
        increments: process noise ``D dW`` of shape ``(steps, 4, n)``
            (:meth:`NoiseConfig.process_increments`), or ``None`` for none.
        t0_s: mission time of ``x0`` (the models' waves are in mission time) [s].
    """
    n = models.n
    x0 = check_state(x0, "x0")
    if x0.ndim == 2 and x0.shape[0] != n:
        raise ValueError(f"x0 has {x0.shape[0]} rows for {n} models")
    if increments is not None and increments.shape != (steps, 4, n):
        raise ValueError(f"increments must have shape {(steps, 4, n)}, got {increments.shape}")
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ValueError("dt_s must be positive")
    p = models.view()
    xs = np.empty((steps + 1, N_STATE, n))
    us = np.empty((steps, N_INPUT, n))
    xs[0] = np.broadcast_to(x0.reshape(-1, N_STATE).T, (N_STATE, n))
    for k in range(steps):
        u = policy(k, xs[k])
        us[k] = u
        dW = None if increments is None else increments[k]
        xs[k + 1] = em_step(list(xs[k]), list(us[k]), p, dt_s, dW, NUMPY_OPS, models.nominal.min_radius_m,
                            t0_s + k * dt_s)
    if models.environment is None:
        return Rollout(dt_s, xs, us)
    heave, rate, _ = wave_heave(p, t0_s + dt_s * np.arange(steps + 1)[:, None], NUMPY_OPS)
    return Rollout(dt_s, xs, us, np.broadcast_to(heave, (steps + 1, n)), np.broadcast_to(rate, (steps + 1, n)))


def rollout_3d(x0: np.ndarray, policy: Policy, p, n: int, dt_s: float, steps: int,
               increments: np.ndarray | None = None, min_radius_m: float = ModelParams.min_radius_m) -> Rollout:
    """:func:`rollout` of ``n`` sampled 3D models at once (:func:`em_step_3d`), state-major.

    Args:
        x0: initial state ``(18,)`` (shared) or ``(n, 18)``.
        policy: ``policy(k, x (18, n)) -> u (6, n)``.
        p: a :class:`~uuv_sim.model3d.ParamView3d` whose entries are floats or ``(n,)`` rows
            (:func:`~uuv_sim.model3d.param_view_3d` with a ``ModelBatch``'s ``m``, ``m_bar``, ``c``).
        increments: process noise ``(steps, 6, n)`` on the joint rates, or ``None``.
    Returns ``xs (steps + 1, 18, n)`` and ``us (steps, 6, n)``.
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.shape not in ((N_STATE_3D,), (n, N_STATE_3D)) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be finite, (18,) or ({n}, 18), got {x0.shape}")
    if increments is not None and increments.shape != (steps, N_INPUT_3D, n):
        raise ValueError(f"increments must have shape {(steps, N_INPUT_3D, n)}, got {increments.shape}")
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ValueError("dt_s must be positive")
    xs = np.empty((steps + 1, N_STATE_3D, n))
    us = np.empty((steps, N_INPUT_3D, n))
    xs[0] = np.broadcast_to(x0.reshape(-1, N_STATE_3D).T, (N_STATE_3D, n))
    for k in range(steps):
        us[k] = policy(k, xs[k])
        dW = None if increments is None else list(increments[k])
        xs[k + 1] = em_step_3d(list(xs[k]), list(us[k]), p, dt_s, dW, NUMPY_OPS, min_radius_m)
    return Rollout(dt_s, xs, us)

