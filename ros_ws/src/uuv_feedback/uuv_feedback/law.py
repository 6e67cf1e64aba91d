"""The saturated PD feedback law around the nominal trajectory (paper eq. ex_linear_FB).

``mu = sat(u_ff + K (x_nom - x))`` with ``K = (K_P  K_D  0)``: proportional on
the joints ``q = (theta, r, l, X)``, derivative on ``q_dot``, nothing on the
force states. One definition serves the feedback node (numpy), the planner's
closed-loop rollouts (CasADi) and the Monte Carlo (batched numpy).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from uuv_msgs_py.layout import N_INPUT, N_JOINT

from uuv_sim.mission import FeedbackGains  # the gains live with the mission that names them
from uuv_sim.model import NUMPY_OPS, SCALAR_OPS, ModelParams, Ops, join, saturate_inputs, split


class FeedbackLaw:
    """``mu(x, t) = sat(u_ff(t) + K_P (q_nom - q) + K_D (q_dot_nom - q_dot))``."""

    def __init__(self, gains: FeedbackGains = FeedbackGains(), params: ModelParams = ModelParams()):
        self.gains = gains
        self.params = params

    def components(self, u_ff: Sequence, x_nom: Sequence, x: Sequence, ops: Ops) -> list:
        """The law on components (floats, numpy rows or CasADi symbols)."""
        kp, kd = self.gains.kp, self.gains.kd
        v = [
            u_ff[i] + kp[i] * (x_nom[i] - x[i]) + kd[i] * (x_nom[N_JOINT + i] - x[N_JOINT + i])
            for i in range(N_INPUT)
        ]
        return saturate_inputs(v, self.params, ops)

    def __call__(self, u_ff: Any, x_nom: Any, x: Any) -> np.ndarray:
        """numpy: ``u_ff (..., 4)``, ``x_nom, x (..., 12)`` -> ``mu (..., 4)`` [N]."""
        u_ff, x_nom, x = (np.asarray(a, dtype=float) for a in (u_ff, x_nom, x))
        if u_ff.ndim == x_nom.ndim == x.ndim == 1:  # one state (the feedback node): floats are faster
            return np.array(self.components(u_ff.tolist(), x_nom.tolist(), x.tolist(), SCALAR_OPS))
        return join(self.components(split(u_ff), split(x_nom), split(x), NUMPY_OPS))
