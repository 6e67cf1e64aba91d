"""The feedback law and plan tracker: tracking, fallbacks, refusal of bad input, never NaN."""
import math
import numpy as np
import pytest
from uuv_msgs_py import convert
from uuv_msgs_py.types import Plan

from uuv_feedback.law import FeedbackGains, FeedbackLaw
from uuv_feedback.tracker import HOLD_BAD_STATE, HOLD_NO_PLAN, HOLD_STALE_PLAN, TRACK, PlanTracker, TrackerConfig
from uuv_sim.model import SCALAR_OPS, ModelParams, rest_state

P = ModelParams()


def straight_plan(t0=0.0, steps=40, dt=0.05):
    x0 = rest_state((0.0, 3.0, 0.0))
    nominal = np.tile(x0, (steps + 1, 1))
    nominal[:, 1] = nominal[:, 2] = np.linspace(3.0, 3.5, steps + 1)
    return Plan(t0, dt, np.tile(P.gravity_trim(), (steps, 1)), nominal)


def test_law_is_feedforward_on_the_nominal_and_pd_off_it():
    law = FeedbackLaw()
    x = rest_state((0.0, 3.0, 0.0))
    u_ff = P.gravity_trim() + [10.0, -20.0, 30.0, 5.0]
    assert np.allclose(law(u_ff, x, x), u_ff)
    off = x.copy()
    off[1] += 0.1  # 10 cm too far out
    off[5] = -0.2  # moving in
    u = law(u_ff, x, off)
    assert u[1] == pytest.approx(u_ff[1] + 800 * -0.1 + 80 * 0.2)
    big = x.copy()
    big[0] += 2.0
    assert law(u_ff, x, big)[0] == pytest.approx(-400.0)  # saturated, within bounds
    assert np.all(np.abs(law(u_ff, x, big)) <= P.u_max)


def test_tracker_tracks_then_holds_when_the_plan_goes_stale():
    tr = PlanTracker(TrackerConfig(plan_timeout_s=0.5))
    x = rest_state((0.0, 3.0, 0.0))
    u, mode = tr.command(x, 0.0)
    assert mode == HOLD_NO_PLAN and np.allclose(u, P.gravity_trim())  # at the hold reference: just the trim
    assert tr.offer(straight_plan(), 0.0) == ""
    u, mode = tr.command(x, 1.0)
    assert mode == TRACK
    u, mode = tr.command(x, 2.0 + 0.49)
    assert mode == TRACK  # past the end, within the timeout: last point held
    u, mode = tr.command(x, 2.0 + 0.51)
    assert mode == HOLD_STALE_PLAN
    # the hold pulls toward the plan's last point (r = 3.5), not the start
    assert u[1] > P.gravity_trim()[1] and u[2] > P.gravity_trim()[2]


def test_tracker_activates_plans_after_their_latency():
    tr = PlanTracker(TrackerConfig(activation_latency_s=0.3))
    tr.offer(straight_plan(t0=1.0), 0.9)
    x = rest_state((0.0, 3.0, 0.0))
    assert tr.command(x, 1.2)[1] == HOLD_NO_PLAN
    assert tr.command(x, 1.3)[1] == TRACK


def test_tracker_refuses_a_plan_that_already_ended():
    tr = PlanTracker()
    assert "past" in tr.offer(straight_plan(t0=0.0, steps=10), now_s=5.0)
    assert tr.command(rest_state((0.0, 3.0, 0.0)), 5.0)[1] == HOLD_NO_PLAN


def test_tracker_never_emits_nan(rng):
    tr = PlanTracker()
    tr.offer(straight_plan(), 0.0)
    for _ in range(500):
        x = rng.normal(size=12) * rng.choice([1.0, 1e3, 1e12])
        x[rng.integers(0, 12)] = rng.choice([np.nan, np.inf, -np.inf, 1.0])
        u, mode = tr.command(x, float(rng.uniform(-1, 5)))
        assert np.all(np.isfinite(u)) and np.all(u <= P.u_max) and np.all(u >= P.u_min)
    assert tr.command(None, 1.0) == (pytest.approx(P.gravity_trim()), HOLD_BAD_STATE)


def _plan_msg():
    return convert.plan_to_msg(straight_plan())


def test_plan_messages_round_trip_and_bad_ones_are_refused():
    plan = convert.msg_to_plan(_plan_msg())
    ref = straight_plan()
    assert plan.t0_s == ref.t0_s and plan.dt_s == pytest.approx(ref.dt_s)
    assert np.allclose(plan.u, ref.u) and np.allclose(plan.nominal[:, :8], ref.nominal[:, :8])

    msg = _plan_msg()
    msg.points[5].time_from_start = msg.points[4].time_from_start
    with pytest.raises(convert.MessageError, match="increase strictly"):
        convert.msg_to_plan(msg)
    msg = _plan_msg()
    msg.joint_names = ["theta", "r", "l", "Y"]
    with pytest.raises(convert.MessageError, match="joint names"):
        convert.msg_to_plan(msg)
    msg = _plan_msg()
    msg.points[3].effort = [0.0, float("nan"), 0.0, 0.0]
    with pytest.raises(convert.MessageError, match="NaN"):
        convert.msg_to_plan(msg)
    msg = _plan_msg()
    msg.points[3].positions = [0.0, 1.0, 1.0]
    with pytest.raises(convert.MessageError, match="expected 4"):
        convert.msg_to_plan(msg)
    msg = _plan_msg()
    msg.points = msg.points[:1]
    with pytest.raises(convert.MessageError, match="at least 2"):
        convert.msg_to_plan(msg)


def test_state_messages_are_validated():
    x = rest_state((0.0, 3.0, 0.0))
    t, back = convert.msg_to_state(convert.state_to_msg(x, 1.25))
    assert t == 1.25 and np.array_equal(back, x)
    msg = convert.state_to_msg(x, 1.0)
    msg.velocity = [0.0, float("nan"), 0.0, 0.0]
    with pytest.raises(convert.MessageError, match="NaN"):
        convert.msg_to_state(msg)
    msg = convert.state_to_msg(x, 1.0)
    msg.position = [0.0, -1.0, 3.0, 0.0]
    with pytest.raises(convert.MessageError, match="r must be > 0"):
        convert.msg_to_state(msg)
    from rclpy.serialization import serialize_message

    assert convert.raw_header_stamp_s(serialize_message(convert.state_to_msg(x, 12.345))) == pytest.approx(12.345)


def ramp_plan(t0=2.0, steps=10, dt=0.1):
    u = np.zeros((steps, 4))
    u[:, 2] = np.arange(steps)  # u_k = k on the winch
    nominal = np.tile(rest_state((0.0, 3.0, 0.0)), (steps + 1, 1))
    nominal[:, 3] = np.arange(steps + 1) * 10.0  # X_k = 10 k
    return Plan(t0, dt, u, nominal)


def test_plan_sampling_holds_the_feedforward_and_interpolates_the_nominal():
    plan = ramp_plan()
    for t, k, X in ((2.0, 0, 0.0), (2.05, 0, 5.0), (2.1, 1, 10.0), (2.149, 1, 14.9), (2.95, 9, 95.0)):
        u_ff, x_nom = plan.sample(t)
        assert u_ff[2] == k, (t, u_ff)  # zero-order hold: the step's own input, not the next one's
        assert x_nom[3] == pytest.approx(X, abs=1e-9)
    # outside the plan both are held at its ends
    assert plan.sample(1.0)[0][2] == 0 and plan.sample(1.0)[1][3] == 0.0
    assert plan.sample(3.5)[0][2] == 9 and plan.sample(3.5)[1][3] == 100.0
    assert plan.t_end_s == pytest.approx(3.0) and np.allclose(plan.times_s, 2.0 + 0.1 * np.arange(11))
    # the warm-start shift takes the input in force at each new step's midpoint
    assert plan.shifted_inputs(2.3, 4)[:, 2].tolist() == [3, 4, 5, 6]
    assert plan.shifted_inputs(2.85, 3)[:, 2].tolist() == [8, 9, 9]


def test_tracking_commands_are_the_law_on_the_plan_at_the_state_time():
    """The command of each state is computed from that state and that instant, nothing else."""
    plan = ramp_plan(t0=0.0)
    tr = PlanTracker(TrackerConfig(activation_latency_s=0.0))
    tr.offer(plan, 0.0)
    law = FeedbackLaw()
    rng = np.random.default_rng(3)
    for t in (0.05, 0.31, 0.77):
        x = rest_state((0.1, 3.2, 0.0)) + rng.normal(0.0, 0.01, 12)
        u, mode = tr.command(x, t)
        u_ff, x_nom = plan.sample(t)
        assert mode == TRACK and np.array_equal(u, law(u_ff, x_nom, x))


def test_tick_answer_times_must_be_finite_and_not_negative():
    from uuv_msgs_py.types import TickAnswer

    with pytest.raises(ValueError, match="TickAnswer.next_tick_s"):
        TickAnswer(1.0, -2.0)
    assert convert.tick_answer_values(TickAnswer(9.0, None, None)) == {"tick_s": 9.0, "next_tick_s": -1.0,
                                                                      "plan_t0_s": -1.0}


def test_the_obstacle_estimate_travels_in_its_typed_fields_exactly_and_is_drawn_apart():
    import math

    from uuv_msgs_py.types import ObstacleEstimate

    est = ObstacleEstimate(np.array([[0.3, 3.0, 1.0], [-1.2, 4.5, 0.6]]), 0.3, 0.1, 1.75)
    msg = convert.obstacle_estimate_msg(est, 1.25)
    assert [(o.x_m, o.depth_m, o.radius_m) for o in msg.obstacles] == [(0.3, 3.0, 1.0), (-1.2, 4.5, 0.6)]
    view = convert.obstacle_estimate_markers(est, 1.25)
    assert sorted({m.ns for m in view.markers}) == ["estimate", "estimate_bound", "estimate_uncertainty"]
    t, back = convert.msg_to_obstacle_estimate(msg)
    assert t == 1.25 and np.array_equal(back.obstacles, est.obstacles)
    assert (back.position_halfwidth_m, back.size_rel) == (0.3, 0.1) and back.next_update_s == pytest.approx(1.75)
    forever = convert.msg_to_obstacle_estimate(convert.obstacle_estimate_msg(
        ObstacleEstimate(est.obstacles, 0.0, 0.0, math.inf), 2.0))[1]
    assert forever.next_update_s == math.inf and forever.size_rel == 0.0


@pytest.mark.parametrize("spoil", [
    lambda m: setattr(m, "size_rel", 2.0), lambda m: setattr(m, "size_rel", -0.1),
    lambda m: setattr(m, "position_halfwidth_m", -1.0), lambda m: setattr(m, "position_halfwidth_m", float("inf")),
    lambda m: setattr(m.obstacles[0], "x_m", float("nan")), lambda m: setattr(m.obstacles[0], "radius_m", 0.0),
    lambda m: setattr(m.obstacles[0], "depth_m", float("inf")), lambda m: m.obstacles.clear(),
    lambda m: setattr(m, "next_update_s", 0.5), lambda m: setattr(m, "next_update_s", float("nan"))],
    ids=["size above 1", "size below 0", "negative halfwidth", "infinite halfwidth", "NaN centre", "zero radius",
         "infinite depth", "no obstacles", "next update before its stamp", "NaN next update"])
def test_an_obstacle_estimate_of_the_wrong_shape_is_a_message_error(spoil):
    from uuv_msgs_py.types import ObstacleEstimate

    msg = convert.obstacle_estimate_msg(ObstacleEstimate(np.array([[0.0, 3.0, 1.0]]), 0.3, 0.1, 2.0), 1.0)
    spoil(msg)
    with pytest.raises(convert.MessageError, match="obstacle estimate"):
        convert.msg_to_obstacle_estimate(msg)
    with pytest.raises(convert.MessageError, match="expected a uuv_interfaces/ObstacleEstimate"):
        convert.msg_to_obstacle_estimate(convert.obstacle_estimate_markers(
            ObstacleEstimate(np.array([[0.0, 3.0, 1.0]]), 0.3, 0.1, 2.0), 1.0))


def test_the_typed_tick_answer_round_trips_and_anything_else_is_refused():
    import math

    from uuv_msgs_py.types import TickAnswer

    for answer in (TickAnswer(2.0, 3.0, 2.0), TickAnswer(9.0, None, None), TickAnswer(0.0, 1.0, None)):
        back, figures = convert.msg_to_tick(convert.tick_msg(answer, 0.12, 14, -0.01, 0.3, True))
        assert back == answer and figures["solve_time_s"] == 0.12 and figures["feasible"] == 1.0
    msg = convert.tick_msg(TickAnswer(1.0, 2.0, 1.0), iterations=float("nan"))
    assert math.isnan(msg.solve_time_s) and msg.iterations == 0 and msg.header.stamp.sec == 1
    figures = [k for k in msg.get_fields_and_field_types() if k not in ("header", "status", "reason")]
    assert tuple(figures) == convert.TICK_FIELDS  # the figures, in the message's order
    for spoil in (lambda m: setattr(m, "tick_s", float("nan")), lambda m: setattr(m, "tick_s", float("inf")),
                  lambda m: setattr(m, "next_tick_s", -2.0)):
        bad = convert.tick_msg(TickAnswer(1.0, 2.0, 1.0))
        spoil(bad)
        with pytest.raises(convert.MessageError, match="planner tick"):
            convert.msg_to_tick(bad)
    with pytest.raises(convert.MessageError, match="expected a uuv_interfaces/PlannerTick"):
        convert.msg_to_tick(convert.heartbeat_msg(1.0, "planner"))


def test_one_far_stamp_moves_no_clock_but_a_confirmed_jump_does():
    from uuv_msgs_py.types import StampGuard

    guard = StampGuard(max_jump_s=1.0)
    times = [0.0, 0.005, 0.01, 1e6, 0.015, float("nan"), 0.02, -50.0, 0.025]
    assert [guard.accept(t) for t in times] == [True, True, True, False, True, False, True, False, True]
    assert guard.t_s == 0.025
    # a genuine jump (a simulator restarted at 100 s) is taken once a second state agrees with it
    assert [guard.accept(t) for t in (100.0, 100.005, 100.01)] == [False, True, True]
    assert guard.t_s == 100.01


def test_a_consistent_forged_stream_outside_the_missions_time_cannot_capture_the_guard():
    """300 states stamped 1e6 s agreed with each other, so the guard followed them and then refused every
    genuine state; the mission's window (0 to t_f and the longest dwell) refuses all of them."""
    from uuv_msgs_py.types import StampGuard
    from uuv_sim.mission import MAX_DWELL_S, seeded_mission, state_window_s

    mission = seeded_mission(17, "ra-saa-fb", FeedbackGains())
    open_guard, guard = StampGuard(), StampGuard()
    guard.limit_to(*state_window_s(mission))
    assert state_window_s(mission) == (0.0, mission.scenario.t_f_s + MAX_DWELL_S)
    forged = [1e6 + 0.005 * k for k in range(300)]
    genuine = [0.005 * k for k in range(300)]
    stream = [t for pair in zip(genuine, forged) for t in pair]  # interleaved, as from two publishers
    assert sum(open_guard.accept(t) for t in stream[:4] + forged) > 250  # captured without a window
    accepted = [t for t in stream if guard.accept(t)]
    assert accepted == genuine and guard.t_s == genuine[-1]
    guard.forget()  # a listener back on the stream after a while takes its next state
    assert guard.accept(12.0) and not guard.accept(1e6) and guard.window == state_window_s(mission)
    with pytest.raises(ValueError, match="empty stamp window"):
        guard.limit_to(5.0, 1.0)


def test_a_plan_too_large_to_be_one_is_refused_by_its_size_and_the_largest_legal_one_is_not():
    from rclpy.serialization import serialize_message

    x = rest_state((0.0, 3.0, 0.0))
    n = convert.MAX_PLAN_POINTS
    largest = Plan(0.0, 0.05, np.tile(ModelParams().gravity_trim(), (n - 1, 1)), np.tile(x, (n, 1)))
    raw = serialize_message(convert.plan_to_msg(largest))
    assert len(raw) <= convert.MAX_PLAN_BYTES and convert.raw_to_plan(raw).u.shape == (n - 1, 4)
    flood = convert.plan_to_msg(largest)
    flood.points = [flood.points[0]] * 100_000
    raw = serialize_message(flood)
    import rclpy.serialization

    def no_deserializing(*_args):
        raise AssertionError("a plan over the size limit was deserialized (that took 1.3 s)")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(rclpy.serialization, "deserialize_message", no_deserializing)
        with pytest.raises(convert.MessageError, match="bytes, more than 72001 points can take"):
            convert.raw_to_plan(raw)  # refused by its size alone
    with pytest.raises(convert.MessageError, match="does not deserialize"):
        convert.raw_to_plan(b"\x00\x01\x00\x00" + b"\xff" * 64)


def _hold_at_target(plant_seed: int, config):
    """Station keeping from rest at scenario 17's target on a true plant drawn at eps 0.2 (lockstep, 200 Hz)."""
    import dataclasses

    from uuv_sim.mission import seeded_mission
    from uuv_sim.model import output_map
    from uuv_sim.scenario import Scenario
    from uuv_sim.simulation import SimConfig, Simulation

    mission = seeded_mission(17, "ra-saa-fb", FeedbackGains(), 0.2)
    target = mission.scenario.target_y
    mission = dataclasses.replace(mission, scenario=Scenario(target, target, 10.0, mission.scenario.obstacles))
    sim = Simulation(mission, SimConfig(plant_seed=plant_seed))
    tracker = PlanTracker(config, mission.model, mission.gains)
    tracker.arrive(target, 0.0)
    at_rest = rest_state(target, mission.model)  # the leg's plan, flown: it ends at the target, at t_f = 0
    assert tracker.offer(Plan(-0.05, 0.05, mission.model.gravity_trim()[None], np.stack([at_rest, at_rest])), -1.0) == ""
    y, modes = [output_map(sim.true_state())], set()
    for k in range(1000):  # 5 s
        u, mode = tracker.command(sim.measured_state(), k * 0.005)
        modes.add(mode)
        sim.advance(u, 0.005)
        y.append(output_map(sim.true_state()))
    y = np.array(y)
    return (float(np.linalg.norm(y[-1] - np.asarray(target))),
            float(np.linalg.norm(y[:, :2] - y[0, :2], axis=1).max()), float(sim.truth.m_bar[0]), modes)


@pytest.mark.parametrize("plant_seed", [1, 2, 5])  # wet masses 106, 83 and 101 kg against the expected 90 kg
def test_hold_target_takes_up_a_mismatched_plant_with_its_integral_and_stays_put(plant_seed):
    from uuv_feedback.tracker import HOLD_TARGET

    error, drift, wet_mass, modes = _hold_at_target(plant_seed, TrackerConfig())
    assert abs(wet_mass - 90.0) > 7.0 and modes == {HOLD_TARGET}
    assert error < 0.02 and drift < 0.15  # measured 5-14 mm, drift 0.05-0.11 m
    pd_error, _pd_drift, _, _ = _hold_at_target(plant_seed, TrackerConfig(integral_time_s=600.0))
    assert pd_error > 2.5 * error and pd_error > 0.04  # without the integral: 45-102 mm, the weight's offset


def test_hold_target_needs_a_plan_of_the_leg_flown_and_starts_at_t_f():
    from uuv_feedback.tracker import HOLD_TARGET

    params = ModelParams()
    start, target = rest_state((0.0, 3.0, 0.0)), (1.0, 4.0, 1.0)
    idle = PlanTracker(TrackerConfig(), params)
    idle.arrive(target, 1.0)
    assert idle.command(start, 2.0)[1] == HOLD_NO_PLAN  # never set off: no heading for the target on no path
    flown = PlanTracker(TrackerConfig(), params)
    flown.arrive(target, 1.0)
    assert flown.offer(Plan(0.0, 0.5, np.tile(params.gravity_trim(), (2, 1)), np.tile(start, (3, 1))), 0.0) == ""
    assert flown.command(start, 0.5)[1] == TRACK
    u, mode = flown.command(start, 1.0)
    assert mode == HOLD_TARGET and abs(u[2] - params.gravity_trim()[2]) < 1.0  # the goal starts where the UUV is
    u, mode = flown.command(start, 4.0)  # 2 glide time constants later: the goal is most of the way there
    assert mode == HOLD_TARGET and u[2] > params.gravity_trim()[2] + 300.0  # the winch pays out toward the deeper target
    flown.arrive((2.0, 4.0, 2.0), 5.0)  # a new leg: no plan of it flown yet
    assert flown.command(start, 5.0)[1] != HOLD_TARGET


def _track_rest(plant_seed: int, gains: FeedbackGains):
    """5 s of tracking a plan that rests at scenario 17's target, on a true plant drawn at eps 0.2."""
    import dataclasses

    from uuv_sim.mission import seeded_mission
    from uuv_sim.model import output_map
    from uuv_sim.scenario import Scenario
    from uuv_sim.simulation import SimConfig, Simulation

    mission = seeded_mission(17, "ra-saa-fb", gains, 0.2)
    target = mission.scenario.target_y
    mission = dataclasses.replace(mission, scenario=Scenario(target, target, 10.0, mission.scenario.obstacles))
    sim = Simulation(mission, SimConfig(plant_seed=plant_seed))
    tracker = PlanTracker(TrackerConfig(), mission.model, gains)
    at_rest = rest_state(target, mission.model)
    steps = 120
    plan = Plan(0.0, 0.05, np.tile(mission.model.gravity_trim(), (steps, 1)), np.tile(at_rest, (steps + 1, 1)))
    assert tracker.offer(plan, 0.0) == ""
    bound = np.max(np.abs(tracker.integral_n))
    for k in range(1000):  # 5 s at 200 Hz
        u, mode = tracker.command(sim.measured_state(), k * 0.005)
        assert mode == TRACK
        bound = max(bound, float(np.max(np.abs(tracker.integral_n) - np.asarray(tracker.law.integral_bound_n))))
        sim.advance(u, 0.005)
    return float(np.linalg.norm(output_map(sim.true_state())[:2] - np.asarray(target[:2]))), tracker.integral_n, bound


@pytest.mark.parametrize("plant_seed", [1, 2])  # wet masses 106 and 83 kg against the expected 90 kg
def test_the_tracking_laws_integral_takes_up_a_mismatched_plants_offset_within_its_bound(plant_seed):
    pid = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2)
    pd_error, pd_integral, _ = _track_rest(plant_seed, FeedbackGains())
    pid_error, pid_integral, excess = _track_rest(plant_seed, pid)
    assert not np.any(pd_integral)  # the paper's PD integrates nothing
    assert pd_error > 0.04  # the weight's offset on the PD's stiffness
    assert pid_error < 0.3 * pd_error
    assert excess <= 1e-9  # F_I within integral_limit_fraction of each actuator's bound
    weight_error = (106.2 - 90.0, 82.7 - 90.0)[plant_seed == 2] * 9.8  # [N], positive: heavier
    assert np.sign(-pid_integral[2]) == np.sign(weight_error)  # the winch's integral pulls the extra weight


def test_the_integral_is_bounded_and_integrates_a_clipped_error():
    law = FeedbackLaw(FeedbackGains(ki=(100.0, 100.0, 100.0, 0.0), integral_error_clip=0.1,
                                    integral_limit_fraction=0.25))
    x, x_nom = rest_state((0.0, 3.0, 0.0)), rest_state((0.0, 3.0, 0.0))
    x_nom = x_nom.copy()
    x_nom[2] += 5.0  # a 5 m winch error: integrated as 0.1 m
    f = law.integral_step([0.0] * 4, list(x_nom), list(x), 0.01, SCALAR_OPS)
    assert f[2] == pytest.approx(0.01 * 100.0 * 0.1, rel=1e-6) and f[0] == f[1] == f[3] == 0.0
    big = law.integral_step([1e4] * 4, list(x_nom), list(x), 0.01, SCALAR_OPS)
    assert big[2] == pytest.approx(0.25 * 6000.0) and big[3] == 0.0  # bounded; no gain on the vessel: nothing


def test_the_station_keepers_thruster_fills_the_winchs_lag_and_the_load_ends_on_the_winch():
    """Bumpless: at arrival the actuators carry the plan's split of the weight (thruster and winch); the
    first hold command asks the winch for all of it and the thruster for what the winch does not yet
    deliver. While the forces follow their lags the radial command stays the weight, and after 5 s the
    thruster carries nothing."""
    from uuv_feedback.tracker import HOLD_TARGET, StationKeeper

    params, config = ModelParams(), TrackerConfig()
    target = (0.0, 3.0, 0.0)
    weight = params.m_bar * params.g
    split = np.array([0.0, -0.25 * weight, -0.75 * weight, 0.0])
    at_rest = rest_state(target, params)
    at_rest[8:12] = split  # the actuators as the plan left them
    tracker = PlanTracker(config, params, FeedbackGains())
    tracker.arrive(target, 1.0)
    assert tracker.offer(Plan(0.0, 0.5, np.tile(split, (2, 1)), np.tile(at_rest, (3, 1))), 0.0) == ""
    assert tracker.command(at_rest, 0.5)[1] == TRACK
    x = at_rest.copy()
    lags = np.array([params.T_theta, params.T_r, params.T_l, params.T_X])
    for k in range(1001):  # 5 s, the vehicle kept still at the target, the forces following their lags
        u, mode = tracker.command(x, 1.0 + 0.005 * k)
        if k == 0:
            assert mode == HOLD_TARGET and np.allclose(u, [0.0, split[1], -weight, 0.0], atol=1e-6)
        assert u[1] + x[10] == pytest.approx(-weight, abs=1e-6)  # the thruster fills what the winch lacks
        x[8:12] += 0.005 / lags * (u - x[8:12])
    assert abs(u[1]) < 0.01 * weight and u[2] == pytest.approx(-weight, rel=1e-6)
    stiff = TrackerConfig(hold_stiffness_n_per_m=1200.0, integral_time_s=2.0)
    mission_gains = FeedbackGains((700.0, 600.0, 500.0, 400.0), (70.0, 60.0, 50.0, 40.0),
                                  integral_error_clip=0.3, integral_limit_fraction=0.2)
    keeper = StationKeeper(mission_gains, params, stiff)
    off_axis = (0.5, 3.0, 1.0)  # the UUV 0.5 m beside the vessel's target
    keeper.hold(off_axis, integral_n=[5.0, -7.0, 30.0, 0.0])
    still = rest_state(off_axis, params)  # its forces: the trim at theta = 0
    theta = still[0]
    first = keeper.command(still, 0.0)
    trim = params.rest_trim(theta)
    lag = np.array([0.0, trim[2] - still[10], 0.0, 0.0])  # the winch asked for the trim at theta
    assert np.allclose(first, trim + lag + np.array([5.0, -7.0, 30.0, 0.0]), atol=1e-6)  # F_I handed over
    r, k_n, zeta = math.hypot(0.5, 3.0), 1200.0, stiff.hold_damping_ratio
    gains = keeper.law.law.gains
    c = 2.0 * zeta * np.sqrt(k_n * params.m)
    assert np.allclose(gains.kp, (k_n * r, k_n, 500.0, 400.0)) and np.allclose(gains.kd, (c * r, c, 50.0, 40.0))
    assert np.allclose(gains.ki, (k_n * r / 2.0, k_n / 2.0, 500.0 / 2.0, 0.0))
    assert (gains.integral_error_clip, gains.integral_limit_fraction) == (0.3, 0.2)
    assert keeper.law.law.params is params
    fresh = StationKeeper(FeedbackGains(), params, config)
    fresh.hold(off_axis)  # no integral given: it starts from zero
    assert np.allclose(fresh.command(still, 0.0), trim + lag, atol=1e-6)
    with pytest.raises(ValueError, match="below the surface"):
        keeper.hold((0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="below the surface"):
        keeper.hold((0.0, -0.5, 0.0))
    keeper.hold((0.0, 0.5, 0.0))  # half a metre down is a target


def test_the_tracking_integral_survives_a_change_of_gains_and_a_new_leg():
    params = ModelParams()
    pid = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2)
    tracker = PlanTracker(TrackerConfig(), params, pid)
    at_rest = rest_state((0.0, 3.0, 0.0), params)
    low = at_rest.copy()
    low[1] = low[2] = 3.1  # 0.1 m deeper than the plan: the integral pulls up
    assert tracker.offer(Plan(0.0, 0.5, np.tile(params.gravity_trim(), (8, 1)), np.tile(at_rest, (9, 1))), 0.0) == ""
    for k in range(200):
        tracker.command(low, 0.005 * k)
    learnt = tracker.integral_n
    assert learnt[1] < 0.0 and learnt[2] < 0.0 and learnt[3] == 0.0
    soft = FeedbackGains((400.0,) * 4, (40.0,) * 4, (200.0, 200.0, 200.0, 0.0))
    tracker.set_gains(soft)
    assert tracker.law.gains == soft and tracker.keeper.gains == soft and np.allclose(tracker.integral_n, learnt)
    assert tracker.law.params is params
    u, mode = tracker.command(low, 1.0)
    assert mode == TRACK and np.allclose(u, FeedbackLaw(soft, params)(params.gravity_trim(), at_rest, low,
                                                                        tracker.integral_n), atol=1e-9)
    from uuv_feedback.tracker import HOLD_TARGET

    tracker.arrive((0.0, 3.0, 0.0), 1.5)  # this leg ends at 1.5 s: a plan of it is flown, then the hold
    assert tracker.offer(Plan(1.0, 0.5, params.gravity_trim()[None], np.tile(at_rest, (2, 1))), 1.0) == ""
    assert tracker.command(low, 1.2)[1] == TRACK
    at_arrival = tracker.integral_n
    for k in range(200):  # 1 s of holding: the keeper starts from the tracking integral and integrates on
        assert tracker.command(low, 1.5 + 0.005 * k)[1] == HOLD_TARGET
    held = tracker.integral_n
    assert np.allclose(held, tracker.keeper.integral_n) and held[2] < at_arrival[2] - 1.0  # still pulling up
    assert not np.allclose(held, tracker.integrating.integral_n)
    tracker.arrive((1.0, 4.0, 1.0), 10.0)  # a new leg: tracking resumes from the keeper's integral
    assert np.allclose(tracker.integral_n, held) and np.allclose(tracker.integrating.integral_n, held)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_the_tracker_refuses_an_integral_time_that_is_not_positive_and_finite(bad):
    with pytest.raises(ValueError, match="integral_time_s must be positive"):
        TrackerConfig(integral_time_s=bad)
    assert TrackerConfig(integral_time_s=0.5).integral_time_s == 0.5


def test_the_batched_law_adds_each_plants_integral_and_the_integrating_law_keeps_one_per_plant():
    from uuv_feedback.law import IntegratingLaw

    params = ModelParams()
    pid = FeedbackGains(ki=(0.5, 0.0, 300.0, 0.0))  # a small gain still integrates; a zero one in the middle
    law = FeedbackLaw(pid, params)
    assert law.integral_bound_n == (100.0, 0.0, 1500.0, 0.0)
    rng = np.random.default_rng(4)
    x_nom = np.tile(rest_state((0.0, 3.0, 0.0), params), (3, 1))
    x = x_nom + rng.normal(0.0, 0.05, x_nom.shape)
    u_ff = np.tile(params.gravity_trim(), (3, 1))
    f_i = rng.normal(0.0, 20.0, (3, 4))
    batch = law(u_ff, x_nom, x, f_i)
    rows = np.array([law(u_ff[i], x_nom[i], x[i], f_i[i]) for i in range(3)])
    assert np.allclose(batch, rows) and not np.allclose(batch, law(u_ff, x_nom, x))
    step = law.integral_step([1.0, 2.0, 3.0, 4.0], list(x_nom[0]), list(x[0]), 0.01, SCALAR_OPS)
    assert len(step) == 4 and step[1] == 0.0 and step[3] == 0.0 and step[0] != 1.0  # every channel, in order
    shared = IntegratingLaw(law, np.array([0.0, 0.0, 50.0, 0.0]))
    shared.command(u_ff, x_nom, x)  # one starting F_I, spread over the three plants
    assert shared.integral_n.shape == (3, 4) and np.all(shared.integral_n[:, 2] == 50.0)
    shared.advance(x_nom, x, 0.05)
    assert np.allclose(shared.integral_n[:, 2], 50.0 + 0.05 * 300.0 * np.clip(x_nom[:, 2] - x[:, 2], -0.1, 0.1),
                       atol=1e-6)  # each plant integrates its own error


def test_the_station_keepers_goal_glides_from_where_the_uuv_arrived_to_the_target():
    """The goal seen from the vessel is ``start + (target - start) (1 - exp(-t / hold_approach_s))``."""
    from uuv_feedback.tracker import StationKeeper

    params, config = ModelParams(), TrackerConfig()
    keeper = StationKeeper(FeedbackGains(), params, config)
    target = np.array([0.0, 3.0])
    keeper.hold((0.0, 3.0, 0.0))
    arrived = rest_state((0.4, 3.3, 0.2), params)  # 0.4 m aside and 0.3 m deep, the vessel 0.2 m off its target
    keeper.command(arrived, 10.0)  # the hold starts here
    tau = config.hold_approach_s
    for elapsed in (0.0, 0.5 * tau, tau, 4.0 * tau):
        ref = keeper.reference(arrived, 10.0 + elapsed)
        goal = np.array([arrived[3] - ref[1] * np.sin(ref[0]), ref[1] * np.cos(ref[0])])  # seen from X measured
        expected = np.array([0.4, 3.3]) + (target - [0.4, 3.3]) * (1.0 - math.exp(-elapsed / tau))
        assert np.allclose(goal, expected, atol=1e-9), elapsed
        assert ref[3] == 0.0 and np.all(ref[4:8] == 0.0)  # the vessel to its target, everything at rest
    assert np.allclose(keeper.reference(arrived), keeper.reference(arrived, 10.0))  # no time: the glide's start


def test_the_tracker_hands_its_learnt_integral_to_the_station_keeper_at_arrival():
    from uuv_feedback.tracker import HOLD_TARGET, StationKeeper

    params = ModelParams()
    pid = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2)
    tracker = PlanTracker(TrackerConfig(), params, pid)
    target = (0.0, 3.0, 0.0)
    at_rest = rest_state(target, params)
    tracker.arrive(target, 1.0)
    assert tracker.offer(Plan(0.0, 0.5, np.tile(params.gravity_trim(), (2, 1)), np.tile(at_rest, (3, 1))), 0.0) == ""
    low = at_rest.copy()
    low[1] = low[2] = 3.1  # 0.1 m deeper than the plan: the integral learns to pull up
    for k in range(200):
        tracker.command(low, 0.005 * k)
    learnt = np.array(tracker.integral_n)
    assert learnt[1] < -1.0 and learnt[2] < -1.0
    u, mode = tracker.command(low, 1.0)
    assert mode == HOLD_TARGET
    handed, fresh = StationKeeper(pid, params), StationKeeper(pid, params)
    handed.hold(target, integral_n=learnt)
    fresh.hold(target, integral_n=np.zeros(4))
    assert np.allclose(u, handed.command(low, 1.0), atol=1e-9) and not np.allclose(u, fresh.command(low, 1.0))


def test_a_status_whose_numbers_are_not_numbers_is_a_message_error():
    from diagnostic_msgs.msg import KeyValue

    good = convert.diagnostics_msg("uuv_planner", "ok", "plan published", {"solve_time_s": 0.25, "iterations": 12,
                                                                           "status": "feasible"}, 1.0)
    assert convert.msg_to_diagnostics(good)[0][3] == {"solve_time_s": "0.25", "iterations": "12", "status": "feasible"}
    for key, value in (("solve_time_s", "abc"), ("slack_onsets", "abc"), ("slack_onsets", "1.5"),
                       ("command_timeouts", "-1"), ("iterations", "inf")):
        bad = convert.diagnostics_msg("uuv_sim", "ok", "forged", {}, 1.0)
        bad.status[0].values = [KeyValue(key=key, value=value)]
        with pytest.raises(convert.MessageError, match=f"{key} = '{value}' is not a"):
            convert.msg_to_diagnostics(bad)
    odd = convert.diagnostics_msg("uuv_sim", "ok", "x", {"clearance_m": float("inf"), "note": "abc"}, 1.0)
    assert convert.msg_to_diagnostics(odd)[0][3]["note"] == "abc"  # words where words belong; inf is a number
