"""RA-SAA(+FB): CVaR against its definition, feasibility, out-of-sample risk, warm starts."""
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uuv_feedback.law import FeedbackGains
from uuv_planner.cvar import cvar, smooth_sup, smooth_sup_error_bound
from uuv_planner.planner import Planner
from uuv_sim.mission import TerminalConfig
from uuv_planner.saa import SaaConfig, SolveRequest, draw_samples, get_problem, knot_matrix, parameter_matrix
from uuv_sim.scenario import Scenario, generate
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]
BLOCKED = 17  # the obstacle lies across the straight start-target line


def test_knot_matrix_spreads_knots_over_the_remaining_steps():
    P = knot_matrix(25, 240, 200)
    assert P.shape == (25, 240) and np.all(P[:, 200:] == 0) and np.all(P[:, :200].sum(axis=0) == 1)
    assert np.all(P.sum(axis=1) == 8)  # 200 steps / 25 knots
    short = knot_matrix(25, 240, 10)
    assert short.sum() == 10 and short[:10, :10].trace() == 10  # one knot per step, 15 unused


def _plan(seed=BLOCKED, n=10, eps=0.2, rng_seed=1, gains=FeedbackGains(), **kw):
    scenario = generate(seed)
    planner = Planner(scenario, SaaConfig(n_samples=n, gains=gains, **kw), eps, np.random.default_rng(rng_seed))
    return planner, planner.plan(scenario.initial_state(), 0.0, warm=False)


def test_blocked_scenario_plans_feasible_and_avoids_the_obstacle():
    planner, result = _plan()
    assert result.status == "feasible", result.reason
    assert result.cvar_m <= 1e-3 and result.terminal_mean_distance_m <= 0.3 + 1e-3
    # the straight line would collide; the nominal path goes around the estimate
    y = planner.nominal_outputs(result)
    (x_o, d_o, a_o), = planner.scenario.obstacles
    assert np.min(np.hypot(y[:, 0] - x_o, y[:, 1] - d_o) - a_o) > 0.0
    assert result.plan.u.shape == (200, 4) and result.plan.nominal.shape == (201, 4 * 3)
    assert np.all(result.plan.u <= planner.params.u_max + 1e-9) and np.all(result.plan.u >= planner.params.u_min - 1e-9)
    # the reported samples are the problem's own closed-loop rollouts
    assert result.samples.shape == (10, 201, 12)


@pytest.mark.slow
def test_out_of_sample_collision_rate_falls_with_n_and_is_small_at_50():
    """The SAA's finite-sample gap: CVaR_0.02 over N samples is about the worst of N."""
    rates = {}
    for n in (3, 50):
        per_draw = []
        for rep in range(3):
            # N = 50 interpreted: its compiled object alone takes 70 s of gcc on an empty cache, against
            # 7 s a solve in CasADi's interpreter; the compiled path is every N = 10 test's
            planner, result = _plan(n=n, rng_seed=100 + rep, compile=n < 50)
            assert result.feasible, result.reason
            per_draw.append(planner.validate(result, np.random.default_rng(7), 1000).collision_rate)
        rates[n] = float(np.mean(per_draw))
    print("out-of-sample collision rate by N:", rates)
    assert rates[50] < rates[3]
    assert rates[50] <= 0.03


def test_feedback_tightens_the_spread_at_high_uncertainty():
    """The paper's trajectory figure, measured: RA-SAA's open-loop samples scatter."""
    spreads = {}
    for name, gains in (("ra-saa-fb", FeedbackGains()), ("ra-saa", FeedbackGains.open_loop())):
        planner, result = _plan(eps=0.5, gains=gains)
        assert result.plan is not None
        spreads[name] = planner.validate(result, np.random.default_rng(3), 300).spread_m
    print("path spread [m]:", spreads)
    assert spreads["ra-saa-fb"] < 0.5 * spreads["ra-saa"]


def test_target_inside_the_obstacle_is_infeasible_quickly():
    sc = generate(BLOCKED)
    (x_o, d_o, a_o), = sc.obstacles
    inside = Scenario(sc.start_y, (x_o + 0.2, d_o, x_o + 0.2), sc.t_f_s, sc.obstacles)
    planner = Planner(inside, SaaConfig(), 0.2, np.random.default_rng(0))
    result = planner.plan(inside.initial_state(), 0.0)
    assert result.status == "infeasible" and "inside obstacle" in result.reason
    assert result.iterations == 0 and result.solver_status == "not solved"  # refused before any solve


def test_a_cold_solve_from_the_preplan_cuts_the_iterations_of_a_blocked_scene_to_the_same_plan():
    """The harbour mission's first solve from the trim took 153 iterations (21 s under CI's load); from the
    deterministic N = 1 plan it takes 32 (after the preplan's 37), to a plan of the same energy."""
    from uuv_bringup import missions
    from uuv_planner.methods import make_online_planner
    from uuv_planner.online import OnlineConfig

    mission = missions.load(ROOT / "ros_ws/src/uuv_bringup/uuv_bringup/missions/harbour_two_obstacles.yaml")
    x0 = mission.scenario.initial_state(mission.model)
    trim, preplan = (make_online_planner(OnlineConfig(cold_start=c), mission) for c in ("trim", "preplan"))
    from_trim, from_preplan = trim.plan(x0), preplan.plan(x0)
    assert from_trim.feasible and from_preplan.feasible and from_preplan.retry == ""
    assert from_preplan.iterations < from_trim.iterations / 2  # measured: 32 against 153
    assert from_preplan.objective == pytest.approx(from_trim.objective, rel=0.02)  # 350.8 against 349.8
    replan = preplan.plan(x0, 1.0)  # with a plan behind it, a replan starts warm from it, not from a preplan
    assert replan.warm_started
    with pytest.raises(ValueError, match="cold_start must be one of"):
        OnlineConfig(cold_start="zero")


def test_unreachable_target_returns_best_plan_marked_infeasible():
    sc = generate(BLOCKED)
    rushed = Scenario(sc.start_y, sc.target_y, 1.0, sc.obstacles)  # 4 m in one second
    planner = Planner(rushed, SaaConfig(max_iter=60), 0.2, np.random.default_rng(0))
    result = planner.plan(rushed.initial_state(), 0.0)
    assert result.status == "infeasible"
    assert "terminal distance" in result.reason
    assert result.plan is not None and np.all(np.isfinite(result.plan.u))
    # retried once from the deterministic N = 1 plan (the authors' preplan): still infeasible, and said so
    assert result.retry == "infeasible"
    once = Planner(rushed, SaaConfig(max_iter=60), 0.2, np.random.default_rng(0), retry_from_preplan=False)
    first = once.plan(rushed.initial_state(), 0.0)
    assert first.retry == "" and first.status == "infeasible"
    assert result.objective <= first.objective + 1e-9  # same samples: the better of the two solves is kept


def test_warm_start_needs_fewer_iterations_than_cold():
    # two planners with the same generator draw the same samples at every solve
    warm_planner, first = _plan()
    cold_planner, twin = _plan()
    assert np.array_equal(first.plan.u, twin.plan.u)
    x1 = first.plan.nominal[20]  # 1 s along the plan
    warm = warm_planner.plan(x1, 1.0, warm=True)
    cold = cold_planner.plan(x1, 1.0, warm=False)
    assert warm.feasible and cold.feasible
    assert warm.warm_started and not cold.warm_started
    assert warm.iterations < cold.iterations
    assert warm.plan.t0_s == 1.0 and warm.plan.steps == 180  # the horizon shrank
    assert abs(warm.objective - cold.objective) < 0.02 * cold.objective  # same problem, same optimum


def test_replanning_reuses_the_built_problem():
    planner, _ = _plan()
    problem = planner.problem
    planner.plan(planner.last.plan.nominal[10], 0.5)  # 190 steps left: still the 200-step problem
    assert planner.problem is problem
    assert get_problem(planner.config, 200) is problem  # same structure, same object


def test_the_retrys_problem_is_built_before_the_clock_runs_not_with_every_planner():
    """A failed cold solve retries from the deterministic N = 1 plan. Its problem is built by
    ``prepare_horizons`` (the node and the baselines call it before their clock runs), not with
    every planner: on an empty cache that was a second compile for each, most of which never retry."""
    import dataclasses

    from uuv_planner import saa
    from uuv_sim.model import ModelParams

    scenario = generate(BLOCKED)
    steps = scenario.steps(SaaConfig().dt_s)
    # structures no other test builds, interpreted, one bucket for the whole leg: nothing is compiled here
    config = SaaConfig(n_knots=7, horizon_bucket_steps=steps, compile=False)

    def retry_key(c):
        return dataclasses.replace(c, n_samples=1), steps, ModelParams()

    planner = Planner(scenario, config, 0.2, np.random.default_rng(0))
    assert retry_key(config) not in saa._CACHE
    assert planner.prepare_horizons() == 1
    assert retry_key(config) in saa._CACHE
    alone = Planner(scenario, dataclasses.replace(config, n_knots=6), 0.2, retry_from_preplan=False)
    alone.prepare_horizons()
    assert retry_key(alone.config) not in saa._CACHE


def test_a_shorter_horizon_solves_the_same_problem_on_a_smaller_build():
    """An iteration costs in proportion to the horizon built: a replan takes the smallest bucket that
    holds its remaining steps. The steps beyond are frozen (dt = 0) in a larger build, so both builds
    solve the same problem: the same iterates, the same plan."""
    planner, first = _plan()
    x = first.plan.nominal[100]
    samples = draw_samples(np.random.default_rng(5), 10, 0.2, planner.scenario.obstacle_array, 100, 0.05)
    full = get_problem(planner.config, 200).solve(SolveRequest(x, planner.scenario.target_y, 100, samples,
                                                               planner.scenario.obstacle_array, t0_s=5.0))
    small = get_problem(planner.config, 100)
    assert small.steps_cap == 120
    short = small.solve(SolveRequest(x, planner.scenario.target_y, 100, samples, planner.scenario.obstacle_array, t0_s=5.0))
    assert short.iterations == full.iterations and short.objective == pytest.approx(full.objective, rel=1e-9)
    assert np.allclose(short.plan.u, full.plan.u, rtol=0, atol=1e-6)
    # the planner switches as its horizon shrinks, and its warm start carries across builds
    replan = planner.plan(x, 5.0)
    assert planner.problem is small and replan.warm_started and replan.feasible, replan.reason
    # every bucket of this leg, 40, 80, ..., 200 steps, built by a twin that interprets them (what is
    # built does not depend on compiling, and three compiles would cost 30 s on an empty cache)
    from uuv_planner.saa.problem import _CACHE as problem_cache

    twin = Planner(planner.scenario, dataclasses.replace(planner.config, compile=False), 0.2)
    assert twin.prepare_horizons() == 5
    assert {cap for config, cap, _ in problem_cache if config == twin.config} == {40, 80, 120, 160, 200}


def test_a_warm_replan_is_bounded_and_a_failed_one_is_not_retried_cold():
    """A replan must fit its period: the warm solver stops at its limit (iterations x steps: the same
    time at every horizon, 300 over 40 steps, 60 over 200); a warm replan that
    fails leaves the last plan in force instead of paying the preplan retry's cold solves."""
    sc = generate(BLOCKED)
    assert [SaaConfig().warm_max_iter(cap) for cap in (40, 120, 200)] == [300, 100, 60]
    planner = Planner(sc, SaaConfig(warm_iteration_steps=200), 0.2, np.random.default_rng(1))  # 1 over 200
    first = planner.plan(sc.initial_state(), 0.0, warm=False)
    assert first.feasible and first.iterations > 1  # cold: the full limit
    pushed = first.plan.nominal[20].copy()
    pushed[0] += 0.2  # 0.2 rad off the plan, swinging: one iteration cannot recover
    pushed[4] += 0.2
    replan = planner.plan(pushed, 1.0)
    assert replan.warm_started and replan.iterations == 1 and "Maximum_Iterations" in replan.solver_status
    assert replan.status == "infeasible" and replan.retry == ""  # failed, and not retried
    cold = planner.plan(pushed, 1.0, warm=False)
    assert not cold.warm_started and cold.iterations > 1
    assert cold.retry != "" or cold.feasible  # a cold failure is retried from the preplan


def test_bad_samples_or_horizon_are_reported_not_raised():
    sc = generate(BLOCKED)
    problem = get_problem(SaaConfig(), sc.steps(0.05))
    samples = draw_samples(np.random.default_rng(0), 5, 0.2, sc.obstacle_array, 200, 0.05)
    result = problem.solve(SolveRequest(sc.initial_state(), sc.target_y, 200, samples, sc.obstacle_array))
    assert result.status == "infeasible" and "samples" in result.reason
    bad = sc.initial_state()
    bad[1] = np.nan
    samples = draw_samples(np.random.default_rng(0), 10, 0.2, sc.obstacle_array, 200, 0.05)
    assert "finite" in problem.solve(SolveRequest(bad, sc.target_y, 200, samples, sc.obstacle_array)).reason
    above = problem.solve(SolveRequest(sc.initial_state(), (0.0, -1.0, 0.0), 200, samples, sc.obstacle_array))
    assert above.status == "infeasible" and "surface" in above.reason
    with pytest.raises(ValueError):
        SaaConfig(alpha=0.0)


def test_plan_script_json_contract(tmp_path):
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "plan.py"), "--seed", str(BLOCKED), "--json", "--validate", "200",
         "--plot", str(tmp_path / "plan.png")],
        check=True, capture_output=True, text=True, timeout=budget_s(300),
    )
    payload = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("status", "solve_time_s", "iterations", "objective", "cvar", "terminal_mean_sq_error",
                "dt_s", "u", "nominal", "obstacle", "target", "t_f_s"):
        assert key in payload
    assert payload["status"] == "feasible"
    assert len(payload["nominal"]) == len(payload["u"]) + 1 == round(payload["t_f_s"] / payload["dt_s"]) + 1
    assert len(payload["u"][0]) == 4 and len(payload["nominal"][0]) == 12
    assert math.isclose(payload["dt_s"], 0.05) and len(payload["obstacle"]) == 3
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    validation = payload["validation"]  # the summary, every number a number (no per-plant arrays)
    assert validation["n"] == 200 and 0 <= validation["collisions"] <= 200 and "collided" not in validation


def _collision_values(result, scenario, rng_seed, n=10, eps=0.2):
    """``C`` of every sample at every step, against the true obstacles the solve drew (same generator)."""
    from uuv_sim.metrics import signed_clearance
    from uuv_sim.model import output_map

    twin = draw_samples(np.random.default_rng(rng_seed), n, eps, scenario.obstacle_array, result.plan.steps, 0.05)
    y = output_map(result.samples[:, 1:])
    return signed_clearance(y, twin.models.obstacles[:, None])


def test_the_nlps_smooth_sup_is_its_numpy_twin_and_bounds_the_exact_max():
    planner, result = _plan()
    values = _collision_values(result, planner.scenario, 1)  # (N, S)
    numpy_sups = smooth_sup(values, planner.config.sharpness_per_m)
    # alpha N <= 1: the reported CVaR is the worst sample's smooth sup, evaluated by CasADi
    assert result.cvar_m == pytest.approx(numpy_sups.max(), abs=1e-9)
    assert result.cvar_exact_m == pytest.approx(values.max(), abs=1e-9)
    assert result.cvar_m >= result.cvar_exact_m
    assert result.cvar_m - result.cvar_exact_m <= smooth_sup_error_bound(values.shape[1], 40.0)


def test_alpha_n_above_one_solves_the_rockafellar_uryasev_form():
    """alpha = 0.2, N = 10: CVaR is the mean of the worst two samples, a looser constraint than the worst."""
    scenario = generate(BLOCKED)
    worst = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1))
    ru = Planner(scenario, SaaConfig(alpha=0.2, compile=False), 0.2, np.random.default_rng(1))
    assert ru.problem.epigraph and not worst.problem.epigraph
    a, b = worst.plan(scenario.initial_state(), 0.0, warm=False), ru.plan(scenario.initial_state(), 0.0, warm=False)
    assert a.feasible and b.feasible, (a.reason, b.reason)
    sups = smooth_sup(_collision_values(b, scenario, 1), 40.0)
    assert b.cvar_m == pytest.approx(cvar(sups, 0.2)[0], abs=1e-9)
    assert cvar(sups, 0.2)[0] <= 1e-3  # the mean of the worst two is within the bound
    assert b.objective <= a.objective * (1 + 1e-3)  # same samples, larger feasible set
    assert b.terminal_mean_distance_m <= 0.3 + 1e-3 and b.terminal_mean_speed_m_s <= 0.3 + 1e-3


def test_an_active_seabed_keeps_every_sample_above_it():
    """Scenario 17's samples dive to 3.36 m under the obstacle; a seabed at 3.3 m squeezes them."""
    from uuv_sim.model import output_map

    free_planner, free = _plan()
    assert output_map(free.samples)[..., 1].max() > 3.3
    planner, result = _plan(terminal=TerminalConfig(seabed_depth_m=3.3))
    assert result.feasible, result.reason
    depths = output_map(result.samples)[..., 1]
    assert depths.max() <= 3.3
    assert result.seabed_cvar_m > -0.01  # active: the constraint binds
    assert result.objective > free.objective * 1.01  # and costs energy
    assert free.seabed_cvar_m < -10.0


def test_the_nlp_names_its_variables_and_rows():
    worst = get_problem(SaaConfig(), 200)
    assert list(worst.variables.blocks) == ["knots_n", "objective_bound"] and worst.variables.size == 4 * 25 + 1
    assert list(worst.rows.blocks) == ["objective_excess", "terminal_mean_distance_m", "terminal_mean_speed_m_s",
                                       "final_depth_m", "sample_risk_m"]
    assert worst.rows["final_depth_m"] == slice(3, 13) and worst.rows["sample_risk_m"] == slice(13, 23)  # per sample
    ru = get_problem(SaaConfig(alpha=0.2, compile=False, terminal=TerminalConfig(form="paper-squared")), 200)
    assert list(ru.variables.blocks) == ["knots_n", "s_collision_mm", "s_seabed_mm", "objective_bound"]
    assert list(ru.rows.blocks) == ["objective_excess", "terminal_mean_sq_error_m2", "final_depth_m",
                                    "cvar_collision_m", "cvar_seabed_m"]
    assert ru.rows.fill({"terminal_mean_sq_error_m2": 0.3}, 0.0).tolist() == [0.0, 0.3, 0.0, 0.0, 0.0]
    with pytest.raises(KeyError):
        ru.rows.fill({"collision": 1.0}, 0.0)


def test_the_objective_is_minimised_through_its_bound_and_the_bound_is_tight():
    """Epigraph form: IPOPT's objective is the bound t, the row keeps mean energy <= t, and at the
    optimum t is the mean energy (the reported objective), to the solver's tolerance."""
    planner, result = _plan()
    assert result.feasible, result.reason
    problem = planner.problem
    w = problem._warm.w
    bound = float(w[problem.variables["objective_bound"]])
    assert bound == pytest.approx(result.objective, rel=1e-3)
    assert bound >= result.objective * (1 - 1e-6)  # the row holds: the energy is below its bound


def _terminal_values(result):
    """The terminal quantities of a result's sampled trajectories, from their definitions."""
    from uuv_sim.model import output_map, output_velocity_map

    final = result.samples[:, -1]
    error = np.linalg.norm(output_map(final) - np.asarray(result.target_y), axis=1)
    speed = np.linalg.norm(output_velocity_map(final), axis=1)
    return error, speed, output_map(final)[:, 1]


@pytest.mark.parametrize("form", ["authors", "paper-squared"])
def test_each_terminal_form_holds_on_the_sampled_trajectories_by_its_definition(form):
    """authors: mean |y(t_f) - y_d| <= 0.3 m, mean |dy/dt(t_f)| <= 0.3 m/s, every sample below 1 cm;
    paper-squared: mean |y(t_f) - y_d|² <= 0.3 m² (and only the nominal below 1 cm)."""
    planner, result = _plan(terminal=TerminalConfig(form=form))
    assert result.feasible, result.reason
    error, speed, depth = _terminal_values(result)
    assert result.terminal_mean_distance_m == pytest.approx(error.mean(), abs=1e-9)
    assert result.terminal_mean_speed_m_s == pytest.approx(speed.mean(), abs=1e-9)
    assert result.terminal_mean_sq_error_m2 == pytest.approx(np.mean(error ** 2), abs=1e-9)
    tol = planner.config.feasibility_tol
    if form == "authors":
        assert error.mean() <= 0.3 + tol and speed.mean() <= 0.3 + tol and depth.min() >= 0.01 - tol
        assert error.mean() > 0.2  # the energy optimum leans on the bound: the constraint is active
    else:
        assert np.mean(error ** 2) <= 0.3 + tol
        assert error.mean() > 0.45 and speed.mean() > 0.5  # what the paper's form allows (seed 17: 0.55 m, 1.1 m/s)


def test_the_output_velocity_is_the_time_derivative_of_the_output():
    from uuv_sim.model import output_map, output_velocity_map

    _planner, result = _plan()
    states, dt = result.samples[0], 0.05
    finite_difference = np.diff(output_map(states), axis=0) / dt
    # Euler–Maruyama moves the joints by dt times the step's starting velocity: the chain rule at
    # the step's start, up to the output map's curvature over one step
    left = output_velocity_map(states[:-1])
    gap = np.abs(finite_difference - left)
    assert np.max(gap) < 0.03 and np.median(gap) < 1e-3  # a wrong sign or term would be ~r θ' ~ 0.5 m/s
    assert np.max(np.abs(left)) > 0.5  # a moving trajectory, not a trivially resting one


def _validated_both_ways(n, gains=FeedbackGains(), **plan_kw):
    """A short uncompiled plan of the blocked scenario, solved with ``plan_kw``; returns the planner, the
    result, its validation by the planner (seed 5) and ``validate_plan`` on the same draw, ``(**kw) ->``."""
    from uuv_planner.planner import validate_plan

    scenario = dataclasses.replace(generate(BLOCKED), t_f_s=3.0)  # a short horizon: a quick uncompiled solve
    planner = Planner(scenario, SaaConfig(n_samples=2, gains=gains, compile=False), 0.2, np.random.default_rng(3))
    result = planner.plan(scenario.initial_state(), **plan_kw)
    assert result.plan is not None

    def direct(plan=result.plan, **kw):
        return validate_plan(plan, scenario.target_y, planner.obstacles, np.random.default_rng(5), n, 0.2,
                             planner.config, planner.params, planner.noise, planner.obstacle_uncertainty, **kw)

    return planner, result, planner.validate(result, np.random.default_rng(5), n), direct


def test_validation_flies_the_closed_loop_the_saa_solved_from_the_integral_it_was_given():
    """A plan solved from a feedback integral ``F_I`` is validated from that integral: the fresh plants
    fly the loop the SAA's samples flew. Validating from ``F_I = 0`` would fly
    another closed loop, with other collisions and errors."""
    pid = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2)
    start = np.array([300.0, -600.0, 1500.0, 0.0])  # what a heavier plant taught the feedback so far [N]
    _planner, _result, validated, direct = _validated_both_ways(60, pid, integral_n=start)
    assert validated == direct(integral0_n=start)
    assert abs(validated.terminal_error_mean_m - direct().terminal_error_mean_m) > 1e-3


def test_a_replan_from_a_measured_state_is_validated_from_where_the_vehicle_may_truly_be():
    """A replan starts from a sensed state; the vehicle is there only up to the sensing noise. Its fresh
    plants start at the measurement minus their own noise draw: the same models and noise as from the
    exact start (drawn first), and paths that spread by the start's error. Validated from the measurement
    alone, a plan certified 0 collisions in 2 000 while 6 of 20 campaign plants collided."""
    planner, _sensed, validated, direct = _validated_both_ways(400, measured=True)
    assert validated == direct(measured_start=True)
    # the start's error: 0.2 per sqrt(s) over the plan's 0.05 s on q, q_dot, about 0.045 rad on the swing
    assert validated.spread_m > direct().spread_m + 0.02
    known = planner.plan(planner.scenario.initial_state(), warm=False)  # a mission's known start: no draw
    assert planner.validate(known, np.random.default_rng(5), 400) == direct(known.plan)


def test_the_nlps_samples_carry_the_laws_integral_from_the_state_they_are_given():
    """With ``ki > 0`` each sample's state holds ``F_I``: the NLP's samples equal the numpy closed loop with
    the integral, started from the ``F_I`` given; without it, or from another start, they differ."""
    from uuv_feedback.law import FeedbackLaw
    from uuv_planner.planner import closed_loop

    pid = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2)
    scenario = generate(BLOCKED)
    config = SaaConfig(n_samples=4, gains=pid, compile=False)
    samples = draw_samples(np.random.default_rng(3), 4, 0.2, scenario.obstacle_array, scenario.steps(0.05), 0.05)
    start = np.array([30.0, -60.0, 150.0, 0.0])  # what a heavier plant taught the feedback so far [N]
    result = get_problem(config, scenario.steps(0.05)).solve(SolveRequest(
        scenario.initial_state(), scenario.target_y, scenario.steps(0.05), samples, scenario.obstacle_array,
        integral0_n=start))
    assert result.plan is not None
    args = (result.plan, FeedbackLaw(pid), samples.models, result.plan.nominal[0], samples.process, samples.sensing)
    replay = closed_loop(*args, integral0_n=start)
    assert np.allclose(replay.states, result.samples, rtol=1e-6, atol=1e-6)
    assert not np.allclose(closed_loop(*args).states, result.samples, atol=1e-3)  # from F_I = 0: other samples
    pd = closed_loop(result.plan, FeedbackLaw(FeedbackGains()), *args[2:])
    assert not np.allclose(pd.states, result.samples, atol=1e-3)  # the PD alone: other samples


@pytest.mark.parametrize("case", ["pd", "pid_in_water", "rockafellar_uryasev"])
def test_the_nlps_constraint_jacobian_is_the_derivative_of_its_rows(case):
    """IPOPT's ``jac_g`` against central differences of ``g``, at a perturbed trim and with the real
    parameters of a solve: the step functions declare which inputs the decision variables reach
    (``is_diff_in``), and a flag that cut a real dependence would zero part of the Jacobian."""
    import casadi as ca

    from uuv_sim.environment import Environment, sample_environments

    gains = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2) if case == "pid_in_water" \
        else FeedbackGains()
    n = 6 if case == "rockafellar_uryasev" else 3
    config = SaaConfig(n_samples=n, gains=gains, compile=False, water=case == "pid_in_water",
                       alpha=0.5 if case == "rockafellar_uryasev" else 0.02)
    scenario = generate(BLOCKED)
    steps = scenario.steps(config.dt_s)
    rng = np.random.default_rng(4)
    samples = draw_samples(rng, n, 0.2, scenario.obstacle_array, steps, config.dt_s)
    water = None
    if config.water:
        water = Environment(0.2, 0.0, 0.2)
        samples = dataclasses.replace(samples, models=samples.models.with_environment(
            sample_environments(rng, n, water)))
    problem = get_problem(config, steps)
    assert problem.epigraph == (case == "rockafellar_uryasev")
    p = problem.parameters(scenario.initial_state(), scenario.target_y, steps, samples, 3.0,
                           np.array([20.0, -30.0, 40.0, 0.0]), 0.05, water)
    trim = problem.params.gravity_trim()
    w = problem.variables.fill({"knots_n": np.tile(trim, config.n_knots) + rng.normal(0.0, 20.0, 4 * config.n_knots)},
                               0.0)
    if problem.epigraph:
        w[problem.variables["s_collision_mm"]] = -150.0
    nlp = problem.transcription.nlp
    jacobian = np.asarray(ca.densify(nlp.factory("constraint_jacobian", ["x", "p"], ["jac:g:x"])(w, p)))
    rows = lambda v: np.asarray(nlp(v, p)[1]).ravel()  # noqa: E731
    knots = problem.variables["knots_n"]
    columns = [knots.start + 4 * k + i for k in (0, 9, 24) for i in range(4)] + \
        list(range(knots.stop, problem.variables.size))
    h = 1e-3
    for j in columns:
        step = np.zeros_like(w)
        step[j] = h
        numeric = (rows(w + step) - rows(w - step)) / (2.0 * h)
        scale = max(1.0, float(np.max(np.abs(numeric))))
        assert np.allclose(jacobian[:, j], numeric, rtol=1e-4, atol=1e-5 * scale), (case, j)
    assert np.count_nonzero(jacobian[:, columns[:4]]) >= n  # the first knot moves every sample's rows


def test_what_reads_a_solution_compiled_gives_the_interpreters_numbers_bit_for_bit():
    """The rows per sample and the trajectories of a solution are read by compiled code (a replan's
    20 ms at N = 10): the same operations in the same order as CasADi's interpreter, so the plans,
    samples and risks reported, and the campaign's stored cells, do not change."""
    scenario = generate(BLOCKED)
    steps = scenario.steps(0.05)
    problem = get_problem(SaaConfig(n_samples=3), steps)
    if not problem.compiled:
        pytest.skip("no compiler here")
    samples = draw_samples(np.random.default_rng(2), 3, 0.2, scenario.obstacle_array, steps, 0.05)
    result = problem.solve(SolveRequest(scenario.initial_state(), scenario.target_y, steps, samples, scenario.obstacle_array))
    assert result.plan is not None
    w, p = problem.warm_point.w, problem.parameters(scenario.initial_state(), scenario.target_y, steps, samples)
    for compiled, interpreted in ((problem._terms, problem.transcription.terms),
                                  (problem._report, problem.transcription.report)):
        assert compiled is not interpreted
        for a, b in zip(compiled(w, parameter_matrix(p)), interpreted(w, p)):  # p as a solve passes it
            assert np.array_equal(np.asarray(a), np.asarray(b))


def test_the_parameters_reach_casadi_unchanged_through_the_buffer():
    """A solve hands CasADi its parameters once, through the buffer protocol: every value arrives
    as it was (signed zeros, subnormals, extremes), from strided and non-float64 arrays too."""
    values = np.random.default_rng(0).normal(size=29_475) * 1e3
    values[:6] = (-0.0, 5e-324, -1.7e308, 1.7e308, 1e-300, 0.0)
    for p in (values, values[::3], values.reshape(5, -1)[:, 1], values[::-1], values[6:].astype(np.float32)):
        dm = parameter_matrix(p)
        assert dm.shape == (p.size, 1)
        got = np.asarray(dm).ravel()
        assert np.array_equal(got, np.asarray(p, dtype=float)) and np.array_equal(np.signbit(got), np.signbit(p))
