"""Currents and waves: the model's new terms against physics computed apart from them.

* with no current and no wave the model is exactly the paper's, in every backend;
* a constant current carries the system along: the velocity *through the water*
  goes to zero, not the velocity over ground;
* with a heaving pivot, a sheared current and a wave's surge force, the change
  of mechanical energy equals the work of the inputs, the drag, the wave and the
  pivot, to integration accuracy (positions and velocities from the UUV's
  position alone, as in ``test_physics.py``);
* numpy and CasADi agree; the compiled single plant and the numpy batch agree;
* sampled environments are seeded, in range, and leave still-water draws as they were.
"""
import math

import numpy as np
import pytest

from uuv_sim.environment import (
    ENVIRONMENT_FIELDS, Environment, EnvironmentBatch, EnvironmentUncertainty, sample_environments,
)
from uuv_sim.integrate import rk4_step
from uuv_sim.model import (
    NUMPY_OPS, SCALAR_OPS, ModelParams, casadi_ops, param_view, rest_state, taut_rhs, taut_tension,
)
from uuv_sim.plant import HybridPlant
from uuv_sim.uncertainty import NoiseConfig, sample_models
from test_physics import random_states  # taut states around the gravity trim

P = ModelParams()
HARBOUR = Environment(current_surface_m_s=0.2, current_shear_per_s=-0.004, wave_amplitude_m=0.2,
                      wave_frequency_rad_s=2.1, wave_phase_rad=0.7)
H_FD = 1e-6


def zero_water(n):
    return EnvironmentBatch(*(np.zeros(n) for _ in ENVIRONMENT_FIELDS))


def test_still_water_is_exactly_the_paper_model_in_numpy(rng):
    x = random_states(rng, 64)
    s, u = list(x.T), list(x[:, 8:].T)
    paper = np.array(taut_rhs(s, u, P.view(), NUMPY_OPS))
    # the water's terms built and evaluated at zero: the same numbers, bit for bit
    zeros = np.array(taut_rhs(s, u, param_view(P, environment=zero_water(64)), NUMPY_OPS, 3.7))
    assert np.array_equal(paper, zeros)
    assert param_view(P, environment=Environment.still()) == P.view()  # a still Environment builds nothing


def test_still_water_is_exactly_the_paper_model_in_casadi_with_its_derivatives(rng):
    ca = pytest.importorskip("casadi")
    x, u, env, t = ca.SX.sym("x", 12), ca.SX.sym("u", 4), ca.SX.sym("env", 6), ca.SX.sym("t")
    ops = casadi_ops()
    paper = ca.vertcat(*taut_rhs(ca.vertsplit(x), ca.vertsplit(u), P.view(), ops))
    water = ca.vertcat(*taut_rhs(ca.vertsplit(x), ca.vertsplit(u), param_view(P, environment=ca.vertsplit(env)), ops, t))
    f_paper = ca.Function("paper", [x, u], [paper, ca.jacobian(paper, ca.vertcat(x, u))])
    f_water = ca.Function("water", [x, u, env, t], [water, ca.jacobian(water, ca.vertcat(x, u))])
    for state in random_states(rng, 20):
        a, ja = f_paper(state, state[8:])
        b, jb = f_water(state, state[8:], np.zeros(6), 2.5)
        assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= 1e-12
        assert np.max(np.abs(np.asarray(ja) - np.asarray(jb))) <= 1e-12


def test_numpy_and_casadi_agree_in_a_current_and_a_wave(rng):
    ca = pytest.importorskip("casadi")
    x, u, env, t = ca.SX.sym("x", 12), ca.SX.sym("u", 4), ca.SX.sym("env", 6), ca.SX.sym("t")
    rhs = ca.Function("rhs", [x, u, env, t], [ca.vertcat(*taut_rhs(
        ca.vertsplit(x), ca.vertsplit(u), param_view(P, environment=ca.vertsplit(env)), casadi_ops(), t))])
    states = random_states(rng, 30)
    envs = sample_environments(rng, 30, HARBOUR)
    times = rng.uniform(0.0, 30.0, 30)
    batch = np.array(taut_rhs(list(states.T), list(states[:, 8:].T), param_view(P, environment=envs), NUMPY_OPS,
                              times))
    for i in range(30):
        one = np.asarray(rhs(states[i], states[i, 8:], envs.stack()[:, i], times[i])).ravel()
        assert np.allclose(one, batch[:, i], rtol=1e-9, atol=1e-9)
    # and the water changes the derivative: the test is not of two still models
    still = np.array(taut_rhs(list(states.T), list(states[:, 8:].T), P.view(), NUMPY_OPS))
    assert np.min(np.max(np.abs(batch - still), axis=0)) > 1e-3


def test_a_constant_current_carries_the_system_along():
    """Holding only the weight in a uniform 0.3 m/s current, from rest: the hull and the UUV come to move
    with the water. The hull's speed through the water goes to zero (linear drag, fast); the UUV's swing
    under quadratic drag dies out slowly, so over the last 20 s of two minutes its mean velocity through
    the water is near zero and its mean speed over ground the current's, not zero."""
    env = Environment(current_surface_m_s=0.3)
    p = param_view(P, environment=env)
    u = list(P.gravity_trim())
    s = list(rest_state((0.0, 4.0, 0.0)))
    h, steps = 1e-2, 12000
    over_ground = []
    for _ in range(steps):
        s = rk4_step(lambda z: taut_rhs(z, u, p, SCALAR_OPS), s, h)
        theta, r, th_d, r_d = s[0], s[1], s[4], s[5]
        over_ground.append(s[7] - r_d * math.sin(theta) - r * math.cos(theta) * th_d)
    over_ground = np.array(over_ground)
    last, earlier = over_ground[-2000:], over_ground[-8000:-6000]
    assert s[7] == pytest.approx(0.3, abs=1e-6)
    assert abs(np.mean(last) - 0.3) < 5e-3  # through the water: about 0
    assert np.ptp(last - 0.3) < 0.6 * np.ptp(earlier - 0.3)  # and the swing is dying out (about as 1 / t)
    # still water from the same start: nothing moves
    s0 = list(rest_state((0.0, 4.0, 0.0)))
    assert taut_rhs(s0, u, P.view(), SCALAR_OPS)[7] == 0.0 and taut_rhs(s0, u, p, SCALAR_OPS)[7] > 0.0


def _heave(env, t):
    """``A sin(omega t + phi)``, written here again on purpose: the test's physics, not the model's."""
    return env.wave_amplitude_m * np.sin(env.wave_frequency_rad_s * np.asarray(t, float) + env.wave_phase_rad)


def _world(x, t, env):
    """The UUV's position ``(x, d)`` below the mean surface, its velocity over ground, and the polar units
    there, all by central differences of the position along the joint velocities and time."""
    def pos(z, tz):
        theta, r, X = z[..., 0], z[..., 1], z[..., 3]
        return np.stack([X - r * np.sin(theta), r * np.cos(theta) - _heave(env, tz)], axis=-1)

    move = np.zeros_like(x)
    move[..., 0:4] = x[..., 4:8]
    v = (pos(x + H_FD * move, t + H_FD) - pos(x - H_FD * move, t - H_FD)) / (2 * H_FD)

    def along(index):
        step = np.zeros_like(x)
        step[..., index] = H_FD
        return (pos(x + step, t) - pos(x - step, t)) / (2 * H_FD)

    e_r = along(1)
    e_theta = along(0)
    e_theta /= np.linalg.norm(e_theta, axis=-1, keepdims=True)
    return pos(x, t), v, e_r, e_theta


def _energy_and_power(traj, times, u, env):
    p = param_view(P, environment=env)
    y, v, e_r, e_theta = _world(traj, times, env)
    water = np.stack([env.current_surface_m_s + env.current_shear_per_s * y[:, 1], np.zeros(len(times))], axis=-1)
    v_rel = v - water
    w_theta, w_r = np.sum(v_rel * e_theta, -1), np.sum(v_rel * e_r, -1)
    drag = -(P.c_theta * np.abs(w_theta) * w_theta)[:, None] * e_theta - (P.c_r * np.abs(w_r) * w_r)[:, None] * e_r
    f_th, f_r, f_l, f_X = (traj[:, 8 + i] for i in range(4))
    thrust = f_th[:, None] * e_theta + f_r[:, None] * e_r
    theta, l_dot, X_dot = traj[:, 0], traj[:, 6], traj[:, 7]
    z_dot = np.gradient(_heave(env, times), times)  # the pivot's heave rate, numerically
    tension = np.array([taut_tension(list(s), u, p, SCALAR_OPS, t) for s, t in zip(traj, times)])
    power = (np.sum((thrust + drag) * v, -1)
             + (f_l - P.c_l * l_dot) * l_dot
             + (f_X - P.c_X * (X_dot - env.current_surface_m_s) + env.wave_surge_n_per_m * _heave(env, times)) * X_dot
             + tension * (X_dot * np.sin(theta) + z_dot * np.cos(theta)))  # the pivot's work through the tether
    energy = (0.5 * P.m * np.sum(v * v, -1) - P.m_bar * P.g * y[:, 1]
              + 0.5 * P.M_l * l_dot ** 2 + 0.5 * P.M * X_dot ** 2)
    return energy, power, drag, v, e_r, e_theta


def test_energy_balance_with_a_heaving_pivot_a_sheared_current_and_wave_surge():
    env = HARBOUR
    p = param_view(P, environment=env)
    x0 = rest_state((1.0, 3.0, 0.0))
    x0[4], x0[5], x0[6], x0[7] = 0.3, 0.2, 0.2, 0.5
    u = list(x0[8:] + (30.0, -40.0, 800.0, 1500.0))
    h = 1e-3
    s, traj = list(x0), [x0]
    for k in range(3000):
        s = rk4_step(lambda z, tz: taut_rhs(z, u, p, SCALAR_OPS, tz), s, h, k * h)
        traj.append(np.array(s))
    traj, times = np.array(traj), h * np.arange(3001)
    energy, power, drag, v, e_r, e_theta = _energy_and_power(traj, times, u, env)
    work = np.sum(0.5 * (power[1:] + power[:-1]) * h)
    assert abs(energy[-1] - energy[0]) > 100.0
    assert energy[-1] - energy[0] == pytest.approx(work, rel=1e-4)
    # each new term is far above the tolerance: leaving one out breaks the balance
    tension = np.array([taut_tension(list(z), u, p, SCALAR_OPS, t) for z, t in zip(traj, times)])
    z_dot = np.gradient(_heave(env, times), times)
    pivot_heave_work = np.sum(tension * z_dot * np.cos(traj[:, 0])) * h
    surge_work = np.sum(env.wave_surge_n_per_m * _heave(env, times) * traj[:, 7]) * h
    assert min(abs(pivot_heave_work), abs(surge_work)) > 1e-2 * abs(work)
    # and the drag on the velocity through the water is not the drag on the velocity over ground
    a_theta, a_r = np.sum(v * e_theta, -1), np.sum(v * e_r, -1)
    over_ground = -(P.c_theta * np.abs(a_theta) ** 3 + P.c_r * np.abs(a_r) ** 3)
    assert abs(np.sum(np.sum(drag * v, -1) - over_ground) * h) > 3e-3 * abs(work)


def test_the_compiled_single_plant_and_the_numpy_batch_agree_in_a_wave():
    env = sample_environments(np.random.default_rng(3), 2, HARBOUR)
    models = sample_models(np.random.default_rng(4), 2, 0.2, None).with_environment(env)
    x0 = rest_state((0.5, 5.0, 0.0))
    batch = HybridPlant(models, x0, NoiseConfig.off(), np.random.default_rng(0), 1e-3)
    singles = [HybridPlant(models.subset([i]), x0, NoiseConfig.off(), np.random.default_rng(0), 1e-3)
               for i in range(2)]
    for _ in range(30):
        for plant in (batch, *singles):
            plant.advance(x0[8:], 0.05)
    for i in range(2):
        assert np.allclose(singles[i].state, batch.state[i], rtol=1e-9, atol=1e-9)
    still = HybridPlant(models.with_environment(None), x0, NoiseConfig.off(), np.random.default_rng(0), 1e-3)
    for _ in range(30):
        still.advance(x0[8:], 0.05)
    assert np.max(np.abs(still.state - batch.state)) > 0.05  # the water moved them


def test_environment_draws_are_seeded_in_range_and_leave_still_water_draws_alone():
    a = sample_environments(np.random.default_rng(7), 500, HARBOUR)
    b = sample_environments(np.random.default_rng(7), 500, HARBOUR)
    assert np.array_equal(a.stack(), b.stack())
    q = EnvironmentUncertainty()
    assert np.all(np.abs(a.current_surface_m_s - 0.2) <= q.current_halfwidth_m_s)
    assert np.all(np.abs(a.wave_amplitude_m / 0.2 - 1.0) <= q.amplitude_rel)
    assert np.all((a.wave_phase_rad >= 0.0) & (a.wave_phase_rad < 2 * math.pi))
    assert np.ptp(a.wave_phase_rad) > 6.0  # the phase is unknown: spread over the cycle
    known = sample_environments(np.random.default_rng(7), 5, HARBOUR, EnvironmentUncertainty.none())
    assert np.all(known.stack() == np.array([[getattr(HARBOUR, f)] for f in ENVIRONMENT_FIELDS]))
    plain = sample_models(np.random.default_rng(1), 8, 0.2, np.array([[1.0, 4.0, 0.5]]))
    water = sample_models(np.random.default_rng(1), 8, 0.2, np.array([[1.0, 4.0, 0.5]]), environment=HARBOUR)
    assert plain.environment is None and water.environment.n == 8
    for name in ("m", "m_bar", "c", "obstacles"):
        assert np.array_equal(getattr(plain, name), getattr(water, name))


@pytest.mark.parametrize("bad", [dict(wave_amplitude_m=-0.1), dict(current_surface_m_s=float("nan")),
                                 dict(wave_frequency_rad_s=0.0), dict(current_shear_per_s=1.0),
                                 dict(wave_surge_n_per_m=True)])
def test_an_impossible_environment_is_refused(bad):
    with pytest.raises(ValueError):
        Environment(**bad)
    with pytest.raises(ValueError):
        Environment.from_dict({"current_m_s": 0.1})


# -- the planner and the campaign in water ------------------------------------------------------------------


def test_a_planner_in_water_samples_it_and_changing_the_water_rebuilds_nothing():
    import dataclasses

    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import generate

    scenario = generate(17)
    planner = Planner(scenario, SaaConfig(n_samples=6), 0.2, np.random.default_rng(2), environment=HARBOUR)
    problem = planner.problem
    assert planner.config.water and problem.transcription.water
    first = planner.plan(scenario.initial_state(), 0.0, warm=False)
    water = first.samples is not None and planner._solved.samples.models.environment
    assert water is not None and water.n == 6 and np.ptp(water.wave_phase_rad) > 0.5  # each sample its own wave
    planner.update_environment(dataclasses.replace(HARBOUR, current_surface_m_s=0.1, wave_phase_rad=2.0))
    again = planner.plan(first.plan.nominal[20], 1.0)
    assert planner.problem is problem and again.plan is not None  # a parameter, not a new problem
    # a still-water planner refuses samples in water, and is never told of any
    still = Planner(scenario, SaaConfig(n_samples=6, compile=False), 0.2, np.random.default_rng(2))
    assert not still.config.water
    with pytest.raises(ValueError):
        still.update_environment(HARBOUR)


def test_planning_in_the_current_arrives_closer_than_planning_blind_to_it():
    """Scenario 17 in a 0.2 m/s current (no wave): both plans flown on the same 300 fresh plants in the
    true water; the blind plan is carried off, the plan that samples the current is not."""
    from uuv_planner.planner import Planner, validate_plan
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import generate

    scenario = generate(17)
    current = Environment(current_surface_m_s=0.2)
    errors = {}
    for name, env in (("water", current), ("blind", None)):
        planner = Planner(scenario, SaaConfig(n_samples=8), 0.2, np.random.default_rng(3), environment=env)
        result = planner.plan(scenario.initial_state(), 0.0, warm=False)
        assert result.feasible, result.reason
        truth = validate_plan(result.plan, scenario.target_y, scenario.obstacle_array, np.random.default_rng(9), 300,
                              0.2, planner.config, environment=current)
        errors[name] = truth.terminal_error_mean_m
    assert errors["water"] < 0.35 < errors["blind"], errors


def test_a_campaign_cell_in_water_flies_the_still_water_plants_in_their_own_water():
    from uuv_planner.evaluation.campaign import CampaignConfig, run_cell

    still = run_cell("astar-pid-cbf", 0.2, 3, models=3)
    wet = run_cell("astar-pid-cbf", 0.2, 3, models=3, current_m_s=0.2, waves_m=0.2)
    assert wet["current_m_s"] == 0.2 and "current_m_s" not in still
    assert wet["final_error_m"] != still["final_error_m"]  # the water moved them
    plain, water = CampaignConfig(), CampaignConfig(current_m_s=0.2, waves_m=0.2)
    assert plain.run_name != water.run_name and "current" not in plain.run_name
    assert water.cell_key("ra-saa-fb", 0.2, 0)["waves_m"] == 0.2 and "waves_m" not in plain.cell_key("ra-saa-fb", 0.2, 0)
    with pytest.raises(ValueError):
        CampaignConfig(current_m_s=-0.1)


def test_a_mission_carries_its_water_through_its_dictionary_form():
    from uuv_sim.mission import Mission, mission_from_dict
    from uuv_sim.scenario import generate

    from uuv_planner.methods import get

    mission = Mission(generate(17), "ra-saa-fb", get("ra-saa-fb").gains, environment=HARBOUR,
                      environment_uncertainty=EnvironmentUncertainty(phase_known=True))
    again = mission_from_dict(mission.to_dict())
    assert again == mission and again.environment == HARBOUR
    assert mission_from_dict({**Mission(generate(17), "ra-saa-fb", get("ra-saa-fb").gains).to_dict()}).environment is None
    with pytest.raises(ValueError):
        mission_from_dict({**mission.to_dict(), "environment": {"wave_amplitude_m": -1.0}})
    with pytest.raises(ValueError):
        mission_from_dict({**mission.to_dict(), "environment_uncertainty": {"phase_known": 1}})


def test_the_current_message_round_trips_and_refuses_what_is_not_a_current():
    from uuv_msgs_py import convert

    assert convert.msg_to_current(convert.current_msg(0.23, 4.5)) == (4.5, pytest.approx(0.23))
    for bad in (float("nan"), float("inf"), 9.0):
        with pytest.raises(convert.MessageError):
            convert.msg_to_current(convert.current_msg(bad, 1.0))
    other = convert.current_msg(0.1, 1.0)
    other.header.frame_id = "base_link"
    with pytest.raises(convert.MessageError, match="frame"):
        convert.msg_to_current(other)
    with pytest.raises(convert.MessageError):
        convert.msg_to_current(object())


def test_the_heave_and_the_current_of_an_environment_and_of_a_batch():
    from uuv_sim.model import current_map, heave_map

    t = np.linspace(0.0, 7.0, 15)
    assert np.allclose(heave_map(HARBOUR, t), _heave(HARBOUR, t), rtol=0, atol=1e-15)
    assert np.allclose(current_map(HARBOUR, [0.0, 5.0]), [0.2, 0.2 - 5 * 0.004], rtol=0, atol=1e-15)
    batch = sample_environments(np.random.default_rng(5), 4, HARBOUR)
    grid = heave_map(batch, t)
    assert grid.shape == (15, 4)
    for i in range(4):
        assert np.allclose(grid[:, i], _heave(batch.member(i), t), rtol=0, atol=1e-15)
    assert np.all(heave_map(Environment.still(), t) == 0.0) and heave_map(Environment.still(), t).shape == t.shape


def test_arrival_in_water_reads_the_uuvs_speed_over_the_ground_or_relative_to_its_vessel():
    """The vessel surges at 0.3 m/s while the pendulum swings the UUV back as fast (theta_dot r = X_dot at
    theta = 0): over the ground the UUV holds still, relative to its vessel it moves at 0.3 m/s. Still
    water reads dy/dt, the vessel's speed included, whichever frame is asked for."""
    from uuv_planner.saa import arrival_velocity
    from uuv_sim.model import NUMPY_OPS, output_velocity

    x = np.zeros(12)
    x[1], x[2], x[4], x[7] = 5.0, 5.0, 0.06, 0.3  # r = 5 m, theta_dot = 0.06 rad/s, X_dot = 0.3 m/s
    still = np.array(output_velocity(list(x), NUMPY_OPS))
    assert still[0] == pytest.approx(0.0, abs=1e-12) and still[2] == 0.3
    ground = np.array(arrival_velocity(list(x), NUMPY_OPS, True, "ground"))
    vessel = np.array(arrival_velocity(list(x), NUMPY_OPS, True, "vessel"))
    assert np.linalg.norm(ground) == pytest.approx(0.0, abs=1e-12)
    assert vessel[0] == pytest.approx(-0.3) and np.linalg.norm(vessel) == pytest.approx(0.3)
    for frame in ("ground", "vessel"):
        assert np.array_equal(arrival_velocity(list(x), NUMPY_OPS, False, frame), list(still))


def test_the_water_speed_frame_is_a_mission_key_and_an_unknown_frame_is_refused():
    from uuv_bringup import missions
    from uuv_planner import methods
    from uuv_sim.mission import TerminalConfig

    assert TerminalConfig().water_speed == "vessel"  # the default reads what the committed campaigns read
    with pytest.raises(ValueError, match="water_speed"):
        TerminalConfig(water_speed="seabed")
    mission = missions.from_dict({"name": "m", "method": "ra-saa-fb", "eps": 0.2, "scenario": {"seed": 17},
                                  "terminal": {"water_speed": "ground"}})
    assert mission.terminal.water_speed == "ground" and mission.terminal.delta_m == 0.2  # key by key
    candidate = methods.make_controller("ra-saa-fb-ground-sqp", 0.2)
    assert candidate.config.solver == "sqp" and candidate.config.terminal.water_speed == "ground"
    assert candidate.config.gains == methods.get("ra-saa-fb").gains
