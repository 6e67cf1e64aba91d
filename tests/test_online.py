"""The two-phase online mode: the offline plan before the clock, delay-compensated replans, anytime solves,
the gate that discards late plans, and the report of how much of a mission flew on a plan.

Every compute delay here is simulated (lockstep, the campaign), so no test depends on the machine's speed.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from graph_support import run_mission

from uuv_feedback.law import FeedbackLaw
from uuv_msgs_py.bag import read_run
from uuv_planner import methods
from uuv_planner.evaluation.campaign import run_cell
from uuv_planner.evaluation.score import score_run
from uuv_planner.online import CertifiedInForce, ComputeBudget, OnlineConfig, judge_arrival, predict_state
from uuv_planner.planner import Planner
from uuv_planner.saa import SaaConfig, SolveBudget
from uuv_sim.model import NUMPY_OPS, output_map
from uuv_sim.plant import HybridPlant, run_plant
from uuv_sim.scenario import generate
from uuv_sim.uncertainty import ModelBatch, NoiseConfig, measure
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]
TARGET_ERROR_M = 0.35


def _dwell_distances(run, mission_target) -> np.ndarray:
    """The UUV's distance in (x, d) from the target over the dwell after t_f = 10 s [m]."""
    y = output_map(run.truth)
    return np.linalg.norm(y[run.truth_t >= 10.0 - 1e-9, :2] - np.asarray(mission_target)[:2], axis=1)


@pytest.fixture(scope="module")
def delayed_runs(tmp_path_factory):
    """The default mission with no compute delay to speak of, and with simulated delays of 0.7 and 2 periods.

    "Undelayed" is one plan step (0.05 s): the least a lockstep feedback can wait for a tick's answer and
    still answer the tick's own state, whose feedback integral the replan starts from."""
    import os

    import domain_coordinator

    root = tmp_path_factory.mktemp("online")
    runs = {}
    with domain_coordinator.domain_id() as domain:  # a domain of its own: no other test's graph in the bags
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        try:
            for name, latency in (("undelayed", 0.05), ("0.7", 0.7), ("2.0", 2.0)):
                run_mission(root / name, latency=latency, delay_compensation=True)
                run = read_run(root / name)
                runs[name] = (run, score_run(run))
        finally:
            del os.environ["ROS_DOMAIN_ID"]  # a domain no longer held is no one's
    return runs


pytestmark = pytest.mark.usefixtures("isolated_domain")


def _answers(run):
    """The planner's answers, the offline one first: (values, published)."""
    return [(v, float(v.get("plan_t0_s", -1)) >= 0.0) for _t, _m, v in run.planner if "solve_time_s" in v]


@pytest.mark.slow
def test_a_compute_delay_inside_the_budget_is_compensated_and_its_plans_are_flown(delayed_runs):
    run, scores = delayed_runs["0.7"]
    answers = _answers(run)
    assert answers[0][0].get("phase") == "offline" and answers[0][1]  # the first plan was solved before the clock
    assert len(answers) == 10 and sum(published for _v, published in answers) >= 8
    assert all(float(v["plan_start_s"]) == pytest.approx(float(v["tick_s"]) + 0.7) for v, _p in answers[1:])
    assert scores["on_plan_fraction"] > 0.95
    assert scores["final_error_m"] <= TARGET_ERROR_M and not scores["collision"]
    assert scores["discarded_replans"] == 0 and scores["late_replans"] == 0
    # every plan took over at its own start: the feedback's records say so
    assert all(abs(t - t0) < 0.006 for t, t0 in run.plan_takeovers)


@pytest.mark.slow
def test_a_compute_delay_of_two_periods_discards_every_replan_and_the_offline_plan_is_flown(delayed_runs):
    run, scores = delayed_runs["2.0"]
    answers = _answers(run)
    assert answers[0][1] and not any(published for _v, published in answers[1:])
    feasible = [v for v, _p in answers[1:] if v["status"] in ("feasible", "budget")]
    # 2 s of compute against a budget of at most the period, 1 s (at the last tick, what leaves a step)
    assert feasible and all(float(v["late_by_s"]) >= 1.0 - 1e-9 for v in feasible)
    assert scores["discarded_replans"] == len(feasible) and scores["accepted_replans"] == 0
    messages = [m for _t, m, v in run.planner if v.get("status") == "feasible"]
    assert messages[1:] and all(m.startswith("late by ") and "discarded" in m for m in messages[1:])
    assert [t0 for _t, t0 in run.plan_takeovers] == [0.0]  # the offline plan, all the way
    assert scores["final_error_m"] <= TARGET_ERROR_M and not scores["collision"]


@pytest.mark.slow
def test_a_delayed_dwell_keeps_station_as_an_undelayed_one(delayed_runs):
    """A hold must not depend on how late the plans were: the largest distance from the target in the dwell
    is at most 0.1 m above the undelayed run's, and within 0.15 m at the end."""
    target = generate(17).target_y
    undelayed = _dwell_distances(delayed_runs["undelayed"][0], target)
    for name in ("0.7", "2.0"):
        delayed = _dwell_distances(delayed_runs[name][0], target)
        assert delayed.max() <= undelayed.max() + 0.1, (name, delayed.max(), undelayed.max())
        assert delayed[-1] <= 0.15, (name, delayed[-1])


def test_the_prediction_agrees_with_the_simulators_plant_to_the_integration_error():
    """With noise off and the expected model, the state predicted 0.7 s ahead (Euler–Maruyama at the plan's
    0.05 s, the law at 20 Hz) equals what the simulator's hybrid plant reaches (RK4 at 1 ms, the law at
    200 Hz): an independent integration. The stated tolerance, 5 mm in the lengths and 5 mrad in the swing,
    is the taut model's integration error over 0.7 s (1.3 mm measured); the vehicle moves over 0.1 m then."""
    scenario = generate(17)
    planner = Planner(scenario, SaaConfig(gains=methods.get("ra-saa-fb").gains), 0.2, np.random.default_rng(1))
    plan = planner.plan(scenario.initial_state(), 0.0).plan
    t_k, b = 2.0, 0.7
    k0 = int(round(t_k / plan.dt_s))
    x_k = plan.nominal[k0] + np.r_[0.02, -0.05, -0.05, 0.03, np.zeros(8)]  # off the nominal: the feedback acts
    integral = np.array([20.0, -60.0, -120.0, 0.0])
    predicted, predicted_integral = predict_state(planner, plan, x_k, integral, t_k, t_k + b)

    law = FeedbackLaw(planner.config.gains, planner.params)
    state_dt, steps = 0.005, int(round(b / 0.005))
    plant = HybridPlant(ModelBatch.expected(planner.params, scenario.obstacle_array), x_k,
                        NoiseConfig(process_std=(0.0,) * 4, sensing_std=0.0), np.random.default_rng(0), 1e-3)
    F = [np.full(1, v) for v in integral]

    def policy(k, x):  # the feedback node's loop: the law and its integral at the state rate
        t = t_k + k * state_dt
        u_ff, x_nom = plan.sample(t)
        seen = measure(list(x), None)
        mu = law.components(u_ff, x_nom, seen, NUMPY_OPS, F)
        F[:] = law.integral_step(F, x_nom, seen, state_dt, NUMPY_OPS)
        return np.array(mu)

    reached = run_plant(plant, policy, steps, state_dt)[0][0, -1]
    moved = np.abs(reached[:4] - x_k[:4])
    error = np.abs(predicted[:4] - reached[:4])
    assert np.max(moved[1:]) > 0.1  # the vehicle travelled: no prediction would be that far off
    assert error[0] <= 0.005 and np.max(error[1:]) <= 0.005, error
    assert np.max(error[1:]) <= np.max(moved[1:]) / 20
    assert np.all(np.abs(predicted_integral - np.concatenate(F)) <= 2.0)  # [N], of integrals of ~100 N


def test_no_plan_or_no_time_to_cover_predicts_the_measurement_itself():
    scenario = generate(17)
    planner = Planner(scenario, SaaConfig(gains=methods.get("ra-saa-fb").gains, compile=False), 0.2,
                      np.random.default_rng(1))
    x = scenario.initial_state()
    same, integral = predict_state(planner, None, x, np.ones(4), 1.0, 1.7)
    assert np.array_equal(same, x) and np.array_equal(integral, np.ones(4))


def test_the_budget_is_the_simulated_delay_in_lockstep_and_adapts_to_solve_times_on_the_wall_clock():
    lockstep = ComputeBudget(OnlineConfig(compute_delay_s=0.7), period_s=1.0, dt_s=0.05, realtime=False)
    assert lockstep.next() == pytest.approx(0.7)
    assert ComputeBudget(OnlineConfig(compute_delay_s=2.0), 1.0, 0.05, False).next() == pytest.approx(1.0)
    assert ComputeBudget(OnlineConfig(compute_delay_s=0.0), 1.0, 0.05, False).next() == pytest.approx(0.05)
    wall = ComputeBudget(OnlineConfig(budget_quantile=0.9, budget_margin_s=0.1, budget_window=5), 1.0, 0.05, True)
    assert wall.next() == pytest.approx(0.5)  # before any solve: half a period
    for seconds in (0.2, 0.21, 0.19, 0.3, 0.2):
        wall.record(seconds)
    assert wall.next() == pytest.approx(0.4)  # 0.9-quantile 0.264 + 0.1 = 0.364, rounded up to the 0.05 s step
    for seconds in (3.0,) * 5:
        wall.record(seconds)
    assert wall.next() == pytest.approx(1.0)  # bounded by the period; the oldest left the window


def test_the_gate_takes_a_plan_ready_by_its_start_and_discards_a_later_one_saying_by_how_much():
    assert judge_arrival(2.7, 2.7, 0.05) == (True, 0.0)
    taken, late = judge_arrival(2.7, 2.74, 0.05)
    assert taken and late == pytest.approx(0.04)
    taken, late = judge_arrival(2.7, 3.0, 0.05)
    assert not taken and late == pytest.approx(0.3)


def test_keep_certified_flies_an_uncertified_plan_only_when_no_certified_one_covers_the_tick():
    from types import SimpleNamespace as NS

    def result(certified, t_end):
        return NS(certification=NS(certified=certified), plan=NS(t_end_s=t_end))

    gate = CertifiedInForce("keep-certified")
    assert gate.admits(result(False, 10.0), 1.0)  # nothing certified in force yet
    gate.flown(result(True, 10.0))
    assert not gate.admits(result(False, 10.0), 3.0) and gate.admits(result(True, 10.0), 3.0)
    assert gate.admits(result(False, 10.0), 10.5)  # past the certified plan's end
    gate.new_leg()
    assert gate.admits(result(False, 20.0), 11.0)
    assert CertifiedInForce("fly-flagged").admits(result(False, 10.0), 1.0)
    with pytest.raises(ValueError, match="uncertified_policy"):
        CertifiedInForce("whatever")


def test_a_budget_limited_solve_returns_its_best_feasible_iterate():
    """Scenario 6's cold solve needs 39 iterations; stopped at 30 it returns the best iterate that meets every
    constraint, status ``budget``, and a solve without a budget is what it was."""
    scenario = generate(6)
    config = SaaConfig(gains=methods.get("ra-saa-fb").gains)
    full = Planner(scenario, config, 0.2, np.random.default_rng(1)).plan(scenario.initial_state(), 0.0)
    limited = Planner(scenario, config, 0.2, np.random.default_rng(1)).plan(
        scenario.initial_state(), 0.0, budget=SolveBudget(max_iterations=30))
    assert full.status == "feasible" and full.iterations > 30
    assert limited.status == "budget" and limited.feasible and limited.iterations <= 31
    assert limited.cvar_m <= config.feasibility_tol and limited.plan is not None
    assert limited.terminal_mean_distance_m <= config.terminal.delta_m + config.feasibility_tol
    assert limited.objective >= full.objective * (1 - 1e-3)  # the optimum is not beaten, only approached
    with pytest.raises(ValueError, match="max_iterations"):
        SolveBudget(max_iterations=0)


@pytest.mark.slow
def test_a_delay_of_two_periods_in_the_campaign_flies_the_offline_plan_on_the_same_plants():
    """Every replan late: each plant flies the offline plan, exactly as RA-SAA+FB offline does on its plants."""
    offline = run_cell("ra-saa-fb", 0.2, 17, 3)
    delayed = run_cell("ra-saa-fb-online", 0.2, 17, 3, compute_delay_s=2.0)
    replans = delayed["replans"]
    assert replans["accepted"] == 0 and replans["late"] == replans["feasible"] > 0.8 * replans["total"]
    assert delayed["final_error_m"] == offline["final_error_m"] and delayed["collision"] == offline["collision"]
    with pytest.raises(ValueError, match="does not replan online"):
        run_cell("ra-saa-fb", 0.2, 17, 1, compute_delay_s=0.7)


@pytest.mark.slow
def test_a_real_time_run_that_flies_no_plan_exits_non_zero_saying_so(tmp_path):
    """A mission whose first plan can never be feasible (4 m in 2 s): the clock never starts, and the run
    ends with one line and exit 1 instead of flying without a plan and exiting 0."""
    mission = tmp_path / "hopeless.yaml"
    mission.write_text("name: too far, too fast\nmethod: ra-saa-fb\neps: 0.2\nscenario:\n"
                       "  start_y: [2.0, 1.5, 2.0]\n  target_y: [-2.0, 4.5, -2.0]\n  t_f_s: 2.0\n"
                       "  obstacles: [[0.0, 8.0, 0.5]]\n")
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--mission", str(mission),
                          "--realtime", "--bag", str(tmp_path / "bag"), "--peer-timeout", "1", "--dwell", "0"],
                         capture_output=True, text=True, timeout=budget_s(600))
    assert out.returncode == 1, out.stderr[-2000:]
    assert "no first plan" in out.stderr and "the clock was not started" in out.stderr


def test_a_flight_without_a_plan_or_a_collision_on_hold_fails_in_any_mode_and_one_mostly_without_on_the_wall_clock():
    """A loaded real-time run flew no plan, collided on ``hold:no-plan`` and exited 0 saying "replans 3/4
    feasible"; a wall timeout over a frozen clock exited 0 too."""
    from types import SimpleNamespace

    from uuv_planner.evaluation.score import collision_modes
    from uuv_sim.model import rest_state

    sys.path.insert(0, str(ROOT / "scripts"))
    from mission import flight_failure

    assert "flew no plan" in flight_failure({"on_plan_fraction": 0.0}, realtime=True, planning=True)
    assert "flew no plan" in flight_failure({"on_plan_fraction": 0.0}, realtime=False, planning=True)
    assert "only 40 %" in flight_failure({"on_plan_fraction": 0.4}, realtime=True, planning=True)
    assert flight_failure({"on_plan_fraction": 0.6}, realtime=True, planning=True) == ""
    assert flight_failure({"on_plan_fraction": 0.4}, realtime=False, planning=True) == ""
    assert flight_failure({"on_plan_fraction": float("nan")}, realtime=True, planning=False) == ""
    assert flight_failure({"start_failure": "no first plan"}, realtime=True, planning=True) == "no first plan"
    # ten states, the last four inside an obstacle at (0, 5): the commands before them held without a plan
    truth = np.array([rest_state((0.0, d, 0.0)) for d in np.linspace(3.0, 5.0, 10)])
    run = SimpleNamespace(truth=truth, truth_t=np.arange(10) * 0.1, command_t=np.arange(10) * 0.1,
                          command_modes=["track"] * 5 + ["hold:no-plan"] * 5)
    modes = collision_modes(run, np.array([[0.0, 5.0, 0.7]]))
    assert modes == {"hold:no-plan": 4}
    assert collision_modes(run, np.array([[4.0, 5.0, 0.7]])) == {}  # no collision
    collided = {"on_plan_fraction": 0.5, "collision_modes": modes}
    assert "collided while holding without a plan (4 states" in flight_failure(collided, False, True)
    assert flight_failure({"on_plan_fraction": 0.5, "collision_modes": {"track": 4}}, False, True) == ""
    stalled = {"wall_timed_out": 90.0, "metrics": {"duration_s": 3.3}, "sim_t_end_s": 3.3,
               "clock_stalled_wall_s": 86.7}
    assert "the simulated clock had stalled at 3.30 s for 86.7 s of wall time" in flight_failure(stalled, False, True)
