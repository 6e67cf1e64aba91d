"""The two setups of the comparison (``uuv_planner.methods.PROFILES``): ``project`` is the project's own,
unchanged; ``authors`` is the authors' MATLAB code's, item by item (docs/reproduction.md, "Two profiles")."""
import dataclasses
import math

import numpy as np
import pytest

from uuv_feedback.law import FeedbackGains, FeedbackLaw
from uuv_planner import methods
from uuv_planner.baselines.mppi import AUTHORS_GAMMA, MppiConfig
from uuv_planner.baselines.ra_saa import RaSaa
from uuv_planner.evaluation.campaign import CampaignConfig, fly
from uuv_planner.planner import Planner, closed_loop
from uuv_planner.saa import SaaConfig, draw_samples
from uuv_sim.model import ModelParams, output_map
from uuv_sim.scenario import Scenario, generate
from uuv_sim.uncertainty import ModelBatch, NoiseConfig, measure

BLOCKED = 17  # the obstacle lies across the straight start-target line


# --- the authors' noise --------------------------------------------------------------------------------
def test_the_authors_noise_is_one_increment_on_the_positions_and_none_on_the_velocities():
    noise = NoiseConfig.authors()
    assert noise.process_std == (0.0,) * 4  # W_effect = 0: the code has no process noise
    z = np.random.default_rng(0).standard_normal((50, 8, 3))
    n = noise.sensing_from_normals(z, 0.05)
    assert np.array_equal(n[:, 4:], np.zeros((50, 4, 3)))  # the velocity errors are exact
    for j in range(4):  # one draw per step and plant, shared by the four positions
        assert np.allclose(n[:, j], 0.2 * math.sqrt(0.05) * z[:, 0])
    independent = NoiseConfig().sensing_from_normals(z, 0.05)  # the project's: one draw per channel
    assert np.allclose(independent, 0.2 * math.sqrt(0.05) * z)


def test_relative_noise_scales_the_feedback_error_and_additive_noise_adds_to_the_state():
    x, ref = [0.1, 5.0, 5.0, 1.0, 0.2, 0.1, 0.1, 0.3], [0.3, 4.0, 4.0, 1.5, 0.0, 0.0, 0.0, 0.0]
    w = [0.05, 0.05, 0.05, 0.05, 0.0, 0.0, 0.0, 0.0]
    seen = measure(x + [0.0] * 4, w, ref)
    for j in range(4):  # the authors' e + e .* sensing_noise .* dW
        assert ref[j] - seen[j] == pytest.approx((ref[j] - x[j]) * 1.05)
    assert seen[4:8] == x[4:8]
    assert measure(x + [0.0] * 4, w)[:4] == pytest.approx([x[j] + 0.05 for j in range(4)])


def test_relative_noise_is_refused_where_no_feedback_error_exists():
    with pytest.raises(ValueError, match="sensing_channels must be 'positions'"):
        NoiseConfig(sensing_relative=True)
    with pytest.raises(ValueError, match="sensing_channels must be one of"):
        NoiseConfig(sensing_channels="velocities")
    from uuv_sim.mission import Mission

    with pytest.raises(ValueError, match="a campaign setting"):  # the simulator cannot know the plan's error
        Mission(scenario=generate(1), method="ra-saa-fb", noise=NoiseConfig.authors())


class _Recorder:
    """A controller that tracks a fixed joint reference (or none) and records what it is shown."""

    name = "recorder"
    offline_time_s = online_time_s = 0.0

    def __init__(self, reference=None):
        self.reference, self.seen = reference, []
        if reference is not None:
            self.tracked_positions = lambda t_s: reference

    def reset(self, scenario, n, rng):
        pass

    def command(self, k, t_s, x):
        self.seen.append(np.array(x))
        return np.tile(ModelParams().gravity_trim(), (x.shape[0], 1))


def test_the_campaign_scales_each_plants_error_to_what_its_feedback_tracks_and_shows_mppi_the_state():
    scenario, params = generate(1), ModelParams()
    plants = ModelBatch.expected(params, scenario.obstacle_array, 3)
    x0 = scenario.initial_state(params)
    ref = x0[:4] + np.array([0.05, 0.5, 0.5, -0.4])
    for controller in (_Recorder(), _Recorder(ref)):
        states = fly(controller, scenario, plants, NoiseConfig.authors(), np.random.default_rng(1),
                     np.random.default_rng(2), 20)
        seen, true = np.stack(controller.seen), states[:, :20].transpose(1, 0, 2)  # (steps, n, 12)
        assert np.array_equal(seen[..., 4:], true[..., 4:])  # velocities exact either way
        if controller.reference is None:  # MPPI: nothing tracked, the state as it is
            assert np.array_equal(seen, true)
            continue
        factor = (ref - seen[..., :4]) / (ref - true[..., :4])  # (1 + w): one w per step and plant
        assert np.allclose(factor, factor[..., :1]) and 0.0 < np.std(factor) < 0.2
        assert np.mean(factor) == pytest.approx(1.0, abs=0.05)


def test_the_saa_samples_see_relative_noise_as_the_numpy_closed_loop_does():
    """The CasADi samples of a plan under the authors' noise fly exactly as the numpy closed loop flies
    the same draws: one definition of the noise for both (``measure`` with a reference)."""
    scenario = generate(3)
    noise = NoiseConfig.authors()
    planner = Planner(scenario, SaaConfig(n_samples=4), 0.2, np.random.default_rng(5), noise=noise)
    assert planner.config.sensing_relative
    result = planner.plan(scenario.initial_state(), 0.0, warm=False)
    twin = draw_samples(np.random.default_rng(5), 4, 0.2, scenario.obstacle_array, result.plan.steps, 0.05, noise)
    rolled = closed_loop(result.plan, FeedbackLaw(planner.config.gains), twin.models, result.plan.nominal[0],
                         twin.process, twin.sensing, relative_sensing=True)
    assert np.allclose(rolled.xs.transpose(2, 0, 1), result.samples, atol=1e-8)
    additive = closed_loop(result.plan, FeedbackLaw(planner.config.gains), twin.models, result.plan.nominal[0],
                           twin.process, twin.sensing)  # the same draws added to the state: another flight
    assert not np.allclose(additive.xs.transpose(2, 0, 1), result.samples, atol=1e-4)


# --- the authors' problem ------------------------------------------------------------------------------
def test_the_exact_sup_over_time_is_the_constraint_the_solve_reports():
    scenario = generate(BLOCKED)
    smooth = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1)).plan(scenario.initial_state(), warm=False)
    exact = Planner(scenario, SaaConfig(time_sup="exact"), 0.2, np.random.default_rng(1)).plan(
        scenario.initial_state(), warm=False)
    assert smooth.feasible and exact.feasible, (smooth.reason, exact.reason)
    assert exact.cvar_m == pytest.approx(exact.cvar_exact_m, abs=1e-9)  # the row is the max itself
    assert smooth.cvar_m > smooth.cvar_exact_m  # the log-sum-exp sits above it
    assert exact.objective <= smooth.objective * (1 + 1e-3)  # a looser constraint costs no more energy
    with pytest.raises(ValueError, match="time_sup must be one of"):
        SaaConfig(time_sup="max")


def test_the_open_water_preplan_ignores_the_obstacle_and_the_solve_from_it_avoids_it():
    base = generate(BLOCKED)
    x0, steps = base.initial_state(), base.steps(0.05)

    def planner(scenario):
        return Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1), cold_start="open-water-preplan",
                       retry_from_preplan=False)

    free_path = output_map(planner(base)._deterministic_plan(x0, 0.0, steps, open_water=True).plan.nominal)
    x_o, d_o = free_path[len(free_path) // 2, :2]  # an obstacle right on the open-water path
    scenario = dataclasses.replace(base, obstacles=((float(x_o), float(d_o), 0.5),))

    def min_clearance(plan):
        y = output_map(plan.nominal)
        return float(np.min(np.hypot(y[:, 0] - x_o, y[:, 1] - d_o) - 0.5))

    blocked = planner(scenario)
    open_water = blocked._deterministic_plan(x0, 0.0, steps, open_water=True)
    assert np.allclose(output_map(open_water.plan.nominal), free_path)  # wherever the obstacle is
    assert min_clearance(open_water.plan) < 0.0 < min_clearance(blocked._deterministic_plan(x0, 0.0, steps).plan)
    result = planner(base).plan(x0, warm=False)  # the authors' main planning, started from it, no retry
    assert result.feasible and result.retry == ""


def test_one_knot_per_0_4_s_holds_each_input_for_8_steps():
    scenario = dataclasses.replace(generate(3), t_f_s=6.0)
    controller = RaSaa(FeedbackGains(), 0.2, knot_period_s=0.4)
    assert controller.problem_config(scenario).n_knots == 15  # the authors' Nt / input_prescale
    controller.reset(scenario, 1, np.random.default_rng(0))
    u = controller.plan.u  # (120, 4)
    assert u.shape == (120, 4)
    blocks = u.reshape(15, 8, 4)
    assert np.array_equal(blocks, np.repeat(blocks[:, :1], 8, axis=1))
    assert not np.allclose(blocks[0], blocks[1])
    with pytest.raises(ValueError, match="knot_period_s"):
        RaSaa(knot_period_s=0.0)


# --- the profiles in the registry and the campaign -----------------------------------------------------
def test_the_project_profile_builds_what_the_registry_always_built():
    fb = methods.get("ra-saa-fb").gains
    controller = methods.make_controller("ra-saa-fb", 0.2)
    assert controller.config == SaaConfig(gains=fb) and controller.noise == NoiseConfig()
    assert (controller.cold_start, controller.retry_from_preplan, controller.knot_period_s) == ("trim", True, None)
    assert methods.make_controller("mppi", 0.2).config == MppiConfig(samples=64, horizon=100)
    sqp = methods.make_controller("ra-saa-fb-ground-sqp", 0.2).config
    assert sqp.solver == "sqp" and sqp.gains == fb and sqp.terminal.water_speed == "ground"


def test_the_authors_profile_is_their_code_item_by_item():
    controller = methods.make_controller("ra-saa-fb", 0.2, "authors")
    assert controller.config.gains == FeedbackGains()  # their PD: kp 800, kd 80, ki 0
    assert methods.gains("ra-saa-fb", "authors") == FeedbackGains()
    assert controller.config.time_sup == "exact" and controller.noise == NoiseConfig.authors()
    assert (controller.cold_start, controller.retry_from_preplan, controller.knot_period_s) == (
        "open-water-preplan", False, 0.4)
    mppi = methods.make_controller("mppi", 0.2, "authors").config
    assert mppi == MppiConfig.authors() and mppi.input_cost_weight == AUTHORS_GAMMA == 0.1
    assert (mppi.samples, mppi.horizon) == (20, 200)
    assert methods.label("mppi", "authors") != methods.label("mppi")
    with pytest.raises(ValueError, match="unknown profile 'matlab'; choose from project, authors"):
        methods.profile("matlab")


def test_a_profile_is_part_of_a_cells_identity():
    project, authors = CampaignConfig(), CampaignConfig(profile="authors")
    assert "profile" not in project.cell_key("ra-saa-fb", 0.2, 0)  # the cells made before profiles stay valid
    key = authors.cell_key("ra-saa-fb", 0.2, 0)
    assert key["profile"] == "authors" and key["gains"] == {"kp": [800.0] * 4, "kd": [80.0] * 4}
    assert authors.run_name != project.run_name and authors.run_name.endswith("-authors-v3")
    with pytest.raises(ValueError, match="unknown profile"):
        CampaignConfig(profile="matlab")


def test_the_authors_mppi_weights_its_input_cost_by_gamma():
    scenario = Scenario(start_y=(0.0, 1.0, 0.0), target_y=(1.0, 3.0, 1.0), t_f_s=4.0, obstacles=())
    from uuv_planner.baselines.mppi import Mppi

    costs = {}
    for weight in (None, 0.1, 0.0):
        mppi = Mppi(dataclasses.replace(MppiConfig.authors(), horizon=20, smoothing=5,
                                        input_cost_weight=weight))
        mppi.reset(scenario, 1, np.random.default_rng(0))
        xs = np.tile(scenario.initial_state()[None, :, None], (21, 1, 2))
        mean = np.full((20, 4, 2), 100.0)
        us = mean - np.array([0.0, 50.0])[None, None, :]  # the second rollout deviates from the mean
        costs[weight] = mppi.costs(xs, us, mean)
    base = costs[0.0]
    assert np.allclose(costs[0.1] - base, (costs[None] - base) * 0.1 / 0.05)  # gamma in place of dt
