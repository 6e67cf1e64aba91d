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
