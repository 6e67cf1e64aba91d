"""A graph that loses a node, or waits on a slow one: a planner killed, raising, silent or at work for long,
a feedback, simulator, mission node or recorder killed in lockstep, a killed launcher. A node that fails
inside a running graph leaves the vehicle on a documented fallback; a node process that dies ends the run at
once, the launcher names it, and the bag stays readable."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from graph_support import ROOT, run_mission
from process_support import alive, budget_s, ctrl_c_default, started_nodes, wait_until

pytestmark = pytest.mark.usefixtures("isolated_domain")  # each test in a ROS domain of its own


def test_a_planner_killed_mid_mission_leaves_safe_hold_and_a_readable_bag(tmp_path):
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run

    live = run_mission(tmp_path / "bag", kill_planner_at=3.0)
    run = read_run(tmp_path / "bag")
    scores = score_run(run)
    assert live.t_end_s >= 10.0  # the mission ran to its end
    assert scores["replans"] <= 4
    modes = scores["command_modes"]
    # the last plan (solved at 2 s) runs to t_f; from then on the vehicle keeps station at the target
    assert modes.get("hold:target", 0) > 0 and modes.get("track", 0) > 0
    assert np.all(np.isfinite(run.commands))
    from uuv_sim.model import output_map

    hold = run.truth_t > 10.0  # from t_f on: station keeping
    y = output_map(run.truth)
    speed = np.hypot(np.gradient(y[:, 0], run.truth_t), np.gradient(y[:, 1], run.truth_t))
    assert np.all(y[:, 1] > 0.2)  # below the surface throughout
    assert np.max(speed) < 2.0 and speed[hold][-1] < speed[hold][0] + 0.05  # bounded, settling


def test_a_planner_that_raises_still_answers_every_tick_and_the_vehicle_holds(tmp_path, monkeypatch):
    from uuv_msgs_py.bag import read_run
    from uuv_planner.planner import Planner

    def broken(self, *args, **kwargs):
        raise RuntimeError("solver bug")

    monkeypatch.setattr(Planner, "plan", broken)
    live = run_mission(tmp_path / "bag")
    run = read_run(tmp_path / "bag")
    statuses = [values["status"] for _t, _msg, values in run.planner]
    assert statuses == ["failed"] * 10  # ticks 0..9 s, each answered, so the lockstep never stalled
    assert all("solver bug" in values["reason"] for _t, _msg, values in run.planner)
    assert live.command_timeouts == 0
    assert not any("presumed dead" in message for _t, message, _v in run.feedback)  # answered, so never dead
    assert set(live.modes) == {"hold:no-plan"} and np.all(np.isfinite(run.commands))


def test_a_planner_whose_first_build_outlasts_the_peer_timeout_is_waited_for_while_it_says_it_prepares(
        tmp_path, monkeypatch):
    """A machine with an empty compile cache builds the planner's first problems for minutes, past the
    simulator's ``peer_timeout_s``; the planner beats its heartbeat meanwhile, so the run waits for it."""
    from uuv_msgs_py.bag import read_run
    from uuv_planner.evaluation.score import score_run
    from uuv_planner.planner import Planner

    prepare = Planner.prepare_horizons

    def slow_build(self, *args, **kwargs):
        time.sleep(3.0)  # six times the simulator's wait below
        return prepare(self, *args, **kwargs)

    monkeypatch.setattr(Planner, "prepare_horizons", slow_build)
    live = run_mission(tmp_path / "bag", peer_timeout_s=0.5)
    scores = score_run(read_run(tmp_path / "bag"))
    assert scores["replans"] == scores["replans_feasible"] == 10  # without the wait: none (the sim starts alone)
    assert scores["command_modes"].get("track", 0) > 1800 and live.command_timeouts == 0


def test_a_planner_at_work_longer_than_a_silence_may_last_is_waited_for_and_a_hung_one_given_up():
    """A cold harbour solve took 21 s under CI's load; the feedback, waiting 5 s for any answer, took
    the planner for dead and the mission flew 6 of its 12 replans. A planner's heartbeat keeps it alive (and,
    passed on by the feedback, the feedback alive to the simulator) up to ``planner_solve_timeout_s``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Header, String
    from uuv_msgs_py import convert, topics

    from uuv_bringup import missions
    from uuv_feedback.feedback_node import FeedbackNode
    from uuv_sim.sim_node import SimNode

    silence_s, hung_s = 1.0, 3.0  # the planner "solves" tick 0 for ever, saying so every 0.25 s
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        sim = SimNode(context=ctx, parameter_overrides=[rclpy.Parameter("command_timeout_s", value=silence_s)])
        fb = FeedbackNode(context=ctx, parameter_overrides=[
            rclpy.Parameter("planner_answer_timeout_s", value=silence_s),
            rclpy.Parameter("planner_solve_timeout_s", value=hung_s)])
        planner = rclpy.create_node("fake_planner", context=ctx)
        topics.publisher(planner, String, topics.MISSION).publish(convert.json_msg(missions.seeded(17).to_dict()))
        heartbeat = topics.publisher(planner, Header, topics.PLANNER_HEARTBEAT)
        relayed = []
        topics.subscription(planner, Header, topics.FEEDBACK_HEARTBEAT, lambda m: relayed.append(convert.msg_to_heartbeat(m)))
        ex = SingleThreadedExecutor(context=ctx)
        for node in (sim, fb, planner):
            ex.add_node(node)
        sim.start()
        held_since = dead_at = None
        next_beat = 0.0

        def step():
            nonlocal held_since, dead_at, next_beat
            ex.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if now > next_beat:
                heartbeat.publish(convert.heartbeat_msg(0.0, "fake_planner"))
                next_beat = now + 0.25
            if held_since is None and fb._deferred is not None:
                held_since = now
            if dead_at is None and not fb.planner_alive:
                dead_at = now

        wait_until(lambda: dead_at is not None and sim.sim.t_s >= 1.0, "the hung planner given up", 60.0, step)
        # given up after 3x the silence, never before; late by as much as the machine's load delays a spin
        assert held_since is not None and hung_s - 0.1 < dead_at - held_since < hung_s + budget_s(1.0)
        assert sim.command_timeouts == 0 and not sim.feedback_dead  # the feedback's relay kept it alive
        assert len(relayed) >= 8 and relayed == pytest.approx([fb.tracker_cfg.activation_latency_s] * len(relayed))
        ex.shutdown()
        for node in (sim, fb, planner):
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_recorder_killed_hard_leaves_a_file_the_mcap_library_reads(tmp_path, isolated_domain):
    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState
    from uuv_msgs_py import convert, topics
    from uuv_msgs_py.bag import read_mcap_messages

    from uuv_sim.model import rest_state

    bag = tmp_path / "bag"
    from uuv_msgs_py.runner import executable

    proc = subprocess.Popen([str(executable("uuv_msgs_py", "uuv_recorder")), "--ros-args", "-p", f"bag:={bag}",
                             "-p", "flush_period_s:=0.2"])
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        node = rclpy.create_node("publisher", context=ctx)
        pub = topics.publisher(node, JointState, topics.STATE)
        wait_until(lambda: pub.get_subscription_count() >= 1, "the recorder subscribing", 30.0)
        x = rest_state((0.0, 3.0, 0.0))
        for k in range(200):
            pub.publish(convert.state_to_msg(x, k * 0.01))
        # wait (bounded) until the recorder's periodic flush has put them on disk, then kill it mid-run
        wait_until(lambda: sum(1 for topic, _t, _d in read_mcap_messages(bag)
                               if topic == topics.resolve(topics.STATE, "/")) >= 200, "the recorder's flush", 30.0)
        for k in range(200, 210):  # and a few more that may or may not make it
            pub.publish(convert.state_to_msg(x, k * 0.01))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=budget_s(10))
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert not (bag / "metadata.yaml").exists()  # never closed
    from uuv_msgs_py.bag import read_run

    recovered = read_run(bag)  # the reader falls back to what the MCAP chunks hold
    assert recovered.source.startswith("mcap") and 200 <= len(recovered.states) <= 210
    states = [data for topic, _t, data in read_mcap_messages(bag) if topic == topics.resolve(topics.STATE, "/")]
    assert 200 <= len(states) <= 210
    stamps = [convert.raw_header_stamp_s(d) for d in states]
    assert stamps[:200] == pytest.approx([k * 0.01 for k in range(200)])  # in order, none lost


def _kill_one_node_in_lockstep(tmp_path, domain, role, phase="flight"):
    """Start a lockstep ``--processes`` mission and ``kill -9`` node ``role``: at ``start-up`` (as soon as
    the launcher has started it, before the clock runs) or in ``flight`` (once the recorder has flushed
    20 states and a plan).

    Returns ``(returncode, stderr, summary, bag)``. The launcher ends the run on the death it sees; the
    test waits for that event, with the launcher's own wall timeout as the only bound (which the caller
    checks did not fire). The time from the kill to the launcher's exit is reported, not asserted.
    """
    import json

    from uuv_msgs_py import topics
    from uuv_msgs_py.bag import read_mcap_messages

    bag = tmp_path / "bag"
    wall_timeout_s = 600
    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "mission.py"), "--seed", "17", "--processes",
                             "--bag", str(bag), "--domain-id", str(domain), "--wall-timeout", str(wall_timeout_s),
                             "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pids = started_nodes(proc)
    state, plan = topics.resolve(topics.STATE), topics.resolve(topics.PLAN)

    def begun():  # the recorder has flushed 20 states and a plan
        names = [t for t, _l, _d in read_mcap_messages(bag)] if bag.exists() else []
        return names.count(state) >= 20 and plan in names

    while phase == "flight" and not begun() and proc.poll() is None:
        time.sleep(0.05)  # waits on the event; a launcher that ended first fails below
    assert proc.poll() is None, f"the launcher ended before the {phase} kill"
    os.kill(pids[role], signal.SIGKILL)
    killed = time.monotonic()
    out, err = proc.communicate(timeout=budget_s(2) * wall_timeout_s)  # a safety net only: the wall timeout fires first
    print(f"{role} killed in {phase}: the launcher exited {time.monotonic() - killed:.2f} s later")
    assert "wall-clock timeout" not in err and "peer_timeout_s" not in err, err[-2000:]  # the death ended it
    summary = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    return proc.returncode, err, summary, bag


@pytest.mark.slow
@pytest.mark.parametrize("role", ["feedback", "planner", "mission"])
def test_a_node_that_dies_during_start_up_ends_the_run_at_once_naming_it(tmp_path, isolated_domain, role):
    """A feedback killed 6 s into a ``--processes`` run was named, but the simulator waited out its 120 s
    peer timeout and flew on the trim (141 s in all); a recorder that died at start ended the run after 154 s."""
    code, err, _summary, _bag = _kill_one_node_in_lockstep(tmp_path, isolated_domain, role, "start-up")
    assert code == 1, err[-2000:]
    assert f"{role} exited with -9 before the end of the run: ending the run" in err, err[-2000:]
    assert f"the {role} died (exit -9); the launcher stopped the graph" in err, err[-2000:]


@pytest.mark.slow
@pytest.mark.parametrize("role", ["sim", "feedback", "planner", "mission", "recorder"])
def test_any_node_killed_in_lockstep_ends_the_mission_naming_it_with_a_closed_bag(tmp_path, isolated_domain, role):
    from rosbags.highlevel import AnyReader

    from uuv_msgs_py.bag import read_run, typestore

    code, err, summary, bag = _kill_one_node_in_lockstep(tmp_path, isolated_domain, role)
    assert code == 1 and f"{role} (exit -9)" in err, err[-2000:]
    assert summary["died"] == {role: -9}
    assert (bag / "metadata.yaml").exists()  # closed: every rosbag2 reader opens it
    with AnyReader([bag], default_typestore=typestore()) as reader:
        assert reader.message_count > 0
    run = read_run(bag)
    assert run.source == "rosbags" and not run.rejected and summary["metrics"]["final_error_m"] >= 0.0
    # the run ends at the death, in flight: the bag holds what was recorded before it, said to end early
    assert 0.0 < run.truth_t[-1] < 15.0 and summary["ends_before_t_f"]
    if role != "sim":  # the clock's owner ends the run by ending; the others are seen to die
        assert f"{role} exited with -9 before the end of the run: ending the run" in err, err[-2000:]
    if role == "recorder":  # what was flushed before the kill is closed as a bag
        assert list(bag.glob("*.mcap.partial")) and "(nothing records it)" in err, err[-2000:]


def test_a_run_stopped_by_the_wall_clock_timeout_exits_non_zero_and_says_so(tmp_path, isolated_domain):
    """A wall timeout once exited 0 with a "final error" over the part that ran."""
    import json

    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--wall-timeout", "1",
                          "--bag", str(tmp_path / "bag"), "--json"], capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 1, out.stderr[-2000:]
    assert "the wall-clock timeout (1 s) stopped the run" in out.stderr.strip().splitlines()[-1], out.stderr[-2000:]
    if out.stdout.strip():  # scored, if the mission was in the bag by then
        summary = json.loads(out.stdout.strip().splitlines()[-1])
        assert summary["wall_timed_out"] == 1.0 and summary["metrics"]["duration_s"] < 15.0


def test_a_recorder_that_cannot_start_ends_the_launcher_on_its_death_not_on_a_timeout(tmp_path, isolated_domain):
    """An out-of-range live-view port kills the recorder at start-up; the launcher sees the death and stops."""
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--foxglove", "99999",
                          "--bag", str(tmp_path / "bag")], capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 1, out.stderr[-2000:]
    assert "foxglove_port out of range" in out.stderr and "recorder exited with 2 before the end of the run: ending the run" in out.stderr
    assert "timeout" not in out.stderr.lower() and "the recorder died (exit 2)" in out.stderr  # the delay is printed
    assert not (tmp_path / "bag").exists() or not any((tmp_path / "bag").iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("how", ["kill -9", "Ctrl-C"])
def test_no_node_and_no_file_outlives_a_killed_launcher(tmp_path, isolated_domain, how):
    """After ``kill -9`` of mission.py no node may run on, no bag stay open, no params YAML stay behind."""
    scratch = tmp_path / "tmp"  # the launcher's TMPDIR: what it leaves there, it left behind
    scratch.mkdir()
    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "mission.py"), "--seed", "17", "--processes",
                             "--realtime", "--bag", str(tmp_path / "bag"), "--domain-id", str(isolated_domain)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(scratch)}, preexec_fn=ctrl_c_default)
    pids = started_nodes(proc)
    from uuv_msgs_py import topics
    from uuv_msgs_py.bag import read_mcap_messages

    bag, state = tmp_path / "bag", topics.resolve(topics.STATE)
    wait_until(lambda: bag.exists() and any(t == state for t, _l, _d in read_mcap_messages(bag)), "the run's start",
               120.0)
    proc.send_signal(signal.SIGKILL if how == "kill -9" else signal.SIGINT)
    proc.wait(timeout=budget_s(30))
    # the kernel's SIGTERM (PR_SET_PDEATHSIG) or the launcher's: waited for, bounded only against a hang
    wait_until(lambda: not any(alive(pid) for pid in pids.values()), "every node's end after the launcher's", 20.0)
    assert list(scratch.iterdir()) == []
    if how == "Ctrl-C":
        err = proc.stderr.read()
        assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err[-2000:]
        assert (tmp_path / "bag" / "metadata.yaml").exists()  # the recorder closed the bag
