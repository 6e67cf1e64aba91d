"""Planar UUV–USV model (docs/design.md §1): one definition of the equations.

The equations are written once, component-wise, against a small array
namespace (:class:`Ops`). A *component* is whatever one state entry is on the
backend at hand:

* a Python ``float`` (:data:`SCALAR_OPS`) — one plant at a high physics rate;
* a numpy row of shape ``(n,)`` (:data:`NUMPY_OPS`) — ``n`` sampled models at once;
* a CasADi ``SX`` scalar (:func:`casadi_ops`) — the planner's symbolic problem,
  and the simulator's one plant, traced once into a CasADi function.

State order everywhere::

    0 theta  1 r  2 l  3 X  4 theta_dot  5 r_dot  6 l_dot  7 X_dot
    8 f_theta  9 f_r  10 f_l  11 f_X

with ``theta`` in rad, lengths in m, forces in N. Inputs
``u = (u_theta, u_r, u_l, u_X)`` in N. Output ``y = (x, d, X)`` in m.

Currents and waves (:mod:`uuv_sim.environment`) add the terms derived in
docs/environment.md, "The terms". With zero current and no wave (the number 0
in :class:`ParamView`) none of them is built: the equations, and so every
backend's derivatives, are exactly the paper's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np
from uuv_msgs_py.layout import JOINT_NAMES, N_INPUT, N_OUTPUT, N_STATE, STATE_NAMES  # noqa: F401

from .environment import ENVIRONMENT_FIELDS


class Ops(NamedTuple):
    """The elementwise primitives the equations need, for one backend."""

    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    log1p: Callable[[Any], Any]
    maximum: Callable[[Any, Any], Any]
    minimum: Callable[[Any, Any], Any]
    where: Callable[[Any, Any, Any], Any]
    logical_and: Callable[[Any, Any], Any]
    hypot: Callable[[Any, Any], Any]


NUMPY_OPS = Ops(np.sin, np.cos, np.exp, np.log1p, np.maximum, np.minimum, np.where, np.logical_and, np.hypot)
SCALAR_OPS = Ops(math.sin, math.cos, math.exp, math.log1p, max, min, lambda c, a, b: a if c else b,
                 lambda a, b: a and b, math.hypot)


def casadi_ops() -> Ops:
    """The CasADi backend (imported lazily: the simulator does not need CasADi)."""
    import casadi as ca

    return Ops(ca.sin, ca.cos, ca.exp, ca.log1p, ca.fmax, ca.fmin, ca.if_else, ca.logic_and,
               lambda a, b: ca.sqrt(a ** 2 + b ** 2))


class InputBounds:
    """``u_min``, ``u_max`` [N] as arrays, from a model's ``u_min_n``, ``u_max_n`` (planar and 3D)."""

    @property
    def u_min(self) -> np.ndarray:
        return np.array(self.u_min_n)

    @property
    def u_max(self) -> np.ndarray:
        return np.array(self.u_max_n)


@dataclass(frozen=True)
class ModelParams(InputBounds):
    """Physical parameters (paper Table 1, docs/design.md §1).

    Attributes:
        m: UUV mass in air, with litter [kg].
        m_bar: apparent (weight minus buoyancy) UUV mass [kg].
        M: USV mass [kg].
        M_l: winch (reel) mass [kg].
        g: gravitational acceleration [m/s²].
        c_r, c_theta: quadratic UUV drag coefficients [N·s²/m²].
        c_l, c_X: linear winch and USV drag [N·s/m].
        T_theta, T_r, T_l, T_X: actuator lag time constants [s].
        u_min_n, u_max_n: input bounds (u_theta, u_r, u_l, u_X) [N].
        sat_softness: width of the smooth saturation's bend, as a fraction of
            each input's half range [-] (20 N for the thrusters, 300 N for
            winch and vessel by default); outside the bend ``sat`` is exact.
        min_radius_m: the vessel's hull: the winch cannot reel the UUV closer
            than this [m] (see :func:`hull_stop`).
        max_tether_m: the tether on the winch's drum: no goal may lie farther from its
            vessel than this [m] (:func:`uuv_sim.mission.goal_problem`).
    """

    m: float = 120.0
    m_bar: float = 90.0
    M: float = 1075.0
    M_l: float = 30.0
    g: float = 9.8
    c_r: float = 120.0
    c_theta: float = 120.0
    c_l: float = 300.0
    c_X: float = 1000.0
    T_theta: float = 0.1
    T_r: float = 0.1
    T_l: float = 0.5
    T_X: float = 1.0
    u_min_n: tuple[float, float, float, float] = (-400.0, -400.0, -6000.0, -6000.0)
    u_max_n: tuple[float, float, float, float] = (400.0, 400.0, 6000.0, 6000.0)
    sat_softness: float = 0.05
    min_radius_m: float = 0.3
    max_tether_m: float = 30.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
                raise ValueError(f"ModelParams.{f.name} must be finite numbers, got {value!r}")
        for name in ("m", "m_bar", "M", "M_l", "g"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"ModelParams.{name} must be positive, got {getattr(self, name)}")
        for name in ("c_r", "c_theta", "c_l", "c_X"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"ModelParams.{name} (drag) must be >= 0, got {getattr(self, name)}")
        for name in ("T_theta", "T_r", "T_l", "T_X"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"ModelParams.{name} (time constant) must be positive")
        if len(self.u_min_n) != N_INPUT or len(self.u_max_n) != N_INPUT:
            raise ValueError("u_min_n and u_max_n need one bound per input (4)")
        if any(lo >= hi for lo, hi in zip(self.u_min_n, self.u_max_n)):
            raise ValueError(f"input bounds must be ordered: {self.u_min_n} < {self.u_max_n}")
        trim = self.gravity_trim()
        if any(not lo < t < hi for lo, t, hi in zip(self.u_min_n, trim, self.u_max_n)):
            raise ValueError("input bounds must contain the gravity trim (0, 0, -m_bar g, 0)")
        if not 0.0 < self.sat_softness < 0.5:
            raise ValueError("sat_softness must be in (0, 0.5)")
        if not self.min_radius_m > 0.0:
            raise ValueError("min_radius_m must be positive")
        if not self.max_tether_m > self.min_radius_m:
            raise ValueError(f"max_tether_m must exceed min_radius_m ({self.min_radius_m} m), got {self.max_tether_m}")

    def top_speeds_m_s(self) -> tuple[float, float]:
        """Upper bounds on the vessel's speed and on the UUV's speed relative to it [m/s]: each
        axis at its largest input against its drag (linear for the vessel and the winch, quadratic for
        the thrusters), lags and the other forces ignored; ``inf`` without drag."""
        def top(force_n: float, drag: float, power: int) -> float:
            return math.inf if drag <= 0.0 else (force_n / drag) ** (1.0 / power)

        force = [max(abs(lo), abs(hi)) for lo, hi in zip(self.u_min_n, self.u_max_n)]
        vessel = top(force[3], self.c_X, 1)
        relative = max(top(force[0], self.c_theta, 2), top(force[1] + self.m_bar * self.g, self.c_r, 2),
                       top(force[2], self.c_l, 1))
        return vessel, relative

    @property
    def time_constants_s(self) -> tuple[float, float, float, float]:
        return (self.T_theta, self.T_r, self.T_l, self.T_X)

    def view(self) -> "ParamView":
        """The parameters as the equations read them."""
        return param_view(self)

    def gravity_trim(self) -> np.ndarray:
        """The input (= steady force) that holds the UUV still at theta = 0 [N]."""
        return np.array([0.0, 0.0, -self.m_bar * self.g, 0.0])

    def rest_trim(self, theta: Any, radial_share_r: float = 0.0) -> np.ndarray:
        """The input that holds the UUV still at swing angle ``theta`` [rad] (scalar or ``(n,)``) [N].

        At rest (all velocities zero) the equations of :func:`taut_rhs` ask
        ``f_theta = m_bar g sin(theta)`` and ``f_r + f_l = -m_bar g cos(theta)``
        (the vessel feels no tether force in this model: ``f_X = 0``). The
        radial load is split between the UUV's thruster (``radial_share_r``)
        and the winch (the rest); ``rest_trim(0) = gravity_trim()``.
        Returns ``(4,)`` or ``(n, 4)``.
        """
        if not 0.0 <= radial_share_r <= 1.0:
            raise ValueError(f"radial_share_r must be in [0, 1], got {radial_share_r}")
        theta = np.asarray(theta, dtype=float)
        weight = self.m_bar * self.g
        radial = -weight * np.cos(theta)
        return np.stack([weight * np.sin(theta), radial_share_r * radial, (1.0 - radial_share_r) * radial,
                         np.zeros_like(theta)], axis=-1)


# --------------------------------------------------------------------------
# The equations (component-wise, backend-generic)
# --------------------------------------------------------------------------

def _is_zero(v) -> bool:
    """``v`` is the number 0 (not an array or a symbol): its terms are left out of the graph."""
    return isinstance(v, (int, float)) and v == 0.0


def still_current(p: Any) -> bool:
    return _is_zero(p.current_v0) and _is_zero(p.current_shear)


def flat_surface(p: Any) -> bool:
    return _is_zero(p.wave_amp)


def current_at(p: Any, depth):
    """``v_c(d) = v_0 + s d`` [m/s], the current at depth ``d`` below the mean surface [m]."""
    return p.current_v0 + p.current_shear * depth


def wave_heave(p: Any, t, ops: Ops):
    """``(z_p, z_p_dot, z_p_dd)``: the pivot's heave [m] (up positive), its rate and acceleration at time ``t`` [s]."""
    phase = p.wave_freq * t + p.wave_phase
    z = p.wave_amp * ops.sin(phase)
    return z, p.wave_amp * p.wave_freq * ops.cos(phase), -(p.wave_freq * p.wave_freq) * z


def _common_terms(s: Sequence, p: Any, ops: Ops, t=0.0):
    """Terms shared by the taut and slack dynamics.

    Returns ``(X_dd, theta_dd, radial_force)``: the vessel's and the swing's
    accelerations, and the radial force balance on the UUV alone (no winch,
    no tension) [N], everything on the right of the UUV's r equation.
    Current and waves (module docstring, "Currents and waves") enter only
    where ``p`` has them; still water and a flat surface build exactly the
    paper's terms.
    """
    theta, r, _l, _X, th_d, r_d, _l_d, X_d, f_th, f_r, _f_l, f_X = s
    sin_th = ops.sin(theta)
    cos_th = ops.cos(theta)
    flat, still = flat_surface(p), still_current(p)
    if not flat:
        heave, heave_d, heave_dd = wave_heave(p, t, ops)
    X_force = f_X - p.c_X * (X_d if still else X_d - p.current_v0)  # the hull's drag on its speed through the water
    if not flat:
        X_force = X_force + p.wave_surge * heave
    X_dd = X_force / p.M
    # UUV velocity through the water, polar frame (docs/design.md §1 sign convention):
    # ``rel`` is the pivot's horizontal speed relative to the water at the UUV.
    if still:
        rel = X_d
    else:
        depth = r * cos_th if flat else r * cos_th - heave
        rel = X_d - current_at(p, depth)
    v_th = r * th_d - rel * cos_th
    v_r = r_d - rel * sin_th
    if not flat:  # the pivot's vertical speed, (0, -z_p_dot) on e_theta and e_r
        v_th = v_th + heave_d * sin_th
        v_r = v_r - heave_d * cos_th
    eta_th = p.c_theta * abs(v_th) * v_th
    eta_r = p.c_r * abs(v_r) * v_r
    tangential = p.m * X_dd * cos_th - 2.0 * p.m * r_d * th_d - p.m_bar * p.g * sin_th - eta_th + f_th
    radial_force = p.m * X_dd * sin_th + p.m * r * th_d * th_d + p.m_bar * p.g * cos_th - eta_r + f_r
    if not flat:  # the pivot's heave acceleration, seen from the pivot as an inertial force -m a_p
        tangential = tangential - p.m * heave_dd * sin_th
        radial_force = radial_force + p.m * heave_dd * cos_th
    theta_dd = tangential / (p.m * r)
    return X_dd, theta_dd, radial_force


def _force_lag(s: Sequence, u: Sequence, p: Any) -> list:
    taus = (p.T_theta, p.T_r, p.T_l, p.T_X)
    return [(u[i] - s[8 + i]) / taus[i] for i in range(N_INPUT)]


def taut_radial_acceleration(radial_force, r_d, f_l, p: Any):
    """``r_dd`` of UUV and reel moving as one along a taut tether [m/s²], from the radial force balance on
    the UUV alone [N], its radial speed [m/s] and the winch force [N] (the 3D model's too)."""
    return (radial_force - p.c_l * r_d + f_l) / (p.m + p.M_l)


def tether_tension(l_dd, l_d, f_l, p: Any):
    """Tether tension ``f_T = M_l l_dd + c_l l_d - f_l`` for the reel's acceleration ``l_dd`` [N]."""
    return p.M_l * l_dd + p.c_l * l_d - f_l


def taut_rhs(s: Sequence, u: Sequence, p: Any, ops: Ops, t=0.0) -> list:
    """Time derivative of the state with a taut tether (paper eq. hybrid_r_geq_l).

    Args:
        s: 12 state components; u: 4 input components [N];
        p: parameters with the attributes of :class:`ParamView` (floats,
            ``(n,)`` arrays or symbols);
        t: mission time [s], read only by a wave.
    Returns the 12 derivative components. ``l_dd = r_dd``: the winch moves with
    the UUV.
    """
    X_dd, theta_dd, radial_force = _common_terms(s, p, ops, t)
    r_dd = taut_radial_acceleration(radial_force, s[5], s[10], p)
    return [s[4], s[5], s[6], s[7], theta_dd, r_dd, r_dd, X_dd, *_force_lag(s, u, p)]


def taut_tension(s: Sequence, u: Sequence, p: Any, ops: Ops, t=0.0):
    """Tether tension under the taut model [N] (> 0: the tether pulls)."""
    return tether_tension(taut_rhs(s, u, p, ops, t)[6], s[6], s[10], p)


def hybrid_rhs(s: Sequence, u: Sequence, p: Any, slack, ops: Ops, t=0.0) -> tuple[list, Any]:
    """Derivative under the hybrid tether model, and the taut-model tension.

    ``slack`` selects per component (bool or bool array) between the taut
    dynamics and the slack ones, where UUV and winch move independently
    (``m r_dd = radial force``, ``M_l l_dd = -c_l l_d + f_l``).
    """
    X_dd, theta_dd, radial_force = _common_terms(s, p, ops, t)
    r_dd_taut = taut_radial_acceleration(radial_force, s[5], s[10], p)
    tension = tether_tension(r_dd_taut, s[6], s[10], p)
    r_dd = ops.where(slack, radial_force / p.m, r_dd_taut)
    l_dd = ops.where(slack, (s[10] - p.c_l * s[6]) / p.M_l, r_dd_taut)
    return [s[4], s[5], s[6], s[7], theta_dd, r_dd, l_dd, X_dd, *_force_lag(s, u, p)], tension


class TetherIndex(NamedTuple):
    """Where a model's state holds the tether: the UUV's radius ``r``, the winch length ``l``, their
    rates, and the first joint rate (the process noise's first entry)."""

    r: int
    l: int
    r_dot: int
    l_dot: int
    rates: int


PLANAR_TETHER = TetherIndex(1, 2, 5, 6, 4)
TETHER_3D = TetherIndex(1, 2, 7, 8, 6)  # uuv_sim.model3d's state


def hull_stop(s: Sequence, min_radius_m: float, ops: Ops, at: TetherIndex = PLANAR_TETHER):
    """The UUV stopped at the hull: ``r >= min_radius_m``, inward speed removed there.

    Not in the paper: without it a winch reeling in (e.g. open-loop trim on a
    light sample) drives ``r`` to 0, where ``theta_dd ~ 1 / r`` is singular.
    Returns ``(state, stopped)``; ``l`` is left to the caller (taut: ``l = r``).
    ``at``: where the state holds the tether (the 3D model's: :data:`TETHER_3D`).
    """
    stopped = s[at.r] < min_radius_m
    out = list(s)
    out[at.r] = ops.where(stopped, min_radius_m, s[at.r])
    out[at.r_dot] = ops.where(stopped, ops.maximum(s[at.r_dot], 0.0), s[at.r_dot])
    return out, stopped


def output(s: Sequence, ops: Ops, heave_m=0.0) -> list:
    """``y = (x, d, X)``: UUV horizontal position and depth, USV position [m].

    ``d`` is below the mean surface: a wave's heave ``z_p`` [m] (up positive,
    :func:`wave_heave`) lifts the UUV with the pivot, ``d = r cos(theta) - z_p``.
    """
    theta, r, X = s[0], s[1], s[3]
    depth = r * ops.cos(theta)
    return [X - r * ops.sin(theta), depth if _is_zero(heave_m) else depth - heave_m, X]


def output_velocity(s: Sequence, ops: Ops, heave_rate_m_s=0.0) -> list:
    """``dy/dt = (dx/dt, dd/dt, dX/dt)`` of :func:`output`, by the chain rule [m/s]."""
    theta, r, X_d, th_d, r_d = s[0], s[1], s[7], s[4], s[5]
    sin_th, cos_th = ops.sin(theta), ops.cos(theta)
    depth_rate = r_d * cos_th - r * sin_th * th_d
    return [X_d - r_d * sin_th - r * cos_th * th_d,
            depth_rate if _is_zero(heave_rate_m_s) else depth_rate - heave_rate_m_s, X_d]


def penetration(x, d, obstacles: Sequence[Sequence], ops: Ops):
    """The paper's collision function C: how deep ``(x, d)`` is in the nearest obstacle [m].

    ``max_k (a_k - |(x, d) - (x_k, d_k)|)`` over ``obstacles``, rows
    ``(x_k, d_k, a_k)`` of components (broadcast against ``x`` and ``d``);
    ``> 0`` inside, ``-C`` is the clearance. ``-inf`` without obstacles.
    """
    depth = -math.inf
    for k, (x_k, d_k, a_k) in enumerate(obstacles):
        into = a_k - ops.hypot(x - x_k, d - d_k)
        depth = into if k == 0 else ops.maximum(depth, into)
    return depth


def smooth_ramp(z, width: float, ops: Ops):
    """``max(z, 0)`` with its corner rounded over ``|z| < width`` (C², no transcendentals).

    ``width * R(z / width)`` with ``R(t) = (t + 1)³ (3 - t) / 16`` on ``|t| < 1``,
    ``0`` below and ``t`` above: value, slope and curvature match at ``t = ±1``.
    """
    t = z * (1.0 / width)
    c = ops.minimum(ops.maximum(t, -1.0), 1.0)
    c1 = c + 1.0
    return width * (c1 * c1 * c1 * (3.0 - c) * (1.0 / 16.0) + ops.maximum(t - 1.0, 0.0))


def saturate(v, lo: float, hi: float, softness: float, ops: Ops):
    """Smooth saturation of one input component into ``[lo, hi]``.

    ``sat(v) = v - ramp(v - hi) + ramp(lo - v)`` with ramps rounded over
    ``width = softness * (hi - lo) / 2``: exactly the identity more than
    ``width`` inside the bounds (the gravity trim passes unchanged), exactly
    the bound more than ``width`` beyond, monotone and C² in between.

    ``v`` is first clipped to ``[lo - width, hi + width]``, where the formula
    already gives the bound, so that no large argument can cancel
    catastrophically (unclipped, ``v = 1e20`` gave -16384): the result is the
    same for any moderate ``v`` and exact for every finite one.
    """
    width = softness * 0.5 * (hi - lo)
    v = ops.minimum(ops.maximum(v, lo - width), hi + width)
    return v - smooth_ramp(v - hi, width, ops) + smooth_ramp(lo - v, width, ops)


def saturate_inputs(v: Sequence, p: ModelParams, ops: Ops) -> list:
    if ops is NUMPY_OPS and all(isinstance(c, np.ndarray) for c in v) and len({c.shape for c in v}) == 1:
        # numpy rows (a batch of plants): one call on the stacked components, the same arithmetic
        # element by element, with a quarter of numpy's per-call overhead
        shape = (N_INPUT,) + (1,) * v[0].ndim
        lo, hi = np.reshape(p.u_min_n, shape), np.reshape(p.u_max_n, shape)
        return list(saturate(np.stack(v), lo, hi, p.sat_softness, ops))
    return [
        saturate(v[i], p.u_min_n[i], p.u_max_n[i], p.sat_softness, ops) for i in range(N_INPUT)
    ]


# --------------------------------------------------------------------------
# numpy front end: validated, accepts (12,) or (n, 12)
# --------------------------------------------------------------------------

def split(a: np.ndarray) -> list:
    """Components of ``(..., k)`` data: ``k`` arrays of shape ``(...)``."""
    return list(np.moveaxis(a, -1, 0))


def join(components: Sequence) -> np.ndarray:
    return np.stack(np.broadcast_arrays(*components), axis=-1)


def check_state(x: Any, name: str = "x") -> np.ndarray:
    """Validate a state ``(12,)`` or ``(n, 12)``: finite, ``r > 0``."""
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2) or x.shape[-1] != N_STATE:
        raise ValueError(f"{name} must have shape (12,) or (n, 12), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    if np.any(x[..., 1] <= 0.0):
        raise ValueError(f"{name}: tether radius r must be > 0 (got min {x[..., 1].min()})")
    return x


def check_input(u: Any, x: np.ndarray, name: str = "u") -> np.ndarray:
    u = np.asarray(u, dtype=float)
    if u.ndim not in (1, 2) or u.shape[-1] != N_INPUT:
        raise ValueError(f"{name} must have shape (4,) or (n, 4), got {u.shape}")
    if u.ndim == 2 and x.ndim == 2 and u.shape[0] != x.shape[0]:
        raise ValueError(f"{name} has {u.shape[0]} rows but the state has {x.shape[0]}")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"{name} contains NaN or inf")
    return u


def _batch_size(x: np.ndarray, u: np.ndarray) -> int | None:
    if x.ndim == 2:
        return x.shape[0]
    if u.ndim == 2:
        return u.shape[0]
    return None


def state_derivative(x: Any, u: Any, params: Any = None) -> np.ndarray:
    """Taut-tether state derivative (docs/design.md §6 stable interface).

    Args:
        x: state, shape ``(12,)`` or ``(n, 12)`` (order: :data:`STATE_NAMES`).
        u: input [N], shape ``(4,)`` or ``(n, 4)``.
        params: :class:`ModelParams`, or a batch of sampled models whose
            attributes are ``(n,)`` arrays (``uuv_sim.uncertainty.ModelBatch``).
    Returns ``x_dot`` with the broadcast shape ``(12,)`` or ``(n, 12)``.
    """
    params = ModelParams() if params is None else params
    x = check_state(x)
    u = check_input(u, x)
    n = _batch_size(x, u)
    p = params.view()
    batch_n = getattr(params, "n", None)
    if batch_n is not None and n not in (None, batch_n):
        raise ValueError(f"state batch of {n} but {batch_n} sampled models")
    dx = join(taut_rhs(split(x), split(u), p, NUMPY_OPS))
    return dx


def output_map(x: Any) -> np.ndarray:
    """``y = (x, d, X)`` for a state ``(..., 12)`` [m]."""
    return join(output(split(np.asarray(x, dtype=float)), NUMPY_OPS))


def output_velocity_map(x: Any) -> np.ndarray:
    """``dy/dt`` for a state ``(..., 12)`` [m/s]."""
    return join(output_velocity(split(np.asarray(x, dtype=float)), NUMPY_OPS))


def sat(v: Any, params: ModelParams | None = None) -> np.ndarray:
    """Smooth saturation of inputs ``(..., 4)`` into the input bounds [N]."""
    params = ModelParams() if params is None else params
    return join(saturate_inputs(split(np.asarray(v, dtype=float)), params, NUMPY_OPS))


def heave_map(environment, t_s, derivative: int = 0) -> np.ndarray:
    """The pivot's heave ``z_p`` [m] (up positive) of an ``Environment`` at times ``t`` (shape of
    ``t``), or of an ``EnvironmentBatch``'s members: ``(T, n)`` for times ``(T,)``; ``derivative``
    1 or 2: its rate [m/s] or its acceleration [m/s²] instead."""
    t = np.asarray(t_s, dtype=float)
    if hasattr(environment, "n"):
        t = t.reshape(-1, 1)
    return np.asarray(wave_heave(param_view(ModelParams(), environment=environment), t, NUMPY_OPS)[derivative]) + 0.0 * t


def current_map(environment, depth_m) -> np.ndarray:
    """The current ``v_c(d)`` [m/s] of an ``Environment`` at depths ``d`` [m]."""
    d = np.asarray(depth_m, dtype=float)
    return np.asarray(current_at(param_view(ModelParams(), environment=environment), d)) + 0.0 * d


def rest_state(y0: Sequence[float], params: ModelParams | None = None) -> np.ndarray:
    """The state at rest with the UUV at ``(x, d)`` and the USV at ``X`` (docs/design.md §2).

    ``y0 = (x, d, X)``; tether taut (``l = r``), forces at gravity trim.
    """
    params = ModelParams() if params is None else params
    x_uuv, depth, X = (float(v) for v in y0)
    if not depth > 0.0:
        raise ValueError(f"the UUV must be below the surface (d > 0), got d = {depth}")
    r = math.hypot(X - x_uuv, depth)
    state = np.zeros(N_STATE)
    state[0] = math.atan2(X - x_uuv, depth)
    state[1] = state[2] = r
    state[3] = X
    state[8:12] = params.gravity_trim()
    return state


def casadi_taut_dynamics(params: ModelParams | None = None):
    """CasADi function ``(x[12], u[4], xi[3]) -> x_dot[12]`` of the same equations.

    ``xi = (m, m_bar, c)`` are the uncertain parameters (``c = c_r = c_theta``);
    the others are fixed from ``params``.
    """
    import casadi as ca

    params = ModelParams() if params is None else params
    x = ca.SX.sym("x", N_STATE)  # pragma: no mutate (a label for printing)
    u = ca.SX.sym("u", N_INPUT)  # pragma: no mutate
    xi = ca.SX.sym("xi", 3)  # pragma: no mutate
    p = symbolic_view(params, xi)
    dx = ca.vertcat(*taut_rhs(ca.vertsplit(x), ca.vertsplit(u), p, casadi_ops()))
    return ca.Function("taut_dynamics", [x, u, xi], [dx], ["x", "u", "xi"], ["x_dot"])


class ParamView(NamedTuple):
    """Parameters as the equations read them: floats, arrays or symbols.

    The last six are the water's (:class:`uuv_sim.environment.Environment`,
    in its units): the number 0 leaves their terms out of the equations.
    """

    m: Any
    m_bar: Any
    M: Any
    M_l: Any
    g: Any
    c_r: Any
    c_theta: Any
    c_l: Any
    c_X: Any
    T_theta: Any
    T_r: Any
    T_l: Any
    T_X: Any
    current_v0: Any = 0.0
    current_shear: Any = 0.0
    wave_amp: Any = 0.0
    wave_freq: Any = 0.0
    wave_phase: Any = 0.0
    wave_surge: Any = 0.0


_WATER_FIELDS = ("current_v0", "current_shear", "wave_amp", "wave_freq", "wave_phase", "wave_surge")
N_BODY_PARAMS = len(ParamView._fields) - len(_WATER_FIELDS)
"""The :class:`ParamView` entries before the water's: the vehicle's, a still-water function's parameters."""


def param_view(params: ModelParams, m=None, m_bar=None, c=None, environment=None) -> ParamView:
    """A :class:`ParamView` of ``params`` with the uncertain entries replaced.

    ``environment``: anything with the attributes of
    :data:`uuv_sim.environment.ENVIRONMENT_FIELDS` (an ``Environment``, an
    ``EnvironmentBatch`` or symbols), or a sequence of six entries in that order;
    ``None`` or a still ``Environment``: still water, a flat surface.
    """
    base = {name: getattr(params, name) for name in ParamView._fields if name not in _WATER_FIELDS}
    if environment is not None and not getattr(environment, "is_still", False):
        values = ([getattr(environment, name) for name in ENVIRONMENT_FIELDS]
                  if hasattr(environment, ENVIRONMENT_FIELDS[0]) else list(environment))
        if len(values) != len(_WATER_FIELDS):
            raise ValueError(f"an environment has {len(_WATER_FIELDS)} entries, got {len(values)}")
        base.update(zip(_WATER_FIELDS, values))
    if m is not None:
        base["m"] = m
    if m_bar is not None:
        base["m_bar"] = m_bar
    if c is not None:
        base["c_r"] = base["c_theta"] = c
    return ParamView(**base)


def symbolic_view(params: ModelParams, xi) -> ParamView:
    """:class:`ParamView` whose uncertain entries are ``xi = (m, m_bar, c)``."""
    return param_view(params, m=xi[0], m_bar=xi[1], c=xi[2])
