"""The simulated world: its sensor and its obstacle perception, against the configured models."""
import math

import numpy as np
import pytest

from uuv_sim.model import ModelParams, output_map, rest_state
from uuv_sim.mission import FeedbackGains, seeded_mission
from uuv_sim.simulation import SimConfig, Simulation
from uuv_sim.uncertainty import NoiseConfig, measure

P = ModelParams()


def test_measure_adds_the_noise_to_positions_and_velocities_only():
    x = list(np.arange(12.0))
    noise = list(np.arange(8.0) * 0.01 + 0.5)
    seen = measure(x, noise)
    assert seen[:8] == [a + b for a, b in zip(x[:8], noise)]
    assert seen[8:] == x[8:]  # the forces are not measured: they are the controller's own
    assert measure(x, None) == x


def test_the_spec_sensing_noise_is_on_by_default():
    assert NoiseConfig().sensing_std == 0.2  # per sqrt(s), the authors' value (docs/design.md §1)
    assert NoiseConfig().process_std == (0.005, 0.01, 0.01, 0.005)


def test_sensing_noise_has_the_configured_intensity(rng):
    samples = NoiseConfig(sensing_std=0.3).sensing_noise(rng, 400, 50, 0.01)
    assert samples.shape == (400, 8, 50)
    assert samples.std() == pytest.approx(0.3 * math.sqrt(0.01), rel=0.02)
    assert abs(samples.mean()) < 0.001
    assert abs(np.corrcoef(samples[:, 0].ravel(), samples[:, 1].ravel())[0, 1]) < 0.03  # independent channels


def _mission(**overrides):
    return seeded_mission(17, "ra-saa-fb", FeedbackGains(), **overrides)


def test_the_simulators_sensor_has_the_configured_noise():
    sim = Simulation(_mission(noise=NoiseConfig(sensing_std=0.2)), SimConfig(plant_seed=2, state_rate_hz=200.0))
    truth = sim.true_state()
    residual = np.array([sim.measured_state() - truth for _ in range(3000)])
    assert np.all(residual[:, 8:] == 0.0)
    assert residual[:, :8].std(axis=0) == pytest.approx(np.full(8, 0.2 * math.sqrt(1 / 200.0)), rel=0.06)
    quiet = Simulation(_mission(noise=NoiseConfig(sensing_std=0.0)), SimConfig(plant_seed=2))
    assert np.array_equal(quiet.measured_state(), quiet.true_state())


def _place_uuv(sim, x, d):
    """Teleport the plant's UUV to ``(x, d)`` with the vessel above it (test hook on the single plant)."""
    sim.plant._x = rest_state((x, d, x))


def test_the_obstacle_estimate_converges_with_clearance_down_to_its_floor():
    sim = Simulation(_mission(), SimConfig(plant_seed=4, min_uncertainty_fraction=0.1))
    prior, truth = sim.scenario.obstacle_array, sim.true_obstacles
    assert not np.allclose(prior, truth)  # the prior is wrong: there is something to learn
    estimate, uncertainty = sim.obstacle_estimate()
    assert sim.estimate_fraction() == 1.0
    assert np.allclose(estimate, prior, atol=1e-12)  # at the start: the prior
    assert uncertainty.position_halfwidth_m == pytest.approx(0.30)
    c0 = sim.clearance_m()
    (x_o, d_o, a_o), = truth
    for fraction in (0.8, 0.5, 0.25):
        # half-way in clearance: the estimate's error and its stated uncertainty are halved
        direction = (output_map(sim.scenario.initial_state())[:2] - (x_o, d_o))
        direction /= np.linalg.norm(direction)
        point = np.array([x_o, d_o]) + (a_o + fraction * c0) * direction
        _place_uuv(sim, *point)
        assert sim.clearance_m() == pytest.approx(fraction * c0, rel=1e-9)
        estimate, uncertainty = sim.obstacle_estimate()
        assert np.allclose(estimate - truth, fraction * (prior - truth), atol=1e-9)
        assert uncertainty.position_halfwidth_m == pytest.approx(0.30 * fraction, rel=1e-9)
        assert uncertainty.size_rel == pytest.approx(0.10 * fraction, rel=1e-9)
    # touching the obstacle: no better than the floor
    _place_uuv(sim, x_o, d_o - a_o - 0.01)
    estimate, uncertainty = sim.obstacle_estimate()
    assert sim.estimate_fraction() == pytest.approx(0.1)
    assert np.allclose(estimate - truth, 0.1 * (prior - truth), atol=1e-9)
    assert uncertainty.position_halfwidth_m == pytest.approx(0.03)


def test_the_true_model_is_drawn_within_eps_and_reported():
    sim = Simulation(_mission(eps=0.2), SimConfig(plant_seed=9))
    info = sim.world_info()
    for key, nominal in (("m", P.m), ("m_bar", P.m_bar), ("c", P.c_r)):
        assert abs(info["true_model"][key] / nominal - 1.0) <= 0.2
    assert info["obstacles_true"] == sim.true_obstacles.tolist()
    assert np.max(np.abs(np.array(info["obstacles_true"])[:, :2] - sim.scenario.obstacle_array[:, :2])) <= 0.3
    other = Simulation(_mission(eps=0.2), SimConfig(plant_seed=10)).world_info()
    assert other["true_model"] != info["true_model"]
