"""Statistics of the comparison (paper §4.2): per-location means, their spread, one-sided t-tests via scipy."""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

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


def paired_difference(ours: np.ndarray, other: np.ndarray, confidence: float = 0.95) -> dict:
    """``ours - other`` on paired values (the same locations, the same plants): its mean, the
    two-sided Student-t interval at ``confidence``, and the two-sided p-value of a zero mean
    (scipy's ``ttest_rel``).

    Pairing removes the locations' spread, which is most of it: two methods flown on the same
    plants differ far less than locations do. Fewer than two pairs: interval and p are NaN; a
    constant difference: the interval is that value and p is 0 (or 1 if it is 0).
    """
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
        return {"mean": mean, "low": mean, "high": mean, "p": 1.0 if mean == 0 else 0.0, "pairs": int(d.size)}
    test = stats.ttest_rel(ours, other)
    low, high = test.confidence_interval(confidence)
    return {"mean": mean, "low": float(low), "high": float(high), "p": float(test.pvalue), "pairs": int(d.size)}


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
