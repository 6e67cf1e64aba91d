"""The 3D model (``uuv_sim.model3d``): the planar model as its special case, and three checks that do not
share its derivation (energy, a Cartesian Newton–Euler model with the tether as a constraint, symmetry)."""
import math

import numpy as np
import pytest

from uuv_msgs_py.layout import N_INPUT_3D, N_STATE_3D, PLANAR_IN_3D
from uuv_sim.model import NUMPY_OPS, SCALAR_OPS, ModelParams, hybrid_rhs, join, param_view, split, taut_rhs
from uuv_sim.model3d import (ModelParams3d, hybrid_rhs_3d, output_map_3d, rest_state_3d, state_derivative_3d,
                             taut_rhs_3d, tether_frame)


def _planar_states(rng, n):
    """Random planar states across the working range, forces anywhere in the bounds."""
    x = np.zeros((n, 12))
    x[:, 0] = rng.uniform(-1.2, 1.2, n)
    x[:, 1] = x[:, 2] = rng.uniform(0.5, 25.0, n)
    x[:, 3] = rng.uniform(-20.0, 20.0, n)
    x[:, 4:8] = rng.normal(0.0, 1.0, (n, 4))
    x[:, 8:12] = rng.uniform([-400, -400, -6000, -6000], [400, 400, 6000, 6000], (n, 4))
    return x


def _lift(planar: np.ndarray) -> np.ndarray:
    lifted = np.zeros((*planar.shape[:-1], N_STATE_3D))
    lifted[..., list(PLANAR_IN_3D)] = planar
    return lifted


@pytest.mark.parametrize("water", [None, (0.3, 0.02)])
def test_the_planar_model_is_the_3d_model_with_the_out_of_plane_state_and_inputs_at_zero(water):
    """10 000 random states, taut and hybrid, still water and a sheared current: to 1e-12, and the
    out-of-plane derivatives exactly 0."""
    rng = np.random.default_rng(3)
    n = 10_000
    planar = _planar_states(rng, n)
    u = rng.uniform([-400, -400, -6000, -6000], [400, 400, 6000, 6000], (n, 4))
    slack = rng.random(n) < 0.5
    p2 = param_view(ModelParams(), environment=None if water is None else (*water, 0.0, 0.0, 0.0, 0.0))
    p3 = ModelParams3d().view(None if water is None else (*water, 0.0, 0.0))
    u3 = np.concatenate([u, np.zeros((n, 2))], axis=1)
    want = join(taut_rhs(split(planar), split(u), p2, NUMPY_OPS))
    got = join(taut_rhs_3d(split(_lift(planar)), split(u3), p3, NUMPY_OPS))
    assert np.max(np.abs(got[:, list(PLANAR_IN_3D)] - want)) <= 1e-12
    assert np.all(got[:, [4, 5, 10, 11, 16, 17]] == 0.0)
    want_h, tension = hybrid_rhs(split(planar), split(u), p2, slack, NUMPY_OPS)
    got_h, tension_3d = hybrid_rhs_3d(split(_lift(planar)), split(u3), p3, slack, NUMPY_OPS)
    assert np.max(np.abs(join(got_h)[:, list(PLANAR_IN_3D)] - join(want_h))) <= 1e-12
    assert np.max(np.abs(tension_3d - tension)) <= 1e-12


def _rk4(f, x, dt, steps):
    out = [x]
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    return np.array(out)


def _frictionless() -> ModelParams3d:
    planar = ModelParams(c_r=0.0, c_theta=0.0, c_l=0.0, c_X=0.0)
    return ModelParams3d(planar, c_phi=0.0, c_Y=0.0)


def _hamiltonian(x: np.ndarray, p: ModelParams3d) -> np.ndarray:
    """``T + V`` of the taut tether with the vessel still: the UUV's kinetic energy on the sphere, the
    reel's, and the apparent weight's potential ``-m_bar g d`` [J]."""
    theta, r, phi = x[..., 0], x[..., 1], x[..., 4]
    th_d, r_d, l_d, phi_d = x[..., 6], x[..., 7], x[..., 8], x[..., 10]
    q = p.planar
    kinetic = 0.5 * q.m * (r_d ** 2 + (r * np.cos(phi) * th_d) ** 2 + (r * phi_d) ** 2) + 0.5 * q.M_l * l_d ** 2
    return kinetic - q.m_bar * q.g * r * np.cos(theta) * np.cos(phi)


def test_without_drag_input_or_noise_the_hamiltonian_is_conserved_to_the_integrators_accuracy():
    """Energy is not in the derivation: a wrong Coriolis or centripetal term would pump or drain it. RK4's
    error falls as dt^4: halving the step divides the drift by about 16."""
    p = _frictionless()
    x0 = rest_state_3d((1.0, 1.5, 5.0, 0.0, 0.0), p)
    x0[12:] = 0.0  # no force: the UUV swings and bobs on the tether under its apparent weight alone
    x0[6], x0[7], x0[8], x0[10] = 0.3, 0.4, 0.4, -0.5  # l_dot = r_dot: taut from the start

    def f(x):
        return state_derivative_3d(x, np.zeros(N_INPUT_3D), p)

    drifts = []
    for dt in (4e-3, 2e-3):
        path = _rk4(f, x0, dt, round(8.0 / dt))
        energy = _hamiltonian(path, p)
        drifts.append(np.max(np.abs(energy - energy[0])) / abs(energy[0]))
        assert np.ptp(path[:, 4]) > 0.2 and np.ptp(path[:, 0]) > 0.2  # it swung both ways, far
    print(f"relative energy drift over 8 s: {drifts[0]:.2e} at dt 4 ms, {drifts[1]:.2e} at 2 ms")
    assert drifts[1] < 1e-9 and 10.0 < drifts[0] / drifts[1] < 24.0, drifts


def _newton_euler_acceleration(x, u, p: ModelParams3d, current):
    """The UUV's and reel's accelerations from Newton's second law in Cartesian coordinates, the tether a
    constraint ``|rho| = l`` whose tension is solved for; returns ``rho_dd`` (3,) and ``l_dd`` [m/s²].

    Built from the tether frame only as the directions of the thrusts and of the drag's components."""
    q = p.planar
    theta, r, phi = x[0], x[1], x[4]
    th_d, r_d, l_d, X_d, phi_d, Y_d = x[6:12]
    f_th, f_r, f_l, f_X, f_phi, f_Y = x[12:18]
    e_r, e_th, e_ph = (np.array(e, dtype=float) for e in tether_frame(theta, phi, NUMPY_OPS))
    rho = r * e_r
    rho_d = r_d * e_r + r * math.cos(phi) * th_d * e_th + r * phi_d * e_ph
    v0x, sx, v0y, sy = current
    pivot_acc = np.array([(f_X - q.c_X * (X_d - v0x)) / q.M, (f_Y - p.c_Y * (Y_d - v0y)) / q.M, 0.0])
    depth = rho[2]
    water = np.array([X_d - (v0x + sx * depth), Y_d - (v0y + sy * depth), 0.0]) + rho_d  # through the water
    drag = -sum(c * abs(water @ e) * (water @ e) * e for c, e in ((q.c_r, e_r), (q.c_theta, e_th), (p.c_phi, e_ph)))
    force = (np.array([0.0, 0.0, q.m_bar * q.g]) + f_th * e_th + f_r * e_r + f_phi * e_ph + drag
             - q.m * pivot_acc)  # in the vessel's frame: the pivot's acceleration as an inertial force
    # m rho_dd = force - T e_r, M_l l_dd = T - c_l l_d + f_l, and d²|rho|/dt² = l_dd:
    # e_r . rho_dd + (|rho_d|² - (e_r . rho_d)²) / r = l_dd
    centripetal = (rho_d @ rho_d - (e_r @ rho_d) ** 2) / r
    tension = ((force @ e_r) / q.m + centripetal - (f_l - q.c_l * l_d) / q.M_l) / (1.0 / q.m + 1.0 / q.M_l)
    return (force - tension * e_r) / q.m, (tension - q.c_l * l_d + f_l) / q.M_l


def test_a_cartesian_newton_euler_model_with_the_tether_as_a_constraint_agrees_to_1e_9():
    """The Lagrangian model's accelerations, mapped to Cartesian ``rho_dd`` by CasADi's exact derivatives
    of the position ``rho(theta, phi, r)``, against Newton–Euler in Cartesian coordinates."""
    import casadi as ca

    qs = ca.SX.sym("q", 3)  # (theta, phi, r)
    qd = ca.SX.sym("qd", 3)
    qdd = ca.SX.sym("qdd", 3)
    e_r, _, _ = tether_frame(qs[0], qs[1], ca)
    rho = qs[2] * ca.vertcat(*e_r)
    jac = ca.jacobian(rho, qs)
    rho_dd = jac @ qdd + ca.jacobian(jac @ qd, qs) @ qd
    to_cartesian = ca.Function("rho_dd", [qs, qd, qdd], [rho_dd])

    rng = np.random.default_rng(11)
    p = ModelParams3d(c_phi=90.0, c_Y=800.0)
    current = (0.25, 0.03, -0.15, 0.01)
    for _ in range(200):
        y0 = (rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(1, 12), rng.uniform(-4, 4), rng.uniform(-4, 4))
        x = rest_state_3d(y0, p)
        x[6:12] = rng.normal(0.0, 0.8, 6)
        x[8] = x[7]  # taut: the reel moves with the UUV
        x[12:] = rng.uniform(p.u_min_n, p.u_max_n)
        u = rng.uniform(p.u_min_n, p.u_max_n)
        dx = state_derivative_3d(x, u, p, current)
        lagrange = np.array(to_cartesian([x[0], x[4], x[1]], [x[6], x[10], x[7]], [dx[6], dx[10], dx[7]])).ravel()
        newton, l_dd = _newton_euler_acceleration(x, u, p, current)
        scale = 1.0 + np.max(np.abs(newton))
        assert np.max(np.abs(lagrange - newton)) <= 1e-9 * scale, (lagrange, newton)
        assert abs(dx[8] - l_dd) <= 1e-9 * scale


def test_mirroring_the_scene_in_y_mirrors_the_trajectory():
    """``y -> -y``: the out-of-plane angle, the sway, their rates, forces, inputs and the current's y
    components change sign, and so, exactly, does the trajectory's ``y``; the rest is the same."""
    p = ModelParams3d()
    flip_state = np.ones(N_STATE_3D)
    flip_state[[4, 5, 10, 11, 16, 17]] = -1.0
    flip_input = np.array([1.0, 1.0, 1.0, 1.0, -1.0, -1.0])
    current = (0.2, 0.02, 0.1, -0.01)
    mirrored_current = (0.2, 0.02, -0.1, 0.01)
    x0 = rest_state_3d((1.0, 2.0, 4.0, 0.0, 0.5), p)
    t = np.arange(0.0, 6.0, 0.01)

    def inputs(k):
        return p.gravity_trim() + np.array([30.0 * math.sin(0.7 * k * 0.01), 20.0, -50.0, 400.0, 60.0, -300.0])

    def fly(x, flip, water):
        path = [x]
        for k in range(len(t) - 1):
            u = inputs(k) * flip
            path.append(_rk4(lambda s: state_derivative_3d(s, u, p, water), path[-1], 0.01, 1)[-1])
        return output_map_3d(np.array(path))

    y = fly(x0, np.ones(N_INPUT_3D), current)
    y_mirror = fly(x0 * flip_state, flip_input, mirrored_current)
    assert np.ptp(y[:, 1]) > 0.5  # it did move across the plane
    assert np.allclose(y_mirror[:, [0, 2, 3]], y[:, [0, 2, 3]], rtol=0, atol=1e-12)
    assert np.allclose(y_mirror[:, [1, 4]], -y[:, [1, 4]], rtol=0, atol=1e-12)


def test_the_rest_state_sits_where_it_was_asked_and_holds_on_the_trim_straight_below():
    p = ModelParams3d()
    x = rest_state_3d((1.0, -2.0, 5.0, 0.5, 0.25), p)
    assert np.allclose(output_map_3d(x), (1.0, -2.0, 5.0, 0.5, 0.25), atol=1e-12)
    below = rest_state_3d((0.5, 0.25, 5.0, 0.5, 0.25), p)
    assert np.max(np.abs(state_derivative_3d(below, p.gravity_trim(), p))) <= 1e-12
    with pytest.raises(ValueError, match="below the surface"):
        rest_state_3d((0.0, 0.0, 0.0, 0.0, 0.0), p)
    with pytest.raises(ValueError, match="shape"):
        state_derivative_3d(np.zeros(12), np.zeros(6), p)
    with pytest.raises(ValueError, match="time constants"):
        ModelParams3d(T_phi=0.0)


def test_one_feedback_law_serves_both_models_and_in_3d_brings_the_vehicle_to_a_target_out_of_the_plane():
    """The saturated PD(+I) law of the planar model on the 3D model's six joints (the planar gains lifted:
    ``phi`` takes ``theta``'s, ``Y`` ``X``'s): from rest 2 m across the plane and 1 m shallower than the
    target, holding the target's rest state (straight below the vessel, on the gravity trim), vessel and
    vehicle get there and stay."""
    from uuv_feedback.law import FeedbackLaw, IntegratingLaw
    from uuv_sim.mission import FeedbackGains

    p = ModelParams3d()
    gains = FeedbackGains(ki=(40.0, 40.0, 40.0, 0.0))
    law = FeedbackLaw(gains, p)
    assert law.n_joint == 6 and law.gains.ki == (40.0, 40.0, 40.0, 0.0, 40.0, 0.0)  # no integral on the vessel
    assert FeedbackLaw(gains, ModelParams()).n_joint == 4  # the planar law as it was
    with pytest.raises(ValueError, match="planar gains have 4"):
        FeedbackLaw(gains.in_3d(), ModelParams())
    target = rest_state_3d((0.5, 2.0, 4.0, 0.5, 2.0), p)
    x = rest_state_3d((0.5, 0.0, 3.0, 0.5, 0.0), p)
    flying = IntegratingLaw(law)
    dt, path = 0.01, []
    for k in range(3000):  # 30 s
        u = flying.step(p.gravity_trim(), target, x, k * dt)
        assert np.all(np.abs(u) <= np.array(p.u_max_n) + 1e-9)
        x = _rk4(lambda s: state_derivative_3d(s, u, p), x, dt, 1)[-1]
        path.append(output_map_3d(x))
    path = np.array(path)
    error = np.linalg.norm(path[:, :3] - output_map_3d(target)[:3], axis=1)
    assert error[0] > 2.0 and error[-1] < 0.05 and np.all(error[-500:] < 0.1), error[[0, 500, 1000, -1]]


def test_the_3d_collision_function_is_each_obstacles_definition_and_the_planar_one_on_the_plane():
    from uuv_sim.model import SCALAR_OPS, penetration
    from uuv_sim.scene3d import Seabed, penetration_3d

    rng = np.random.default_rng(5)
    for _ in range(1000):
        x, y, d = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0.1, 12)
        sphere = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(1, 8), rng.uniform(0.3, 2))
        pile = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.2, 1))
        floor = Seabed(10.0, 0.1, -0.2)
        want = max(sphere[3] - math.dist((x, y, d), sphere[:3]), pile[2] - math.dist((x, y), pile[:2]),
                   d - (10.0 + 0.1 * x - 0.2 * y))
        assert penetration_3d(x, y, d, [sphere], [pile], floor, SCALAR_OPS) == pytest.approx(want, abs=1e-12)
        on_plane = (sphere[0], 0.0, sphere[2], sphere[3])
        assert penetration_3d(x, 0.0, d, [on_plane], [], None, SCALAR_OPS) == pytest.approx(
            penetration(x, d, [(sphere[0], sphere[2], sphere[3])], SCALAR_OPS), abs=1e-12)
    assert penetration_3d(0.0, 0.0, 1.0, [], [], None, SCALAR_OPS) == -math.inf


def test_the_authors_locations_lift_by_the_documented_rule_and_the_generator_puts_a_sphere_beside_the_line():
    from uuv_sim.scenario import load_scenarios
    from uuv_sim.scene3d import (LIFT_MAX_ANGLE_RAD, ObstacleUncertainty3d, clearance_3d, generate_3d, lift,
                                 sample_obstacles_3d)

    from graph_support import ROOT

    scenarios = load_scenarios(ROOT / "data" / "authors_scenarios" / "path_100_obs.json")
    angles = []
    for index, planar in enumerate(scenarios):
        scene = lift(planar, index)
        assert scene == lift(planar, index)  # seeded per location
        (x0, d0, X0), (xd, dd, _vessel) = planar.start_y, planar.target_y
        assert scene.start_y == (x0, 0.0, d0, X0, 0.0) and scene.target_y[2] == dd
        offset = np.subtract(scene.target_y[:2], scene.start_y[:2])
        assert np.hypot(*offset) == pytest.approx(abs(xd - x0), abs=1e-9)  # turned, not stretched
        if abs(xd - x0) > 1e-6:
            angles.append(math.atan2(offset[1], offset[0] * np.sign(xd - x0)))
        assert [s[1] for s in scene.spheres] == [0.0] * len(planar.obstacles)
    assert max(map(abs, angles)) <= LIFT_MAX_ANGLE_RAD + 1e-9 and np.std(angles) > 0.2  # spread over ±30°
    for seed in range(20):
        scene = generate_3d(seed)
        start, target = np.array(scene.start_y[:3]), np.array(scene.target_y[:3])
        line = start + np.linspace(0, 1, 200)[:, None] * (target - start)
        clearances = [clearance_3d(p, scene) for p in line]
        assert min(clearances) < 0.0 and clearance_3d(start, scene) > 0.8 and clearance_3d(target, scene) > 0.8
        assert abs(scene.target_y[1] - scene.start_y[1]) >= 1.0  # out of the start's plane
    rng = np.random.default_rng(1)
    spheres, _piles, depth = sample_obstacles_3d(rng, scene, ObstacleUncertainty3d(), 500)
    assert spheres.shape == (500, 1, 4) and np.all(np.abs(spheres[:, 0, :3] - scene.spheres[0][:3]) <= 0.3)
    assert np.all(np.abs(spheres[:, 0, 3] / scene.spheres[0][3] - 1.0) <= 0.1) and np.ptp(depth) > 0.4


def test_the_3d_euler_maruyama_step_is_the_planar_one_on_the_plane_and_keeps_the_tether_taut_at_the_hull():
    from uuv_sim.integrate import em_step, em_step_3d

    rng = np.random.default_rng(8)
    planar = _planar_states(rng, 500)
    u = rng.uniform([-400, -400, -6000, -6000], [400, 400, 6000, 6000], (500, 4))
    dW = rng.normal(0.0, 0.01, (500, 4))
    want = join(em_step(split(planar), split(u), param_view(ModelParams()), 0.05, split(dW), NUMPY_OPS))
    dW3 = np.concatenate([dW, np.zeros((500, 2))], axis=1)
    got = join(em_step_3d(split(_lift(planar)), split(np.concatenate([u, np.zeros((500, 2))], axis=1)),
                          ModelParams3d().view(), 0.05, split(dW3), NUMPY_OPS))
    assert np.max(np.abs(got[:, list(PLANAR_IN_3D)] - want)) <= 1e-12 and np.all(got[:, [4, 5, 10, 11]] == 0.0)
    reeled = rest_state_3d((0.0, 0.0, 0.31, 0.0, 0.0))
    reeled[7] = -1.0  # reeling in fast at the hull
    nxt = np.array(em_step_3d(list(reeled), list(ModelParams3d().gravity_trim()), ModelParams3d().view(), 0.05,
                              None, NUMPY_OPS))
    assert nxt[1] == nxt[2] == ModelParams().min_radius_m and nxt[7] == nxt[8] == 0.0


def test_the_output_velocity_is_the_time_derivative_of_the_output():
    from uuv_sim.model import output_velocity_map
    from uuv_sim.model3d import output_velocity_3d

    rng = np.random.default_rng(4)
    x = rest_state_3d((1.0, -1.0, 4.0, 0.2, 0.4))
    x[6:12] = rng.normal(0.0, 0.5, 6)
    x[8] = x[7]
    h = 1e-6
    dx = state_derivative_3d(x, ModelParams3d().gravity_trim())
    numeric = (output_map_3d(x + h * dx) - output_map_3d(x - h * dx)) / (2 * h)
    assert np.allclose(np.array(output_velocity_3d(list(x), NUMPY_OPS)), numeric, atol=1e-6)
    planar = _planar_states(rng, 100)
    v3 = join(output_velocity_3d(split(_lift(planar)), NUMPY_OPS))
    assert np.allclose(v3[:, [0, 2, 3]], output_velocity_map(planar), rtol=0, atol=1e-12) and np.all(v3[:, 1] == 0)


def test_a_batch_of_sampled_3d_models_rolls_out_as_each_one_alone():
    from uuv_sim.integrate import em_step_3d, rollout_3d
    from uuv_sim.model3d import param_view_3d

    rng = np.random.default_rng(2)
    params = ModelParams3d()
    m, m_bar, c = rng.uniform(110, 130, 6), rng.uniform(80, 100, 6), rng.uniform(100, 140, 6)
    x0 = rest_state_3d((0.5, 1.0, 3.0, 0.0, 0.5), params)
    u = params.gravity_trim() + np.array([20.0, 0.0, -100.0, 300.0, -40.0, 200.0])
    dW = rng.normal(0.0, 0.01, (40, 6, 6))
    batch = rollout_3d(x0, lambda k, x: np.broadcast_to(u[:, None], (6, x.shape[1])),
                       param_view_3d(params, m=m, m_bar=m_bar, c=c), 6, 0.05, 40, dW)
    assert batch.xs.shape == (41, 18, 6) and np.ptp(batch.xs[-1, 4]) > 0.0  # the models differ
    for i in range(6):
        x = list(x0)
        one = param_view_3d(params, m=m[i], m_bar=m_bar[i], c=c[i])
        for k in range(40):
            x = em_step_3d(x, list(u), one, 0.05, list(dW[k, :, i]), SCALAR_OPS)
        assert np.allclose(batch.xs[-1, :, i], x, rtol=0, atol=1e-9)


def test_the_hybrid_substep_in_3d_is_the_planar_one_on_the_plane_and_goes_slack_and_catches_out_of_it():
    """The simulator's physics: a substep of the hybrid tether (RK4, noise, the catch, the hull) on the
    3D state equals the planar one on the plane; out of it, a winch paying out fast slackens the tether,
    and the UUV running out onto it is caught with ``m r_dot + M_l l_dot`` conserved."""
    from uuv_sim.plant import hybrid_substep

    rng = np.random.default_rng(9)
    planar = _planar_states(rng, 300)
    u = rng.uniform([-400, -400, -6000, -6000], [400, 400, 6000, 6000], (300, 4))
    slack = rng.random(300) < 0.3
    dW = rng.normal(0.0, 0.001, (300, 4))
    want, want_slack, _ = hybrid_substep(split(planar), split(u), param_view(ModelParams()), slack, split(dW), 1e-3,
                                         0.3, NUMPY_OPS)
    u3 = np.concatenate([u, np.zeros((300, 2))], axis=1)
    dW3 = np.concatenate([dW, np.zeros((300, 2))], axis=1)
    got, got_slack, _ = hybrid_substep(split(_lift(planar)), split(u3), ModelParams3d().view(), slack, split(dW3),
                                       1e-3, 0.3, NUMPY_OPS, three_d=True)
    assert np.max(np.abs(join(got)[:, list(PLANAR_IN_3D)] - join(want))) <= 1e-12
    assert np.array_equal(got_slack, want_slack)
    p = ModelParams3d()
    x = rest_state_3d((1.0, 1.5, 4.0, 0.0, 0.0), p)
    x[8] = 2.0  # the reel paying out at 2 m/s faster than the UUV follows
    x[14] = 2000.0
    s, slack_now = list(x), False
    events = []
    for _ in range(400):
        s, slack_now, ev = hybrid_substep(s, list(p.gravity_trim()), p.view(), slack_now, None, 1e-3, 0.3, SCALAR_OPS,
                                          three_d=True)
        events.append(ev)
    assert any(e[0] for e in events)  # went slack
    x = rest_state_3d((1.0, 1.5, 4.0, 0.0, 0.0), p)
    x[2] = x[1] - 1e-4  # slack by a hair, the UUV running out onto the tether
    x[7], x[8] = 1.0, 0.2
    q = p.planar
    momentum = q.m * x[7] + q.M_l * x[8]
    s, slack_now, (_went, caught, _stopped) = hybrid_substep(list(x), list(p.gravity_trim()), p.view(), True, None,
                                                              1e-3, 0.3, SCALAR_OPS, three_d=True)
    assert caught and not slack_now and s[7] == s[8]
    assert q.m * s[7] + q.M_l * s[8] == pytest.approx(momentum, rel=0.02)  # conserved by the catch (1 ms of forces)


def test_a_3d_state_travels_as_a_joint_state_of_six_joints_and_its_frames_place_the_vehicle():
    """The state message of the 3D model (docs/model3d.md, "Messages") round-trips; a planar reader refuses
    it in one line; ``/tf`` puts the UUV where the model's output does, its z axis along the tether."""
    from uuv_msgs_py import convert
    from uuv_msgs_py.layout import JOINT_NAMES_3D

    x = rest_state_3d((1.0, -0.8, 4.0, 0.2, 0.4))
    x[6:12] = [0.1, -0.2, -0.2, 0.3, 0.05, -0.1]
    msg = convert.state_to_msg(x, 2.5)
    assert list(msg.name) == list(JOINT_NAMES_3D) and len(msg.position) == len(msg.velocity) == len(msg.effort) == 6
    t, back = convert.msg_to_state(msg, JOINT_NAMES_3D)
    assert t == 2.5 and np.array_equal(back, x)
    with pytest.raises(convert.MessageError, match="joint names must be"):
        convert.msg_to_state(msg)  # a planar node meets a 3D state
    y = output_map_3d(x)
    tf = convert.vehicle_transforms_3d(x[0], x[4], x[1], x[3], x[5], 2.5)
    usv, uuv = tf.transforms
    position = np.array([usv.transform.translation.x + uuv.transform.translation.x,
                         usv.transform.translation.y + uuv.transform.translation.y,
                         usv.transform.translation.z + uuv.transform.translation.z])
    assert np.allclose(position, [y[0], y[1], -y[2]], atol=1e-12)
    q = uuv.transform.rotation
    w, v = q.w, np.array([q.x, q.y, q.z])
    z_axis = 2 * np.dot(v, [0, 0, 1]) * v + (w * w - v @ v) * np.array([0, 0, 1]) + 2 * w * np.cross(v, [0, 0, 1])
    to_pivot = -np.array([uuv.transform.translation.x, uuv.transform.translation.y, uuv.transform.translation.z])
    assert np.allclose(z_axis, to_pivot / np.linalg.norm(to_pivot), atol=1e-12)
    planar = convert.vehicle_transforms(x[0], x[1], x[3], 0.0, 2.5).transforms[1].transform
    flat = convert.vehicle_transforms_3d(x[0], 0.0, x[1], x[3], 0.0, 2.5).transforms[1].transform
    assert (flat.translation.x, flat.translation.z) == (planar.translation.x, planar.translation.z)
    assert np.allclose([flat.rotation.x, flat.rotation.y, flat.rotation.z, flat.rotation.w],
                       [planar.rotation.x, planar.rotation.y, planar.rotation.z, planar.rotation.w], atol=1e-15)


@pytest.mark.slow
def test_mppi_on_the_3d_model_flies_past_a_sphere_across_the_straight_line_to_a_target_out_of_the_plane():
    """The MPPI baseline's sampling, weighting and warm start on the 3D model and scene (``Mppi3d``):
    the straight line cuts the sphere; MPPI passes it and arrives within 2 m of the target, less than half
    the start's distance (MPPI's planar final error is 1.0-1.2 m in the campaign)."""
    from uuv_planner.baselines.mppi import Mppi3d, MppiConfig
    from uuv_sim.integrate import em_step_3d
    from uuv_sim.scene3d import clearance_map_3d, generate_3d

    p = ModelParams3d()
    for seed in (0, 2):
        scene = generate_3d(seed)
        controller = Mppi3d(MppiConfig(samples=128, horizon=80), p)
        controller.reset(scene, 1, np.random.default_rng(seed))
        x = rest_state_3d(scene.start_y, p)
        dt, steps = 0.05, int(round(scene.t_f_s / 0.05))
        path = [output_map_3d(x)]
        for k in range(steps):
            u = controller.command(k, k * dt, x[None])[0]
            assert u.shape == (6,) and np.all(np.abs(u) <= np.array(p.u_max_n) + 1e-9)
            for _ in range(5):
                x = np.array(em_step_3d(list(x), list(u), p.view(), 0.01, None, SCALAR_OPS))
            path.append(output_map_3d(x))
        path = np.array(path)
        clearance = clearance_map_3d(path[:, :3], scene.sphere_array, scene.pile_array, scene.seabed)
        error = np.linalg.norm(path[-1, :3] - np.array(scene.target_y[:3]))
        start_error = np.linalg.norm(path[0, :3] - np.array(scene.target_y[:3]))
        assert clearance.min() > 0.0 and error < min(2.0, 0.5 * start_error), (seed, clearance.min(), error)
        assert np.ptp(path[:, 1]) >= 1.0  # it crossed the planar model's plane


def test_the_3d_plant_is_the_planar_plant_on_the_plane_and_a_batch_of_different_plants_differs():
    """The simulator's plants in 3D (``HybridPlant3d``): on the plane, without noise, the planar
    ``HybridPlant`` batch's states to 1e-9 over 2 s of a swinging, reeling flight; across the plane, the
    noise is seeded and sampled masses part the plants."""
    from uuv_sim.plant import HybridPlant, HybridPlant3d
    from uuv_sim.uncertainty import ModelBatch, NoiseConfig

    planar = ModelParams()
    models = ModelBatch(planar, np.array([110.0, 130.0]), np.array([85.0, 95.0]), np.array([100.0, 140.0]))
    x0 = planar_x0 = np.array([0.3, 4.0, 4.0, 0.0, 0.2, -0.1, -0.1, 0.5, 0.0, 0.0, -900.0, 0.0])
    u = np.array([50.0, -20.0, -700.0, 800.0])
    flat = HybridPlant(models, np.tile(planar_x0, (2, 1)), NoiseConfig(process_std=(0.0,) * 4),
                       np.random.default_rng(0), 1e-3)
    lifted = HybridPlant3d(ModelParams3d(), models.m, models.m_bar, models.c, _lift(x0), (0.0,) * 4,
                           np.random.default_rng(0), 1e-3)
    for _ in range(40):
        flat.advance(np.tile(u, (2, 1)), 0.05)
        lifted.advance(np.concatenate([u, [0.0, 0.0]]), 0.05)
    assert np.max(np.abs(lifted.state[:, list(PLANAR_IN_3D)] - flat.state)) <= 1e-9
    assert np.all(lifted.state[:, [4, 5, 10, 11, 16, 17]] == 0.0)
    noisy = [HybridPlant3d(ModelParams3d(), models.m, models.m_bar, models.c, rest_state_3d((0.5, 1.0, 3.0, 0.0, 0.0)),
                           NoiseConfig().process_std, np.random.default_rng(4), 1e-3) for _ in range(2)]
    for plant in noisy:
        for _ in range(20):
            plant.advance(ModelParams3d().gravity_trim(), 0.05)
    assert np.array_equal(noisy[0].state, noisy[1].state)  # seeded
    assert np.ptp(noisy[0].state[:, 4]) > 0.0 and np.all(np.isfinite(noisy[0].state))


def test_a_3d_scene_and_its_paths_draw_from_above_and_from_the_side(tmp_path):
    from uuv_sim.plotting import scene_figure_3d
    from uuv_sim.scene3d import Scene3d, Seabed

    scene = Scene3d((0.0, 0.0, 2.0, 0.0, 0.0), (3.0, 2.0, 4.0, 3.0, 2.0), 10.0, ((1.5, 1.0, 3.0, 0.6),),
                    ((2.5, -1.0, 0.3),), Seabed(8.0, 0.05, 0.0))
    straight = np.linspace(scene.start_y, scene.target_y, 50)
    scene_figure_3d(str(tmp_path / "scene.png"), scene, {"straight": straight}, "a scene")
    assert (tmp_path / "scene.png").stat().st_size > 20_000


@pytest.mark.slow
def test_a_3d_campaign_cell_flies_sampled_plants_of_a_lifted_location_reproducibly():
    """A cell of the 3D campaign: MPPI on sampled true plants (masses, drag, obstacles, seabed) of one of the
    authors' locations lifted out of the plane; per-plant metrics, the same from the same seed."""
    from graph_support import ROOT
    from uuv_planner.baselines.mppi import Mppi3d, MppiConfig
    from uuv_planner.evaluation.campaign3d import run_cell_3d
    from uuv_sim.scenario import load_scenarios
    from uuv_sim.scene3d import lift

    scene = lift(load_scenarios(ROOT / "data" / "authors_scenarios" / "path_100_obs.json")[3], 3)
    cells = [run_cell_3d(Mppi3d(MppiConfig(samples=48, horizon=60)), scene, 0.2, 4, seed=7) for _ in range(2)]
    first = cells[0]
    assert all(len(first[k]) == 4 for k in ("final_error_m", "min_clearance_m", "collision", "energy_ns"))
    assert first["paths_y"].shape == (4, int(round(scene.t_f_s / 0.05)) + 1, 5)
    assert np.all(np.isfinite(first["final_error_m"])) and np.all(np.array(first["energy_ns"]) > 0)
    assert np.ptp(first["final_error_m"]) > 0.0  # the plants differ
    assert all(np.array_equal(np.asarray(cells[0][k]), np.asarray(cells[1][k])) for k in first)
    start_error = np.linalg.norm(np.subtract(scene.start_y[:3], scene.target_y[:3]))
    assert np.median(first["final_error_m"]) < start_error  # it flew towards the target


def test_the_3d_metrics_are_the_planar_ones_for_a_flight_on_the_plane():
    from uuv_sim.metrics import run_metrics, run_metrics_3d

    rng = np.random.default_rng(6)
    planar = _planar_states(rng, 80)
    planar[:, 1] = planar[:, 2] = np.linspace(3.0, 5.0, 80)
    times = 0.05 * np.arange(80)
    target = (0.5, 4.0, 0.5)
    want = run_metrics(times, planar, target, np.array([[0.0, 4.0, 1.0]]), 3.0)
    got = run_metrics_3d(times, _lift(planar), (target[0], 0.0, target[1], target[2], 0.0),
                         np.array([[0.0, 0.0, 4.0, 1.0]]), np.zeros((0, 3)), None, 3.0)
    for name in ("final_error_m", "min_clearance_m", "collision", "energy_ns", "energy_n2s", "duration_s", "dwell_s",
                 "final_error_end_m"):
        assert getattr(got, name) == pytest.approx(getattr(want, name), rel=1e-12, abs=1e-12), name


@pytest.mark.slow
def test_the_3d_campaign_tool_writes_its_results_and_figure(tmp_path):
    import json
    import subprocess
    import sys

    from graph_support import ROOT
    from process_support import budget_s

    out = subprocess.run([sys.executable, str(ROOT / "tools" / "campaign3d.py"), "--locations", "1", "--plants", "2",
                          "--figure-location", "0", "--methods", "mppi,astar-pid-cbf", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 0, out.stderr[-2000:]
    results = json.loads((tmp_path / "results.json").read_text())
    assert [len(c["final_error_m"]) for c in results["cells"]["mppi"]] == [2] and "_meta" in results
    assert set(results["cells"]) == {"mppi", "astar-pid-cbf"}
    assert (tmp_path / "trajectories_loc0.png").stat().st_size > 20_000
    assert (tmp_path / "result.png").stat().st_size > 20_000
    refused = subprocess.run([sys.executable, str(ROOT / "tools" / "campaign3d.py"), "--methods", "ra-saa-fb-online",
                              "--out", str(tmp_path / "no")], capture_output=True, text=True, timeout=budget_s(120))
    assert refused.returncode == 2 and "ra-saa-fb-online flies the planar model only" in refused.stderr
    assert not (tmp_path / "no").exists()


def test_the_registry_names_the_models_each_method_flies():
    from uuv_planner import methods
    from uuv_planner.baselines.astar_cbf import AStarPidCbf3d
    from uuv_planner.baselines.mppi import Mppi, Mppi3d
    from uuv_planner.baselines.ra_saa import RaSaa, RaSaa3d

    assert methods.MODEL_KINDS == ("planar", "3d")
    assert all(methods.get(name).models == ("planar", "3d") for name in methods.names(campaign_only=True))
    assert methods.get("ra-saa-fb-online").models == ("planar",)
    assert isinstance(methods.make_controller("mppi", 0.2, model="3d"), Mppi3d)
    assert isinstance(methods.make_controller("astar-pid-cbf", 0.2, model="3d"), AStarPidCbf3d)
    fb = methods.make_controller("ra-saa-fb", 0.2, model="3d")
    assert isinstance(fb, RaSaa3d) and fb.law.n_joint == 6 and fb.config.gains == methods.gains("ra-saa-fb")
    assert methods.make_controller("ra-saa", 0.2, model="3d").config.closed_loop is False
    assert type(methods.make_controller("mppi", 0.2)) is Mppi  # the planar default, as before
    assert type(methods.make_controller("ra-saa-fb", 0.2)) is RaSaa
    with pytest.raises(ValueError, match=r"ra-saa-fb-online flies the planar model only; in 3d: ra-saa-fb, "):
        methods.make_controller("ra-saa-fb-online", 0.2, model="3d")
    with pytest.raises(ValueError, match="unknown model kind"):
        methods.make_controller("mppi", 0.2, model="4d")
