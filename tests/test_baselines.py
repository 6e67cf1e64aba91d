"""The baselines reach targets and the CBF keeps its barrier."""
import numpy as np
import pytest

from uuv_planner.baselines import AStarPidCbf, Mppi, MppiConfig
from uuv_planner.baselines.astar_cbf import AStarCbfConfig, CbfModel
from uuv_sim.plant import HybridPlant
from uuv_sim.model import ModelParams, output_map
from uuv_sim.scenario import Scenario
from uuv_sim.uncertainty import ModelBatch, NoiseConfig

P = ModelParams()
OPEN_WATER = Scenario((1.0, 2.0, 0.0), (-1.0, 3.5, -1.0), 8.0, ())


def closed_loop(controller, scenario, n=1, noise=NoiseConfig.off(), seconds=None):
    plants = ModelBatch.expected(P, scenario.obstacle_array, n)
    plant = HybridPlant(plants, scenario.initial_state(), noise, np.random.default_rng(0), 0.01)
    controller.reset(scenario, n, np.random.default_rng(1))
    steps = int(round((seconds or scenario.t_f_s) / 0.05))
    states = [plant.state.reshape(n, 12)]
    for k in range(steps):
        plant.advance(controller.command(k, k * 0.05, plant.state.reshape(n, 12)), 0.05)
        states.append(plant.state.reshape(n, 12))
    return np.stack(states, axis=1)


def test_mppi_reaches_an_unobstructed_target():
    states = closed_loop(Mppi(MppiConfig(samples=256, horizon=100)), OPEN_WATER, seconds=OPEN_WATER.t_f_s + 2.0)
    err = np.linalg.norm(output_map(states[0, -1]) - OPEN_WATER.target_y)
    assert err < 0.5, err
    start = np.linalg.norm(np.asarray(OPEN_WATER.start_y) - OPEN_WATER.target_y)
    assert err < 0.25 * start


def test_astar_pid_cbf_reaches_an_unobstructed_target():
    """The authors' PID gains leave the 1075 kg vessel underdamped (1 s actuator lag): it swings
    through the target and settles; measured: within 0.1 m after t_f, decaying."""
    states = closed_loop(AStarPidCbf(), OPEN_WATER, seconds=OPEN_WATER.t_f_s + 8.0)
    err = np.linalg.norm(output_map(states[0]) - OPEN_WATER.target_y, axis=1)[int(OPEN_WATER.t_f_s / 0.05):]
    assert err.min() < 0.1, err.min()
    assert err[-40:].max() < err[:40].max()


def test_astar_path_avoids_the_inflated_obstacle():
    sc = Scenario((2.0, 3.0, 2.0), (-2.0, 3.0, -2.0), 12.0, ((0.0, 3.0, 1.0),))
    ctrl = AStarPidCbf()
    ctrl.reset(sc, 1, np.random.default_rng(0))
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in zip(ctrl.path[:-1], ctrl.path[1:])])
    assert np.min(np.hypot(dense[:, 0], dense[:, 1] - 3.0)) >= 1.0 + ctrl.config.clearance_m - 1e-6
    assert np.all(dense[:, 1] > 0.1)


def test_cbf_keeps_h_nonnegative_on_a_head_on_approach():
    """PID reference straight through the obstacle: the filter must hold the barrier (expected model)."""
    sc = Scenario((2.5, 3.0, 2.5), (-2.5, 3.0, -2.5), 10.0, ((0.0, 3.0, 0.8),))
    ctrl = AStarPidCbf(AStarCbfConfig.tuned())  # the variant whose reference follows the path set below
    ctrl.reset(sc, 1, np.random.default_rng(0))
    ctrl.path = np.array([[2.5, 3.0], [-2.5, 3.0]])  # head on, no detour
    ctrl.arc = np.array([0.0, 5.0])
    states = closed_loop_keep(ctrl, sc)
    cbf = CbfModel(P, ctrl.config.gammas)
    h, _, _ = cbf(states[0], np.array(sc.obstacles[0]))
    assert np.min(h) >= -1e-3
    y = output_map(states[0])
    assert np.min(np.hypot(y[:, 0], y[:, 1] - 3.0)) > 0.8  # never inside
    # without the filter the same reference collides: the test can fail
    no_filter = AStarPidCbf()
    no_filter.reset(sc, 1, np.random.default_rng(0))
    no_filter.path, no_filter.arc, no_filter.qp = ctrl.path, ctrl.arc, None
    y_free = output_map(closed_loop_keep(no_filter, sc)[0])
    assert np.min(np.hypot(y_free[:, 0], y_free[:, 1] - 3.0)) < 0.8


def closed_loop_keep(ctrl, sc):
    """Like closed_loop, but the controller was reset and edited already."""
    plants = ModelBatch.expected(P, sc.obstacle_array, 1)
    plant = HybridPlant(plants, sc.initial_state(), NoiseConfig.off(), np.random.default_rng(0), 0.01)
    states = [plant.state.reshape(1, 12)]
    for k in range(int(sc.t_f_s / 0.05)):
        plant.advance(ctrl.command(k, k * 0.05, plant.state.reshape(1, 12)), 0.05)
        states.append(plant.state.reshape(1, 12))
    return np.stack(states, axis=1)


def test_in_the_campaign_a_baselines_obstacle_estimate_sharpens_as_its_plant_approaches(monkeypatch):
    """The authors' baselines see an estimate that improves with proximity (evaluateStates.m), not the prior."""
    from uuv_planner import methods
    from uuv_planner.evaluation.campaign import run_cell
    from uuv_sim.scenario import generate

    seen = []
    make = methods.make_controller

    def recording(name, eps, profile=methods.DEFAULT_PROFILE):
        controller = make(name, eps, profile)
        observe = controller.observe_obstacles
        controller.observe_obstacles = lambda estimate, fraction: (seen.append(np.array(estimate)),
                                                                   observe(estimate, fraction))
        return controller

    monkeypatch.setattr(methods, "make_controller", recording)
    run_cell("astar-pid-cbf", 0.5, 3, models=3)
    prior = generate(3).obstacle_array
    estimates = np.array(seen)  # (steps, n, K, 3)
    assert estimates.shape[1:] == (3, 1, 3) and len(estimates) == generate(3).steps(0.05)
    assert np.allclose(estimates[0], prior)  # at the start: the prior, for every plant
    moved = np.linalg.norm(estimates - prior, axis=(2, 3))  # (steps, n): how far from the prior it has moved
    assert np.all(moved.max(axis=0) > 0.05)  # every plant's estimate leaves the prior as it comes near
    assert len({tuple(e.ravel()) for e in estimates[:, 0]}) > 10  # and changes along the way
    closest = moved.argmax(axis=0)
    assert not np.allclose(estimates[closest[0], 0], estimates[closest[1], 1])  # each plant sees its own


def test_the_authors_astar_variant_is_uniformly_timed_without_velocities_and_skips_an_infeasible_qp():
    sc = Scenario((2.0, 3.0, 2.0), (-2.0, 3.0, -2.0), 12.0, ((0.0, 3.0, 1.0),))
    authors, tuned = AStarPidCbf(), AStarPidCbf(AStarCbfConfig.tuned())
    for ctrl in (authors, tuned):
        ctrl.reset(sc, 1, np.random.default_rng(0))
    assert authors.config.clearance_m == 0.0 and not authors.config.cbf_slack  # radius only; no slack
    refs = np.array([authors.reference(t)[0] for t in np.arange(0.0, 12.0, 0.05)])
    positions = np.column_stack([refs[:, 3] - refs[:, 1] * np.sin(refs[:, 0]), refs[:, 1] * np.cos(refs[:, 0])])
    speed = np.linalg.norm(np.diff(positions, axis=0), axis=1) / 0.05
    middle = speed[40:-40]
    assert middle.std() < 0.15 * middle.mean()  # constant speed along the path (smoothed at the corners)
    assert speed[0] > 0.3 * middle.mean()  # it sets off at once: no minimum-jerk ramp
    assert all(np.all(authors.reference(t)[1] == 0.0) for t in (0.0, 3.0, 6.0))  # zero velocity references
    assert np.linalg.norm(tuned.reference(0.0)[1]) == 0.0 and np.linalg.norm(tuned.reference(6.0)[1]) > 0.1
    # an infeasible CBF row without slack: the PID input goes through, and it is counted
    qp = authors.qp
    u_pid = np.array([[10.0, -20.0, -900.0, 5.0]])
    u = qp.solve(u_pid, np.zeros((1, 1, 4)), np.array([[1.0]]))  # 0 · u >= 1: no input satisfies it
    assert np.allclose(u, u_pid) and qp.infeasible == 1


def test_the_stacked_cbf_qp_is_each_plants_qp_and_an_infeasible_plant_leaves_the_others_filtered():
    """Three plants in one OSQP problem against each alone: the same inputs; the plant whose row no
    input can meet gets its clipped PID input, and the others are still filtered."""
    from uuv_planner.baselines.astar_cbf import CbfQp

    rng = np.random.default_rng(4)
    u_pid = rng.uniform(-300.0, 300.0, (3, 4))
    lgh = rng.normal(0.0, 1.0, (3, 1, 4))
    bound = np.einsum("nkj,nj->nk", lgh, u_pid) + 50.0  # every PID input violates its row by 50
    lgh[1], bound[1] = 0.0, 50.0  # plant 1: 0 · u >= 50, infeasible
    for slack in (False, True):
        stacked = CbfQp(P, 1, 1e4, slack=slack, n_plants=3)
        alone = [CbfQp(P, 1, 1e4, slack=slack) for _ in range(3)]
        u = stacked.solve(u_pid, lgh, bound)
        each = np.vstack([alone[i].solve(u_pid[i:i + 1], lgh[i:i + 1], bound[i:i + 1]) for i in range(3)])
        assert np.allclose(u, each, atol=1e-2)
        for i in (0, 2):  # filtered: the input moved, and without slack the row now holds
            assert np.abs(u[i] - u_pid[i]).max() > 1.0
            assert slack or lgh[i, 0] @ u[i] >= bound[i, 0] - 1e-2
        if not slack:
            assert np.allclose(u[1], np.clip(u_pid[1], P.u_min, P.u_max)) and stacked.infeasible == 1


def test_mppi_authors_is_the_authors_setting_and_its_costs_are_theirs():
    """controllerMPPI.m / evaluateStates.m: 20 x 200, white noise of std sqrt(R^-1) = m, Q and P on positions
    and velocities, one penalty per trajectory in the obstacle, sgolay(3, 71)."""
    from uuv_sim.model import rest_state

    cfg = MppiConfig.authors()
    assert (cfg.samples, cfg.horizon, cfg.noise_hold_steps, cfg.noise_std_n) == (20, 200, 1, (P.m,) * 4)
    assert (cfg.smoother, cfg.savgol_order, cfg.smoothing, cfg.collision_per) == ("savgol", 3, 71, "trajectory")
    assert (cfg.q_weight, cfg.p_weight, cfg.velocity_weight) == (100.0, 10000.0, 1.0)
    scenario = Scenario((0.0, 3.0, 0.0), (0.0, 3.0, 0.0), 8.0, ((0.0, 3.0, 0.5),))  # the UUV sits in the obstacle
    authors, tuned = Mppi(cfg), Mppi(MppiConfig(samples=2, horizon=10))
    for m in (authors, tuned):
        m.reset(scenario, 1, np.random.default_rng(0))
    rest = np.repeat(rest_state((0.0, 3.0, 0.0))[None, :, None], 11, axis=0)  # (H+1, 12, 1), at the target
    u = np.zeros((10, 4, 1))
    assert authors.costs(rest, u)[0] == pytest.approx(1000.0 ** 2)  # once per trajectory, not per step
    assert tuned.costs(rest, u)[0] == pytest.approx(10 * 1000.0 ** 2)
    moving = rest.copy()
    moving[:, 5] = 0.1  # r_dot: the UUV sinks at 0.1 m/s, still at the target
    extra = authors.costs(moving, u)[0] - authors.costs(rest, u)[0]
    assert extra == pytest.approx(100.0 * 9 * 0.05 * 0.01 + 10000.0 * 0.01, rel=1e-6)  # Q dt and P on |y_dot|²
    assert tuned.costs(moving, u)[0] == pytest.approx(tuned.costs(rest, u)[0])  # the tuned one: positions only


def test_the_savgol_smoother_keeps_a_cubic_and_refuses_a_window_it_cannot_fit():
    from scipy.signal import savgol_filter

    k = np.arange(200.0)
    cubic = 1e-4 * (k - 50.0) ** 3
    assert np.allclose(savgol_filter(cubic, 71, 3, mode="interp"), cubic)  # what MppiConfig.authors() applies
    with pytest.raises(ValueError, match="Savitzky"):
        MppiConfig(smoother="savgol", smoothing=70)
    with pytest.raises(ValueError, match="smoother"):
        MppiConfig(smoother="median")


def test_online_ra_saa_fb_replans_each_plant_from_its_own_state_through_the_planner():
    """The paper's online phase in the campaign: every plant replans at 1 Hz from its measured state
    on its own sharpening estimate; each plant then flies a plan of its own, and arrives."""
    from uuv_planner import methods
    from uuv_planner.evaluation.campaign import run_cell

    made = []
    make = methods.make_controller

    def keep(name, eps, profile=methods.DEFAULT_PROFILE):
        made.append(make(name, eps, profile))
        return made[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(methods, "make_controller", keep)
        cell = run_cell("ra-saa-fb-online", 0.2, 17, models=2)
        certified = run_cell("ra-saa-fb-certified", 0.2, 17, models=2)
    online, cert = made
    ticks = 9  # t = 1 .. 9 s of scenario 17's 10 s
    assert online.replans == 2 * ticks and online.replans_feasible >= 2 * ticks - 2
    first, second = online.plans  # what each plant flies at the end
    assert first.t0_s == second.t0_s == 9.0 and not np.allclose(first.nominal[0], second.nominal[0])
    assert max(cell["final_error_m"]) < 0.5 and not any(cell["collision"])
    # certified: the shared first plan (as the node certifies its first) and every feasible replan were
    # certified, one record per plant that flies the plan; their bounds are in the cell
    shared = [c for c in cert.certifications if c["t_s"] == 0.0]
    assert [c["plant"] for c in shared] == [0, 1] and cert.result.certification is not None
    assert certified["certification"]["replans"] == cert.replans_feasible + 2
    assert cert.replans_feasible >= 2 * ticks - 2
    assert all((c["status"] == "certified") == (c["bound"] <= 0.02) for c in cert.certifications)
    assert certified["certification"]["bound_max"] == max(c["bound"] for c in cert.certifications)
    assert max(certified["final_error_m"]) < 0.5 and not any(certified["collision"])


def test_a_warm_start_of_another_problem_is_refused():
    from uuv_planner.saa import SaaConfig, WarmStart, get_problem

    problem = get_problem(SaaConfig(), 200)
    with pytest.raises(ValueError, match="warm start"):
        problem.restore(WarmStart(np.zeros(3), np.zeros(3), np.zeros(2)))
    problem.restore(None)
    assert problem.warm_point is None
