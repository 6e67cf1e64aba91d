"""Sampling of uncertain models and obstacles, and the seeded scenario generator."""
import math

import numpy as np
import pytest

from uuv_sim.model import ModelParams
from uuv_sim.scenario import Scenario, clearance_m, generate, horizon_s
from uuv_sim.uncertainty import NoiseConfig, ObstacleUncertainty, sample_models

P = ModelParams()


def test_sampled_parameters_within_bounds_and_means_converge(rng):
    eps = 0.2
    obstacle = np.array([[1.0, 3.0, 1.0]])
    models = sample_models(rng, 200_000, eps, obstacle)
    for values, nominal in ((models.m, P.m), (models.m_bar, P.m_bar), (models.c, P.c_r)):
        assert values.min() >= nominal * (1 - eps) and values.max() <= nominal * (1 + eps)
        assert values.min() < nominal * (1 - 0.99 * eps) and values.max() > nominal * (1 + 0.99 * eps)
        sigma = nominal * eps / math.sqrt(3.0)  # uniform on ±eps
        assert abs(values.mean() - nominal) < 4 * sigma / math.sqrt(values.size)
    obs = models.obstacles[:, 0]
    assert np.all(np.abs(obs[:, :2] - obstacle[0, :2]) <= 0.30)
    assert np.all(np.abs(obs[:, 2] / obstacle[0, 2] - 1.0) <= 0.10)
    assert np.allclose(obs.mean(axis=0), obstacle[0], atol=0.005)
    # independent draws: parameters are not correlated with each other
    assert abs(np.corrcoef(models.m, models.m_bar)[0, 1]) < 0.01


def test_eps_zero_gives_the_nominal_model(rng):
    models = sample_models(rng, 5, 0.0)
    assert np.all(models.m == P.m) and np.all(models.c == P.c_r)


def test_same_rng_seed_same_models():
    a = sample_models(np.random.default_rng(7), 10, 0.5, np.array([[0, 3, 1]]))
    b = sample_models(np.random.default_rng(7), 10, 0.5, np.array([[0, 3, 1]]))
    assert np.array_equal(a.m, b.m) and np.array_equal(a.obstacles, b.obstacles)


@pytest.mark.parametrize("eps", [-0.1, 1.0, 1.5, float("nan")])
def test_eps_outside_unit_interval_is_refused(rng, eps):
    with pytest.raises(ValueError, match=r"eps"):
        sample_models(rng, 3, eps)


def test_bad_noise_and_uncertainty_are_refused():
    with pytest.raises(ValueError):
        NoiseConfig(process_std=(0.1, 0.1, 0.1))
    with pytest.raises(ValueError):
        NoiseConfig(sensing_std=-1.0)
    with pytest.raises(ValueError):
        ObstacleUncertainty(size_rel=1.0)


def test_noise_increments_have_the_diffusion_variance(rng):
    noise = NoiseConfig(process_std=(0.1, 0.2, 0.3, 0.4))
    inc = noise.process_increments(rng, 100, 2000, 0.05)
    assert inc.shape == (100, 4, 2000)
    assert np.allclose(inc.std(axis=(0, 2)), np.array([0.1, 0.2, 0.3, 0.4]) * math.sqrt(0.05), rtol=0.02)


def test_scenarios_satisfy_the_spec_for_1000_seeds():
    for seed in range(1000):
        sc = generate(seed)
        (x0, d0, X0), (xd, dd, Xd) = sc.start_y, sc.target_y
        assert -3 <= x0 <= 3 and -3 <= xd <= 3 and -3 <= X0 <= 3 and Xd == xd
        assert 1 <= d0 <= 6 and 1 <= dd <= 6
        assert math.hypot(x0 - xd, d0 - dd) > 1.0
        (ob,) = sc.obstacles
        assert -3 <= ob[0] <= 3 and 2 <= ob[1] <= 6 and 0.5 <= ob[2] <= 2
        assert clearance_m((x0, d0), ob) > 0.8 and clearance_m((xd, dd), ob) > 0.8
        t_f = max(math.ceil(abs(dd - d0) / 0.3), math.ceil(abs(xd - x0) / 0.5), math.ceil(abs(Xd - X0) / 0.5))
        assert sc.t_f_s >= t_f and sc.t_f_s - t_f <= 1 and sc.t_f_s % 2 == 0
        x = sc.initial_state()
        assert x[1] == x[2] and np.all(x[4:8] == 0) and x[10] == -P.m_bar * P.g


def test_same_seed_same_scenario_on_every_machine():
    assert generate(5) == generate(5)
    assert generate(5) != generate(6)
    # golden values: PCG64 streams are platform independent, so this must hold everywhere
    sc = generate(0)
    assert sc.start_y == pytest.approx((0.8217701239287258, 1.0826381776426455, -2.7541588563828316), abs=1e-12)
    assert sc.target_y[0] == pytest.approx(-1.3812797174167781, abs=1e-12)
    assert sc.t_f_s == 14.0
    assert sc.obstacles[0] == pytest.approx((2.47653346366633, 4.4265431030687195, 1.5942448414759975), abs=1e-12)


def test_several_obstacles():
    sc = generate(3, n_obstacles=3)
    assert sc.obstacle_array.shape == (3, 3)


def test_horizon_rounds_up_to_even_seconds():
    assert horizon_s((0, 1, 0), (0, 4, 0)) == 10.0  # 3 m at 0.3 m/s
    assert horizon_s((0, 1, 0), (0, 1.5, 2.5)) == 6.0  # 5 s -> 6 s


def test_bad_scenarios_are_refused():
    with pytest.raises(ValueError, match="below the surface"):
        Scenario((0, 2, 0), (0, -1, 0), 10.0, ())
    with pytest.raises(ValueError, match="t_f_s"):
        Scenario((0, 2, 0), (0, 3, 0), 0.0, ())
    with pytest.raises(ValueError, match="radius"):
        Scenario((0, 2, 0), (0, 3, 0), 4.0, ((0.0, 1.0, -1.0),))
    with pytest.raises(ValueError, match="seed"):
        generate(-1)
