"""Statistical statements about a plan from fresh closed-loop samples (docs/certification.md).

A plan's validation rolls it out on ``n`` fresh sampled plants and counts
the ``k`` that collide. The one-sided Clopper–Pearson bound turns that count
into a statement that holds whatever the true collision probability ``p`` is:
with probability at least ``1 - beta`` over the fresh draw, ``p`` is at most
:func:`clopper_pearson_upper` ``(k, n, beta)``. It is exact, not asymptotic,
and conservative: its coverage is ``>= 1 - beta`` at every ``p``.

Certification (:class:`CertifyConfig`, :meth:`uuv_planner.planner.Planner.certify`)
validates a plan on fresh samples and, while the bound is above the risk
target, re-solves with a margin on every sampled obstacle, on the same
sampled models, and validates again on a fresh draw. Its result is a
:class:`Certification`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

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


STATUS_CERTIFIED = "certified"
# The id of certification's own random stream beside a node's planning seed, ``[rng_seed,
# CERTIFICATION_STREAM]``: certifying draws nothing from the samples' stream, so turning it on changes
# no plan. The value is part of every recorded run's reproducibility; do not change it.
CERTIFICATION_STREAM = 14
STATUS_UNCERTIFIED = "uncertified"
# how the margin is searched (CertifyConfig.search)
SEARCHES = ("bisect", "step")


@dataclass(frozen=True)
class CertifyConfig:
    """How a plan is certified: validated on fresh samples, and tightened until its bound holds.

    Attributes:
        validation_samples: fresh closed-loop plants ``M`` drawn per round.
        beta: ``1 -`` the confidence of the final statement. It is split
            evenly over ``max_rounds`` (Bonferroni): every round's bound is at
            ``beta / max_rounds``, so all of them hold together with probability
            ``>= 1 - beta``, and so does the one reported, whichever round it is.
        risk_target: the collision probability the bound must reach; the
            paper's CVaR level alpha (0.02) by default.
        max_rounds: validations at most, the first plan's included.
        first_margin_m: the first margin added to every sampled obstacle's
            radius in the re-solve [m]; doubled until a plan certifies, then
            bisected toward the smallest margin that does (less margin, less energy).
            A margin that leaves no feasible plan before then is a ceiling: the
            search bisects between the last feasible margin and it.
        max_margin_m: the largest margin tried [m].
        search: ``bisect`` (the margin doubled, then bisected, as above) or ``step``: a search that
            fits a replan's tick. From the plan's own margin (the one carried from the last
            certified replan), it climbs by ``step_m`` until a plan certifies; a plan certified at
            its carried margin ``m > 0`` with a bound of at most half the target tries
            ``m - step_m`` once. It needs 1–2 rounds on a replan whose margin was right, and keeps
            the first certified margin in steps of ``step_m`` from the carried one.
        step_m: ``step``'s margin step [m].
        budget_s: wall time for all rounds, solves and validations [s]; the default, 1e9, is none: the
            rounds alone end a certification, so it is reproducible from its seed on any machine
            (the planner node on the wall clock gives it what is left of its compute budget).
    """

    validation_samples: int = 2000
    beta: float = 0.05
    risk_target: float = 0.02
    max_rounds: int = 5
    first_margin_m: float = 0.1
    max_margin_m: float = 1.0
    budget_s: float = 1e9
    search: str = "bisect"
    step_m: float = 0.05

    def __post_init__(self) -> None:
        if isinstance(self.validation_samples, bool) or not isinstance(self.validation_samples, int) \
                or self.validation_samples < 1:
            raise ValueError(f"validation_samples must be a whole number >= 1, got {self.validation_samples!r}")
        for name in ("beta", "risk_target"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < 1.0):
                raise ValueError(f"{name} must be in (0, 1), got {value!r}")
        if isinstance(self.max_rounds, bool) or not isinstance(self.max_rounds, int) or self.max_rounds < 1:
            raise ValueError(f"max_rounds must be a whole number >= 1, got {self.max_rounds!r}")
        if not (math.isfinite(self.first_margin_m) and 0.0 < self.first_margin_m <= self.max_margin_m
                and math.isfinite(self.max_margin_m)):
            raise ValueError(f"need 0 < first_margin_m <= max_margin_m, got {self.first_margin_m!r}, "
                             f"{self.max_margin_m!r}")
        if not (math.isfinite(self.budget_s) and self.budget_s > 0.0):
            raise ValueError(f"budget_s must be > 0, got {self.budget_s!r}")
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {SEARCHES}, got {self.search!r}")
        if not (isinstance(self.step_m, (int, float)) and math.isfinite(self.step_m)
                and 0.0 < self.step_m <= self.max_margin_m):
            raise ValueError(f"need 0 < step_m <= max_margin_m, got {self.step_m!r}")
        # the best possible bound, no collision in M samples, must be able to reach the target
        if clopper_pearson_upper(0, self.validation_samples, self.beta_per_round) > self.risk_target:
            raise ValueError(f"{self.validation_samples} samples cannot certify {self.risk_target} at "
                             f"beta {self.beta} over {self.max_rounds} rounds, even with no collision")

    @property
    def beta_per_round(self) -> float:
        return self.beta / self.max_rounds


@dataclass(frozen=True)
class Certification:
    """What a certification established about the plan it kept.

    Attributes:
        status: ``certified`` (bound <= risk target) or ``uncertified``.
        certified_collision_bound: with probability ``>= 1 - beta``, the
            plan's P(collision) on the planner's uncertainty is at most this.
        validation_collision_rate: the collided share of that plan's fresh samples.
        margin_m: the obstacle margin the kept plan was solved with [m].
        n_samples_used: the SAA's sampled models N of the kept plan.
        rounds: validations made (each a fresh draw of ``validation_samples``).
        time_s: wall time of the certification, solves and validations [s].
        beta, risk_target: the statement's terms.
    """

    status: str
    certified_collision_bound: float
    validation_collision_rate: float
    margin_m: float
    n_samples_used: int
    rounds: int
    time_s: float
    beta: float
    risk_target: float

    @property
    def certified(self) -> bool:
        return self.status == STATUS_CERTIFIED

    def summary(self) -> dict:
        return {
            "certification": self.status,
            "certified_collision_bound": self.certified_collision_bound,
            "validation_collision_rate": self.validation_collision_rate,
            "margin_m": self.margin_m,
            "n_samples_used": self.n_samples_used,
            "certification_rounds": self.rounds,
            "certification_time_s": self.time_s,
            "certification_beta": self.beta,
            "risk_target": self.risk_target,
        }
