"""The core's contracts at their edges: every refusal says what is wrong, every boundary sits where
the docstring puts it, every backend computes the same primitives, every default is the documented one."""
import dataclasses
import math

import numpy as np
import pytest

from uuv_feedback.law import FeedbackGains, FeedbackLaw
from uuv_feedback.tracker import HOLD_BAD_STATE, HOLD_STALE_PLAN, TRACK, PlanTracker, TrackerConfig
from uuv_msgs_py.types import Plan
from uuv_sim.integrate import add_process_noise, em_step, open_loop, rollout
from uuv_sim.plant import HybridPlant, run_plant, simulate_open_loop
from uuv_sim.model import (
    N_BODY_PARAMS,
    NUMPY_OPS,
    SCALAR_OPS,
    ModelParams,
    casadi_ops,
    casadi_taut_dynamics,
    hull_stop,
    hybrid_rhs,
    output_map,
    penetration,
    rest_state,
    sat,
    state_derivative,
    taut_tension,
)
from uuv_sim.uncertainty import ModelBatch, NoiseConfig, sample_models

P = ModelParams()
X0 = rest_state((0.5, 3.0, 0.0))


# -- the three backends compute the same primitives ----------------------------------------------------------
def test_every_backend_has_the_same_primitives():
    import casadi as ca

    a, b = 0.7, -1.3
    sx_a, sx_b = ca.SX.sym("a"), ca.SX.sym("b")
    ops_ca = casadi_ops()
    for name in ("sin", "cos", "exp", "log1p"):
        expected = getattr(np, name)(a)
        assert getattr(SCALAR_OPS, name)(a) == pytest.approx(expected, rel=1e-15)
        assert getattr(NUMPY_OPS, name)(np.array(a)) == pytest.approx(expected, rel=1e-15)
        f = ca.Function("f", [sx_a], [getattr(ops_ca, name)(sx_a)])
        assert float(f(a)) == pytest.approx(expected, rel=1e-15)
    for name, expected in (("maximum", a), ("minimum", b), ("hypot", math.hypot(a, b))):
        assert getattr(SCALAR_OPS, name)(a, b) == pytest.approx(expected, rel=1e-15)
        assert getattr(NUMPY_OPS, name)(np.array(a), np.array(b)) == pytest.approx(expected, rel=1e-15)
        f = ca.Function("f", [sx_a, sx_b], [getattr(ops_ca, name)(sx_a, sx_b)])
        assert float(f(a, b)) == pytest.approx(expected, rel=1e-15)
    for ops, wrap in ((SCALAR_OPS, bool), (NUMPY_OPS, np.bool_)):
        assert ops.where(wrap(True), 1.0, 2.0) == 1.0 and ops.where(wrap(False), 1.0, 2.0) == 2.0
        assert bool(ops.logical_and(wrap(True), wrap(False))) is False
        assert bool(ops.logical_and(wrap(True), wrap(True))) is True
    c = ca.SX.sym("c")
    f = ca.Function("f", [c], [ops_ca.where(c, 1.0, 2.0), ops_ca.logical_and(c, 1.0)])
    assert [float(v) for v in f(1.0)] == [1.0, 1.0] and [float(v) for v in f(0.0)] == [2.0, 0.0]


def test_the_casadi_dynamics_function_has_a_named_interface_and_takes_its_params():
    heavy_vessel = dataclasses.replace(P, M=2150.0)
    f = casadi_taut_dynamics(heavy_vessel)
    assert f.name() == "taut_dynamics" and f.name_in() == ["x", "u", "xi"] and f.name_out() == ["x_dot"]
    x = X0.copy()
    x[11] = 1000.0  # vessel force
    out = np.array(f(x=x, u=x[8:], xi=[P.m, P.m_bar, P.c_r])["x_dot"]).ravel()
    assert out[7] == pytest.approx(1000.0 / 2150.0)
    assert np.allclose(out, state_derivative(x, x[8:], heavy_vessel), rtol=1e-12, atol=1e-12)
    default = np.array(casadi_taut_dynamics()(x, x[8:], [P.m, P.m_bar, P.c_r])).ravel()
    assert default[7] == pytest.approx(1000.0 / P.M)


# -- ModelParams ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["m", "m_bar", "M", "M_l", "g"])
def test_masses_and_gravity_must_be_positive(name):
    with pytest.raises(ValueError, match=f"^ModelParams.{name} must be positive"):
        ModelParams(**{name: 0.0})
    dataclasses.replace(P, **{name: 0.5})  # small is fine


@pytest.mark.parametrize("name", ["c_r", "c_theta", "c_l", "c_X"])
def test_drag_must_be_non_negative(name):
    with pytest.raises(ValueError, match=rf"^ModelParams.{name} \(drag\) must be >= 0"):
        ModelParams(**{name: -1.0})
    ModelParams(**{name: 0.0})


@pytest.mark.parametrize("name", ["T_theta", "T_r", "T_l", "T_X"])
def test_time_constants_must_be_positive(name):
    with pytest.raises(ValueError, match=rf"^ModelParams.{name} \(time constant\) must be positive"):
        ModelParams(**{name: 0.0})


@pytest.mark.parametrize("kwargs, message", [
    ({"u_min_n": (-400.0, -400.0, -6000.0)}, r"^u_min_n and u_max_n need one bound per input \(4\)$"),
    ({"u_max_n": (400.0, 400.0, 6000.0)}, r"^u_min_n and u_max_n need one bound per input \(4\)$"),
    ({"u_max_n": (400.0, 400.0, 6000.0, math.inf)}, "^ModelParams.u_max_n must be finite numbers"),
    ({"u_min_n": (-400.0, -400.0, -800.0, -6000.0)}, r"^input bounds must contain the gravity trim \(0, 0, -m_bar g, 0\)$"),
    ({"u_min_n": (-400.0, -400.0, -P.m_bar * P.g, -6000.0)}, r"^input bounds must contain the gravity trim \(0, 0, -m_bar g, 0\)$"),  # the trim on the bound
    ({"u_max_n": (0.0, 400.0, 6000.0, 6000.0)}, r"^input bounds must contain the gravity trim \(0, 0, -m_bar g, 0\)$"),
    ({"sat_softness": 0.0}, r"^sat_softness must be in \(0, 0.5\)$"),
    ({"sat_softness": 0.5}, r"^sat_softness must be in \(0, 0.5\)$"),
    ({"sat_softness": 1.2}, r"^sat_softness must be in \(0, 0.5\)$"),
    ({"min_radius_m": 0.0}, "^min_radius_m must be positive$"),
    ({"m": "heavy"}, "^ModelParams.m must be finite numbers"),
])
def test_bad_parameters_are_refused_with_a_reason(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ModelParams(**kwargs)


def test_the_defaults_are_the_spec_table():
    assert (P.m, P.m_bar, P.M, P.M_l, P.g) == (120.0, 90.0, 1075.0, 30.0, 9.8)
    assert (P.c_r, P.c_theta, P.c_l, P.c_X) == (120.0, 120.0, 300.0, 1000.0)
    assert P.u_min_n == (-400.0, -400.0, -6000.0, -6000.0) and P.u_max_n == (400.0, 400.0, 6000.0, 6000.0)
    assert np.array_equal(P.u_min, P.u_min_n) and np.array_equal(P.u_max, P.u_max_n)
    assert np.allclose(P.gravity_trim(), [0.0, 0.0, -882.0, 0.0], rtol=1e-15, atol=0)
    ModelParams(sat_softness=0.49)


# -- the numpy front end -------------------------------------------------------------------------------------
def test_state_and_input_refusals_name_the_culprit():
    bad_r = X0.copy()
    bad_r[1], bad_r[2] = -1.0, 5.0
    with pytest.raises(ValueError, match=r"^x: tether radius r must be > 0 \(got min -1.0\)"):
        state_derivative(bad_r, P.gravity_trim())
    with pytest.raises(ValueError, match=r"^x must have shape \(12,\) or \(n, 12\), got \(11,\)"):
        state_derivative(X0[:11], P.gravity_trim())
    with pytest.raises(ValueError, match=r"^x contains NaN or inf"):
        state_derivative([None] * 12, P.gravity_trim())  # not a number: NaN, refused
    with pytest.raises(ValueError, match=r"^u must have shape \(4,\) or \(n, 4\), got \(3,\)"):
        state_derivative(X0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="^u has 3 rows but the state has 2"):
        state_derivative(np.stack([X0, X0]), np.zeros((3, 4)))
    with pytest.raises(ValueError, match="^u contains NaN or inf"):
        state_derivative(X0, [0.0, math.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="^u contains NaN or inf"):
        state_derivative(X0, [None] * 4)


def test_batches_of_states_inputs_and_models_must_agree():
    models = sample_models(np.random.default_rng(0), 3, 0.2)
    with pytest.raises(ValueError, match="^state batch of 2 but 3 sampled models"):
        state_derivative(np.stack([X0, X0]), P.gravity_trim(), models)
    with pytest.raises(ValueError, match="^state batch of 2 but 3 sampled models"):
        state_derivative(X0, np.tile(P.gravity_trim(), (2, 1)), models)
    out = state_derivative(X0, np.tile(P.gravity_trim(), (3, 1)), models)  # one state, one input per model
    assert out.shape == (3, 12)
    assert state_derivative(X0, P.gravity_trim(), models).shape == (3, 12)  # broadcast to every model


def test_rest_state_puts_the_uuv_where_asked():
    heavy = dataclasses.replace(P, m_bar=50.0)
    x = rest_state((1.0, 3.0, 0.0), heavy)
    assert x[0] == pytest.approx(math.atan2(-1.0, 3.0)) and x[1] == x[2] == pytest.approx(math.sqrt(10.0))
    assert x[3] == 0.0 and np.all(x[4:8] == 0.0)
    assert np.array_equal(x[8:], [0.0, 0.0, -50.0 * 9.8, 0.0])
    assert np.allclose(output_map(x), [1.0, 3.0, 0.0])
    assert rest_state((0.0, 0.5, 0.0))[1] == 0.5  # shallow is fine
    with pytest.raises(ValueError, match=r"^the UUV must be below the surface \(d > 0\), got d = 0.0$"):
        rest_state((0.0, 0.0, 0.0))


def test_sat_uses_the_bounds_it_is_given():
    narrow = dataclasses.replace(P, u_min_n=(-100.0, -400.0, -6000.0, -6000.0), u_max_n=(100.0, 400.0, 6000.0, 6000.0))
    assert sat([1e4, 0.0, 0.0, 0.0], narrow)[0] == 100.0
    assert sat([1e4, 0.0, 0.0, 0.0])[0] == 400.0
    assert sat([[1, 2, 3, 4]]).dtype == float


def test_the_tether_tension_is_its_definition_and_the_hybrid_model_agrees():
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = X0 + rng.normal(0.0, 0.1, 12)
        x[6] = x[5] = rng.normal(0.0, 0.5)
        u = x[8:] + rng.normal(0.0, 50.0, 4)
        l_dd = state_derivative(x, u)[6]
        expected = P.M_l * l_dd + P.c_l * x[6] - x[10]
        assert taut_tension(list(x), list(u), P.view(), SCALAR_OPS) == pytest.approx(expected, rel=1e-12)
        _, tension = hybrid_rhs(list(x), list(u), P.view(), False, SCALAR_OPS)
        assert tension == pytest.approx(expected, rel=1e-12)
    hanging = rest_state((0.0, 3.0, 0.0))
    assert taut_tension(list(hanging), list(hanging[8:]), P.view(), SCALAR_OPS) == pytest.approx(P.m_bar * P.g)


def test_the_hull_stop_acts_below_the_hull_only_and_keeps_outward_motion():
    s = list(X0)
    s[1], s[2], s[5], s[6] = 0.2, 0.9, -0.4, 0.3  # slack: reel elsewhere
    out, stopped = hull_stop(s, 0.3, SCALAR_OPS)
    assert stopped and out[1] == 0.3 and out[5] == 0.0 and out[2] == 0.9 and out[6] == 0.3
    s[5] = 0.25  # moving out again: kept
    out, _ = hull_stop(s, 0.3, SCALAR_OPS)
    assert out[5] == 0.25
    s[1], s[5] = 0.3, -0.4  # at the hull, not through it
    out, stopped = hull_stop(s, 0.3, SCALAR_OPS)
    assert not stopped and out[5] == -0.4
    s[1], s[2] = 0.5, 0.1  # the reel's length is not the UUV's radius
    out, stopped = hull_stop(s, 0.3, SCALAR_OPS)
    assert not stopped and out[1] == 0.5 and out[2] == 0.1


def test_penetration_without_obstacles_is_minus_infinity():
    assert penetration(0.0, 3.0, [], SCALAR_OPS) == -math.inf
    assert penetration(0.0, 3.0, [(0.0, 3.0, 1.0)], SCALAR_OPS) == 1.0
    assert penetration(0.0, 3.0, [(5.0, 3.0, 1.0), (0.0, 3.5, 1.0)], SCALAR_OPS) == pytest.approx(0.5)


# -- integration ------------------------------------------------------------------------------------------------
def test_process_noise_goes_to_the_velocities_and_to_the_reel_only_when_slack():
    s = list(np.arange(12.0))
    dW = [0.1, 0.2, 0.3, 0.4]
    taut = add_process_noise(s, dW, False, SCALAR_OPS)
    assert taut[4:8] == [4.1, 5.2, 6.2, 7.4] and taut[:4] == s[:4] and taut[8:] == s[8:]
    assert add_process_noise(s, dW, True, SCALAR_OPS)[6] == 6.3
    slack = add_process_noise([np.array([v, v]) for v in s], dW, np.array([True, False]), NUMPY_OPS)
    assert slack[6].tolist() == [6.3, 6.2]  # slack: the reel has its own noise
    assert slack[5].tolist() == [5.2, 5.2] and slack[7].tolist() == [7.4, 7.4]


def test_em_step_keeps_the_tether_taut_and_stops_at_the_hull():
    x = rest_state((0.0, 0.31, 0.0))
    x[5] = x[6] = -1.0  # reeling in fast
    nxt = em_step(list(x), list(x[8:]), P.view(), 0.05, [0.0, 0.0, 0.7, 0.0], SCALAR_OPS)
    assert nxt[1] == P.min_radius_m and nxt[2] == nxt[1] and nxt[5] == 0.0 and nxt[6] == 0.0
    short = dataclasses.replace(P, min_radius_m=0.1)
    nxt = em_step(list(x), list(x[8:]), short.view(), 0.05, None, SCALAR_OPS, short.min_radius_m)
    assert nxt[1] == pytest.approx(0.31 - 0.05) and nxt[5] == nxt[6] < 0.0


def test_rollout_refuses_what_it_cannot_integrate():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 2)
    hold = open_loop(np.tile(P.gravity_trim(), (3, 1)))
    with pytest.raises(ValueError, match="^x0 has 3 rows for 2 models"):
        rollout(np.tile(X0, (3, 1)), hold, models, 0.05, 3)
    with pytest.raises(ValueError, match=r"^increments must have shape \(3, 4, 2\), got \(3, 4, 1\)"):
        rollout(X0, hold, models, 0.05, 3, np.zeros((3, 4, 1)))
    for dt in (0.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="^dt_s must be positive"):
            rollout(X0, hold, models, dt, 3)
    with pytest.raises(ValueError, match="^x0: tether radius"):
        rollout(np.zeros(12), hold, models, 0.05, 3)


def test_rollout_starts_each_model_from_its_own_state_and_reports_its_step():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 2)
    starts = np.stack([rest_state((0.0, 3.0, 0.0)), rest_state((1.0, 2.0, 1.0))])
    out = rollout(starts, open_loop(np.tile(P.gravity_trim(), (4, 1))), models, 0.05, 4)
    assert out.dt_s == 0.05 and np.allclose(out.times_s, [0.0, 0.05, 0.1, 0.15, 0.2])
    assert np.allclose(out.states[:, -1], starts, atol=1e-12)  # both at rest at trim
    assert out.outputs.shape == (2, 5, 3) and np.allclose(out.outputs[1, 0], [1.0, 2.0, 1.0])
    assert out.inputs.shape == (2, 4, 4)


def test_an_open_loop_policy_plays_per_model_sequences():
    u = np.zeros((2, 4, 3))
    u[:, 2, :] = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    policy = open_loop(u)
    assert policy(1, np.zeros((12, 3)))[2].tolist() == [4.0, 5.0, 6.0]
    shared = open_loop(np.ones((2, 4)))
    assert shared(0, np.zeros((12, 5))).shape == (4, 5)


@pytest.mark.parametrize("dt, ok", [(0.0, False), (0.05, True), (0.0501, False), (math.inf, False)])
def test_the_plant_physics_step_range(dt, ok):
    models = ModelBatch.expected(P, np.zeros((0, 3)), 1)
    if ok:
        HybridPlant(models, X0, NoiseConfig.off(), np.random.default_rng(0), dt)
    else:
        with pytest.raises(ValueError, match=r"^physics_dt_s must be in \(0, 0.05\] s"):
            HybridPlant(models, X0, NoiseConfig.off(), np.random.default_rng(0), dt)
    with pytest.raises(ValueError, match="^x0 contains NaN"):
        HybridPlant(models, np.full(12, np.nan), NoiseConfig.off(), np.random.default_rng(0))


@pytest.mark.parametrize("n", [1, 3])
def test_the_plant_keeps_time_and_its_substeps(n):
    models = ModelBatch.expected(P, np.zeros((0, 3)), n)
    hanging = rest_state((0.0, 3.0, 0.0))
    plant = HybridPlant(models, hanging, NoiseConfig.off(), np.random.default_rng(0), 1e-3)
    assert plant.time_s == 0.0 and plant.noise == NoiseConfig.off()
    assert (plant.slack is False) if n == 1 else (plant.slack.dtype == bool and not plant.slack.any())
    plant.advance(P.gravity_trim(), 0.25)
    plant.advance(P.gravity_trim(), 0.25)
    assert plant.time_s == pytest.approx(0.5)
    assert np.allclose(plant.state.reshape(n, 12), hanging, atol=1e-12)  # at rest at trim: stays
    events = plant.advance(P.gravity_trim() + [0.0, 0.0, -3000.0, 0.0], 3.0)  # into the hull
    assert np.all(events.end_stops > 100) and events.end_stops.dtype.kind == "i" and events.end_stops.shape == (n,)
    with pytest.raises(ValueError, match="^plant input contains NaN or inf"):
        plant.advance([0.0, math.nan, 0.0, 0.0], 0.1)


@pytest.mark.parametrize("n", [1, 2])
def test_the_plants_process_noise_has_the_configured_intensity(n):
    """Velocity increments over one substep: D sqrt(h) N(0, 1), per component, from the plant's own generator."""
    models = ModelBatch.expected(P, np.zeros((0, 3)), n)
    noise = NoiseConfig(process_std=(0.05, 0.1, 0.0, 0.02), sensing_std=0.0)
    plant = HybridPlant(models, X0, noise, np.random.default_rng(1), 1e-3)
    quiet = HybridPlant(models, X0, NoiseConfig.off(), np.random.default_rng(1), 1e-3)
    jumps = []
    for _ in range(400):
        before = plant.state.reshape(n, 12).copy()
        plant.advance(P.gravity_trim(), 1e-3)
        if n == 1:  # the same substep without noise, from the same state
            quiet._x = before[0].copy()
        else:
            quiet._s = list(before.T.copy())
        quiet.advance(P.gravity_trim(), 1e-3)
        jumps.append(plant.state.reshape(n, 12) - quiet.state.reshape(n, 12))
    jumps = np.array(jumps)
    std = jumps[:, :, [4, 5, 7]].std(axis=(0, 1))
    assert std == pytest.approx(np.array([0.05, 0.1, 0.02]) * math.sqrt(1e-3), rel=0.15)


def test_run_plant_and_simulate_open_loop_hold_each_input_for_a_step():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 2)
    seen = []

    def policy(k, x):  # the rollouts' shape: state-major in, (4, n) out
        seen.append((k, x.shape))
        return np.tile((P.gravity_trim() + [0.0, 0.0, 100.0 * k, 0.0])[:, None], (1, 2))

    plant = HybridPlant(models, X0, NoiseConfig.off(), np.random.default_rng(0), 1e-3)
    states, events = run_plant(plant, policy, 3, 0.1)
    assert seen == [(0, (12, 2)), (1, (12, 2)), (2, (12, 2))] and states.shape == (2, 4, 12)
    assert plant.time_s == pytest.approx(0.3) and events.slack_onsets.dtype.kind == "i"
    u = np.tile(P.gravity_trim() + [0.0, 0.0, 100.0, 0.0], (3, 1))
    a, _ = simulate_open_loop(X0, u, models, NoiseConfig.off(), np.random.default_rng(0))
    b, _ = simulate_open_loop(X0, u, models, NoiseConfig.off(), np.random.default_rng(0), dt_s=0.05, physics_dt_s=1e-3)
    assert np.array_equal(a, b) and a.shape == (2, 4, 12)
    c, _ = simulate_open_loop(X0, u, models, NoiseConfig.off(), np.random.default_rng(0), dt_s=0.1)
    assert not np.allclose(a[:, -1], c[:, -1])  # the step length matters


# -- the feedback law and the tracker -----------------------------------------------------------------------------
@pytest.mark.parametrize("kp, kd", [((1.0,) * 3, (1.0,) * 4), ((1.0,) * 4, (1.0,) * 3), ((-1.0, 0, 0, 0), (0,) * 4),
                                    ((0,) * 4, (math.nan, 0, 0, 0)), ((math.inf, 0, 0, 0), (0,) * 4)])
def test_bad_gains_are_refused(kp, kd):
    with pytest.raises(ValueError, match=r"^FeedbackGains.k[pd] must be 4 \(or, in 3D, 6\) finite gains >= 0"):
        FeedbackGains(kp, kd)


def test_open_loop_gains_are_zero_and_small_gains_are_fine():
    ol = FeedbackGains.open_loop()
    assert ol.kp == (0.0,) * 4 and ol.kd == (0.0,) * 4 and ol.is_open_loop
    assert not FeedbackGains((0.5, 0, 0, 0), (0.0,) * 4).is_open_loop
    assert not FeedbackGains((0.0,) * 4, (0, 0, 0, 0.5)).is_open_loop
    law = FeedbackLaw(ol)
    x = X0.copy()
    x[1] += 1.0
    assert np.array_equal(law(P.gravity_trim(), X0, x), P.gravity_trim())  # the plan as it is


def test_the_law_is_the_same_on_one_state_and_on_a_batch():
    law = FeedbackLaw()
    rng = np.random.default_rng(2)
    x = X0 + rng.normal(0, 0.05, (5, 12))
    u_ff = np.tile(P.gravity_trim(), (5, 1)) + rng.normal(0, 20, (5, 4))
    batch = law(u_ff, np.tile(X0, (5, 1)), x)
    for i in range(5):
        assert np.allclose(law(u_ff[i], X0, x[i]), batch[i], rtol=0, atol=1e-12)
    assert np.allclose(law(u_ff[0], X0, x), law(np.tile(u_ff[0], (5, 1)), np.tile(X0, (5, 1)), x))
    assert law([0, 0, -882, 0], list(X0), list(X0)).dtype == float


@pytest.mark.parametrize("kwargs", [{"plan_timeout_s": -0.1}, {"activation_latency_s": -0.1}])
def test_tracker_timeouts_must_be_non_negative(kwargs):
    with pytest.raises(ValueError, match="^timeouts and latencies must be >= 0"):
        TrackerConfig(**kwargs)
    TrackerConfig(plan_timeout_s=0.0, activation_latency_s=0.0)


def test_tracker_gains_and_model_come_from_the_mission_it_is_given():
    from uuv_feedback.law import FeedbackGains

    with pytest.raises(ValueError, match="^FeedbackGains.kd"):
        FeedbackGains(kd=(1.0, 1.0))
    with pytest.raises(ValueError, match="^FeedbackGains.kp"):
        FeedbackGains(kp=(1.0, 1.0))
    with pytest.raises(ValueError, match="^FeedbackGains.kp"):
        FeedbackGains(kp=(1.0, float("nan"), 1.0, 1.0))
    light = dataclasses.replace(P, m_bar=50.0)
    tr = PlanTracker(TrackerConfig(), light, FeedbackGains((0.0, 10.0, 0.0, 0.0), (0.0, 0.0, 0.0, 5.0)))
    assert tr.law.gains.kd == (0.0, 0.0, 0.0, 5.0) and tr.law.params is light and tr.params is light
    assert np.array_equal(tr.trim, light.gravity_trim())


def _hold_plan(t0=0.0, steps=10, dt=0.1, r_end=3.5):
    nominal = np.tile(X0, (steps + 1, 1))
    nominal[:, 1] = nominal[:, 2] = np.linspace(3.0, r_end, steps + 1)
    nominal[:, 4] = 0.3  # swinging
    nominal[:, 5] = nominal[:, 6] = 0.5  # moving out along the plan
    nominal[:, 8], nominal[:, 9] = 5.0, 7.0  # force states the hold must keep
    return Plan(t0, dt, np.tile(P.gravity_trim(), (steps, 1)), nominal)


def test_tracker_boundaries_in_time():
    tr = PlanTracker(TrackerConfig(plan_timeout_s=0.5, activation_latency_s=0.2))
    plan = _hold_plan(t0=1.0)  # ends at 2.0
    assert tr.offer(plan, 2.0) == ""  # ending right now is not in the past
    assert "in the past" in tr.offer(plan, 2.0001)
    assert tr.command(X0, 1.2 - 1e-6)[1] != TRACK
    assert tr.command(X0, 1.2)[1] == TRACK  # exactly at t0 + latency
    assert tr.command(X0, 2.5)[1] == TRACK  # exactly at the end + timeout: still the plan's last point
    u, mode = tr.command(X0, 2.5 + 1e-6)
    assert mode == HOLD_STALE_PLAN
    ref = tr.hold_reference
    assert ref[1] == pytest.approx(3.5) and np.all(ref[4:8] == 0.0)  # the last point, at rest
    assert ref[8] == 5.0 and ref[9] == 7.0


def test_tracker_takes_the_latest_due_plan_and_keeps_later_ones_pending():
    tr = PlanTracker(TrackerConfig(activation_latency_s=0.0))
    late, early, mid = _hold_plan(t0=3.0), _hold_plan(t0=1.0), _hold_plan(t0=2.0)
    for plan in (late, early, mid):
        tr.offer(plan, 0.0)
    assert [p.t0_s for _, p in tr.pending] == [1.0, 2.0, 3.0]  # sorted by take-over time
    tr.command(X0, 2.0)
    assert tr.active is mid and [p.t0_s for _, p in tr.pending] == [3.0]
    tr.command(X0, 2.999999)
    assert tr.active is mid
    tr.command(X0, 3.0)
    assert tr.active is late and tr.pending == []


def test_tracker_hold_reference_follows_the_plan_while_tracking():
    tr = PlanTracker()
    tr.offer(_hold_plan(), 0.0)
    tr.command(X0, 0.55)
    assert tr.hold_reference[1] == pytest.approx(3.0 + 0.5 * 0.55 / 1.0) and np.all(tr.hold_reference[4:8] == 0.0)


@pytest.mark.parametrize("x, t", [(None, 1.0), (np.zeros(11), 1.0), (np.full(12, np.nan), 1.0), (X0, math.nan),
                                  (X0, math.inf)])
def test_each_unusable_input_alone_gives_the_trim(x, t):
    tr = PlanTracker()
    tr.offer(_hold_plan(), 0.0)
    u, mode = tr.command(x, t)
    assert mode == HOLD_BAD_STATE and np.array_equal(u, P.gravity_trim())


def test_plans_taking_over_at_the_same_instant_keep_their_order():
    tr = PlanTracker(TrackerConfig(activation_latency_s=0.0))
    first, second = _hold_plan(t0=1.0), _hold_plan(t0=1.0, r_end=4.0)
    tr.offer(first, 0.0)
    tr.offer(second, 0.0)
    tr.command(X0, 1.5)
    assert tr.active is second  # the newer of two plans for the same instant


def test_the_law_broadcasts_mixed_shapes():
    law = FeedbackLaw()
    u_ff = np.tile(P.gravity_trim(), (5, 1))
    x = X0.copy()
    x[1] += 0.1
    shared = law(u_ff, X0, x)  # one nominal and one state for five feedforwards
    assert shared.shape == (5, 4) and np.allclose(shared, law(P.gravity_trim(), X0, x))
    assert law(u_ff, np.tile(X0, (5, 1)), x).shape == (5, 4)


# -- the hybrid tether, event by event ----------------------------------------------------------------------------
from uuv_sim.plant import catch_tether, compiled_substeps, hybrid_substep  # noqa: E402


def _slack_pair():
    """Two slack states side by side: the UUV inside the tether's length (0) and just run out past it (1)."""
    s = [np.array([v, v]) for v in rest_state((0.0, 3.0, 0.0))]
    s[1] = np.array([2.9, 3.0001])
    s[2] = np.array([3.0, 3.0])
    s[5] = np.array([0.8, 0.8])  # the UUV moving out
    s[6] = np.array([0.1, 0.1])  # faster than the reel
    s[3] = np.array([7.0, 7.0])  # the vessel far away: its X is not a length
    s[7] = np.array([-0.2, -0.2])
    return s


def test_the_tether_catches_only_a_uuv_that_has_run_out_to_it():
    s = _slack_pair()
    out, caught = catch_tether(s, np.array([True, True]), P.view(), NUMPY_OPS)
    assert caught.tolist() == [False, True]
    assert out[1].tolist() == [2.9, 3.0] and out[2].tolist() == [3.0, 3.0]  # inside: untouched
    v = (P.m * 0.8 + P.M_l * 0.1) / (P.m + P.M_l)
    assert out[5].tolist() == [0.8, pytest.approx(v)] and out[6].tolist() == [0.1, pytest.approx(v)]
    s[1] = np.array([3.0, 3.0])  # exactly at the tether's length: caught
    assert catch_tether(s, np.array([True, True]), P.view(), NUMPY_OPS)[1].tolist() == [True, True]
    assert catch_tether(s, np.array([False, False]), P.view(), NUMPY_OPS)[1].tolist() == [False, False]


def test_a_slack_substep_keeps_the_reel_apart_and_counts_no_new_onset():
    s = _slack_pair()
    s[1] = np.array([2.5, 2.6])
    u = list(np.tile(P.gravity_trim()[:, None], (1, 2)))
    out, slack, (went_slack, caught, stopped) = hybrid_substep(s, u, P.view(), np.array([True, True]), None, 1e-3,
                                                               P.min_radius_m, NUMPY_OPS)
    assert slack.tolist() == [True, True] and not went_slack.any() and not caught.any() and not stopped.any()
    assert np.allclose(out[2], 3.0 + 1e-3 * 0.1, atol=1e-6)  # the reel pays out on its own
    # the reel alone: M_l l_dd = f_l - c_l l_dot, solved exactly over the substep
    terminal = P.gravity_trim()[2] / P.c_l
    reel_speed = terminal + (0.1 - terminal) * math.exp(-P.c_l / P.M_l * 1e-3)
    assert np.allclose(out[6], reel_speed, rtol=1e-9) and np.all(out[6] != out[5])
    assert np.all(out[1] < out[2])


def test_a_barely_taut_tether_stays_taut_and_a_pushed_one_goes_slack():
    x = rest_state((0.0, 3.0, 0.0))
    # at rest hanging straight: tension = M_l r_dd - f_l with (m + M_l) r_dd = m_bar g + f_l
    f_l_for = lambda t: (t - P.M_l * P.m_bar * P.g / (P.m + P.M_l)) / (P.M_l / (P.m + P.M_l) - 1.0)  # noqa: E731
    for tension, goes_slack in ((0.5, False), (-50.0, True)):
        s = list(x)
        s[10] = f_l_for(tension)
        _, t = hybrid_rhs(s, s[8:], P.view(), False, SCALAR_OPS)
        assert t == pytest.approx(tension, abs=1e-9)
        _, slack, (went_slack, _, _) = hybrid_substep(s, s[8:], P.view(), False, None, 1e-3, P.min_radius_m,
                                                      SCALAR_OPS)
        assert slack == goes_slack and went_slack == goes_slack


def test_the_compiled_substeps_accumulate_state_and_slack_and_count_events_once():
    fn = compiled_substeps(1e-3, 5, P.min_radius_m)
    assert fn.name() == "hybrid_substeps_5"
    x = rest_state((0.0, 3.0, 0.0))
    u = x[8:] + [0.0, 0.0, 5000.0, 0.0]  # the reel pays out faster than the UUV sinks
    x[10] = u[2]
    xs, slack, _, _, events = (np.asarray(v) for v in fn(x, 0.0, np.array(P.view(), float)[:N_BODY_PARAMS], u, np.zeros((4, 5))))
    assert slack.ravel().tolist() == [1.0] * 5  # slack from the first substep on, carried along
    assert events.sum(axis=1).tolist() == [1.0, 0.0, 0.0]  # one onset
    assert np.all(xs[2] > xs[1])
    noisy = np.asarray(fn(x, 0.0, np.array(P.view(), float)[:N_BODY_PARAMS], u, np.full((4, 5), 0.01))[0])
    assert not np.allclose(noisy, xs)  # the noise reaches the state


def test_batch_plants_get_independent_noise_and_a_quiet_plant_leaves_its_generator_alone():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 3)
    hanging = rest_state((0.0, 3.0, 0.0))
    plant = HybridPlant(models, hanging, NoiseConfig(), np.random.default_rng(3), 1e-3)
    plant.advance(P.gravity_trim(), 0.2)
    states = plant.state
    assert not np.allclose(states[0], states[1]) and not np.allclose(states[1], states[2])
    for n in (1, 3):
        rng = np.random.default_rng(8)
        quiet = HybridPlant(ModelBatch.expected(P, np.zeros((0, 3)), n), hanging, NoiseConfig.off(), rng, 1e-3)
        quiet.advance(P.gravity_trim(), 0.1)
        assert rng.random() == np.random.default_rng(8).random()  # no draws were spent


def test_the_single_plants_noise_channels_are_independent():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 1)
    hanging = rest_state((0.0, 3.0, 0.0))
    noise = NoiseConfig(process_std=(0.05, 0.05, 0.0, 0.05), sensing_std=0.0)
    plant = HybridPlant(models, hanging, noise, np.random.default_rng(1), 1e-3)
    quiet = HybridPlant(models, hanging, NoiseConfig.off(), np.random.default_rng(1), 1e-3)
    jumps = []
    for _ in range(300):
        quiet._x = plant.state.copy()
        plant.advance(P.gravity_trim(), 2e-3)  # two substeps
        quiet.advance(P.gravity_trim(), 2e-3)
        jumps.append(plant.state - quiet.state)
    jumps = np.array(jumps)
    assert abs(np.corrcoef(jumps[:, 4], jumps[:, 7])[0, 1]) < 0.2
    assert abs(np.corrcoef(jumps[:, 4], jumps[:, 5])[0, 1]) < 0.2
    assert jumps[:, 4].std() == pytest.approx(0.05 * math.sqrt(2e-3), rel=0.2)


def test_rollout_stops_at_the_hull_of_the_models_own_vessel():
    small_hull = dataclasses.replace(P, min_radius_m=0.1)
    models = ModelBatch.expected(small_hull, np.zeros((0, 3)), 1)
    x = rest_state((0.0, 0.5, 0.0))
    reel_in = open_loop(np.tile(P.gravity_trim() + [0.0, 0.0, -3000.0, 0.0], (60, 1)))
    out = rollout(x, reel_in, models, 0.05, 60)
    assert out.states[0, :, 1].min() == pytest.approx(0.1)


def test_simulate_open_loop_draws_its_noise_from_the_generator_it_is_given():
    models = ModelBatch.expected(P, np.zeros((0, 3)), 2)
    hanging = rest_state((0.0, 3.0, 0.0))
    u = np.tile(P.gravity_trim(), (10, 1))
    a, _ = simulate_open_loop(hanging, u, models, NoiseConfig(), np.random.default_rng(4))
    b, _ = simulate_open_loop(hanging, u, models, NoiseConfig(), np.random.default_rng(4))
    c, _ = simulate_open_loop(hanging, u, models, NoiseConfig(), np.random.default_rng(5))
    assert np.array_equal(a, b) and not np.allclose(a, c)
    fine, _ = simulate_open_loop(hanging, u, models, NoiseConfig(), np.random.default_rng(4), physics_dt_s=2e-3)
    assert not np.array_equal(fine, a)  # the physics step is the one given
