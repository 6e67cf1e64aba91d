"""Physical and numerical properties of the one model definition."""
import dataclasses

import numpy as np
import pytest

from uuv_sim.integrate import rk4_step
from uuv_sim.model import (
    NUMPY_OPS,
    SCALAR_OPS,
    ModelParams,
    casadi_taut_dynamics,
    output_map,
    rest_state,
    sat,
    split,
    state_derivative,
    taut_rhs,
)
from uuv_sim.uncertainty import sample_models

P = ModelParams()


def random_states(rng, n):
    x = rng.normal(size=(n, 12))
    x[:, 0] = rng.uniform(-1.2, 1.2, n)
    x[:, 1] = rng.uniform(0.5, 8.0, n)
    x[:, 2] = x[:, 1]
    x[:, 8:] *= 300.0
    return x


def test_gravity_trim_is_an_equilibrium():
    x = rest_state((1.5, 4.0, 1.5))  # vessel right above the UUV: theta = 0
    assert x[0] == 0.0
    assert np.array_equal(state_derivative(x, P.gravity_trim()), np.zeros(12))
    s = list(x)
    for _ in range(2000):  # 10 s of RK4 at 5 ms
        s = rk4_step(lambda z: taut_rhs(z, list(P.gravity_trim()), P.view(), SCALAR_OPS), s, 5e-3)
    assert np.allclose(s, x, atol=1e-12)


def test_off_trim_is_not_an_equilibrium():
    """50 N more winch force than the trim pulls the UUV and the reel together: r_dd = 50 / (m + M_l)."""
    x = rest_state((1.5, 4.0, 1.5))
    x[10] += 50.0  # the force state itself, not just the command (which only drives the lag)
    dx = state_derivative(x, x[8:])
    assert dx[5] == pytest.approx(50.0 / (P.m + P.M_l), rel=1e-12) and dx[6] == dx[5]
    assert np.all(dx[[0, 1, 2, 3, 4, 7, 8, 9, 10, 11]] == 0.0)


def test_numpy_and_casadi_agree(rng):
    f = casadi_taut_dynamics(P)
    x = random_states(rng, 50)
    u = rng.uniform(-400, 400, size=(50, 4))
    models = sample_models(rng, 50, 0.5)
    xi = models.xi()
    numpy_dx = state_derivative(x, u, models)
    casadi_dx = np.array(f.map(50)(x.T, u.T, xi)).T
    assert np.max(np.abs(numpy_dx - casadi_dx) / (1 + np.abs(numpy_dx))) < 1e-9


def test_batched_equals_one_by_one(rng):
    x = random_states(rng, 20)
    u = rng.uniform(-400, 400, size=(20, 4))
    models = sample_models(rng, 20, 0.2)
    batched = state_derivative(x, u, models)
    for i in range(20):
        single = state_derivative(x[i], u[i], models.subset(i))
        assert np.allclose(batched[i], single.reshape(-1), rtol=0, atol=1e-12)
    # and the scalar backend is the same equations
    s = taut_rhs(list(x[3]), list(u[3]), P.view(), SCALAR_OPS)
    assert np.allclose(s, state_derivative(x[3], u[3]), atol=1e-12)


def test_velocity_kinematics_match_output_map(rng):
    """The drag's water velocities follow from y = h(x): d/dt of the output map."""
    x = random_states(rng, 5)
    h = 1e-6
    xd = state_derivative(x, np.zeros((5, 4)))
    numeric = (output_map(x + h * xd) - output_map(x - h * xd)) / (2 * h)
    th, r, X_d, r_d, th_d = x[:, 0], x[:, 1], x[:, 7], x[:, 5], x[:, 4]
    analytic_x = X_d - r_d * np.sin(th) - r * th_d * np.cos(th)
    analytic_d = r_d * np.cos(th) - r * th_d * np.sin(th)
    assert np.allclose(numeric[:, 0], analytic_x, atol=1e-5)
    assert np.allclose(numeric[:, 1], analytic_d, atol=1e-5)


def test_drag_opposes_motion_through_water():
    """A UUV moving sideways through still water decelerates; one dragged by the vessel is pulled along."""
    x = rest_state((0.0, 4.0, 0.0))
    x[4] = 0.5  # swinging, vessel at rest
    x_free = x.copy()
    frictionless = dataclasses.replace(P, c_theta=0.0)
    slow = state_derivative(x, P.gravity_trim(), P)[4]
    free = state_derivative(x_free, P.gravity_trim(), frictionless)[4]
    assert slow < free


def test_smooth_saturation():
    lo, hi = P.u_min, P.u_max
    width = P.sat_softness * 0.5 * (hi - lo)
    v = np.array([[0.0, 0.0, -P.m_bar * P.g, 0.0], [1e6, -1e6, 1e6, -1e6], hi - 1.001 * width, lo + 1.5 * width])
    out = sat(v)
    assert np.array_equal(out[0], v[0])  # the trim passes unchanged
    assert np.array_equal(out[1], [400, -400, 6000, -6000])  # beyond the bend: exactly the bound
    assert np.allclose(out[2], v[2], rtol=0, atol=1e-9) and np.allclose(out[3], v[3], rtol=0, atol=1e-9)
    grid = np.linspace(-1000, 1000, 200001)
    s = sat(np.stack([grid] * 4, axis=-1))[:, 0]
    assert np.all(np.diff(s) >= -1e-9) and s.max() <= 400 and s.min() >= -400  # monotone, bounded
    # C2: first and second differences have no jumps at the ends of the bend
    h = grid[1] - grid[0]
    d1 = np.diff(s) / h
    d2 = np.diff(d1) / h
    assert np.max(np.abs(np.diff(d1))) < 1e-3 and np.max(np.abs(np.diff(d2))) < 0.05


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"m": -1.0}, "positive"),
        ({"M_l": 0.0}, "positive"),
        ({"T_r": 0.0}, "time constant"),
        ({"c_r": -5.0}, "drag"),
        ({"u_min_n": (400.0, -400.0, -6000.0, -6000.0)}, "ordered"),
        ({"g": float("nan")}, "finite"),
    ],
)
def test_bad_parameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ModelParams(**kwargs)


def test_bad_states_are_refused():
    x = rest_state((0.0, 2.0, 0.0))
    u = P.gravity_trim()
    bad_r = x.copy()
    bad_r[1] = 0.0
    with pytest.raises(ValueError, match="r must be > 0"):
        state_derivative(bad_r, u)
    nan = x.copy()
    nan[5] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        state_derivative(nan, u)
    with pytest.raises(ValueError, match="shape"):
        state_derivative(x[:11], u)
    with pytest.raises(ValueError, match="shape"):
        state_derivative(x, u[:3])
    with pytest.raises(ValueError, match="rows"):
        state_derivative(np.stack([x, x]), np.stack([u, u, u]))
    with pytest.raises(ValueError, match="below the surface"):
        rest_state((0.0, -1.0, 0.0))


def test_split_of_public_layout():
    x = np.arange(24.0).reshape(2, 12)
    comps = split(x)
    assert len(comps) == 12 and np.array_equal(comps[1], [1.0, 13.0])
    assert NUMPY_OPS.where(np.array([True, False]), 1.0, 2.0).tolist() == [1.0, 2.0]


def test_the_smooth_ramp_is_its_piecewise_definition_and_bounds_the_ramp_from_above():
    """``w R(z / w)``: 0 below ``-w``, ``z`` above ``+w``, ``(t + 1)³ (3 - t) / 16`` between; C¹ at ``±w``."""
    from uuv_sim.model import smooth_ramp

    width = 0.2
    z = np.linspace(-3.0 * width, 3.0 * width, 601)  # the corner and both straight parts
    t = z / width
    inner = (t + 1.0) ** 3 * (3.0 - t) / 16.0
    expected = width * np.where(t <= -1.0, 0.0, np.where(t >= 1.0, t, inner))
    got = smooth_ramp(z, width, NUMPY_OPS)
    assert np.allclose(got, expected, rtol=0.0, atol=1e-12)
    assert np.all(got >= np.maximum(z, 0.0) - 1e-15) and np.max(got - np.maximum(z, 0.0)) == pytest.approx(
        3.0 * width / 16.0, rel=1e-9)  # the largest excess, at z = 0
    slope = np.gradient(got, z)
    assert np.max(np.abs(np.diff(slope))) < 0.02  # no kink anywhere, the corners included
    assert slope[0] == pytest.approx(0.0, abs=1e-9) and slope[-1] == pytest.approx(1.0, abs=1e-9)


def test_the_output_velocity_is_the_uuvs_own_on_a_slack_tether():
    """``dy/dt`` against central differences of ``output`` along the joint rates, on a state whose tether
    is slack (``r != l``, ``r_dot != l_dot``): the UUV's velocity reads the UUV's ``r``, not the reel's."""
    from uuv_sim.model import output_map, output_velocity_map

    rng = np.random.default_rng(11)
    for _ in range(5):
        x = np.zeros(12)
        x[0], x[1], x[2], x[3] = rng.uniform(-0.8, 0.8), rng.uniform(1.0, 5.0), rng.uniform(5.5, 7.0), rng.normal()
        x[4:8] = rng.normal(0.0, 0.5, 4)
        rates = np.zeros(12)
        rates[:4] = x[4:8]
        h = 1e-6
        numeric = (output_map(x + h * rates) - output_map(x - h * rates)) / (2.0 * h)
        assert np.allclose(output_velocity_map(x), numeric, atol=1e-7)
