"""Statistical statements about a plan from fresh closed-loop samples (issue 14's certification).

A plan's validation rolls it out on ``n`` fresh sampled plants and counts
the ``k`` that collide. The one-sided Clopper–Pearson bound turns that count
into a statement that holds whatever the true collision probability ``p`` is:
with probability at least ``1 - beta`` over the fresh draw, ``p`` is at most
:func:`clopper_pearson_upper` ``(k, n, beta)``. It is exact, not asymptotic,
and conservative: its coverage is ``>= 1 - beta`` at every ``p``.
"""
from __future__ import annotations

import math

from scipy import stats


def clopper_pearson_upper(events: int, n: int, beta: float) -> float:
    """The one-sided ``1 - beta`` upper confidence bound on a Bernoulli probability from ``events`` of ``n``.

    It is the ``p_u`` with ``P(Binomial(n, p_u) <= events) = beta``, the
    ``1 - beta`` quantile of ``Beta(events + 1, n - events)``; 1 when every
    trial was an event. ``0 <= events <= n``, ``n >= 1``, ``0 < beta < 1``.
    """
    for name, value in (("events", events), ("n", n)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be a whole number, got {value!r}")
    if not (n >= 1 and 0 <= events <= n):
        raise ValueError(f"need 0 <= events <= n and n >= 1, got events {events}, n {n}")
    if not (isinstance(beta, (int, float)) and math.isfinite(beta) and 0.0 < beta < 1.0):
        raise ValueError(f"beta must be in (0, 1), got {beta!r}")
    if events == n:
        return 1.0
    return float(stats.beta.ppf(1.0 - beta, events + 1, n - events))
