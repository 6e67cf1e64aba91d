"""Conditional value at risk (Rockafellar–Uryasev) and the smooth sup used in the NLP.

For samples ``v_1..v_n`` with equal weights,
``CVaR_alpha(v) = inf_s  s + 1/(alpha n) sum_i max(v_i - s, 0)``: the mean of
the worst ``alpha`` fraction. With ``alpha n < 1`` it is the maximum.
"""
from __future__ import annotations

import math

import numpy as np

from uuv_sim.uncertainty import check_alpha


def ru_objective(values: np.ndarray, s: float, alpha: float) -> float:
    """The Rockafellar–Uryasev function ``s + 1/(alpha n) sum max(v - s, 0)``."""
    values = np.asarray(values, dtype=float)
    return float(s + np.maximum(values - s, 0.0).sum() / (alpha * values.size))


def cvar(values: np.ndarray, alpha: float) -> tuple[float, float]:
    """Exact empirical ``(CVaR_alpha, VaR_alpha)`` of equally weighted samples.

    The RU function is convex and piecewise linear in ``s`` with kinks at the
    samples, so its minimum is attained at the ``ceil(alpha n)``-th largest
    sample (the VaR); the sort gives it in closed form.
    """
    alpha = check_alpha(alpha)
    v = np.sort(np.asarray(values, dtype=float).ravel())[::-1]
    if v.size == 0:
        raise ValueError("cvar needs at least one sample")
    if not np.all(np.isfinite(v)):
        return math.inf, math.inf
    tail = alpha * v.size
    k = min(int(math.ceil(tail - 1e-12)), v.size)  # samples (partly) in the tail
    var = float(v[k - 1])
    return ru_objective(v, var, alpha), var


def smooth_sup_error_bound(n_terms: int, sharpness_per_m: float) -> float:
    """``0 <= smooth_sup - max <= ln(n) / sharpness`` for the log-sum-exp below [m]."""
    return math.log(n_terms) / sharpness_per_m


def smooth_sup(values: np.ndarray, sharpness_per_m: float, weights: np.ndarray | None = None, axis=-1):
    """Log-sum-exp upper bound of ``max(values)`` (numpy twin of the NLP's expression).

    ``max + ln(sum_k w_k exp(beta (v_k - max))) / beta`` with 0/1 weights ``w``
    selecting the active time steps.
    """
    values = np.asarray(values, dtype=float)
    w = np.ones_like(values) if weights is None else np.broadcast_to(weights, values.shape)
    masked = np.where(w > 0, values, -np.inf)
    top = masked.max(axis=axis, keepdims=True)
    total = (w * np.exp(sharpness_per_m * (masked - top))).sum(axis=axis, keepdims=True)  # masked: no overflow
    return np.squeeze(top + np.log(total) / sharpness_per_m, axis=axis)
