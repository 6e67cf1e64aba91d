"""The SAA problem's solvers and what they are given: the SQP against IPOPT and its own KKT conditions,
the elastic QP, lazy rows and their fallback, common random numbers, the solve request."""
import dataclasses

import numpy as np
import pytest
from scipy import stats

from uuv_planner.planner import Planner
from uuv_planner.saa import (
    SOLVER_CLASSES, SOLVERS, DenseSqp, SaaConfig, SampleDraws, SolveRequest, SqpOptions, draw_samples, get_problem,
    knot_matrix,
)
from uuv_sim.environment import Environment, EnvironmentUncertainty
from uuv_sim.mission import TerminalConfig
from uuv_sim.scenario import Scenario, generate
from uuv_sim.uncertainty import NoiseConfig, ObstacleUncertainty

BLOCKED = 17  # the obstacle lies across the straight start-target line


def test_every_solver_named_in_the_config_has_its_class():
    assert set(SOLVERS) == set(SOLVER_CLASSES)
    with pytest.raises(ValueError, match="solver"):
        SaaConfig(solver="snopt")
    with pytest.raises(ValueError, match="lazy_rows"):
        SaaConfig(lazy_rows=("terminal_mean_distance_m",))


def _casadi_sqp(options=SqpOptions()):
    """min (1 - x)² + 100 (y - x²)²  s.t.  x² + y² <= 1.5, -2 <= x, y <= 2: a curved objective, a curved row."""
    import casadi as ca

    w = ca.SX.sym("w", 2)
    p = ca.SX.sym("p", 0)
    f = (1 - w[0]) ** 2 + 100 * (w[1] - w[0] ** 2) ** 2
    g = ca.vertcat(w[0] ** 2 + w[1] ** 2)
    rows = ca.Function("rows", [w, p], [f, g])
    jac = ca.Function("derivatives", [w, p], [ca.gradient(f, w), ca.jacobian(g, w)])

    def derivatives(z, q):
        grad, J = jac(z, q)
        return np.asarray(grad).ravel(), np.asarray(J)

    def values(z, q):
        fz, gz = rows(z, q)
        return float(fz), np.asarray(gz).ravel()

    sqp = DenseSqp(values, derivatives, 2, 1, options)
    return sqp, values, derivatives


def test_the_sqp_meets_the_kkt_conditions_at_its_solution():
    sqp, values, derivatives = _casadi_sqp()
    lbw, ubw = np.full(2, -2.0), np.full(2, 2.0)
    result = sqp.solve(np.array([-1.2, 1.0]), [], lbw, ubw, [-np.inf], [1.5])
    assert result.converged, result.status
    grad, J = derivatives(result.w, [])
    _, g = values(result.w, [])
    residual = grad + J.T @ result.lam_g + result.lam_x  # CasADi's signs: lam > 0 at an upper bound
    assert np.max(np.abs(residual)) <= 1e-3 * (1 + np.max(np.abs(result.lam_g)))
    assert g[0] <= 1.5 + 1e-6 and result.lam_g[0] >= -1e-9  # feasible, the multiplier of an upper bound
    assert abs(result.lam_g[0] * (g[0] - 1.5)) <= 1e-6  # complementary
    # the constraint binds (the unconstrained optimum (1, 1) lies outside it) and the point is IPOPT's
    import casadi as ca

    x = ca.SX.sym("x", 2)
    ipopt = ca.nlpsol("ref", "ipopt", {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2,
                                      "g": x[0] ** 2 + x[1] ** 2}, {"ipopt.print_level": 0, "print_time": False,
                                                                    "ipopt.sb": "yes"})
    reference = np.asarray(ipopt(x0=[-1.2, 1.0], lbx=-2, ubx=2, lbg=-np.inf, ubg=1.5)["x"]).ravel()
    assert np.allclose(result.w, reference, atol=1e-3) and abs(g[0] - 1.5) < 1e-6


def test_the_elastic_qp_steps_toward_the_least_violation_where_the_rows_admit_no_step():
    sqp = DenseSqp(None, None, 2, 2)  # its QPs alone
    # one row twice, with contradicting bounds: d0 >= 1 and d0 <= -1 have no common step
    J = np.array([[1.0, 0.0], [1.0, 0.0]])
    step = sqp._qp(np.eye(2), np.zeros(2), J, np.zeros(2), np.array([1.0, -np.inf]), np.array([np.inf, -1.0]),
                   np.full(2, -10.0), np.full(2, 10.0))
    assert step is not None
    d, lam, lam_x, elastic = step
    assert elastic and np.all(np.isfinite(d)) and np.all(np.isfinite(lam))
    # every d0 in [-1, 1] has the least total violation (2); the least step among them is 0
    assert abs(d[0]) < 1e-3 and abs(d[1]) < 1e-9
    feasible = sqp._qp(np.eye(2), np.zeros(2), J, np.zeros(2), np.array([1.0, -np.inf]), np.array([np.inf, 2.0]),
                       np.full(2, -10.0), np.full(2, 10.0))
    assert not feasible[3] and feasible[0][0] == pytest.approx(1.0, abs=1e-9)  # a step exists: no elastic mode


def test_an_infeasible_problem_ends_with_its_violation_reported_not_an_exception():
    import casadi as ca

    w, p = ca.SX.sym("w", 2), ca.SX.sym("p", 0)
    rows = ca.Function("rows", [w, p], [ca.sumsqr(w), ca.vertcat(w[0] ** 2 + 1.0)])
    jac = ca.Function("derivatives", [w, p], [2 * w, ca.jacobian(w[0] ** 2 + 1.0, w)])
    sqp = DenseSqp(lambda z, q: (float(rows(z, q)[0]), np.asarray(rows(z, q)[1]).ravel()),
                   lambda z, q: (np.asarray(jac(z, q)[0]).ravel(), np.asarray(jac(z, q)[1])), 2, 1,
                   SqpOptions(max_iter=30))
    result = sqp.solve(np.array([0.5, 0.5]), [], np.full(2, -5.0), np.full(2, 5.0), [-np.inf], [0.0])  # x² + 1 <= 0
    assert not result.converged and result.violation >= 1.0 - 1e-6 and np.all(np.isfinite(result.w))


def _replan_pair(solver_config: SaaConfig, seed=BLOCKED):
    """A cold IPOPT plan, then the replan at 1 s from the same point with IPOPT and with ``solver_config``
    (its planner returned too)."""
    scenario = generate(seed)
    reference = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1))
    first = reference.plan(scenario.initial_state(), 0.0, warm=False)
    candidate = Planner(scenario, solver_config, 0.2, np.random.default_rng(1))
    again = candidate.plan(scenario.initial_state(), 0.0, warm=False)
    assert again.objective == pytest.approx(first.objective, rel=1e-9)  # the same cold solve: IPOPT's
    x = first.plan.nominal[20]
    return reference.plan(x, 1.0, warm=True, measured=True), candidate.plan(x, 1.0, warm=True, measured=True), candidate


def test_an_sqp_replan_solves_ipopts_problem_to_its_objective():
    ipopt, sqp, _ = _replan_pair(SaaConfig(warm_solver="sqp"))
    assert ipopt.feasible and sqp.feasible, (ipopt.reason, sqp.reason)
    assert sqp.solver_status == "converged" and ipopt.solver_status != "converged"
    assert sqp.objective == pytest.approx(ipopt.objective, rel=5e-3)
    assert sqp.cvar_m <= 1e-3 and sqp.terminal_mean_distance_m <= 0.3 + 1e-3


def test_the_sqps_solution_of_the_saa_problem_meets_its_kkt_conditions():
    _, sqp, planner = _replan_pair(SaaConfig(warm_solver="sqp"))
    problem = planner.problem
    point = problem.warm_point
    assert point.hessian is not None and np.all(np.linalg.eigvalsh(point.hessian) > 0.0)  # BFGS: positive definite
    start = problem.nlp_start(dataclasses.replace(planner.solved_request, warm=False))
    jac_g = problem.compiled_nlp.function("nlp_jac_g")
    g, J = (np.asarray(v) for v in jac_g(point.w, start.p))
    g = g.ravel()
    grad_f = np.zeros(problem.variables.size)
    grad_f[problem.variables["objective_bound"]] = 1.0  # the objective is its epigraph's bound
    residual = grad_f + J.T @ point.lam_g + point.lam_x
    assert np.max(np.abs(residual)) / (1.0 + np.max(np.abs(point.lam_g))) <= 1e-3
    assert np.max(g - start.ubg) <= 1e-4  # every row within its bound (all are upper bounds)
    assert np.all(point.lam_g >= -1e-9) and np.max(np.abs(point.lam_g * (g - start.ubg))) <= 1e-2  # complementary


def test_a_lazy_row_broken_by_the_solution_is_put_back_and_the_plan_meets_it():
    # from 0.5 m deep to a target 0.2 m shallower and 3 m on: the samples end above the surface limit
    # unless the final-depth rows are in, so the lazy solve must fall back
    # (interpreted: structures no other test builds, not worth a compile each on an empty cache)
    scenario = Scenario((0.0, 0.5, 0.0), (3.0, 0.3, 3.0), 5.0, ((8.0, 8.0, 0.5),))
    terminal = TerminalConfig(min_final_depth_m=0.3)
    lazy_config = SaaConfig(terminal=terminal, lazy_rows=("final_depth_m",), compile=False)
    lazy = Planner(scenario, lazy_config, 0.2, np.random.default_rng(1)).plan(scenario.initial_state(), 0.0, warm=False)
    assert lazy.lazy_rows_broken == ("final_depth_m",)
    assert lazy.feasible and lazy.final_depth_min_m >= 0.3 - 1e-3
    assert "final_depth_m" not in get_problem(lazy_config, 100).rows.blocks
    # in the bench's blocked scene the row is far from active: no fallback, and the same plan as with it in
    eager_planner = Planner(generate(BLOCKED), SaaConfig(), 0.2, np.random.default_rng(1))
    eager = eager_planner.plan(generate(BLOCKED).initial_state(), 0.0, warm=False)
    kept = Planner(generate(BLOCKED), SaaConfig(lazy_rows=("final_depth_m",), compile=False), 0.2,
                   np.random.default_rng(1)).plan(generate(BLOCKED).initial_state(), 0.0, warm=False)
    assert kept.lazy_rows_broken == () and kept.feasible
    assert kept.objective == pytest.approx(eager.objective, rel=1e-4)


def test_draw_samples_consumes_the_stream_as_it_always_has():
    rng = np.random.default_rng(7)
    obstacles = np.array([[0.5, 3.0, 1.0]])
    samples = draw_samples(rng, 5, 0.2, obstacles, 12, 0.05)
    again = np.random.default_rng(7)
    u = again.uniform(-1.0, 1.0, size=(3, 5))
    offsets = again.uniform(-1.0, 1.0, size=(5, 1, 2))
    scales = again.uniform(-1.0, 1.0, size=(5, 1))
    process = again.standard_normal((12, 4, 5))
    sensing = again.standard_normal((12, 8, 5))
    noise = NoiseConfig()
    assert np.array_equal(samples.models.m, samples.models.nominal.m * (1.0 + 0.2 * u[0]))
    assert np.array_equal(samples.models.obstacles[:, :, :2], obstacles[None, :, :2] + offsets * 0.3)
    assert np.array_equal(samples.models.obstacles[:, :, 2], obstacles[None, :, 2] * (1.0 + scales * 0.1))
    assert np.array_equal(samples.process, np.asarray(noise.process_std).reshape(1, 4, 1) * np.sqrt(0.05) * process)
    assert np.array_equal(samples.sensing, noise.sensing_std * np.sqrt(0.05) * sensing)


def test_common_random_numbers_keep_the_draws_and_shift_the_noise_by_the_steps_flown():
    scenario = generate(BLOCKED)
    planner = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1), common_random_numbers=True)
    first = planner.plan(scenario.initial_state(), 0.0, warm=False)
    drawn = planner.solved_request.samples
    again = planner.plan(first.plan.nominal[20], 1.0, warm=True, measured=True)
    kept = planner.solved_request.samples
    assert again.feasible
    for name in ("m", "m_bar", "c", "obstacles"):  # the estimate unchanged: the same models exactly
        assert np.array_equal(getattr(kept.models, name), getattr(drawn.models, name))
    steps = kept.steps
    assert np.array_equal(kept.process, drawn.process[20:20 + steps])  # 1 s = 20 steps on
    assert np.array_equal(kept.sensing, drawn.sensing[20:20 + steps])
    # off: every solve draws anew
    fresh = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1))
    fresh.plan(scenario.initial_state(), 0.0, warm=False)
    fresh.plan(first.plan.nominal[20], 1.0, warm=True, measured=True)
    assert not np.array_equal(fresh.solved_request.samples.models.m, drawn.models.m)
    # a new leg draws anew
    planner.retarget(dataclasses.replace(scenario, target_y=(scenario.target_y[0] + 0.5, *scenario.target_y[1:])))
    planner.plan(again.plan.nominal[20], 2.0, warm=True)
    assert not np.array_equal(planner.solved_request.samples.models.m, drawn.models.m)


def test_kept_draws_mapped_through_a_new_estimate_follow_its_distribution():
    n = 10_000
    draws = SampleDraws.draw(np.random.default_rng(3), n, 1, 1, True, 0.0, 0.05)
    uncertainty = ObstacleUncertainty(0.3, 0.1)
    old = draws.realise(0.0, 1, 0.2, np.array([[0.0, 3.0, 1.0]]), obstacle_uncertainty=uncertainty,
                        environment=Environment(0.1), environment_uncertainty=EnvironmentUncertainty())
    new_estimate = np.array([[0.8, 2.5, 1.4]])
    new = draws.realise(0.0, 1, 0.2, new_estimate, obstacle_uncertainty=uncertainty,
                        environment=Environment(0.3), environment_uncertainty=EnvironmentUncertainty())
    obstacles = new.models.obstacles[:, 0]
    for values, low, high in ((obstacles[:, 0], 0.5, 1.1), (obstacles[:, 1], 2.2, 2.8), (obstacles[:, 2], 1.26, 1.54),
                              (new.models.environment.current_surface_m_s, 0.25, 0.35)):
        assert stats.kstest(values, stats.uniform(low, high - low).cdf).pvalue > 0.01
    # the same draws: each sample moved with the estimate, its rank kept
    assert np.array_equal(np.argsort(old.models.obstacles[:, 0, 0]), np.argsort(obstacles[:, 0]))
    assert np.array_equal(new.models.m, old.models.m)  # eps unchanged: the parameters are the same draws


def test_a_solve_request_solves_again_to_the_same_plan():
    scenario = generate(BLOCKED)
    planner = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1))
    result = planner.plan(scenario.initial_state(), 0.0, warm=False)
    request = planner.solved_request
    assert isinstance(request, SolveRequest) and request.steps == scenario.steps(0.05) and request.t0_s == 0.0
    again = get_problem(planner.config, request.steps).solve(request)
    assert again.objective == result.objective and np.array_equal(again.plan.u, result.plan.u)
    moved = get_problem(planner.config, request.steps).solve(dataclasses.replace(request, obstacle_margin_m=0.1))
    assert moved.obstacle_margin_m == 0.1 and moved.objective > result.objective


def test_fixed_knots_keep_their_times_so_a_replan_starts_from_its_predecessors_knots():
    full, later = knot_matrix(25, 240, 200, (0, 200)), knot_matrix(25, 240, 180, (20, 200))
    assert np.array_equal(later[:, :180], full[:, 20:200])  # the same knot holds the same instant
    assert np.all(later[:2] == 0) and later[2].sum() == 4  # two knots elapsed, the third half flown
    with pytest.raises(ValueError):
        knot_matrix(25, 240, 190, (20, 200))
    scenario = generate(BLOCKED)
    planner = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1), common_random_numbers=True,
                      fixed_knots=True)
    first = planner.plan(scenario.initial_state(), 0.0, warm=False)
    planner.plan(first.plan.nominal[20], 1.0, warm=True, measured=True)
    request = planner.solved_request
    assert request.knot_grid == (20, 200)
    # the previous plan, shifted, is exactly a point of the replan's problem: its future knots unchanged
    start = planner.problem.nlp_start(dataclasses.replace(request, initial_u=first.plan.shifted_inputs(1.0, 180)))
    knots = start.w0[planner.problem.variables["knots_n"]].reshape(25, 4)
    assert np.allclose(knots[3:], first.knots[3:], rtol=0, atol=1e-5)  # (IPOPT may cross a bound by 1e-8 relative)


def test_stratified_wave_phases_fill_every_slice_of_the_cycle_once_and_stay_uniform():
    from uuv_sim.uncertainty import ModelUniforms

    few = ModelUniforms.draw(np.random.default_rng(4), 10, 1, True, stratified_phase=True)
    slices = np.floor((few.environment[4] + 1.0) / 2.0 * 10).astype(int)
    assert sorted(slices) == list(range(10))
    many = ModelUniforms.draw(np.random.default_rng(5), 10_000, 1, True, stratified_phase=True)
    assert stats.kstest(many.environment[4], stats.uniform(-1.0, 2.0).cdf).pvalue > 0.01
    plain = ModelUniforms.draw(np.random.default_rng(4), 10, 1, True)
    assert np.array_equal(plain.environment[:4], few.environment[:4])  # drawn after the rest


def test_fast_replans_reach_the_planners_problem_and_the_default_stays_the_reference():
    from pathlib import Path

    from uuv_bringup import missions
    from uuv_bringup.mission_nodes import MissionOptions, node_parameters
    from uuv_planner.methods import make_online_planner, saa_config
    from uuv_planner.online import OnlineConfig

    mission = missions.seeded(17, "ra-saa-fb")
    fields = set(OnlineConfig.__dataclass_fields__)
    chosen = {k: v for k, v in node_parameters(MissionOptions(bag=Path("b"), fast_replans=True))["uuv_planner"].items()
              if k in fields}
    fast = saa_config(OnlineConfig(**chosen), mission)
    assert fast.warm_solver == "sqp" and fast.solver == "ipopt" and fast.lazy_rows == ("final_depth_m",)
    assert OnlineConfig(**{**chosen, "certify": True}).certify_config().search == "step"
    default = {k: v for k, v in node_parameters(MissionOptions(bag=Path("b")))["uuv_planner"].items() if k in fields}
    reference = saa_config(OnlineConfig(**default), mission)
    assert reference.warm_solver is None and reference.solver == "ipopt" and reference.lazy_rows == ()
    assert OnlineConfig(**{**default, "certify": True}).certify_config().search == "bisect"
    planner = make_online_planner(OnlineConfig(common_random_numbers=True, fixed_knots=True), mission)
    assert planner.common_random_numbers and planner.fixed_knots
