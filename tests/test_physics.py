"""The model against physics computed independently of its equations.

Each expectation here comes from the UUV's position alone — ``y = h(x)``,
differentiated numerically — and textbook mechanics of a pendulum hanging
from a moving pivot, never from the model's own intermediate formulas:

* drag acts on the velocity *through the water*, read off the position;
* the vessel's acceleration swings the UUV back (the moving-pivot term);
* each actuator lag has its own time constant (docs/design.md §1 table);
* energy balance with the vessel moving and drag on: the change of
  mechanical energy equals the work of the inputs, the drag and the pivot;
* the same on the hybrid plant (taut and slack), compiled and batched.
"""
import dataclasses
import math

import numpy as np
import pytest

from uuv_sim.integrate import rk4_step
from uuv_sim.plant import HybridPlant
from uuv_sim.model import (
    NUMPY_OPS,
    SCALAR_OPS,
    ModelParams,
    hybrid_rhs,
    output_map,
    rest_state,
    state_derivative,
    taut_rhs,
)
from uuv_sim.uncertainty import ModelBatch, NoiseConfig

P = ModelParams()
FRICTIONLESS = dataclasses.replace(P, c_r=0.0, c_theta=0.0, c_l=0.0, c_X=0.0)
H_FD = 1e-6


def random_states(rng, n):
    x = np.zeros((n, 12))
    x[:, 0] = rng.uniform(-1.0, 1.0, n)
    x[:, 1] = x[:, 2] = rng.uniform(1.0, 6.0, n)
    x[:, 3] = rng.uniform(-3.0, 3.0, n)
    x[:, 4:8] = rng.normal(scale=0.6, size=(n, 4))
    x[:, 6] = x[:, 5]  # taut: the winch moves with the UUV
    x[:, 8:] = rng.uniform(-300.0, 300.0, size=(n, 4)) + P.gravity_trim()
    return x


def position(x):
    """The UUV's ``(x, d)`` [m] for states ``(..., 12)``."""
    return output_map(x)[..., :2]


def uuv_velocity(x):
    """``d/dt (x, d)`` by central differences of the position along the joint velocities."""
    move = np.zeros_like(x)
    move[..., 0:4] = x[..., 4:8]
    return (position(x + H_FD * move) - position(x - H_FD * move)) / (2 * H_FD)


def polar_units(x):
    """Unit vectors of growing ``r`` and of growing ``theta`` at the UUV, by differences of the position."""
    def along(index):
        step = np.zeros_like(x)
        step[..., index] = H_FD
        return (position(x + step) - position(x - step)) / (2 * H_FD)

    e_r = along(1)
    e_theta = along(0) / x[..., 1:2]
    return e_r, e_theta


def water_velocity(x):
    """The UUV's velocity through still water, ``(v_theta, v_r)`` [m/s], from its position alone."""
    v = uuv_velocity(x)
    e_r, e_theta = polar_units(x)
    return np.sum(v * e_theta, axis=-1), np.sum(v * e_r, axis=-1)


def test_the_position_gives_orthonormal_polar_units(rng):
    x = random_states(rng, 20)
    e_r, e_theta = polar_units(x)
    assert np.allclose(np.linalg.norm(e_r, axis=1), 1.0, atol=1e-8)
    assert np.allclose(np.linalg.norm(e_theta, axis=1), 1.0, atol=1e-8)
    assert np.allclose(np.sum(e_r * e_theta, axis=1), 0.0, atol=1e-8)


@pytest.mark.parametrize("which", ["theta", "r"])
def test_drag_acts_on_the_velocity_through_the_water(rng, which):
    """Drag alone (difference to a drag-free model) is ``-c |v| v`` of the water velocity from the position."""
    x = random_states(rng, 200)
    u = x[:, 8:]  # no lag transient: isolates the mechanics
    with_drag = dataclasses.replace(P, c_r=0.0) if which == "theta" else dataclasses.replace(P, c_theta=0.0)
    drag_free = dataclasses.replace(P, c_r=0.0, c_theta=0.0)
    delta = state_derivative(x, u, with_drag) - state_derivative(x, u, drag_free)
    v_theta, v_r = water_velocity(x)
    m, r = P.m, x[:, 1]
    if which == "theta":
        expected = -P.c_theta * np.abs(v_theta) * v_theta / (m * r)
        assert np.allclose(delta[:, 4], expected, rtol=1e-6, atol=1e-7)
        assert np.allclose(delta[:, 5], 0.0, atol=1e-12)
    else:
        expected = -P.c_r * np.abs(v_r) * v_r / (m + P.M_l)  # the winch moves with a taut tether
        assert np.allclose(delta[:, 5], expected, rtol=1e-6, atol=1e-7)
        assert np.allclose(delta[:, 6], expected, rtol=1e-6, atol=1e-7)
        assert np.allclose(delta[:, 4], 0.0, atol=1e-12)
    assert np.all(delta[:, 7] == 0.0)  # the vessel does not feel the UUV's drag (docs/design.md §1 model)
    # the vessel's motion matters: the same UUV motion with the vessel at rest drags differently
    assert np.max(np.abs(x[:, 7])) > 0.5


def test_a_towed_uuv_is_dragged_back_by_the_water():
    """Tether vertical, vessel and UUV moving at 0.8 m/s together: the water streams past the UUV."""
    x = rest_state((1.0, 3.0, 1.0))
    x[7] = 0.8
    v_theta, v_r = water_velocity(x[None])
    assert v_theta[0] == pytest.approx(-0.8, abs=1e-8)  # the water streams past it backwards
    assert v_r[0] == pytest.approx(0.0, abs=1e-8)
    delta = state_derivative(x, x[8:]) - state_derivative(x, x[8:], dataclasses.replace(P, c_r=0.0, c_theta=0.0))
    assert delta[4] == pytest.approx(P.c_theta * 0.8 ** 2 / (P.m * x[1]), rel=1e-9)  # pushed along with the vessel


@pytest.mark.parametrize("theta0", [0.0, 0.3, -0.5])
def test_a_frictionless_pendulum_trails_an_accelerating_vessel(theta0):
    """Moving pivot: ``r theta_dd = X_dd cos(theta) - (m_bar / m) g sin(theta)``, at rest."""
    r = 4.0
    x = np.zeros(12)
    x[0], x[1], x[2] = theta0, r, r
    force_n = 2150.0  # X_dd = 2 m/s²
    x[8:] = (0.0, 0.0, -P.m_bar * P.g * math.cos(theta0), force_n)
    dx = state_derivative(x, x[8:], FRICTIONLESS)
    x_dd = force_n / P.M
    assert dx[7] == pytest.approx(x_dd, rel=1e-12)
    expected = (x_dd * math.cos(theta0) - P.m_bar / P.m * P.g * math.sin(theta0)) / r
    assert dx[4] == pytest.approx(expected, rel=1e-12, abs=1e-12)
    if theta0 == 0.0:
        assert dx[4] > 0.0  # the UUV falls behind: x = X - r sin(theta) lags the vessel
    # in the accelerating frame the UUV hangs still where tan(theta) = m X_dd / (m_bar g)
    trail = math.atan(P.m * x_dd / (P.m_bar * P.g))
    x[0] = trail
    x[8:] = (0.0, 0.0, 0.0, force_n)
    assert state_derivative(x, x[8:], FRICTIONLESS)[4] == pytest.approx(0.0, abs=1e-12)


def test_coriolis_and_centrifugal_terms_of_polar_coordinates():
    """Hanging straight down with no gravity load: ``r theta_dd = -2 r_dot theta_dot``, ``r_dd ∝ r theta_dot²``."""
    r, omega, r_dot = 3.0, 0.4, 0.25
    x = np.zeros(12)
    x[1] = x[2] = r
    x[4], x[5], x[6] = omega, r_dot, r_dot
    x[10] = -P.m_bar * P.g  # the winch carries the UUV's weight
    dx = state_derivative(x, x[8:], FRICTIONLESS)
    assert dx[4] == pytest.approx(-2.0 * r_dot * omega / r, rel=1e-12)
    assert dx[5] == pytest.approx(P.m * r * omega ** 2 / (P.m + P.M_l), rel=1e-12)
    assert dx[6] == dx[5]


def test_the_time_constants_are_the_spec_table():
    assert P.time_constants_s == (0.1, 0.1, 0.5, 1.0)  # theta, r, l, X (docs/design.md §1)


def _step_forces(x0, channel, step_n, seconds, h=1e-3):
    u = list(x0[8:])
    u[channel] += step_n
    s = list(x0)
    for _ in range(int(round(seconds / h))):
        s = rk4_step(lambda z: taut_rhs(z, u, P.view(), SCALAR_OPS), s, h)
    return np.array(s[8:])


@pytest.mark.parametrize("channel", [0, 1, 2, 3])
def test_each_actuator_step_response_has_its_own_time_constant(channel):
    """After one time constant a step has risen to 1 - 1/e, in its own channel only."""
    x0 = rest_state((0.0, 3.0, 0.0))
    tau = P.time_constants_s[channel]
    step_n = 100.0
    f = _step_forces(x0, channel, step_n, tau)
    rise = f - x0[8:]
    assert rise[channel] == pytest.approx(step_n * (1.0 - math.exp(-1.0)), rel=1e-9)
    assert np.all(rise[np.arange(4) != channel] == 0.0)


@pytest.mark.parametrize("channel", [0, 1, 2, 3])
def test_the_hybrid_plant_lags_each_channel_by_its_own_time_constant(channel):
    x0 = rest_state((0.0, 3.0, 0.0))
    tau = P.time_constants_s[channel]
    u = x0[8:].copy()
    u[channel] += 100.0
    single = HybridPlant(ModelBatch.expected(P, np.zeros((0, 3)), 1), x0, NoiseConfig.off(), np.random.default_rng(0))
    batch = HybridPlant(ModelBatch.expected(P, np.zeros((0, 3)), 2), x0, NoiseConfig.off(), np.random.default_rng(0))
    single.advance(u, tau)
    batch.advance(u, tau)
    for f in (single.state[8:], batch.state[0, 8:], batch.state[1, 8:]):
        rise = f - x0[8:]
        assert rise[channel] == pytest.approx(100.0 * (1.0 - math.exp(-1.0)), rel=1e-9)
        assert np.all(rise[np.arange(4) != channel] == 0.0)


def _power_w(x, params, slack=False):
    """Power of the inputs, the drag and the moving pivot on the system [W], from positions and the tension.

    The tether pulls the UUV toward the vessel (along -e_r) and the winch the
    other way; with a taut tether their work cancels except for the pivot's
    own motion, ``T X_dot sin(theta)``. Slack, the tether does no work.
    """
    v_theta, v_r = water_velocity(x)
    f_th, f_r, f_l, f_X = x[..., 8], x[..., 9], x[..., 10], x[..., 11]
    theta, l_dot, X_dot = x[..., 0], x[..., 6], x[..., 7]
    power = (
        (f_th - params.c_theta * np.abs(v_theta) * v_theta) * v_theta
        + (f_r - params.c_r * np.abs(v_r) * v_r) * v_r
        + (f_l - params.c_l * l_dot) * l_dot
        + (f_X - params.c_X * X_dot) * X_dot
    )
    if not slack:
        l_dd = state_derivative(x, x[..., 8:], params)[..., 6]
        tension = params.M_l * l_dd + params.c_l * l_dot - f_l  # docs/design.md §1 definition
        power = power + tension * X_dot * np.sin(theta)
    return power


def _energy_j(x, params):
    """Kinetic energy of UUV, winch and vessel plus the UUV's apparent-weight potential [J]."""
    v = uuv_velocity(x)
    depth = position(x)[..., 1]
    return (0.5 * params.m * np.sum(v * v, axis=-1) - params.m_bar * params.g * depth
            + 0.5 * params.M_l * x[..., 6] ** 2 + 0.5 * params.M * x[..., 7] ** 2)


def _swinging_start():
    x = rest_state((1.0, 3.0, 0.0))  # theta0 ~ -0.32 rad
    x[4], x[5], x[6], x[7] = 0.3, 0.2, 0.2, 0.5
    return x


def test_energy_balance_with_the_vessel_moving_and_drag_on():
    """``E(t) - E(0) = ∫ P dt``: inputs, drag and the pivot's work, vessel accelerating under its own force."""
    x0 = _swinging_start()
    u = list(x0[8:] + (30.0, -40.0, 800.0, 1500.0))  # forces ramp through the lags while the vessel speeds up
    h = 1e-3
    s, traj = list(x0), [x0]
    for _ in range(3000):
        s = rk4_step(lambda z: taut_rhs(z, u, P.view(), SCALAR_OPS), s, h)
        traj.append(np.array(s))
    traj = np.array(traj)
    energy, power = _energy_j(traj, P), _power_w(traj, P)
    work = np.sum(0.5 * (power[1:] + power[:-1]) * h)
    assert abs(traj[-1, 3] - traj[0, 3]) > 1.0 and abs(energy[-1] - energy[0]) > 100.0  # a real test
    assert energy[-1] - energy[0] == pytest.approx(work, rel=1e-4)
    # the drag's share is far above the tolerance: a wrong drag breaks the balance
    v_theta, v_r = water_velocity(traj)
    dissipated = np.sum(P.c_theta * np.abs(v_theta) ** 3 + P.c_r * np.abs(v_r) ** 3) * h
    assert dissipated > 1e-2 * abs(work)


def test_energy_is_conserved_without_drag_and_with_the_vessel_at_rest():
    """Frictionless, constant winch force (potential ``-f_l r``), no thrust: ``E - f_l r`` stays put."""
    x0 = rest_state((1.0, 3.0, 0.0), FRICTIONLESS)  # swings: theta0 ~ -0.32 rad
    x0[4], x0[5], x0[6] = 0.2, 0.1, 0.1
    u = list(FRICTIONLESS.gravity_trim())
    s = list(x0)
    for _ in range(10000):  # 10 s of RK4 at 1 ms
        s = rk4_step(lambda z: taut_rhs(z, u, FRICTIONLESS.view(), SCALAR_OPS), s, 1e-3)
    conserved = lambda z: _energy_j(z, FRICTIONLESS) - z[10] * z[1]  # noqa: E731
    assert abs(conserved(np.array(s)) - conserved(x0)) < 1e-6 * abs(conserved(x0))
    assert abs(np.array(s)[0] - x0[0]) > 0.05  # it did swing


def test_energy_balance_of_the_slack_dynamics():
    """Slack: UUV and winch move on their own, the tether does no work."""
    x0 = _swinging_start()
    x0[6] = -0.3  # the winch reels in while the UUV moves out: they separate
    u = list(x0[8:] + (20.0, 10.0, 200.0, 900.0))
    h = 1e-3
    s, traj = list(x0), [x0]
    for _ in range(1000):
        s = rk4_step(lambda z: hybrid_rhs(z, u, P.view(), True, SCALAR_OPS)[0], s, h)
        traj.append(np.array(s))
    traj = np.array(traj)
    assert traj[-1, 2] < traj[-1, 1] - 0.1  # apart
    energy, power = _energy_j(traj, P), _power_w(traj, P, slack=True)
    work = np.sum(0.5 * (power[1:] + power[:-1]) * h)
    assert energy[-1] - energy[0] == pytest.approx(work, rel=1e-4)


def test_the_hybrid_model_is_the_taut_model_while_taut_and_newton_when_slack(rng):
    x = random_states(rng, 50)
    u = x[:, 8:] + rng.uniform(-100, 100, size=(50, 4))
    s, uc = list(x.T), list(u.T)
    taut = np.array(taut_rhs(s, uc, P.view(), NUMPY_OPS))
    hybrid_taut, _ = hybrid_rhs(s, uc, P.view(), np.zeros(50, bool), NUMPY_OPS)
    assert np.array_equal(np.array(hybrid_taut), taut)
    slack, _ = hybrid_rhs(s, uc, P.view(), np.ones(50, bool), NUMPY_OPS)
    slack = np.array(slack)
    # slack: Newton for the UUV alone along e_r, and for the winch alone
    th, r, th_d, X_d = x[:, 0], x[:, 1], x[:, 4], x[:, 7]
    X_dd = (x[:, 11] - P.c_X * X_d) / P.M
    _, v_r = water_velocity(x)
    uuv = (P.m * (r * th_d ** 2 + X_dd * np.sin(th)) + P.m_bar * P.g * np.cos(th) - P.c_r * np.abs(v_r) * v_r
           + x[:, 9]) / P.m
    winch = (x[:, 10] - P.c_l * x[:, 6]) / P.M_l
    assert np.allclose(slack[5], uuv, rtol=1e-9, atol=1e-9)
    assert np.allclose(slack[6], winch, rtol=1e-12, atol=1e-12)
    assert np.array_equal(slack[4], taut[4]) and np.array_equal(slack[7], taut[7])


def test_energy_balance_on_the_compiled_hybrid_plant():
    """The simulator's plant (one model, compiled) keeps the same balance, step by step."""
    x0 = _swinging_start()
    u = x0[8:] + (30.0, -40.0, 800.0, 1500.0)
    plant = HybridPlant(ModelBatch.expected(P, np.zeros((0, 3)), 1), x0, NoiseConfig.off(), np.random.default_rng(0),
                        physics_dt_s=1e-3)
    traj = [x0]
    for _ in range(2000):
        events = plant.advance(u, 1e-3)
        assert events.slack_onsets.sum() == 0
        traj.append(plant.state)
    traj = np.array(traj)
    energy, power = _energy_j(traj, P), _power_w(traj, P)
    work = np.sum(0.5 * (power[1:] + power[:-1]) * 1e-3)
    assert energy[-1] - energy[0] == pytest.approx(work, rel=1e-4)


@pytest.mark.parametrize("theta", [-0.6, -0.1, 0.0, 0.3, 0.9])
@pytest.mark.parametrize("share", [0.0, 0.4, 1.0])
def test_the_rest_trim_holds_the_uuv_still_at_any_swing_angle(theta, share):
    """``rest_trim(theta)`` as the forces and the input of a state at rest: every acceleration is zero."""
    from uuv_sim.model import ModelParams, state_derivative

    params = ModelParams()
    x = np.zeros(12)
    x[0], x[1], x[2], x[3] = theta, 3.0, 3.0, 0.5
    trim = params.rest_trim(theta, share)
    x[8:12] = trim
    dx = state_derivative(x, trim, params)
    assert np.allclose(dx, 0.0, atol=1e-12)
    assert np.allclose(params.rest_trim(0.0), params.gravity_trim())
    assert trim[1] == pytest.approx(share * -params.m_bar * params.g * np.cos(theta))


def test_the_output_velocity_is_the_chain_rule_of_the_output_on_a_swinging_state():
    """``output_velocity`` against central differences of ``output`` along an exact straight-line motion
    of the joints (theta, r, X moving, l = r): every component, both signs of the swing."""
    from uuv_sim.model import output_map, output_velocity_map

    base = np.zeros(12)
    base[0], base[1], base[2], base[3] = 0.4, 3.0, 3.0, -1.0
    for rates in ((0.3, -0.2, 0.5), (-0.5, 0.4, -0.3)):
        x = base.copy()
        x[4], x[5], x[6], x[7] = rates[0], rates[1], rates[1], rates[2]
        h = 1e-6
        ahead, behind = x.copy(), x.copy()
        ahead[:4] += h * x[4:8]
        behind[:4] -= h * x[4:8]
        numeric = (output_map(ahead) - output_map(behind)) / (2 * h)
        assert np.allclose(output_velocity_map(x), numeric, atol=1e-7)
        assert np.all(np.abs(numeric) > 0.05)  # every component moves


def test_the_rest_trim_refuses_a_share_outside_zero_to_one():
    from uuv_sim.model import ModelParams

    params = ModelParams()
    for bad in (-0.1, 1.5, 2.0):
        with pytest.raises(ValueError, match=r"radial_share_r must be in \[0, 1\]"):
            params.rest_trim(0.0, bad)
    assert params.rest_trim(0.2, 1.0)[2] == 0.0 and params.rest_trim([0.0, 0.3]).shape == (2, 4)
