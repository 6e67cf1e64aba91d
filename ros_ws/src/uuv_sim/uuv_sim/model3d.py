"""The 3D UUV–USV model (docs/model3d.md): the planar model out of its vertical plane, written once.

The vessel moves in ``(X, Y)`` (surge and sway thrust, each with its lag); the
tether swings by two angles about horizontal axes, ``theta`` in the planar
model's plane and ``phi`` out of it, and has the radial length ``r`` (winch
length ``l``); the UUV thrusts along the tether frame ``(e_theta, e_r,
e_phi)``. With

    e_r     = (-sin(theta) cos(phi),  sin(phi),  cos(theta) cos(phi))
    e_theta = (-cos(theta),           0,        -sin(theta))
    e_phi   = ( sin(theta) sin(phi),  cos(phi), -cos(theta) sin(phi))

in ``(x, y, depth)``, the UUV sits at ``(X, Y, 0) + r e_r``. Straight below the
vessel (``theta = phi = 0``) nothing is singular; the coordinates are singular
only with the tether horizontal across the plane (``|phi| = 90°``).

The equations are the Euler–Lagrange equations of docs/model3d.md, component-wise
against the planar model's :class:`~uuv_sim.model.Ops` (floats, numpy rows,
CasADi symbols), with the planar model's forces: quadratic drag per tether-frame
component on the velocity through the water (a current with two horizontal
components, each ``v0 + shear * depth``), the hybrid slack and taut tether, the
actuator lags. With ``phi``, ``Y``, their rates, their forces and their inputs
at zero, every derivative equals the planar model's (``uuv_sim.model``), which
stays the default and is untouched. Waves are the planar model's only.

State order (:data:`~uuv_msgs_py.layout.STATE_NAMES_3D`): the joints
``q = (theta, r, l, X, phi, Y)``, their rates, then the six actuator forces.
Inputs ``u = (u_theta, u_r, u_l, u_X, u_phi, u_Y)`` [N]. Output
``y = (x, y, d, X, Y)`` [m].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from collections import namedtuple
from typing import Any, Sequence

import numpy as np
from uuv_msgs_py.layout import N_INPUT_3D, N_STATE_3D, STATE_NAMES_3D  # noqa: F401

from .model import (N_BODY_PARAMS, NUMPY_OPS, InputBounds, ModelParams, Ops, ParamView, _is_zero, join, param_view,
                    saturate, saturate_inputs, split, taut_radial_acceleration, tether_tension)


@dataclass(frozen=True)
class ModelParams3d(InputBounds):
    """The 3D model's parameters: the planar model's (paper Table 1) and the out-of-plane axes'.

    The out-of-plane axes default to their planar counterparts (the vehicle and the vessel are
    taken as symmetric): the swing's drag and thruster are the planar swing's, the vessel's sway
    its surge's.

    Attributes:
        planar: the parameters the planar model shares [ModelParams].
        c_phi: quadratic drag of the UUV across the plane [N·s²/m²] (the planar ``c_theta``).
        c_Y: linear drag of the vessel in sway [N·s/m] (its surge's ``c_X``).
        T_phi, T_Y: lag time constants of the out-of-plane thruster and the vessel's sway [s].
        u_phi_max_n, u_Y_max_n: symmetric bounds of ``u_phi`` and ``u_Y`` [N].
    """

    planar: ModelParams = field(default_factory=ModelParams)
    c_phi: float = ModelParams.c_theta
    c_Y: float = ModelParams.c_X
    T_phi: float = ModelParams.T_theta
    T_Y: float = ModelParams.T_X
    u_phi_max_n: float = ModelParams.u_max_n[0]
    u_Y_max_n: float = ModelParams.u_max_n[3]

    def __post_init__(self) -> None:
        if not isinstance(self.planar, ModelParams):
            raise ValueError(f"ModelParams3d.planar must be ModelParams, got {self.planar!r}")
        for f in fields(self)[1:]:
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"ModelParams3d.{f.name} must be a finite number, got {value!r}")
        if self.c_phi < 0.0 or self.c_Y < 0.0:
            raise ValueError("ModelParams3d drags must be >= 0")
        if self.T_phi <= 0.0 or self.T_Y <= 0.0:
            raise ValueError("ModelParams3d time constants must be positive")
        if self.u_phi_max_n <= 0.0 or self.u_Y_max_n <= 0.0:
            raise ValueError("ModelParams3d input bounds must be positive")

    @property
    def sat_softness(self) -> float:
        return self.planar.sat_softness

    @property
    def u_min_n(self) -> tuple[float, ...]:
        return (*self.planar.u_min_n, -self.u_phi_max_n, -self.u_Y_max_n)

    @property
    def u_max_n(self) -> tuple[float, ...]:
        return (*self.planar.u_max_n, self.u_phi_max_n, self.u_Y_max_n)

    @property
    def m(self) -> float:
        """The vehicle's mass [kg] (the planar model's)."""
        return self.planar.m

    @property
    def min_radius_m(self) -> float:
        return self.planar.min_radius_m

    def view(self, current=None) -> ParamView3d:
        """The parameters as the equations read them; ``current``: ``(v0_x, shear_x, v0_y, shear_y)``
        [m/s, 1/s] (``None``: still water)."""
        return param_view_3d(self, current)

    def gravity_trim(self) -> np.ndarray:
        """The input that holds the UUV still straight below the vessel [N]."""
        return np.array([*self.planar.gravity_trim(), 0.0, 0.0])

    def rest_trim(self, theta: Any, phi: Any) -> np.ndarray:
        """The input that holds the UUV still at the swing angles ``theta``, ``phi`` [rad] (scalars or
        ``(n,)``) [N], ``(6,)`` or ``(n, 6)``: at rest the equations ask ``f_theta = m_bar g sin(theta)``,
        ``f_phi = m_bar g cos(theta) sin(phi)`` and ``f_r + f_l = -m_bar g cos(theta) cos(phi)``, the
        winch taking the radial load (the planar ``rest_trim`` at ``phi = 0``)."""
        theta, phi = np.broadcast_arrays(np.asarray(theta, dtype=float), np.asarray(phi, dtype=float))
        weight = self.planar.m_bar * self.planar.g
        zero = np.zeros_like(theta)
        return np.stack([weight * np.sin(theta), zero, -weight * np.cos(theta) * np.cos(phi), zero,
                         weight * np.cos(theta) * np.sin(phi), zero], axis=-1)


_OUT_OF_PLANE_FIELDS = ("c_phi", "c_Y", "T_phi", "T_Y")
_CURRENT_FIELDS = ("current_v0", "current_shear", "current_v0_y", "current_shear_y")
ParamView3d = namedtuple("ParamView3d", (*ParamView._fields[:N_BODY_PARAMS], *_OUT_OF_PLANE_FIELDS, *_CURRENT_FIELDS),
                         defaults=(0.0,) * len(_CURRENT_FIELDS))
ParamView3d.__doc__ = """The 3D model's parameters as the equations read them (floats, arrays or symbols): the planar
:class:`~uuv_sim.model.ParamView`'s vehicle entries, the out-of-plane axes', and the current's four (the number 0
leaves their terms out of the equations)."""


def param_view_3d(params: ModelParams3d, current=None, m=None, m_bar=None, c=None) -> ParamView3d:
    """A :class:`ParamView3d` of ``params``; ``m``, ``m_bar`` and ``c`` replace the uncertain entries as
    in :func:`uuv_sim.model.param_view` (``c`` is every UUV drag: ``c_r``, ``c_theta`` and ``c_phi``)."""
    planar = param_view(params.planar, m=m, m_bar=m_bar, c=c)
    base = {name: getattr(planar, name) for name in ParamView3d._fields if name in planar._fields}
    base.update(c_phi=params.c_phi if c is None else c, c_Y=params.c_Y, T_phi=params.T_phi, T_Y=params.T_Y)
    for name in _CURRENT_FIELDS:
        base[name] = 0.0
    if current is not None:
        if len(current) != len(_CURRENT_FIELDS):
            raise ValueError(f"a 3D current has {len(_CURRENT_FIELDS)} entries (v0_x, shear_x, v0_y, shear_y)")
        base.update(zip(_CURRENT_FIELDS, current))
    return ParamView3d(**base)


# --------------------------------------------------------------------------
# The equations (component-wise, backend-generic)
# --------------------------------------------------------------------------

def tether_frame(theta, phi, ops: Ops) -> tuple[tuple, tuple, tuple]:
    """``(e_r, e_theta, e_phi)``, each ``(x, y, depth)`` components: the tether's direction from the
    vessel and the two swing directions (module docstring)."""
    s_th, c_th, s_ph, c_ph = ops.sin(theta), ops.cos(theta), ops.sin(phi), ops.cos(phi)
    return ((-s_th * c_ph, s_ph, c_th * c_ph), (-c_th, 0.0 * theta, -s_th), (s_th * s_ph, c_ph, -c_th * s_ph))


def _common_terms_3d(s: Sequence, p: Any, ops: Ops):
    """Terms shared by the taut and the slack dynamics: ``(X_dd, Y_dd, theta_dd, phi_dd, radial_force)``,
    the radial force being the balance on the UUV alone (no winch, no tension) [N].

    Each expression is the planar one (``uuv_sim.model._common_terms``) in the same order of operations,
    with the out-of-plane factors and terms after it, so that with those at zero the floating-point
    results are the planar ones."""
    theta, r, _l, _X, phi, _Y, th_d, r_d, _l_d, X_d, phi_d, Y_d, f_th, f_r, _f_l, f_X, f_phi, f_Y = s
    sin_th, cos_th = ops.sin(theta), ops.cos(theta)
    sin_ph, cos_ph = ops.sin(phi), ops.cos(phi)
    still_x = _is_zero(p.current_v0) and _is_zero(p.current_shear)
    still_y = _is_zero(p.current_v0_y) and _is_zero(p.current_shear_y)
    X_dd = (f_X - p.c_X * (X_d if still_x else X_d - p.current_v0)) / p.M
    Y_dd = (f_Y - p.c_Y * (Y_d if still_y else Y_d - p.current_v0_y)) / p.M
    # the pivot's horizontal velocity relative to the water at the UUV's depth
    depth = r * cos_th * cos_ph
    rel_x = X_d if still_x else X_d - (p.current_v0 + p.current_shear * depth)
    rel_y = Y_d if still_y else Y_d - (p.current_v0_y + p.current_shear_y * depth)
    # the UUV's velocity through the water on (e_theta, e_r, e_phi)
    v_th = r * th_d * cos_ph - rel_x * cos_th
    v_r = r_d - rel_x * sin_th * cos_ph + rel_y * sin_ph
    v_ph = r * phi_d + rel_x * sin_th * sin_ph + rel_y * cos_ph
    eta_th = p.c_theta * abs(v_th) * v_th
    eta_r = p.c_r * abs(v_r) * v_r
    eta_ph = p.c_phi * abs(v_ph) * v_ph
    tangential = (p.m * X_dd * cos_th - 2.0 * p.m * r_d * th_d * cos_ph - p.m_bar * p.g * sin_th - eta_th + f_th
                  + 2.0 * p.m * r * th_d * phi_d * sin_ph)
    radial_force = (p.m * X_dd * sin_th * cos_ph + p.m * r * th_d * th_d * cos_ph * cos_ph
                    + p.m_bar * p.g * cos_th * cos_ph - eta_r + f_r
                    - p.m * Y_dd * sin_ph + p.m * r * phi_d * phi_d)
    across = (-p.m * X_dd * sin_th * sin_ph - p.m * Y_dd * cos_ph - 2.0 * p.m * r_d * phi_d
              - p.m * r * th_d * th_d * sin_ph * cos_ph - p.m_bar * p.g * cos_th * sin_ph - eta_ph + f_phi)
    theta_dd = tangential / (p.m * r * cos_ph)
    phi_dd = across / (p.m * r)
    return X_dd, Y_dd, theta_dd, phi_dd, radial_force


def _force_lag_3d(s: Sequence, u: Sequence, p: Any) -> list:
    taus = (p.T_theta, p.T_r, p.T_l, p.T_X, p.T_phi, p.T_Y)
    return [(u[i] - s[12 + i]) / taus[i] for i in range(N_INPUT_3D)]


def taut_rhs_3d(s: Sequence, u: Sequence, p: Any, ops: Ops) -> list:
    """Time derivative of the 18 state components with a taut tether (``l_dd = r_dd``).

    Args:
        s: 18 state components; u: 6 input components [N]; p: a :class:`ParamView3d`.
    """
    X_dd, Y_dd, theta_dd, phi_dd, radial_force = _common_terms_3d(s, p, ops)
    r_dd = taut_radial_acceleration(radial_force, s[7], s[14], p)
    return [*s[6:12], theta_dd, r_dd, r_dd, X_dd, phi_dd, Y_dd, *_force_lag_3d(s, u, p)]


def hybrid_rhs_3d(s: Sequence, u: Sequence, p: Any, slack, ops: Ops) -> tuple[list, Any]:
    """Derivative under the hybrid tether model, and the taut-model tension [N] (as
    :func:`uuv_sim.model.hybrid_rhs`: ``slack`` selects per component)."""
    X_dd, Y_dd, theta_dd, phi_dd, radial_force = _common_terms_3d(s, p, ops)
    r_dd_taut = taut_radial_acceleration(radial_force, s[7], s[14], p)
    tension = tether_tension(r_dd_taut, s[8], s[14], p)
    r_dd = ops.where(slack, radial_force / p.m, r_dd_taut)
    l_dd = ops.where(slack, (s[14] - p.c_l * s[8]) / p.M_l, r_dd_taut)
    return [*s[6:12], theta_dd, r_dd, l_dd, X_dd, phi_dd, Y_dd, *_force_lag_3d(s, u, p)], tension


def output_3d(s: Sequence, ops: Ops) -> list:
    """``y = (x, y, d, X, Y)``: the UUV's position and depth, the vessel's position [m]."""
    theta, r, X, phi, Y = s[0], s[1], s[3], s[4], s[5]
    e_r, _, _ = tether_frame(theta, phi, ops)
    return [X + r * e_r[0], Y + r * e_r[1], r * e_r[2], X, Y]


def output_velocity_3d(s: Sequence, ops: Ops) -> list:
    """``dy/dt`` of :func:`output_3d`: ``(X_dot, Y_dot, 0) + r_dot e_r + r cos(phi) theta_dot e_theta +
    r phi_dot e_phi``, then the vessel's ``(X_dot, Y_dot)`` [m/s]."""
    theta, r, phi = s[0], s[1], s[4]
    th_d, r_d, X_d, phi_d, Y_d = s[6], s[7], s[9], s[10], s[11]
    e_r, e_th, e_ph = tether_frame(theta, phi, ops)
    a, b, c = r_d, r * ops.cos(phi) * th_d, r * phi_d
    return [X_d + a * e_r[0] + b * e_th[0] + c * e_ph[0], Y_d + a * e_r[1] + b * e_th[1] + c * e_ph[1],
            a * e_r[2] + b * e_th[2] + c * e_ph[2], X_d, Y_d]


def saturate_inputs_3d(v: Sequence, params: ModelParams3d, ops: Ops) -> list:
    """The smooth saturation of :func:`uuv_sim.model.saturate` on all six inputs."""
    planar = saturate_inputs(list(v[:4]), params.planar, ops)
    soft = params.planar.sat_softness
    return [*planar, saturate(v[4], -params.u_phi_max_n, params.u_phi_max_n, soft, ops),
            saturate(v[5], -params.u_Y_max_n, params.u_Y_max_n, soft, ops)]


# --------------------------------------------------------------------------
# numpy front end: (18,) or (n, 18)
# --------------------------------------------------------------------------

def _checked(a: Any, width: int, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim not in (1, 2) or a.shape[-1] != width:
        raise ValueError(f"{name} must have shape ({width},) or (n, {width}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    return a


def state_derivative_3d(x: Any, u: Any, params: ModelParams3d | None = None, current=None) -> np.ndarray:
    """Taut-tether derivative of 3D states ``(18,)`` or ``(n, 18)`` under inputs ``(6,)`` or ``(n, 6)``."""
    params = ModelParams3d() if params is None else params
    x = _checked(x, N_STATE_3D, "x")
    u = _checked(u, N_INPUT_3D, "u")
    if np.any(x[..., 1] <= 0.0):
        raise ValueError("x: tether radius r must be > 0")
    return join(taut_rhs_3d(split(x), split(u), params.view(current), NUMPY_OPS))


def output_map_3d(x: Any) -> np.ndarray:
    """``y = (x, y, d, X, Y)`` for 3D states ``(..., 18)`` [m]."""
    return join(output_3d(split(np.asarray(x, dtype=float)), NUMPY_OPS))


def rest_state_3d(y0: Sequence[float], params: ModelParams3d | None = None) -> np.ndarray:
    """The 3D state at rest with the UUV at ``(x, y, d)`` and the vessel at ``(X, Y)``: taut, at the trim of
    straight below (``y0 = (x, y, d, X, Y)`` [m])."""
    params = ModelParams3d() if params is None else params
    state = np.zeros(N_STATE_3D)
    state[:6] = joints_at_3d(y0)
    state[12:] = params.gravity_trim()
    return state


def joints_at_3d(y: Sequence[float]) -> tuple[float, ...]:
    """The joints ``(theta, r, l, X, phi, Y)`` that put the UUV at ``y = (x, y, d, X, Y)`` with a taut
    tether (``l = r``): the inverse of :func:`output_3d` [rad, m]."""
    x_uuv, y_uuv, depth, X, Y = (float(v) for v in y)
    if not depth > 0.0:
        raise ValueError(f"the UUV must be below the surface (d > 0), got d = {depth}")
    r = math.sqrt((X - x_uuv) ** 2 + (y_uuv - Y) ** 2 + depth ** 2)
    return math.atan2(X - x_uuv, depth), r, r, X, math.asin((y_uuv - Y) / r), Y
