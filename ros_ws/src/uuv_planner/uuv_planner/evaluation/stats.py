"""Statistics of the comparison (paper §4.2): one-sided two-sample t-tests via scipy."""
from __future__ import annotations

import math

import numpy as np
from scipy import stats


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
