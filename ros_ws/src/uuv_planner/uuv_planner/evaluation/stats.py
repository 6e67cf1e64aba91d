"""Statistics of the comparison (paper §4.2, and what a reviewer asks beyond it).

- the paper's test: :func:`one_sided_ttest` (Student, unpaired, as MATLAB's ``ttest2``) in :func:`summary_rows`;
- paired on shared plants: :func:`paired_difference` (the paired t, with its interval) and
  :func:`wilcoxon_signed_rank` as a check that assumes no normality; unpaired: :func:`welch_t`;
- a family of tests: :func:`holm` (Holm–Bonferroni adjusted p-values);
- intervals: :func:`mean_interval` (Student t on a mean), :func:`clopper_pearson` (exact, on a rate
  of independent trials), :func:`clustered_rate_interval` (a bootstrap over locations, for a rate
  whose events cluster by location, as collisions do).

scipy computes every distribution here; Holm and the clustered bootstrap are written out because
scipy has neither. docs/reproduction.md, "Statistics", says which table uses which.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

ALTERNATIVES = ("two-sided", "less", "greater")


@dataclass(frozen=True)
class Interval:
    """An estimate and its confidence interval: ``low <= estimate <= high`` at ``confidence``; ``n``:
    the values (or trials) behind it."""

    estimate: float
    low: float
    high: float
    confidence: float
    n: int


def _confidence(confidence: float) -> float:
    if not (isinstance(confidence, (int, float)) and 0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    return float(confidence)


def _alternative(alternative: str) -> str:
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative must be one of {ALTERNATIVES}, got {alternative!r}")
    return alternative


def _finite_1d(values, name: str = "values") -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a non-empty 1-D array of finite numbers, got shape {v.shape}")
    return v


def mean_interval(values, confidence: float = 0.95) -> Interval:
    """The mean of ``values`` and its two-sided Student-t interval (``n - 1`` degrees of freedom).

    One value: the interval is NaN; constant values: the interval is that value.
    """
    v, confidence = _finite_1d(values), _confidence(confidence)
    mean = float(v.mean())
    if v.size < 2:
        return Interval(mean, math.nan, math.nan, confidence, 1)
    half = float(stats.t.ppf(0.5 + confidence / 2.0, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return Interval(mean, mean - half, mean + half, confidence, int(v.size))


def _events(events: int, n: int) -> None:
    for name, value in (("events", events), ("n", n)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"{name} must be a whole number, got {value!r}")
    if not (n >= 1 and 0 <= events <= n):
        raise ValueError(f"need 0 <= events <= n and n >= 1, got events {events}, n {n}")


def clopper_pearson(events: int, n: int, confidence: float = 0.95) -> Interval:
    """The rate ``events / n`` and its exact two-sided Clopper–Pearson interval (independent trials).

    ``[B(a/2; k, n-k+1), B(1-a/2; k+1, n-k)]`` with ``a = 1 - confidence`` and ``B`` the beta
    quantile; 0 and 1 at the ends. Its coverage is at least ``confidence`` at every rate.
    """
    _events(events, n)
    confidence = _confidence(confidence)
    ci = stats.binomtest(int(events), int(n)).proportion_ci(confidence, method="exact")
    return Interval(events / n, float(ci.low), float(ci.high), confidence, int(n))


def clustered_rate_interval(events, trials, rng: np.random.Generator, confidence: float = 0.95,
                            resamples: int = 10_000) -> Interval:
    """A rate whose events cluster, ``sum(events) / sum(trials)``, with a bootstrap interval over clusters.

    ``events[j]``, ``trials[j]``: cluster ``j``'s events and trials (a location's collided plants and
    its plants). Each of ``resamples`` resamples draws as many clusters as there are, with
    replacement, and takes their pooled rate; the interval is the resamples' two-sided percentile
    interval at ``confidence``. Plants of one location share its obstacle and its plan, so they
    are not independent: this interval widens with the clustering that Clopper–Pearson ignores.
    A one-sided ``1 - b`` upper bound is the ``high`` of ``confidence = 1 - 2 b``.
    """
    e = np.asarray(events, dtype=float)
    t = np.asarray(trials, dtype=float)
    if e.ndim != 1 or e.shape != t.shape or e.size == 0:
        raise ValueError(f"events and trials must be equally long 1-D arrays, got {e.shape} and {t.shape}")
    if not (np.all(np.isfinite(e)) and np.all(t >= 1) and np.all(e >= 0) and np.all(e <= t)):
        raise ValueError("every cluster needs trials >= 1 and 0 <= events <= trials")
    confidence = _confidence(confidence)
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 1:
        raise ValueError(f"resamples must be a whole number >= 1, got {resamples!r}")
    picks = rng.integers(0, e.size, size=(resamples, e.size))
    rates = e[picks].sum(axis=1) / t[picks].sum(axis=1)
    low, high = np.quantile(rates, [0.5 - confidence / 2.0, 0.5 + confidence / 2.0])
    return Interval(float(e.sum() / t.sum()), float(low), float(high), confidence, int(t.sum()))


def wilcoxon_signed_rank(ours, other, alternative: str = "two-sided") -> float:
    """p-value of the Wilcoxon signed-rank test on the paired differences ``ours - other`` (scipy's
    ``wilcoxon``, zero differences dropped): the paired t's check without its normality. Every
    difference zero: p = 1."""
    a, b = _finite_1d(ours, "ours"), _finite_1d(other, "other")
    if a.shape != b.shape:
        raise ValueError(f"need paired samples of one length, got {a.size} and {b.size}")
    if np.all(a == b):
        return 1.0
    return float(stats.wilcoxon(a, b, alternative=_alternative(alternative)).pvalue)


def welch_t(ours, other, alternative: str = "two-sided") -> float:
    """p-value of Welch's unequal-variance t-test of ``mean(ours)`` against ``mean(other)`` (scipy's
    ``ttest_ind(equal_var=False)``): for samples that share no plants."""
    a, b = _finite_1d(ours, "ours"), _finite_1d(other, "other")
    if a.size < 2 or b.size < 2:
        return math.nan
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        d = a.mean() - b.mean()
        return {"two-sided": float(d == 0), "less": float(d >= 0), "greater": float(d <= 0)}[_alternative(alternative)]
    return float(stats.ttest_ind(a, b, equal_var=False, alternative=_alternative(alternative)).pvalue)


def holm(p_values) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values of one family of tests, in the order given.

    The ``i``-th smallest of the ``m`` p-values is multiplied by ``m - i + 1`` (``i`` from 1), the
    products made non-decreasing in that order and capped at 1: reject where the adjusted p is
    below the level, and the chance of any false rejection in the family stays below it. NaN
    entries (a test that could not be made) stay NaN and do not count in ``m``.
    """
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1:
        raise ValueError(f"p-values must be 1-D, got shape {p.shape}")
    valid = ~np.isnan(p)
    if np.any((p[valid] < 0) | (p[valid] > 1)):
        raise ValueError("p-values must lie in [0, 1]")
    out = np.full(p.shape, np.nan)
    index = np.flatnonzero(valid)
    order = index[np.argsort(p[index], kind="stable")]
    m = order.size
    adjusted = np.minimum(1.0, np.maximum.accumulate(p[order] * (m - np.arange(m))))
    out[order] = adjusted
    return out

from ..methods import DEFAULT


def one_sided_ttest(ours: np.ndarray, other: np.ndarray) -> float:
    """p-value of H1: mean(ours) < mean(other) (Student's two-sample t-test, equal variances).

    The paper's test (MATLAB ttest2 defaults). Degenerate samples, both
    constant: p = 0 if ours is lower, else 1 (scipy returns NaN there).
    """
    ours = np.asarray(ours, dtype=float)
    other = np.asarray(other, dtype=float)
    if ours.size < 2 or other.size < 2:
        return math.nan
    if np.ptp(ours) == 0 and np.ptp(other) == 0:
        return 0.0 if ours.mean() < other.mean() else 1.0
    return float(stats.ttest_ind(ours, other, equal_var=True, alternative="less").pvalue)


def paired_difference(ours: np.ndarray, other: np.ndarray, confidence: float = 0.95,
                      alternative: str = "two-sided") -> dict:
    """``ours - other`` on paired values (the same locations, the same plants): its mean, the
    two-sided Student-t interval at ``confidence``, and the p-value of a zero mean against
    ``alternative`` (``less``: ours lower; scipy's ``ttest_rel``).

    Pairing removes the locations' spread, which is most of it: two methods flown on the same
    plants differ far less than locations do. Fewer than two pairs: interval and p are NaN; a
    constant difference: the interval is that value and p is 0 where it lies in the alternative's
    direction, else 1.
    """
    alternative = _alternative(alternative)
    ours, other = np.asarray(ours, dtype=float), np.asarray(other, dtype=float)
    if ours.ndim != 1 or ours.shape != other.shape or ours.size == 0:
        raise ValueError(f"need two equally long 1-D samples, got shapes {ours.shape} and {other.shape}")
    d = ours - other
    if not np.all(np.isfinite(d)):
        raise ValueError("every pair must be finite")
    mean = float(d.mean())
    if d.size < 2:
        return {"mean": mean, "low": math.nan, "high": math.nan, "p": math.nan, "pairs": int(d.size)}
    if np.ptp(d) == 0:
        in_direction = {"two-sided": mean != 0, "less": mean < 0, "greater": mean > 0}[alternative]
        return {"mean": mean, "low": mean, "high": mean, "p": 0.0 if in_direction else 1.0, "pairs": int(d.size)}
    low, high = stats.ttest_rel(ours, other).confidence_interval(confidence)
    p = stats.ttest_rel(ours, other, alternative=alternative).pvalue
    return {"mean": mean, "low": float(low), "high": float(high), "p": float(p), "pairs": int(d.size)}


def paired_family(pairs, confidence: float = 0.95) -> list[dict]:
    """One family of paired comparisons, ``pairs`` a sequence of ``(ours, other)``: each pair's
    :func:`paired_difference` (two-sided), its Wilcoxon signed-rank p (``p_wilcoxon``), and both
    p-values Holm-adjusted over the whole family (``p_holm``, ``p_wilcoxon_holm``)."""
    tests = []
    for ours, other in pairs:
        test = paired_difference(ours, other, confidence)
        test["p_wilcoxon"] = wilcoxon_signed_rank(ours, other)
        tests.append(test)
    for key in ("p", "p_wilcoxon"):
        for test, adjusted in zip(tests, holm([t[key] for t in tests])):
            test[f"{key}_holm"] = float(adjusted)
    return tests


REFERENCE = DEFAULT  # every method is tested against the paper's


def summary_rows(per_location: dict, methods, eps_values, metrics, reference: str = REFERENCE,
                 significance: float = 0.05) -> list[dict]:
    """One row per (eps, method): mean and std (ddof 1) over locations, and the test against ``reference``.

    ``per_location[(method, eps, metric)]`` holds one value per location,
    each already the mean over that location's sampled plants (the paper
    averages plants within a location, then compares locations).
    """
    rows = []
    for e in eps_values:
        for m in methods:
            row = {"method": m, "eps": e}
            for metric in metrics:
                v = np.asarray(per_location[(m, e, metric)], dtype=float)
                row[f"{metric}_mean"] = float(v.mean())
                row[f"{metric}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
                if m != reference and reference in methods:
                    p = one_sided_ttest(per_location[(reference, e, metric)], v)
                    row[f"{metric}_p"] = p
                    row[f"{metric}_significant"] = bool(p < significance)
            rows.append(row)
    return rows
