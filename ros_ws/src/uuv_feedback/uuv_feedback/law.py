"""The saturated feedback law around the nominal trajectory (paper eq. ex_linear_FB, plus an integral).

``mu = sat(u_ff + F_I + K (x_nom - x))`` with ``K = (K_P  K_D  0)``:
proportional on the joints ``q = (theta, r, l, X)``, derivative on
``q_dot``, nothing on the force states. ``F_I`` is the law's integral state
[N], one per input, zero for the paper's PD (``ki = 0``, the default of
:class:`FeedbackGains`):

    F_I(k+1) = bound(F_I(k) + dt * K_I clip(q_nom - q)),

with the error clipped to ``integral_error_clip`` and ``F_I`` bounded by
``integral_limit_fraction`` of each actuator's bound, both by the model's
smooth saturation (:func:`uuv_sim.model.saturate`: the identity inside, so
CasADi differentiates it). One definition serves the feedback node (numpy),
the planner's closed-loop rollouts (CasADi, where ``F_I`` is a sample's
state next to the plant's) and the Monte Carlo (batched numpy,
:class:`IntegratingLaw`).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from uuv_sim.mission import FeedbackGains  # the gains live with the mission that names them
from uuv_sim.model import NUMPY_OPS, SCALAR_OPS, ModelParams, Ops, join, saturate, saturate_inputs, split
from uuv_sim.model3d import ModelParams3d, saturate_inputs_3d


class FeedbackLaw:
    """``mu(x, t) = sat(u_ff(t) + F_I + K_P (q_nom - q) + K_D (q_dot_nom - q_dot))``.

    With :class:`~uuv_sim.model3d.ModelParams3d` it is the same law on the 3D model's six joints and
    inputs (planar gains are lifted by :meth:`FeedbackGains.in_3d`).
    """

    def __init__(self, gains: FeedbackGains = FeedbackGains(), params: ModelParams | ModelParams3d = ModelParams()):
        three_d = isinstance(params, ModelParams3d)
        if three_d:
            gains = gains.in_3d()
        elif gains.joints != len(params.u_min_n):
            raise ValueError(f"planar gains have {len(params.u_min_n)} entries per joint, got {gains.joints}")
        self.gains = gains
        self.params = params
        #: joints (= inputs) of the law's model: 4 planar, 6 in 3D
        self.n_joint = gains.joints
        self._saturate = saturate_inputs_3d if three_d else saturate_inputs
        bound = np.maximum(np.abs(np.asarray(params.u_min_n)), np.abs(np.asarray(params.u_max_n)))
        #: ``|F_I|`` bound per input [N]; zero where ``ki`` is zero (that input integrates nothing)
        self.integral_bound_n = tuple(float(b) for b in np.where(np.asarray(gains.ki) > 0.0,
                                                                  gains.integral_limit_fraction * bound, 0.0))

    @property
    def has_integral(self) -> bool:
        return self.gains.has_integral

    def components(self, u_ff: Sequence, x_nom: Sequence, x: Sequence, ops: Ops, integral: Sequence | None = None
                   ) -> list:
        """The law on components (floats, numpy rows or CasADi symbols); ``integral``: ``F_I`` [N] or ``None``."""
        kp, kd, n = self.gains.kp, self.gains.kd, self.n_joint
        v = [
            u_ff[i] + kp[i] * (x_nom[i] - x[i]) + kd[i] * (x_nom[n + i] - x[n + i])
            for i in range(n)
        ]
        if integral is not None:
            v = [v[i] + integral[i] for i in range(n)]
        return self._saturate(v, self.params, ops)

    def integral_step(self, integral: Sequence, x_nom: Sequence, x: Sequence, dt_s: Any, ops: Ops) -> list:
        """``F_I`` after ``dt_s`` seconds at the state ``x`` against ``x_nom`` (components)."""
        ki, clip, soft = self.gains.ki, self.gains.integral_error_clip, self.params.sat_softness
        out = []
        for i in range(self.n_joint):
            bound = self.integral_bound_n[i]
            if bound == 0.0:
                out.append(integral[i] * 0.0)
                continue
            error = saturate(x_nom[i] - x[i], -clip, clip, soft, ops)
            out.append(saturate(integral[i] + dt_s * ki[i] * error, -bound, bound, soft, ops))
        return out

    def __call__(self, u_ff: Any, x_nom: Any, x: Any, integral: Any = None) -> np.ndarray:
        """numpy: ``u_ff (..., 4)``, ``x_nom, x (..., 12)``, ``integral (..., 4)`` or ``None`` -> ``mu (..., 4)`` [N]."""
        u_ff, x_nom, x = (np.asarray(a, dtype=float) for a in (u_ff, x_nom, x))
        if u_ff.ndim == x_nom.ndim == x.ndim == 1:  # one state (the feedback node): floats are faster
            f = None if integral is None else np.asarray(integral, dtype=float).tolist()
            return np.array(self.components(u_ff.tolist(), x_nom.tolist(), x.tolist(), SCALAR_OPS, f))
        f = None if integral is None else split(np.asarray(integral, dtype=float))
        return join(self.components(split(u_ff), split(x_nom), split(x), NUMPY_OPS, f))


class IntegratingLaw:
    """The law with its integral state, for one vehicle or a batch.

    ``command(u_ff, x_nom, x)`` applies the law with the current ``F_I``;
    ``advance(x_nom, x, dt_s)`` integrates the error of that same step (the
    order of the planner's rollouts: the command of step ``k`` uses
    ``F_I(k)``). ``step(u_ff, x_nom, x, t_s)`` does both on a stream of
    time-stamped states: it first integrates the previous state's error over
    the time since it (at most ``MAX_STEP_S``: a pause is not integrated),
    then commands. ``integral_n`` is ``(4,)`` or ``(n, 4)`` [N].
    """

    MAX_STEP_S = 0.1

    def __init__(self, law: FeedbackLaw, integral_n: Any = None):
        self.law = law
        self.integral_n = np.zeros(law.n_joint) if integral_n is None else np.array(integral_n, dtype=float)
        self._last: tuple | None = None  # (t_s, x_nom, x) of the previous step

    def step(self, u_ff: Any, x_nom: Any, x: Any, t_s: float) -> np.ndarray:
        if self._last is not None:
            t_prev, x_nom_prev, x_prev = self._last
            if np.shape(x_prev) == np.shape(x):
                self.advance(x_nom_prev, x_prev, min(max(t_s - t_prev, 0.0), self.MAX_STEP_S))
        self._last = (t_s, np.array(x_nom, dtype=float), np.array(x, dtype=float))
        return self.command(u_ff, x_nom, x)

    def command(self, u_ff: Any, x_nom: Any, x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        shape = x.shape[:-1] + (self.law.n_joint,)
        if np.shape(self.integral_n) != shape:
            self.integral_n = np.broadcast_to(self.integral_n, shape).copy()
        return self.law(u_ff, x_nom, x, self.integral_n if self.law.has_integral else None)

    def advance(self, x_nom: Any, x: Any, dt_s: float) -> None:
        if not self.law.has_integral or dt_s <= 0.0:
            return
        x_nom, x = np.asarray(x_nom, dtype=float), np.asarray(x, dtype=float)
        if x.ndim == 1:
            self.integral_n = np.array(self.law.integral_step(self.integral_n.tolist(), x_nom.tolist(), x.tolist(),
                                                              dt_s, SCALAR_OPS))
        else:
            x_nom = np.broadcast_to(x_nom, x.shape)
            self.integral_n = join(self.law.integral_step(split(self.integral_n), split(x_nom), split(x), dt_s,
                                                          NUMPY_OPS))
