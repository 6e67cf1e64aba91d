"""The ROS 2 graph: real nodes on real topics — missions, determinism, bags, modes, forged input
(a node lost, silent or killed: ``test_faults.py``)."""
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from graph_support import ROOT, run_mission
from process_support import budget_s, wait_until

pytestmark = pytest.mark.usefixtures("isolated_domain")  # each test in a ROS domain of its own


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    import domain_coordinator

    bag = tmp_path_factory.mktemp("mission") / "bag"
    with domain_coordinator.domain_id() as domain:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        try:
            live = run_mission(bag)
        finally:
            del os.environ["ROS_DOMAIN_ID"]  # a domain no longer held is no one's
    return bag, live


def test_lockstep_mission_reaches_the_target_without_collision(mission):
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    bag, live = mission
    scores = score_run(read_run(bag))
    m = scores["metrics"]
    assert m["final_error_m"] < 0.6, m
    assert not m["collision"] and m["min_clearance_m"] > 0.0
    assert scores["replans"] == 10 and scores["replans_feasible"] == 10  # ticks 0..9 s of a 10 s mission
    assert scores["command_modes"].get("track", 0) > 1800
    assert live.command_timeouts == 0


def test_score_bag_equals_the_in_process_metrics(mission):
    from uuv_msgs_py.bag import read_run
    from uuv_sim.metrics import run_metrics
    from uuv_planner.evaluation.score import score_run

    bag, live = mission
    last = live.mission
    inproc = run_metrics(live.history_t, live.history_x, last.scenario.target_y,
                         np.array(live.world["obstacles_true"]), last.scenario.t_f_s).as_dict()
    # the same states by two paths; a sum over differently laid-out arrays may differ in its last bit
    assert score_run(read_run(bag))["metrics"] == pytest.approx(inproc, rel=1e-12, abs=0.0)
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "score_bag.py"), str(bag), "--json"],
                         check=True, capture_output=True, text=True)
    import json

    assert json.loads(out.stdout.strip().splitlines()[-1])["metrics"] == pytest.approx(inproc, rel=1e-12, abs=0.0)


def test_bag_round_trips_through_rosbags_and_the_mcap_reader(mission):
    from uuv_msgs_py import topics
    from uuv_msgs_py.bag import read_mcap_messages, read_run

    bag, _ = mission
    run = read_run(bag)
    counts = {}
    for topic, _t, _data in read_mcap_messages(bag):
        counts[topic] = counts.get(topic, 0) + 1
    assert counts == run.counts
    assert counts[topics.resolve(topics.STATE)] == counts[topics.resolve(topics.GROUND_TRUTH)] == len(run.truth_t) > 2000
    assert counts[topics.resolve(topics.COMMAND)] >= counts[topics.resolve(topics.STATE)] - 1
    meta = (bag / "metadata.yaml").read_text()
    assert "offered_qos_profiles" in meta and "mcap" in meta
    import datetime

    import yaml

    info = yaml.safe_load(meta)["rosbag2_bagfile_information"]
    assert info["ros_distro"] == "jazzy"
    started = datetime.datetime.fromisoformat(info["custom_data"]["uuv/recorder_started_utc"])
    assert started.tzinfo is not None and started.year >= 2024  # wall time, where the stamps are sim time
    assert info["starting_time"]["nanoseconds_since_epoch"] < 10**11  # sim time: the first message, near 0 s
    # the states in the bag are the ones the simulator integrated
    assert np.all(np.diff(run.truth_t) > 0) and np.all(np.isfinite(run.truth))


# sha256 of the reference mission's /uuv/state messages, CDR bytes in order: what the simulator
# measured is unchanged by any change to the graph's other messages (a change to the plant, the
# noise or the plan on purpose updates it, and says so in the CHANGELOG)
REFERENCE_STATE_SHA256 = "252534e8a952045d0290b7b5f5791128d5a76df86d29e617f985f83daff7ea92"


def test_the_reference_missions_state_bytes_are_the_committed_ones(mission):
    import hashlib

    from rosbags.highlevel import AnyReader

    bag, _ = mission
    digest = hashlib.sha256()
    with AnyReader([bag]) as reader:
        for _c, _t, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/uuv/state"]):
            digest.update(raw)
    assert digest.hexdigest() == REFERENCE_STATE_SHA256


@pytest.mark.slow
def test_lockstep_beside_two_busy_processes_measures_the_same_states(tmp_path):
    """Lockstep owns simulated time: a machine shared with two busy processes changes its pace, not
    one byte of what the simulator measured."""
    import hashlib

    from process_support import alive, busy_processes
    from rosbags.highlevel import AnyReader

    with busy_processes(2) as load:
        assert all(alive(pid) for pid in load.pids)
        run_mission(tmp_path / "bag")
    assert not any(alive(pid) for pid in load.pids)  # ended by pid
    digest = hashlib.sha256()
    with AnyReader([tmp_path / "bag"]) as reader:
        for _c, _t, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/uuv/state"]):
            digest.update(raw)
    assert digest.hexdigest() == REFERENCE_STATE_SHA256


def test_every_schema_in_the_bag_is_complete_so_a_reader_needs_no_package(mission):
    """Foxglove and rosbags decode a bag from its own schemas: each names every type it nests."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from uuv_msgs_py.bag import read_run

    bag, _ = mission
    stores = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        schemas = reader.get_summary().schemas.values()
        names = {schema.name for schema in schemas}
        assert {"uuv_interfaces/msg/PlannerTick", "tf2_msgs/msg/TFMessage", "nav_msgs/msg/Odometry"} <= names
        for schema in schemas:
            assert schema.encoding == "ros2msg"
            store = get_typestore(Stores.EMPTY)  # knows nothing: the schema alone must define every type
            parts = schema.data.decode().split("=" * 80 + "\n")
            types = get_types_from_msg(parts[0], schema.name)
            for part in parts[1:]:
                head, _, body = part.partition("\n")
                assert head.startswith("MSG: "), head
                types.update(get_types_from_msg(body, head[5:].strip()))
            store.register(types)
            stores[schema.id] = store
        decoded = 0
        for schema, channel, message in reader.iter_messages():  # every message, by its own schema alone
            stores[schema.id].deserialize_cdr(message.data, schema.name)
            decoded += 1
    assert decoded == sum(read_run(bag).counts.values())
    with AnyReader([bag]) as anyreader:  # and rosbags from the bag's own definitions
        assert sum(1 for c, _t, raw in anyreader.messages() if anyreader.deserialize(raw, c.msgtype)) == decoded


def test_a_bag_of_the_untyped_form_still_scores_as_it_did(tmp_path):
    """A 0.16.0 bag (seed 5, no dwell): its tick a Float64MultiArray, its estimate a MarkerArray."""
    import json
    import tarfile

    from rosbags.highlevel import AnyReader

    with tarfile.open(ROOT / "tests" / "data" / "bag_0.16.0_seed5.tgz") as archive:
        archive.extractall(tmp_path, filter="data")
    bag = tmp_path / "bag_old5"
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types["/uuv/planner/tick"] == "std_msgs/msg/Float64MultiArray"
    assert types["/uuv/obstacles/estimate"] == "visualization_msgs/msg/MarkerArray"
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "score_bag.py"), str(bag), "--json"],
                         capture_output=True, text=True, timeout=budget_s(120))
    assert out.returncode == 0, out.stderr
    metrics = json.loads(out.stdout.strip().splitlines()[-1])["metrics"]
    # what 0.16.0's score_bag.py said of it
    assert metrics["final_error_m"] == 0.3436142934536909 and metrics["energy_ns"] == 4327.932583242755
    assert not metrics["collision"] and metrics["duration_s"] == 4.0


def test_a_bag_whose_data_ends_before_t_f_is_scored_with_that_said_and_a_status_of_its_own(tmp_path):
    """A bag cut at 2 s of a 4 s leg (as after a killed recorder) was once scored "at t_f", exit 0."""
    import json
    import tarfile

    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    with tarfile.open(ROOT / "tests" / "data" / "bag_0.16.0_seed5.tgz") as archive:
        archive.extractall(tmp_path, filter="data")
    cut = tmp_path / "cut"
    with Reader(tmp_path / "bag_old5") as reader, Writer(cut, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        out = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
               for c in reader.connections}
        for connection, log_ns, raw in reader.messages():
            if log_ns < 2_000_000_000:
                writer.write(out[connection.id], log_ns, raw)
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "score_bag.py"), str(cut), "--json"],
                         capture_output=True, text=True, timeout=budget_s(120))
    assert run.returncode == 3, run.stderr
    assert "the bag's data ends at 2.00 s, before the last leg's t_f = 4.00 s" in run.stderr.strip().splitlines()[-1]
    scores = json.loads(run.stdout.strip().splitlines()[-1])
    assert scores["ends_before_t_f"] and scores["t_f_s"] == 4.0


def test_the_recorders_flush_uses_rosbags_internals_that_the_pinned_version_has(tmp_path):
    """rosbags has no public flush; the recorder's (uuv_msgs_py.bag.Recorder.flush) relies on these."""
    from importlib.metadata import version

    from rosbags.rosbag2 import StoragePlugin, Writer
    from uuv_msgs_py.bag import read_mcap_messages, typestore

    pinned = [line.split("==")[1].split()[0] for line in (ROOT / "requirements.txt").read_text().splitlines()
              if line.startswith("rosbags==")]
    assert pinned == [version("rosbags")]
    store = typestore()
    writer = Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connection = writer.add_connection("/x", "std_msgs/msg/String", typestore=store)
    String = store.types["std_msgs/msg/String"]
    writer.write(connection, 7, store.serialize_cdr(String(data="kept"), "std_msgs/msg/String"))
    storage = writer.storage
    assert storage.chunk.bio.tell() > 0
    storage.close_chunk()
    storage.bio.flush()
    # on disk before close, as after a killed recorder: the mcap reader recovers it
    assert [(topic, log) for topic, log, _data in read_mcap_messages(tmp_path / "bag")] == [("/x", 7)]
    writer.close()


def test_the_same_seed_twice_records_identical_state_messages(mission, tmp_path):
    from uuv_msgs_py.bag import read_run

    bag, _ = mission
    # on the other executor too: what is recorded must not depend on how callbacks are dispatched
    run_mission(tmp_path / "again", executor="single")
    first, second = read_run(bag), read_run(tmp_path / "again")
    assert len(first.raw_states) == len(second.raw_states)
    assert first.raw_states == second.raw_states  # byte for byte
    assert np.array_equal(first.commands, second.commands)


def test_the_bag_holds_every_state_the_simulator_made_and_every_plan_the_planner_published(mission):
    from uuv_msgs_py import topics
    from uuv_msgs_py.bag import read_run

    bag, live = mission
    run = read_run(bag)
    assert run.counts[topics.resolve(topics.STATE)] == run.counts[topics.resolve(topics.GROUND_TRUTH)] == len(live.history_t)
    assert np.allclose(run.truth_t, live.history_t, rtol=0, atol=1e-9)  # stamps: integer nanoseconds
    assert np.array_equal(run.truth, live.history_x)  # the recorded truth is the integrated one, bit for bit
    published = sorted(float(v["plan_t0_s"]) for _t, _m, v in run.planner if float(v["plan_t0_s"]) >= 0)
    feasible = [r for r in live.planner_results if r["status"] == "feasible"]
    assert len(published) == len(feasible) == len(run.plans) == 10
    assert [p.t0_s for p in run.plans] == pytest.approx(published, abs=1e-9)


def test_the_measured_state_carries_the_configured_sensing_noise(mission):
    from uuv_msgs_py.bag import read_run

    bag, _ = mission
    run = read_run(bag)
    assert np.array_equal(run.state_t, run.truth_t)
    residual = run.states - run.truth
    expected = 0.2 * np.sqrt(1.0 / 200.0)  # 0.2 per sqrt(s) at the 200 Hz state rate
    assert residual[:, :8].std(axis=0) == pytest.approx(np.full(8, expected), rel=0.06)
    assert np.all(residual[:, 8:] == 0.0)


def test_every_recorded_command_is_the_tracker_on_the_recorded_state_and_plan(mission):
    """Recompute the feedback offline from the bag alone: same effort, same mode, for every state."""
    from uuv_msgs_py.bag import read_run

    from uuv_feedback.tracker import PlanTracker, TrackerConfig
    from uuv_sim.mission import mission_from_dict

    bag, _ = mission
    run = read_run(bag)
    gains = mission_from_dict(run.mission).gains  # as recorded: the registry's, with the integral
    assert gains.has_integral
    tracker = PlanTracker(TrackerConfig(activation_latency_s=0.3), gains=gains)  # MissionOptions.latency
    tracker.arrive(run.mission["scenario"]["target_y"], run.mission["scenario"]["t_f_s"])
    for plan in run.plans:
        assert tracker.offer(plan, -1.0) == ""
    by_stamp = {round(t, 9): (u, mode) for t, u, mode in zip(run.command_t, run.commands, run.command_modes)}
    integral_at = {round(t, 9): v for t, v in zip(run.integral_t, run.integrals)}
    assert len(by_stamp) >= len(run.state_t) - 1 and integral_at.keys() <= by_stamp.keys()
    checked = 0
    for t, x in zip(run.state_t, run.states):
        if round(t, 9) not in by_stamp:
            continue  # the last state of the run may go unanswered
        u, mode = tracker.command(x, float(t))
        assert (mode, u.tolist()) == (by_stamp[round(t, 9)][1], by_stamp[round(t, 9)][0].tolist()), t
        if round(t, 9) in integral_at:  # and the integral it published for the planner's states
            assert tracker.integral_n.tolist() == integral_at[round(t, 9)].tolist(), t
        checked += 1
    assert checked > 2000


def test_every_replan_starts_its_samples_from_the_feedbacks_integral_at_its_state(mission):
    """The SAA's samples (and the certification's fresh plants) start from F_I as the vehicle has it."""
    from uuv_msgs_py.bag import read_run

    bag, _ = mission
    run = read_run(bag)
    integral_at = {round(t, 6): v for t, v in zip(run.integral_t, run.integrals)}
    nonzero = 0
    for _t, _message, values in run.planner:
        assert values["integral_source"] == "feedback", values
        expected = integral_at[round(float(values["tick_s"]), 6)]  # the tick's state: the first at or after it
        assert [float(values[f"integral0_n_{j}"]) for j in range(4)] == expected.tolist()
        nonzero += bool(np.any(expected != 0.0))
    assert len(run.planner) == 10 and nonzero >= 8  # from tick 1 s on the vehicle's integral is not zero


def test_a_goal_waits_for_a_state_of_the_missions_time_and_a_forged_far_stamp_moves_nothing():
    """A goal plus forged states stamped 1e6 s once moved the mission to t = 1e6 s."""
    from graph_support import node_in_own_context
    from rclpy.serialization import serialize_message
    from uuv_msgs_py import convert

    from uuv_bringup.mission_node import MissionNode
    from uuv_sim.model import rest_state

    with node_in_own_context(MissionNode) as node:
        target = node.mission.scenario.target_y
        node._on_goal(convert.goal_msg((target[0] - 0.5, target[1] + 0.3, target[0] - 0.5)))
        x = rest_state((0.0, 3.0, 0.0))
        for _ in range(300):
            node._on_state(serialize_message(convert.state_to_msg(x, 1e6)))
        assert node.mission.leg == 0 and node.implausible_states == 300 and not node.refused
        node._on_state(serialize_message(convert.state_to_msg(x, 2.0)))  # the simulator's own
        assert node.mission.leg == 1 and node.mission.start_s == 2.0


def test_a_flood_of_current_measurements_grows_no_buffer_of_the_planner():
    """20 000 in-range currents with distinct stamps once stalled the loop 7.4 s: the buffer was never pruned."""
    from graph_support import node_in_own_context
    from uuv_msgs_py import convert

    from uuv_planner.planner_node import CURRENT_WINDOW, PlannerNode

    with node_in_own_context(PlannerNode) as node:
        for k in range(20_000):
            node._on_current(convert.current_msg(0.1 + 1e-6 * k, 0.01 * k))
        assert len(node._currents) <= 2 * CURRENT_WINDOW
        assert max(node._currents) == pytest.approx(199.99)  # the newest are kept


def test_floods_of_forged_ticks_plans_and_goals_grow_no_buffer_of_the_feedback_or_the_mission_node():
    """Every buffer a message can grow is bounded: 20 000 forged tick answers with distinct ticks, 500
    distinct forged plans and 5 000 bad goals keep at most a fixed number; the newest plans and the latest
    refusals are the ones kept."""
    from graph_support import node_in_own_context
    from rclpy.serialization import serialize_message
    from uuv_interfaces.msg import PlannerTick
    from uuv_msgs_py import convert
    from uuv_msgs_py.types import Plan

    from uuv_bringup.mission_node import MissionNode
    from uuv_feedback.feedback_node import MAX_PENDING, FeedbackNode
    from uuv_sim.model import ModelParams, rest_state

    from uuv_bringup import missions

    x = rest_state((0.0, 3.0, 0.0))
    with node_in_own_context(FeedbackNode) as fb:
        fb._on_mission(missions.seeded(17))
        for k in range(20_000):
            fb._on_planner_tick(PlannerTick(tick_s=1.0 + 0.001 * k, next_tick_s=2.0 + 0.001 * k, plan_t0_s=-1.0))
        assert len(fb._answers) <= MAX_PENDING
        trim = ModelParams().gravity_trim()
        for k in range(500):
            plan = Plan(100.0 + k, 0.05, np.tile(trim, (4, 1)), np.tile(x, (5, 1)))
            fb._on_plan(serialize_message(convert.plan_to_msg(plan)))
        assert len(fb._plans_seen) <= MAX_PENDING and len(fb._unoffered) <= MAX_PENDING
        assert max(fb._plans_seen) == round(599.0 * 1e6)  # the newest kept
    with node_in_own_context(MissionNode) as node:
        for k in range(5_000):
            node._on_goal(convert.goal_msg((0.0, -1.0 - k, 0.0)))  # above the surface: each refused
        assert len(node.refused) == 100 and "-5000.0" in node.refused[-1]


def test_feedback_node_rejects_bad_plans_and_states_and_never_emits_nan():
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.types import Plan

    from uuv_feedback.feedback_node import FeedbackNode
    from uuv_sim.model import ModelParams, rest_state

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        fb = FeedbackNode(context=ctx, parameter_overrides=[rclpy.Parameter("lockstep", value=False)])
        probe = rclpy.create_node("probe", context=ctx)
        commands, fb_modes = [], []
        topics.subscription(probe, JointState, topics.COMMAND, commands.append)
        from diagnostic_msgs.msg import DiagnosticArray

        def on_diagnostics(msg):
            fb_modes.extend((float(v["t_s"]), v["mode"]) for name, _l, m, v in convert.msg_to_diagnostics(msg)
                            if name == "uuv_feedback" and m == "mode")

        topics.subscription(probe, DiagnosticArray, topics.DIAGNOSTICS, on_diagnostics)
        pub_state = topics.publisher(probe, JointState, topics.STATE)
        from trajectory_msgs.msg import JointTrajectory

        pub_plan = topics.publisher(probe, JointTrajectory, topics.PLAN)
        from std_msgs.msg import String

        from uuv_bringup import missions

        topics.publisher(probe, String, topics.MISSION).publish(convert.json_msg(missions.seeded(17).to_dict()))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(fb)
        ex.add_node(probe)
        wait_until(lambda: (pub_state.get_subscription_count() >= 1 and probe.count_subscribers(topics.PLAN) >= 1
                            and probe.count_publishers(topics.DIAGNOSTICS) >= 1), "the feedback's endpoints", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.05))
        x = rest_state((0.0, 3.0, 0.0))
        plan = Plan(0.0, 0.05, np.tile(ModelParams().gravity_trim(), (40, 1)), np.tile(x, (41, 1)))
        bad = convert.plan_to_msg(plan)
        bad.points[7].time_from_start = bad.points[3].time_from_start
        pub_plan.publish(bad)
        nan_state = convert.state_to_msg(x, 0.1)
        nan_state.position = [float("nan")] * 4
        for k, msg in enumerate([convert.state_to_msg(x, 0.05), nan_state, convert.state_to_msg(x, 0.15)]):
            pub_state.publish(msg)
        wait_until(lambda: len(commands) >= 3 and len(fb_modes) >= 3, "three commands", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.05))
        assert fb.rejected_plans == 1
        assert [c.header.frame_id for c in commands[:3]] == ["world"] * 3  # a frame, not a mode
        assert [m for _t, m in fb_modes] == ["hold:no-plan", "hold:bad-state", "hold:no-plan"]  # changes, as announced
        assert all(np.all(np.isfinite(c.effort)) for c in commands)
        pub_plan.publish(convert.plan_to_msg(plan))  # a good plan is taken
        wait_until(lambda: fb.tracker.active is not None or fb.tracker.pending, "the good plan taken", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.05))
        pub_state.publish(convert.state_to_msg(x, 0.5))
        wait_until(lambda: len(commands) >= 4 and len(fb_modes) >= 4, "the fourth command", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.05))
        assert [m for _t, m in fb_modes][-1] == "track" and fb_modes[-1][0] == pytest.approx(0.5)
        # the effort is this state's command, not the previous one's: the law on the plan at t = 0.5 s
        from uuv_feedback.tracker import PlanTracker

        offline = PlanTracker()
        offline.offer(plan, 0.0)
        assert np.array_equal(commands[3].effort, offline.command(x, 0.5)[0])
        assert commands[3].header.stamp.nanosec == 500_000_000
        ex.shutdown()
        fb.destroy_node()
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_out_of_range_parameters_are_refused_with_a_message():
    import rclpy
    from rclpy.context import Context
    from rclpy.exceptions import InvalidParameterValueException

    from uuv_bringup.mission_node import MissionNode
    from uuv_sim.sim_node import SimNode

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        with pytest.raises(InvalidParameterValueException):
            MissionNode(context=ctx, parameter_overrides=[rclpy.Parameter("eps", value=1.5)])
        with pytest.raises(InvalidParameterValueException):
            SimNode(context=ctx, parameter_overrides=[rclpy.Parameter("physics_rate_hz", value=5.0)])
        node = SimNode(context=ctx)
        result = node.set_parameters([rclpy.Parameter("physics_rate_hz", value=5.0)])[0]
        assert not result.successful and result.reason
        result = node.set_parameters([rclpy.Parameter("plant_seed", value=3)])[0]
        assert not result.successful and "read-only" in result.reason
        assert node.describe_parameters(["plant_seed"])[0].read_only  # ROS tools see it before trying
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.slow
def test_processes_mode_runs_a_short_mission(tmp_path, isolated_domain):
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "mission.py"), "--seed", "5", "--processes", "--bag",
         str(tmp_path / "bag"), "--domain-id", str(isolated_domain), "--json", "--plot", str(tmp_path / "p.png")],
        capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 0, out.stderr[-3000:]
    import json

    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["replans_feasible"] == summary["replans"] >= 3 and summary["messages"]["/uuv/state"] > 700
    assert not summary["metrics"]["collision"] and summary["metrics"]["final_error_m"] < 0.7  # in process: 0.54 m
    assert (tmp_path / "p.png").exists()
    from uuv_msgs_py.bag import read_run

    run = read_run(tmp_path / "bag")
    _assert_lossless(run, expected_ticks=int(run.mission["scenario"]["t_f_s"]))  # ticks 0, 1, .. t_f - 1 s


@pytest.mark.slow
def test_realtime_mode_keeps_to_the_wall_clock(tmp_path):
    live = run_mission(tmp_path / "bag", seed=5, realtime=True)
    simulated = live.t_end_s
    assert simulated >= 4.9
    # paced by the wall clock, never ahead of it (how closely it keeps up is bench.py's realtime figure)
    assert live.sim_wall_s >= 0.95 * simulated, (live.sim_wall_s, simulated)
    assert live.command_timeouts == 0
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    # the pacing the simulator reports, read from the bag (what a processes-mode run is judged by)
    assert 0.0 < score_run(read_run(tmp_path / "bag"))["sim_rtf"] <= 1.05


def test_player_replays_a_bag_with_clock(mission, monkeypatch):
    import types

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from uuv_msgs_py import topics
    from uuv_msgs_py.bag import Player

    bag, _ = mission
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        source = rclpy.create_node("player", context=ctx)
        sink = rclpy.create_node("sink", context=ctx)
        player = Player(source, bag, rate=5.0)
        states, clocks = [], []
        topics.subscription(sink, JointState, topics.GROUND_TRUTH, states.append)
        topics.subscription(sink, Clock, topics.CLOCK, clocks.append)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(source)
        ex.add_node(sink)
        spin = threading.Thread(target=ex.spin, daemon=True)
        spin.start()
        wait_until(lambda: source.count_subscribers(topics.GROUND_TRUTH) >= 1 and source.count_subscribers(topics.CLOCK) >= 1,
                   "the sink matching", 10.0)
        # the player's clock is a fake that only its sleeps move: the pacing is read off it, not the wall
        fake = {"now": 0.0, "slept": 0.0}

        def sleep(seconds):
            fake["now"] += seconds
            fake["slept"] += seconds

        from uuv_msgs_py import bag as bag_module

        monkeypatch.setattr(bag_module, "time", types.SimpleNamespace(monotonic=lambda: fake["now"], sleep=sleep))
        sent = player.play()
        monkeypatch.undo()
        expected = sum(1 for m in player.messages if m[1] == topics.GROUND_TRUTH)
        wait_until(lambda: len(states) >= expected, "every state played", 10.0)
        ex.shutdown()
        assert sent > 0 and len(states) == expected  # reliable, deep queue: all of them
        stamps = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
        assert len(stamps) > 100 and np.all(np.diff(stamps) >= 0) and stamps[-1] > 10.0
        recorded_s = (player.messages[-1][0] - player.messages[0][0]) * 1e-9
        assert recorded_s > 14.0 and fake["slept"] == pytest.approx(recorded_s / 5.0)  # paced at 5x, not dumped
        source.destroy_node()
        sink.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["astar-pid-cbf", "mppi"])
def test_every_method_runs_in_the_graph(tmp_path, method):
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    live = run_mission(tmp_path / "bag", seed=5, method=method)
    scores = score_run(read_run(tmp_path / "bag"))
    assert live.t_end_s >= 4.9 and live.command_timeouts == 0
    assert scores["command_modes"] == {method: len(read_run(tmp_path / "bag").command_t)}
    # seed 5 starts 2.10 m from its target and gives 4 s; measured at t_f: A* 1.50 m, MPPI 0.99 m
    m = scores["metrics"]
    assert not m["collision"] and m["final_error_m"] < 0.75 * 2.104, m


def test_the_estimate_a_tick_plans_on_is_chosen_by_stamps_not_arrival_order():
    from uuv_msgs_py.types import ObstacleEstimate
    from uuv_planner.planner_node import estimate_in_force

    def est(stamp, nxt):
        return stamp, ObstacleEstimate(np.array([[stamp, 1.0, 0.5]]), 0.1, 0.1, next_update_s=nxt)

    e0, e1, e2 = est(0.0, 0.25), est(0.25, 0.75), est(0.75, 1.25)
    # the state at t = 0 may arrive before the estimate published with it: wait for it
    assert estimate_in_force([], 0.0) == (False, None)
    assert estimate_in_force([e0], 0.0)[1] is e0[1]
    # tick 1.0 plans on the estimate of 0.75, whether or not the one of 1.25 came in first
    assert estimate_in_force([e0, e1, e2], 1.0)[1] is e2[1]
    assert estimate_in_force([e1, e2, est(1.25, 1.75)], 1.0)[1] is e2[1]
    # held only up to 0.25, which says the next comes at 0.75: not final for t = 1.0 yet
    assert estimate_in_force([e0, e1], 1.0) == (False, None)
    # a dead publisher: after the wait, the newest held one, or the prior
    assert estimate_in_force([e0, e1], 1.0, give_up=True)[1] is e1[1]
    assert estimate_in_force([], 1.0, give_up=True) == (True, None)
    # the contract travels in the message
    from uuv_msgs_py.convert import msg_to_obstacle_estimate, obstacle_estimate_msg

    stamp, back = msg_to_obstacle_estimate(obstacle_estimate_msg(e1[1], 0.25))
    assert stamp == 0.25 and back.next_update_s == 0.75
    _, none_next = msg_to_obstacle_estimate(obstacle_estimate_msg(ObstacleEstimate(np.zeros((1, 3)) + 1, 0.1, 0.1), 0))
    assert none_next.next_update_s == float("inf")


def test_every_node_publishes_exactly_what_it_declares_so_the_recorder_gate_expects_the_right_topics(tmp_path):
    import rclpy
    from rclpy.context import Context
    from uuv_msgs_py import topics

    from uuv_bringup.mission_nodes import published_topics
    from uuv_feedback.feedback_node import FeedbackNode
    from uuv_planner.method_node import MethodNode
    from uuv_planner.planner_node import PlannerNode
    from uuv_sim.sim_node import SimNode

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        for cls in (SimNode, FeedbackNode, PlannerNode, MethodNode):
            node = cls(context=ctx)
            try:
                names = {topic for topic, _types in node.get_publisher_names_and_types_by_node(node.get_name(), "/")}
                assert names - {"/rosout", "/parameter_events"} == {node.resolve_topic_name(t) for t in cls.PUBLISHES}, \
                    cls.__name__
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert set(published_topics(True)) <= set(topics.TOPIC_TYPES) and topics.PLAN not in published_topics(False)


def test_the_recorder_says_ready_only_once_every_expected_publisher_is_matched(tmp_path):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from trajectory_msgs.msg import JointTrajectory
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.recorder_node import RecorderNode

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        recorder = RecorderNode(context=ctx, parameter_overrides=[
            rclpy.Parameter("bag", value=str(tmp_path / "bag")),
            rclpy.Parameter("expect_publishers", value=[topics.PLAN, topics.PLANNER_STATUS])])
        probe = rclpy.create_node("probe", context=ctx)
        said = []
        topics.subscription(probe, DiagnosticArray, topics.RECORDER_STATUS,
                            lambda m: said.extend(convert.msg_to_diagnostics(m)))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(recorder)
        ex.add_node(probe)
        end = time.monotonic() + 1.0
        topics.publisher(probe, DiagnosticArray, topics.PLANNER_STATUS)  # one of the two
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        assert not recorder.ready and not said
        topics.publisher(probe, JointTrajectory, topics.PLAN)
        wait_until(lambda: bool(said), "the recorder saying ready", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.02))
        assert recorder.ready and said[0][0] == "uuv_recorder" and said[0][2] == "ready"
        assert said[0][3]["bag"] == str(tmp_path / "bag")  # the simulator waits for the recorder of its bag
        recorder.recorder.close()
        ex.shutdown()
        recorder.destroy_node()  # else its participant lingers in the domain and matches the next test's graph
        probe.destroy_node()
        with pytest.raises(ValueError, match="not recorded"):
            RecorderNode(context=ctx, parameter_overrides=[rclpy.Parameter("bag", value=str(tmp_path / "bag2")),
                                                           rclpy.Parameter("expect_publishers", value=["/nope"])])
    finally:
        rclpy.try_shutdown(context=ctx)


def test_a_goal_sent_mid_mission_is_planned_to_and_reached(tmp_path):
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import missions_of, score_run
    from uuv_sim.model import output_map

    goal = (-1.0, 4.0)
    live = run_mission(tmp_path / "bag", goals=((5.0, goal),))
    answers = [message for _t, _level, message in live.mission_answers]
    assert "leg 1: goal accepted" in answers, answers
    run = read_run(tmp_path / "bag")
    legs = missions_of(run)
    assert [m.leg for m in legs] == [0, 1] and legs[1].scenario.target_y == (*goal, goal[0])
    # the leg starts from the next state the mission node takes after the goal came (the loop may be waiting
    # on a tick's answer then: the state after 5.0 s can be the one at the 5.3 s hand-over)
    assert 4.9 <= legs[1].start_s < 6.0 and legs[1].gains == legs[0].gains, (legs[1].start_s, live.goals_sent_s)
    # every plan after the goal is toward it: it ends within the terminal bound of the new target (the tick
    # right at the goal may have been taken before the leg reached the planner: a goal is not in lockstep)
    later = [p for p in run.plans if p.t0_s > legs[1].start_s + 1.0]
    assert len(later) >= 1, [p.t0_s for p in run.plans]
    for plan in later:
        end = output_map(plan.nominal)[-1]
        assert math.dist(end[:2], goal) < math.sqrt(legs[1].terminal.delta_m2) + 0.1, (plan.t0_s, end)
    # and the vehicle gets there, without collision
    y = output_map(run.truth)
    after = run.truth_t > legs[1].start_s
    closest = np.min(np.linalg.norm(y[after, :2] - np.array(goal), axis=1))
    assert closest < 0.3, (closest, legs[1].start_s)
    scores = score_run(run)
    assert not scores["metrics"]["collision"] and scores["legs"] == 2, scores
    assert run.truth_t[-1] == pytest.approx(legs[1].scenario.t_f_s + 5.0, abs=0.01)  # the new leg, and its dwell


def test_malformed_goals_are_refused_and_the_vehicle_flies_on_exactly_as_without_them(mission, tmp_path):
    from geometry_msgs.msg import PointStamped
    from uuv_msgs_py import convert
    from uuv_msgs_py.bag import read_run

    bag, _live = mission
    nan = PointStamped()
    nan.header.frame_id = "world"
    nan.point.x = float("nan")
    wrong_frame = convert.goal_msg((-1.0, 4.0, -1.0))
    wrong_frame.header.frame_id = "base_link"
    # the last, 10 km away, was once a 20 002 s leg that froze lockstep
    goals = ((1.0, nan), (2.0, (0.0, -1.0)), (3.0, (0.0, 25.0)), (4.0, (0.656, 2.03)), (5.0, wrong_frame),
             (6.0, (10_000.0, 3.0)))
    live = run_mission(tmp_path / "bag", goals=goals)
    answers = [message for _t, _level, message in live.mission_answers]
    assert len(live.goals_sent_s) == 6
    refusals = [a for a in answers if a.startswith("refused goal")]
    assert len(refusals) == 6, answers
    for needle in ("not finite", "above the surface", "below the seabed", "inside the obstacle", "frame",
                   "at most 120 s"):
        assert any(needle in a for a in refusals), (needle, refusals)
    again = read_run(tmp_path / "bag")
    assert len(again.missions) == 1 and again.raw_states == read_run(bag).raw_states  # byte for byte


@pytest.mark.slow
def test_a_mission_file_with_its_own_start_target_and_two_obstacles_runs_end_to_end(tmp_path, isolated_domain):
    import json

    harbour = ROOT / "ros_ws" / "src" / "uuv_bringup" / "uuv_bringup" / "missions" / "harbour_two_obstacles.yaml"
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "mission.py"), "--mission", str(harbour), "--bag", str(tmp_path / "bag"),
         "--plot", str(tmp_path / "p.png"), "--domain-id", str(isolated_domain), "--json", "--cold-start", "preplan",
         # interpreted: its seven two-obstacle structures would take 80 s of gcc on an empty cache, which this
         # test of a mission file does not need; the compiled planner flies every other mission here
         "--no-compile"],
        capture_output=True, text=True, timeout=budget_s(600))
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["replans_feasible"] == summary["replans"] == 12  # ticks 0..11 s of a 12 s mission
    assert not summary["metrics"]["collision"] and summary["metrics"]["final_error_m"] < 0.8
    assert (tmp_path / "p.png").stat().st_size > 10_000
    from uuv_msgs_py.bag import read_run

    run = read_run(tmp_path / "bag")
    assert len(run.world["obstacles_true"]) == 2 and run.mission["name"] == "harbour, two obstacles"
    first = next(v for _t, _m, v in run.planner if "solve_time_s" in v)
    assert int(float(first["iterations"])) < 77  # --cold-start preplan reached the node: 153 from the trim


def _assert_lossless(run, expected_ticks: int):
    """Every message the nodes published is in the bag: lockstep fixes how many there are."""
    from uuv_msgs_py import topics

    counts = run.counts
    namespace = next(n for n in counts if n.endswith("/" + topics.MISSION))[: -len("/" + topics.MISSION)]
    published = int(float(run.sim[-1][2]["states_published"]))
    assert published > 500
    for topic in (topics.CLOCK, topics.STATE, topics.GROUND_TRUTH, topics.COMMAND):
        name = topics.resolve(topic, namespace)
        assert counts.get(name) == published, (name, counts.get(name), published)
    statuses = [v for _t, _m, v in run.planner if "solve_time_s" in v]
    assert len(statuses) == expected_ticks
    assert counts[topics.resolve(topics.PLANNER_STATUS, namespace)] == expected_ticks
    assert counts[topics.resolve(topics.PLANNER_TICK, namespace)] == expected_ticks
    plan_stamps = [float(v["plan_t0_s"]) for v in statuses if float(v["plan_t0_s"]) >= 0]
    assert counts[topics.resolve(topics.PLAN, namespace)] == len(plan_stamps) == len(run.plans)
    assert [p.t0_s for p in run.plans] == pytest.approx(plan_stamps)


def test_the_recorder_loses_nothing_and_keeps_the_mission_in_the_bags_metadata(mission):
    import json

    from uuv_msgs_py.bag import read_custom_metadata, read_run

    bag, _live = mission
    run = read_run(bag)
    _assert_lossless(run, expected_ticks=10)
    custom = read_custom_metadata(bag)
    assert json.loads(custom["uuv/mission"]) == run.mission and json.loads(custom["uuv/world"]) == run.world


NODE_EXECUTABLES = (("uuv_sim", "uuv_sim_node"), ("uuv_feedback", "uuv_feedback_node"),
                    ("uuv_planner", "uuv_planner_node"), ("uuv_planner", "uuv_method_node"),
                    ("uuv_bringup", "uuv_mission_node"), ("uuv_msgs_py", "uuv_recorder"), ("uuv_msgs_py", "uuv_player"))


def test_every_node_executable_explains_its_parameters_and_refuses_bad_ones_in_one_line():
    import dataclasses

    from uuv_sim.sim_node import SimNode

    from uuv_msgs_py.runner import executable

    for package, exe in NODE_EXECUTABLES:
        out = subprocess.run([str(executable(package, exe)), "--help"], capture_output=True, text=True, timeout=budget_s(60))
        assert out.returncode == 0 and out.stdout.startswith(f"usage: ros2 run <package> {exe}"), (exe, out.stderr)
        assert "parameters" in out.stdout, exe
    sim = str(executable("uuv_sim", "uuv_sim_node"))
    text = subprocess.run([sim, "--help"], capture_output=True, text=True, timeout=budget_s(60)).stdout
    for config in SimNode.CONFIGS:  # every parameter, with its range and unit
        for f in dataclasses.fields(config):
            assert f"  {f.name} (" in text, f.name
    assert "physics_rate_hz (float, default 1000.0 in [100.0, 20000.0]): RK4 substep rate of the hybrid plant [Hz]." in text
    for bad, needle in (("physics_rate_hz:=5.0", "out of range"), ("physics_rate_hz:=abc", "expecting type")):
        out = subprocess.run([sim, "--ros-args", "-p", bad], capture_output=True, text=True,
                             timeout=budget_s(60))
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and needle in lines[0] and "physics_rate_hz" in lines[0], out.stderr


def test_foxglove_clients_receive_and_decode_the_states_of_a_running_mission(tmp_path):
    """The recorder's live view: a WebSocket client subscribes to /uuv/state and decodes what it is sent."""
    import asyncio
    import json
    import socket
    import struct

    import websockets
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    result: dict = {}
    run = threading.Thread(target=lambda: result.update(live=run_mission(tmp_path / "bag", seed=17, realtime=True,
                                                                      foxglove_port=port)))
    run.start()

    async def client():
        for _ in range(300):  # the recorder process takes a moment to start its server
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"])
                break
            except OSError:
                await asyncio.sleep(0.05)
        channels = {}
        async with ws:
            while "/uuv/state" not in channels:
                message = json.loads(await ws.recv())
                if message["op"] == "advertise":
                    channels.update({c["topic"]: c for c in message["channels"]})
            state = channels["/uuv/state"]
            assert (state["schemaName"], state["encoding"], state["schemaEncoding"]) == (
                "sensor_msgs/msg/JointState", "cdr", "ros2msg")
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": state["id"]}]}))
            decoded = []
            while len(decoded) < 50:
                frame = await asyncio.wait_for(ws.recv(), timeout=budget_s(30))
                if isinstance(frame, bytes) and frame[0] == 0x01:  # message data: op, subscription id, log time
                    subscription, _log_time_ns = struct.unpack_from("<IQ", frame, 1)
                    assert subscription == 7
                    decoded.append(deserialize_message(frame[13:], JointState))
            return decoded

    decoded = asyncio.run(client())
    run.join(timeout=budget_s(120))
    assert list(decoded[-1].name) == ["theta", "r", "l", "X"] and decoded[-1].header.frame_id == "world"
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in decoded]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]
    assert all(np.all(np.isfinite(m.position)) and len(m.position) == 4 for m in decoded)
    assert "live" in result


@pytest.mark.slow
def test_a_foxglove_client_sees_frames_and_diagnostics_and_its_point_becomes_the_next_goal(tmp_path):
    """The live view advertises /tf and /diagnostics and clientPublish; a point a client publishes on the
    goal channel (in the section frame, as Foxglove's publish tool clicks it) is the mission's next leg."""
    import asyncio
    import json
    import socket
    import struct

    import websockets

    from uuv_bringup import missions
    from uuv_msgs_py.bag import read_run

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    first = missions.seeded(17).scenario.target_y
    goal = (first[0] - 1.0, first[1] + 0.5)  # (x, depth): a metre back, half a metre deeper
    result: dict = {}
    run = threading.Thread(target=lambda: result.update(live=run_mission(tmp_path / "bag", seed=17, realtime=True,
                                                                      foxglove_port=port)))
    run.start()

    async def client():
        for _ in range(600):  # the recorder takes a moment to start its server
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"])
                break
            except OSError:
                await asyncio.sleep(0.05)
        async with ws:
            info, channels = None, {}
            while info is None or "/diagnostics" not in channels:
                message = json.loads(await asyncio.wait_for(ws.recv(), timeout=budget_s(60)))
                if message["op"] == "serverInfo":
                    info = message
                elif message["op"] == "advertise":
                    channels.update({c["topic"]: c for c in message["channels"]})
            await ws.send(json.dumps({"op": "advertise", "channels": [
                {"id": 1, "topic": "/uuv/goal", "encoding": "json", "schemaName": "geometry_msgs/msg/PointStamped"},
                {"id": 2, "topic": "/uuv/command", "encoding": "json", "schemaName": "sensor_msgs/msg/JointState"}]}))
            status, state = channels["/uuv/mission/status"], channels["/uuv/state"]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 9, "channelId": status["id"]},
                                                                          {"id": 8, "channelId": state["id"]}]}))
            while True:  # the vehicle is flying: the mission node is up and listens for goals
                frame = await asyncio.wait_for(ws.recv(), timeout=budget_s(120))
                if isinstance(frame, bytes) and frame[0] == 0x01 and struct.unpack_from("<I", frame, 1)[0] == 8:
                    break
            point = {"header": {"frame_id": "section"}, "point": {"x": goal[0], "y": -goal[1], "z": 0.0}}
            for channel in (2, 1):  # the refused channel's message is dropped, the goal's is taken
                await ws.send(struct.pack("<BI", 0x01, channel) + json.dumps(point).encode())
            answers = []
            while not any("goal accepted" in a or "refused" in a for a in answers):  # the mission node's answer
                frame = await asyncio.wait_for(ws.recv(), timeout=budget_s(120))
                if isinstance(frame, bytes) and frame[0] == 0x01 and struct.unpack_from("<I", frame, 1)[0] == 9:
                    answers += [s.message for s in deserialize_message(frame[13:], DiagnosticArray).status]
            return info, channels, answers

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    info, channels, answers = asyncio.run(client())
    run.join(timeout=budget_s(300))
    assert any("leg 1: goal accepted" in a for a in answers), answers
    assert "clientPublish" in info["capabilities"] and "json" in info["supportedEncodings"]
    assert channels["/tf"]["schemaName"] == "tf2_msgs/msg/TFMessage"
    assert channels["/diagnostics"]["schemaName"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert "live" in result
    run = read_run(tmp_path / "bag")
    assert [m["leg"] for m in run.missions] == [0, 1]
    assert run.mission["scenario"]["target_y"] == pytest.approx([goal[0], goal[1], goal[0]])
    assert run.counts.get("/uuv/goal") == 1 and "/diagnostics" in run.counts and run.counts["/tf"] > 100, run.counts


def test_the_foxglove_layout_shows_topics_and_fields_the_graph_has():
    import json

    from uuv_msgs_py import convert, topics

    layout = json.loads((ROOT / "ros_ws" / "src" / "uuv_bringup" / "uuv_bringup" / "config" /
                         "foxglove_layout.json").read_text())
    panels = layout["configById"]
    scene = panels["3D!scene"]
    graph = {topics.resolve(t) for t in topics.TOPIC_TYPES}  # the default graph's names
    assert set(scene["topics"]) <= graph and {topics.resolve(t) for t in (topics.MARKERS, topics.PLAN_SAMPLES,
                                                                            topics.PLAN_PATH, topics.OBSTACLE_MARKERS)} <= set(scene["topics"])
    assert scene["cameraState"]["phi"] == 90 and scene["cameraState"]["perspective"] is False  # at the plane
    assert (scene["followTf"], scene["followMode"]) == ("uuv", "follow-position")  # beside the vehicle, as it moves
    assert {topics.TF, topics.TF_STATIC, topics.resolve(topics.ODOM)} <= set(scene["topics"])
    assert [p["value"] for p in panels["Plot!commands"]["paths"]] == [
        f"{topics.resolve(topics.COMMAND)}.effort[{k}]" for k in range(4)]
    for path in panels["Plot!planner"]["paths"]:  # fields of uuv_interfaces/PlannerTick, by name
        assert path["value"] == f"{topics.resolve(topics.PLANNER_TICK)}.{path['label']}" and path["label"] in convert.TICK_FIELDS
    assert [p["value"] for p in panels["Plot!water"]["paths"]] == [f"{topics.resolve(topics.CURRENT)}.twist.linear.x"]
    assert panels["DiagnosticSummary!diagnostics"]["topicToRender"] == topics.DIAGNOSTICS
    # every panel of the layout tree is configured
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)


@pytest.mark.slow
def test_two_vehicles_share_a_domain_under_their_own_namespaces_and_nothing_crosses(tmp_path, isolated_domain):
    import json

    from uuv_msgs_py.bag import read_run

    procs = {ns: subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "mission.py"), "--seed", seed, "--namespace", ns, "--bag",
         str(tmp_path / ns.strip("/")), "--domain-id", str(isolated_domain), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for ns, seed in (("/uuv1", "5"), ("/uuv2", "17"))}
    outs = {ns: p.communicate(timeout=budget_s(600)) for ns, p in procs.items()}
    for ns, p in procs.items():
        assert p.returncode == 0, outs[ns][1][-3000:]
    for ns, seed, ticks in (("/uuv1", 5, 4), ("/uuv2", 17, 10)):
        summary = json.loads(outs[ns][0].strip().splitlines()[-1])
        run = read_run(tmp_path / ns.strip("/"))
        assert run.mission["scenario"]["seed"] == seed  # its own mission, and only that one
        assert len(run.missions) == 1
        names = set(run.counts)
        assert {f"{ns}/state", f"{ns}/clock", f"{ns}/command", f"{ns}/mission"} <= names
        assert not any(n.startswith("/uuv/") or n == "/clock" for n in names)
        assert not any(n.startswith("/uuv1/" if ns == "/uuv2" else "/uuv2/") for n in names)
        _assert_lossless(run, expected_ticks=ticks)  # nothing of the other vehicle's: the counts are its own
        assert summary["replans_feasible"] == summary["replans"] == ticks and not summary["metrics"]["collision"]


def test_a_bag_with_bad_messages_is_read_and_scored_with_them_skipped_and_counted(mission, tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rclpy.serialization import serialize_message
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.bag import read_run, typestore

    from uuv_planner.evaluation.score import score_run
    from diagnostic_msgs.msg import KeyValue
    from std_msgs.msg import String

    bag, _live = mission
    good = read_run(bag)
    spoilt = tmp_path / "spoilt"
    state_name, plan_name = topics.resolve(topics.STATE), topics.resolve(topics.PLAN)
    nan_state = convert.state_to_msg(good.states[5], 0.0251)
    nan_state.position = [float("nan")] * 4
    bad_plan = convert.plan_to_msg(good.plans[0])
    bad_plan.points[3].time_from_start = bad_plan.points[1].time_from_start
    store = typestore()
    with AnyReader([bag], default_typestore=store) as reader, Writer(spoilt, version=9,
                                                                     storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.topic: writer.add_connection(c.topic, c.msgtype, typestore=store) for c in reader.connections}
        for conn, t, raw in reader.messages():
            writer.write(conns[conn.topic], t, raw)
        writer.write(conns[state_name], 1, serialize_message(nan_state))
        writer.write(conns[plan_name], 2, serialize_message(bad_plan))
        writer.write(conns[plan_name], 3, b"\x00\x01\x00\x00garbage")
        # forged missions with a leg of the wrong type once crashed the scoring (a TypeError), and a status
        # with solve_time_s "abc" made score_bag.py refuse the whole bag
        mission_name, status_name = topics.resolve(topics.MISSION), topics.resolve(topics.PLANNER_STATUS)
        for k, leg in enumerate(("null", "[1]", "1" + "0" * 400)):  # the last overflowed a float
            forged = json.dumps({**good.missions[0], "leg": "LEG"}).replace('"LEG"', leg)
            writer.write(conns[mission_name], 4 + k, serialize_message(String(data=forged)))
        status = convert.diagnostics_msg("uuv_planner", "ok", "forged", {"tick_s": 1.0}, 1.0)
        status.status[0].values = [KeyValue(key="solve_time_s", value="abc")]
        writer.write(conns[status_name], 7, serialize_message(status))
    run = read_run(spoilt)
    assert run.rejected == {state_name: 1, plan_name: 2, status_name: 1} and run.source == "rosbags"
    scored = score_run(run)
    assert scored["metrics"] == score_run(good)["metrics"] and len(run.plans) == len(good.plans)
    assert scored["ignored_missions"] == 3 and scored["legs"] == 1
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "score_bag.py"), str(spoilt)], capture_output=True,
                         text=True, timeout=budget_s(120))
    assert out.returncode == 0 and "skipped messages" in out.stdout
    for broken in (tmp_path / "empty", tmp_path / "zero"):
        broken.mkdir()
    (tmp_path / "zero" / "metadata.yaml").write_text("")
    (tmp_path / "zero" / "zero_0.mcap").write_bytes(b"")
    for broken in (tmp_path / "empty", tmp_path / "zero", tmp_path / "missing"):
        out = subprocess.run([sys.executable, str(ROOT / "scripts" / "score_bag.py"), str(broken)],
                             capture_output=True, text=True, timeout=budget_s(120))
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_a_plan_out_of_bounds_or_too_long_is_refused_and_a_raising_callback_does_not_kill_its_node():
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.types import Plan

    from uuv_sim.model import ModelParams, rest_state

    x = rest_state((0.0, 3.0, 0.0))
    good = Plan(0.0, 0.05, np.tile(ModelParams().gravity_trim(), (40, 1)), np.tile(x, (41, 1)))
    far = Plan(0.0, 0.05, good.u, good.nominal.copy())
    far.nominal[7, 1] = far.nominal[7, 2] = 1e30  # finite, but no tether is that long
    with pytest.raises(convert.MessageError, match=r"point 7 positions\[r\] = 1e\+30 is beyond 200"):
        convert.msg_to_plan(convert.plan_to_msg(far))
    loud = Plan(0.0, 0.05, np.full((40, 4), 1e12), good.nominal)
    with pytest.raises(convert.MessageError, match=r"effort\[theta\] = 1e\+12 is beyond"):
        convert.msg_to_plan(convert.plan_to_msg(loud))
    long = convert.plan_to_msg(good)
    long.points = [long.points[0]] * (convert.MAX_PLAN_POINTS + 1)
    with pytest.raises(convert.MessageError, match="at most"):
        convert.msg_to_plan(long)
    # a callback that raises is logged and counted, and the node goes on answering
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        node = rclpy.create_node("edge", context=ctx)
        seen = []

        def explode(msg):
            seen.append(msg)
            raise RuntimeError("boom")

        from std_msgs.msg import String

        topics.subscription(node, String, "edge", explode)
        pub = topics.publisher(node, String, "edge")
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        wait_until(lambda: pub.get_subscription_count() >= 1, "the subscription", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.05))
        for _ in range(3):
            pub.publish(String(data="x"))
        wait_until(lambda: len(seen) >= 3, "three raising callbacks", 10.0, lambda: ex.spin_once(timeout_sec=0.05))
        assert node.callback_errors == 3
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_node_entry_points_keep_discovery_on_this_machine_and_bad_domain_ids_are_refused(tmp_path):
    import os as _os

    env = {k: v for k, v in _os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    out = subprocess.run([sys.executable, "-c", "import os; from uuv_msgs_py.runner import keep_discovery_local; "
                          "keep_discovery_local(); print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])"],
                         env=env, capture_output=True, text=True, timeout=budget_s(60), check=True)
    assert out.stdout.strip() == "LOCALHOST"
    out = subprocess.run([sys.executable, "-c", "import os; from uuv_msgs_py.runner import keep_discovery_local; "
                          "keep_discovery_local(); print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])"],
                         env={**env, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, capture_output=True, text=True,
                         timeout=budget_s(60), check=True)
    assert out.stdout.strip() == "SUBNET"  # the user's choice stands
    # observed in the kernel: a node executable started with the variable unset joins no multicast
    # group beyond loopback (plain rclpy joins the SPDP group 239.255.0.1 on every interface)
    from uuv_msgs_py.runner import executable

    def groups_off_loopback():
        joined, device = set(), None
        for line in Path("/proc/net/igmp").read_text().splitlines()[1:]:
            if not line.startswith("\t"):
                device = line.split()[1]
            elif device != "lo":
                joined.add((device, line.split()[0]))
        return joined

    before = groups_off_loopback()
    node = subprocess.Popen([str(executable("uuv_bringup", "uuv_mission_node"))], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(3.0)  # up, and discovering (measured: plain rclpy has joined within 2 s)
        assert node.poll() is None
        assert not {g for g in groups_off_loopback() - before if g[1] == "0100FFEF"}  # 239.255.0.1, little-endian
    finally:
        node.terminate()
        node.wait(timeout=budget_s(20))
    for bad in ("-1", "300"):
        out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--domain-id", bad, "--bag",
                              str(tmp_path / f"b{bad}")], capture_output=True, text=True, timeout=budget_s(120))
        assert out.returncode == 2 and "--domain-id must be in 0..232" in out.stderr
    for bad, needle in (("abc", "ROS_DOMAIN_ID must be a whole number"), ("300", "ROS_DOMAIN_ID must be in 0..232")):
        out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--bag", str(tmp_path / "e")],
                             env={**_os.environ, "ROS_DOMAIN_ID": bad}, capture_output=True, text=True, timeout=budget_s(120))
        assert out.returncode == 2 and needle in out.stderr, out.stderr


def test_the_launcher_runs_in_the_users_ros_domain(tmp_path, isolated_domain):
    """ROS_DOMAIN_ID set: the mission runs there (its nodes and its bag); unset: a free one, and it says so."""
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--seed", "5", "--processes",
                          "--bag", str(tmp_path / "bag"), "--json"], capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"domain {isolated_domain} (ROS_DOMAIN_ID)" in out.stderr


def _forgeries():
    """``(topic, message)`` for each forged input, each one a reproduced defect or a boundary."""
    from diagnostic_msgs.msg import KeyValue
    from std_msgs.msg import String
    from uuv_interfaces.msg import PlannerTick
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.types import ObstacleEstimate, Plan, TickAnswer

    from uuv_sim.model import ModelParams, rest_state

    x = rest_state((0.0, 3.0, 0.0))
    status = convert.diagnostics_msg("uuv_planner", "ok", "forged", {"tick_s": 1.0}, 1.0)
    status.status[0].values = [KeyValue(key="tick_s", value="abc")]  # killed the feedback process
    sim_status = convert.diagnostics_msg("uuv_sim", "ok", "forged", {"t_s": 1.0}, 1.0)
    sim_status.status[0].values = [KeyValue(key="slack_onsets", value="abc")]  # made score_bag refuse the bag
    tick_short = PlannerTick(tick_s=1.0, next_tick_s=0.5)  # the next tick before this one
    tick_nan = convert.tick_msg(TickAnswer(1.0, 2.0, 1.0))
    tick_nan.tick_s = float("nan")
    lone = convert.obstacle_estimate_msg(ObstacleEstimate(np.array([[0.0, 3.0, 0.5]]), 0.3, 0.1), 1.0)
    lone.obstacles = []  # an estimate of nothing
    nan_estimate = convert.obstacle_estimate_msg(ObstacleEstimate(np.array([[0.0, 3.0, 0.5]]), 0.3, 0.1), 1.0)
    nan_estimate.obstacles[0].x_m = float("nan")
    wrong_type = convert.obstacle_estimate_msg(ObstacleEstimate(np.array([[0.0, 3.0, 0.5]]), 0.3, 0.1), 1.0)
    wrong_type.obstacles[0].radius_m, wrong_type.size_rel = 0.0, 5.0  # zero size, impossible uncertainty
    trim = ModelParams().gravity_trim()
    far = Plan(1.0, 0.05, np.tile(trim, (40, 1)), np.tile(x, (41, 1)))
    far.nominal[7, 1] = far.nominal[7, 2] = 1e30  # made the plant NaN for the rest of the run
    huge = convert.plan_to_msg(Plan(1.0, 0.05, np.tile(trim, (40, 1)), np.tile(x, (41, 1))))
    huge.points = [huge.points[0]] * 100_000  # blocked the feedback's callbacks for 5 s
    future = convert.state_to_msg(x, 1e6)  # made the next real plan "in the past"
    # a consistent stream far from the mission's time captured the feedback's guard, which then refused
    # every genuine state
    forged_stream = [convert.state_to_msg(x, 1e6 + 0.005 * k) for k in range(300)]
    return [
        (topics.PLANNER_STATUS, status), (topics.SIM_STATUS, sim_status), (topics.PLANNER_TICK, tick_short), (topics.PLANNER_TICK, tick_nan),
        (topics.OBSTACLE_ESTIMATE, lone), (topics.OBSTACLE_ESTIMATE, nan_estimate),
        (topics.OBSTACLE_ESTIMATE, wrong_type), (topics.PLAN, convert.plan_to_msg(far)), (topics.PLAN, huge),
        (topics.STATE, future), (topics.STATE, forged_stream), (topics.MISSION, String(data="{}")), (topics.MISSION, String(data="[1, 2]")),
        (topics.WORLD, String(data='{"obstacles_true": "abc"}')),
    ]


def test_forged_messages_on_every_input_change_nothing_in_a_running_mission(mission, tmp_path):
    """Graph attacks, sent mid-run by a second participant: nothing crashes, stalls or changes."""
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    forgeries = _forgeries()
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    node = rclpy.create_node("attacker", namespace=topics.NAMESPACE, context=ctx)
    pubs = {topic: topics.publisher(node, type(msg[0] if isinstance(msg, list) else msg), topic)
            for topic, msg in forgeries}
    begun, sent = threading.Event(), threading.Event()
    topics.subscription(node, JointState, topics.STATE,
                        lambda m: begun.set() if 1.0 <= convert.from_stamp(m.header.stamp) < 100.0 else None)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    stop = threading.Event()

    def attack():
        while not stop.is_set() and not begun.wait(0.05):
            pass
        # a forgery sent before its reader has matched is lost, not refused (under load one was): wait
        # for every forged publisher to have a reader (the recorder has them all)
        while not stop.is_set() and not all(p.get_subscription_count() >= 1 for p in pubs.values()):
            time.sleep(0.05)
        for topic, msg in forgeries:
            for one in msg if isinstance(msg, list) else [msg]:
                pubs[topic].publish(one)
            time.sleep(0.2)  # the latched topics keep one message: let each reach every reader
        sent.set()

    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                               daemon=True)
    attacker = threading.Thread(target=attack, daemon=True)
    spinner.start()
    attacker.start()
    try:
        live = run_mission(tmp_path / "bag")
    finally:
        stop.set()
        attacker.join(10)
        spinner.join(10)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert sent.is_set(), "the attack was never sent"
    assert live.callback_errors == {role: 0 for role in live.callback_errors}  # every decoder refused cleanly
    assert live.command_timeouts == 0  # no stall: every state answered within the timeout
    reference, attacked = read_run(mission[0]), read_run(tmp_path / "bag")
    # the plant met none of it: ground truth identical, byte for byte
    assert np.array_equal(attacked.truth, reference.truth) and np.array_equal(attacked.truth_t, reference.truth_t)
    assert [r for r in attacked.raw_states if convert.raw_header_stamp_s(r) < 100.0] == reference.raw_states
    # the bag holds them: skipped and counted by the reader, or by the scorer's decoders
    # (the 13.6 MB plan may be overwritten in the latched topic's one-deep history before the recorder has it)
    forged_plans = attacked.counts[topics.resolve(topics.PLAN)] - reference.counts[topics.resolve(topics.PLAN)]
    assert forged_plans in (1, 2)
    assert attacked.rejected == {topics.resolve(topics.PLAN): forged_plans, topics.resolve(topics.MISSION): 1,
                                 topics.resolve(topics.PLANNER_STATUS): 1, topics.resolve(topics.SIM_STATUS): 1}
    scored, expected = score_run(attacked), score_run(reference)
    assert scored["metrics"] == expected["metrics"] and scored["ignored_missions"] == 1
    assert len(attacked.worlds) == 2 and scored["legs"] == 1
    assert len(attacked.plans) == len(reference.plans)
    assert attacked.missions == reference.missions + [{}]  # the forged "{}" is recorded; the scorer ignores it
    for a, b in zip(attacked.plans, reference.plans):
        assert a.t0_s == b.t0_s and np.array_equal(a.nominal, b.nominal) and np.array_equal(a.u, b.u)


def test_recorder_parameters_are_checked_before_the_bag_exists_and_refused_at_run_time(tmp_path):
    """flush_period_s 0 would spin at 124 % CPU and -1 leave a stray bag folder; set_parameters is refused."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from uuv_msgs_py.recorder_node import RecorderNode
    from uuv_msgs_py.runner import executable

    for bad in ("0.0", "-1.0", "1e9"):
        bag = tmp_path / f"bag{bad}"
        out = subprocess.run([str(executable("uuv_msgs_py", "uuv_recorder")), "--ros-args", "-p", f"bag:={bag}",
                              "-p", f"flush_period_s:={bad}"], capture_output=True, text=True, timeout=budget_s(60))
        assert out.returncode == 2 and "flush_period_s out of range" in out.stderr, out.stderr
        assert not bag.exists()
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        node = RecorderNode(context=ctx, parameter_overrides=[Parameter("bag", value=str(tmp_path / "live"))])
        for name, value in (("flush_period_s", 0.2), ("bag", "/elsewhere"), ("expect_publishers", ["state"])):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and "read-only" in result.reason, (name, result.reason)
        assert node.recorder.flush_period_s == 0.5
        node.recorder.close()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.slow
def test_a_certified_missions_plans_carry_their_status_and_bound_into_the_bag(tmp_path):
    """With certify on, every replan's status on /uuv/planner/status names its certification, bound,
    validation rate and margin, the plot's panel reads them back, and a certified plan's bound meets
    the risk target at the confidence it states."""
    from uuv_msgs_py.bag import read_run
    from uuv_planner.certify import clopper_pearson_upper
    from uuv_planner.evaluation.figures import mission_figure
    from uuv_planner.evaluation.score import score_run

    bag = tmp_path / "bag"
    run_mission(bag, seed=5, dwell_s=0.0, certify=True, risk_target=0.02)
    run = read_run(bag)
    statuses = [v for _t, _m, v in run.planner if "certification" in v]
    assert len(statuses) == 4  # ticks 0..3 s of seed 5's mission, every one certified or flagged
    for v in statuses:
        bound, rate = float(v["certified_collision_bound"]), float(v["validation_collision_rate"])
        assert v["certification"] in ("certified", "uncertified") and rate <= bound <= 1.0
        assert float(v["margin_m"]) >= 0.0 and int(v["certification_rounds"]) >= 1
        assert (v["certification"] == "certified") == (bound <= 0.02)
        # the bound is Clopper-Pearson's for 2 000 fresh plants at beta 0.05 over 5 rounds
        assert bound == pytest.approx(clopper_pearson_upper(round(rate * 2000), 2000, 0.01), rel=1e-9)
    scores = score_run(run)
    assert scores["replans_certified"] + scores["replans_uncertified"] == 4
    assert scores["certified_bound_max"] == pytest.approx(max(float(v["certified_collision_bound"])
                                                               for v in statuses))
    mission_figure(str(tmp_path / "m.png"), run, "certified")
    assert (tmp_path / "m.png").stat().st_size > 10_000


@pytest.mark.slow
def test_a_mission_in_a_current_and_waves_runs_in_lockstep_and_its_bag_holds_the_water(tmp_path):
    """Scenario 17 in a 0.2 m/s current and 0.2 m waves (the mission file): all replans answered, nearly
    all feasible (9 of 10 with this plant; an infeasible one keeps the plan in force), no collision, and the bag says what the water was: the mission's estimate, the plant's true water on
    /uuv/sim/world, the current sensor on /uuv/sim/current, the surface and the current in the scene."""
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import missions_of, score_run, true_environment_of

    bag = tmp_path / "bag"
    file = ROOT / "ros_ws" / "src" / "uuv_bringup" / "uuv_bringup" / "missions" / "seed17_current_waves.yaml"
    live = run_mission(bag, mission_file=file)
    run = read_run(bag)
    mission = missions_of(run)[-1]
    assert mission.environment.current_surface_m_s == 0.2 and mission.environment.wave_amplitude_m == 0.2
    truth = true_environment_of(run)
    assert truth is not None and abs(truth.current_surface_m_s - 0.2) <= 0.05 and truth.wave_amplitude_m > 0.1
    assert run.counts["/uuv/sim/current"] >= 20  # every estimate's stamp
    # the planner's current estimate follows the sensor: the mean of what it measured, near the truth
    estimates = [float(v["current_estimate_m_s"]) for _t, _m, v in run.planner if "current_estimate_m_s" in v]
    assert len(estimates) == 10 and len(set(estimates)) > 1
    assert abs(estimates[-1] - truth.current_surface_m_s) < 0.03
    scores = score_run(run)
    assert scores["replans"] == 10 and scores["replans_feasible"] >= 8, scores
    assert scores["command_modes"].get("track", 0) > 1800
    assert not scores["metrics"]["collision"] and live.command_timeouts == 0
    assert scores["metrics"]["final_error_m"] < 0.8, scores["metrics"]
