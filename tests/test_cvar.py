"""CVaR (Rockafellar–Uryasev) and the smooth sup, against their definitions."""
import numpy as np
import pytest

from uuv_planner.cvar import check_alpha, cvar, ru_objective, smooth_sup, smooth_sup_error_bound


def brute_force_cvar(values, alpha):
    grid = np.concatenate([values, np.linspace(values.min() - 1, values.max() + 1, 20001)])
    return min(ru_objective(values, s, alpha) for s in grid)


@pytest.mark.parametrize("n, alpha", [(10, 0.02), (50, 0.02), (200, 0.02), (7, 0.3), (1000, 0.05), (3, 1.0)])
def test_cvar_equals_its_definition(rng, n, alpha):
    values = rng.normal(size=n) ** 3
    c, var = cvar(values, alpha)
    assert c == pytest.approx(brute_force_cvar(values, alpha), abs=1e-9)
    assert ru_objective(values, var, alpha) == pytest.approx(c, abs=1e-12)
    if alpha * n <= 1:
        assert c == pytest.approx(values.max())  # the worst sample
    if alpha == 1.0:
        assert c == pytest.approx(values.mean())
    worst = np.sort(values)[::-1][: int(alpha * n)]
    if alpha * n == int(alpha * n) and alpha * n >= 1:
        assert c == pytest.approx(worst.mean())  # mean of the worst alpha fraction


def test_smooth_sup_is_a_bounded_upper_bound(rng):
    values = rng.normal(size=(50, 300))
    for beta in (10.0, 40.0, 200.0):
        s = smooth_sup(values, beta)
        gap = s - values.max(axis=1)
        assert np.all(gap >= 0) and np.all(gap <= smooth_sup_error_bound(300, beta) + 1e-12)
    mask = np.zeros(300)
    mask[:100] = 1.0
    assert np.all(smooth_sup(values, 40.0, mask) >= values[:, :100].max(axis=1))


def test_cvar_of_known_samples():
    values = np.array([0.0, 1.0, 2.0, 3.0, 10.0])
    assert cvar(values, 0.2) == (10.0, 10.0)  # alpha n = 1: the worst sample
    assert cvar(values, 0.4) == (6.5, 3.0)  # the mean of the worst two; VaR is the second worst
    c, var = cvar(values, 0.3)  # alpha n = 1.5: all of the worst, half of the second
    assert var == 3.0 and c == pytest.approx((10.0 + 0.5 * 3.0) / 1.5)
    assert cvar(values, 1.0)[0] == pytest.approx(values.mean())
    assert cvar(np.array([1.0, np.inf]), 0.5) == (np.inf, np.inf)
    with pytest.raises(ValueError, match="^cvar needs at least one sample$"):
        cvar(np.array([]), 0.5)


@pytest.mark.parametrize("alpha", [0.0, -0.1, 1.5, float("nan")])
def test_bad_alpha_is_refused(alpha):
    with pytest.raises(ValueError, match=r"^alpha \(the CVaR level\) must be in \(0, 1\], got"):
        check_alpha(alpha)
    assert check_alpha(1) == 1.0 and isinstance(check_alpha(1), float)


def test_ru_objective_is_minimal_at_the_var(rng):
    values = rng.normal(size=40)
    c, var = cvar(values, 0.1)
    for s in (var - 0.3, var - 1e-3, var + 1e-3, var + 0.3):
        assert ru_objective(values, s, 0.1) >= c - 1e-12
    assert ru_objective(values, var, 0.1) == pytest.approx(c, abs=1e-12)
    assert ru_objective(values, 0.5, 0.25) == pytest.approx(0.5 + np.maximum(values - 0.5, 0).sum() / 10.0)


def test_smooth_sup_of_known_values():
    values = np.array([[0.0, 0.0], [1.0, 0.0]])
    beta = 10.0
    expected = np.array([np.log(2.0) / beta, 1.0 + np.log(1.0 + np.exp(-beta)) / beta])
    assert np.allclose(smooth_sup(values, beta), expected, rtol=1e-14)
    assert smooth_sup_error_bound(2, beta) == pytest.approx(np.log(2.0) / beta)
    # masked steps do not count, even when they hold the largest value
    assert smooth_sup(np.array([5.0, 1.0, 1.0]), beta, np.array([0.0, 1.0, 1.0])) == pytest.approx(
        1.0 + np.log(2.0) / beta)


def test_smooth_sup_works_row_by_row_without_underflow():
    values = np.array([[0.0, 0.0], [100.0, 100.0]])  # rows far apart: each is shifted by its own max
    assert np.allclose(smooth_sup(values, 40.0), [np.log(2) / 40.0, 100.0 + np.log(2) / 40.0])
    masked = smooth_sup(np.array([50.0, 1.0, 1.0]), 1000.0, np.array([0.0, 1.0, 1.0]))
    assert masked == pytest.approx(1.0 + np.log(2.0) / 1000.0)  # a masked step does not even shift
    assert smooth_sup(np.zeros((1, 5)), 40.0).shape == (1,)
    columns = smooth_sup(np.array([[0.0, 100.0], [0.0, 100.0]]), 40.0, axis=0)
    assert np.allclose(columns, [np.log(2) / 40.0, 100.0 + np.log(2) / 40.0])
