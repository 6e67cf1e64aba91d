"""uuv_sim_node: owns simulated time, integrates the hybrid plant, publishes state and ``/clock``.

The world is the mission on ``/uuv/mission`` (:mod:`uuv_sim.mission`): the
first one received fixes the start and, with ``plant_seed``, the true plant
and obstacles (published latched on ``/uuv/sim/world`` for scoring). A later
leg of the mission moves only the end of the run (its arrival time plus
``dwell_s``: the station keeping after arrival). Nothing is simulated before the first mission.

Lockstep (default): state at t is published, and time advances only when the
command stamped t has arrived (or the feedback was silent for ``command_timeout_s``
of wall time: neither that command nor a heartbeat on ``/uuv/feedback/heartbeat``
saying it holds state t for a planner at work; then the gravity trim is applied
and it says so). It is event-driven: the
command callback integrates one state period and publishes the next state,
so a step never crosses threads. Real time: a stepping thread advances by
one state period per wall-clock tick (x ``realtime_factor``), applying the
latest command.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from uuv_interfaces.msg import ObstacleEstimate as ObstacleEstimateMsg
from uuv_msgs_py import convert, topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import run_node, subscribe_heartbeat, subscribe_json
from uuv_msgs_py.types import ObstacleEstimate

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .model import STATE_NAMES
from .mission import MAX_DWELL_S, Mission, mission_for_graph
from .simulation import SimConfig, Simulation


@dataclass(frozen=True)
class SimNodeConfig:
    """Simulator node settings.

    Attributes:
        lockstep: advance only when the feedback has answered (deterministic).
        realtime_factor: simulated seconds per wall second in real-time mode.
        command_timeout_s: lockstep wait for a command before applying the trim [wall s].
        dwell_s: keep simulating this long past the leg's t_f: the dwell at the target, where the
            feedback keeps station (``hold:target``) [s].
        marker_rate_hz: rate of the Foxglove scene markers [Hz, sim time].
        estimate_period_s: period of the obstacle estimate [s, sim time].
        min_state_subscribers: wait for this many /uuv/state subscribers before starting.
        wait_for_recorder_bag: also wait for the "ready" of the recorder writing this bag
            (every publisher of the graph matched to it), so the bag holds the run from its
            first message; empty: do not wait. Naming the bag keeps another graph's
            recorder, or a lingering one, from opening the gate.
        peer_timeout_s: how long to wait for them after the first mission [wall s]. A planner that says it is
            preparing (its heartbeat, while its first problems build or compile) is waited
            for past it, until it has been silent for ``PREPARING_SILENCE_S``.
        wait_for_first_plan: the two-phase online mode: the clock starts only once the leg's first
            plan is published (solved before the clock); without it when the wait is over, the run
            ends at once with one line saying so (``start_failure``).
    """

    lockstep: bool = True
    realtime_factor: float = field(default=1.0, metadata={"range": (0.01, 100.0)})
    command_timeout_s: float = field(default=10.0, metadata={"range": (0.01, 600.0)})
    dwell_s: float = field(default=5.0, metadata={"range": (0.0, MAX_DWELL_S)})
    marker_rate_hz: float = field(default=10.0, metadata={"range": (0.1, 100.0)})
    estimate_period_s: float = field(default=0.5, metadata={"range": (0.05, 60.0)})
    min_state_subscribers: int = field(default=1, metadata={"range": (0, 100)})
    wait_for_recorder_bag: str = ""
    peer_timeout_s: float = field(default=120.0, metadata={"range": (0.0, 600.0)})
    wait_for_first_plan: bool = False


#: how long a planner's preparing heartbeat holds the start gate open past ``peer_timeout_s`` [wall s]
PREPARING_SILENCE_S = 4 * topics.HEARTBEAT_PERIOD_S


_FRAME_STATE = tuple(STATE_NAMES.index(k) for k in ("theta", "r", "X", "theta_dot"))  # what /tf needs of a state


class SimNode(Node):
    CONFIGS = (SimConfig, SimNodeConfig)  # its parameters (``--help`` lists them)
    #: the topics this node publishes (a recorder waits to have matched them all)
    PUBLISHES = (topics.CLOCK, topics.STATE, topics.GROUND_TRUTH, topics.SIM_STATUS, topics.MARKERS,
                 topics.OBSTACLE_ESTIMATE, topics.OBSTACLE_MARKERS, topics.WORLD, topics.CURRENT, topics.DIAGNOSTICS,
                 topics.TF, topics.TF_STATIC, topics.ODOM, topics.USV_ODOM)

    def __init__(self, **kwargs):
        super().__init__("uuv_sim", **kwargs)
        self.cfg = declare_config(self, SimConfig)
        self.node_cfg = declare_config(self, SimNodeConfig)
        self.sim: Simulation | None = None  # built from the first mission
        self.dt = self.cfg.state_period_s
        self.stop_s = math.inf
        self._pub_clock = topics.publisher(self, Clock, topics.CLOCK)
        self._pub_state = topics.publisher(self, JointState, topics.STATE)
        self._pub_truth = topics.publisher(self, JointState, topics.GROUND_TRUTH)
        self._pub_status = topics.StatusPublisher(self, topics.SIM_STATUS)
        self._pub_markers = topics.publisher(self, MarkerArray, topics.MARKERS)
        self._pub_tf = topics.publisher(self, TFMessage, topics.TF)
        self._pub_tf_static = topics.publisher(self, TFMessage, topics.TF_STATIC)  # latched: kept for late joiners
        self._pub_tf_static.publish(convert.section_transform())
        self._pub_odom = topics.publisher(self, Odometry, topics.ODOM)
        self._pub_usv_odom = topics.publisher(self, Odometry, topics.USV_ODOM)
        self._pub_estimate = topics.publisher(self, ObstacleEstimateMsg, topics.OBSTACLE_ESTIMATE)
        self._pub_estimate_markers = topics.publisher(self, MarkerArray, topics.OBSTACLE_MARKERS)
        self._pub_world = topics.publisher(self, String, topics.WORLD)
        self._pub_current = topics.publisher(self, TwistStamped, topics.CURRENT)
        self._group = MutuallyExclusiveCallbackGroup()
        subscribe_json(self, topics.MISSION, mission_for_graph, self._on_mission, self._group)
        topics.subscription(self, JointState, topics.COMMAND, self._on_command, self._group)
        subscribe_heartbeat(self, topics.FEEDBACK_HEARTBEAT, self._on_feedback_heartbeat, self._group)
        subscribe_heartbeat(self, topics.PLANNER_HEARTBEAT, self._on_planner_heartbeat, self._group)
        self._recorder_ready = not self.node_cfg.wait_for_recorder_bag
        topics.subscription(self, DiagnosticArray, topics.RECORDER_STATUS, self._on_recorder_status, self._group)
        self._first_plan = not self.node_cfg.wait_for_first_plan
        if self.node_cfg.wait_for_first_plan:  # raw: the gate needs to know it came, not what it says
            topics.subscription(self, JointTrajectory, topics.PLAN, self._on_plan, self._group, raw=True)
        self.start_failure = ""  # why the run never started (empty: it did, or it has not yet)
        self._lock = threading.Lock()
        self._expected_ns = -1  # lockstep: the stamp of the state awaiting its command
        self._command: np.ndarray | None = None
        self._last_command_wall = time.monotonic()
        self.done = threading.Event()
        self._stop = threading.Event()
        self.history_t: list[float] = []
        self.history_x: list[np.ndarray] = []
        self.command_timeouts = 0
        self.feedback_dead = False  # lockstep: no command came within command_timeout_s
        self._next_marker_s = 0.0
        self._next_estimate_s = 0.0
        self._events_reported = np.zeros(3, dtype=int)
        self._thread: threading.Thread | None = None
        self._watchdog = None
        self._started = False
        self._ready_since: float | None = None
        self._wall0 = self._last_publish_wall = math.nan
        self._feedback_heard_wall = -math.inf  # the feedback's last heartbeat about the state in flight
        self._planner_heard_wall = -math.inf  # the planner's last heartbeat [monotonic s]
        self._mission_wall = math.inf  # when the first mission came [monotonic s]
        self.wall_duration_s = math.nan

    # -- lifecycle --------------------------------------------------------------------------
    def missing_peers(self) -> list[str]:
        """What the start gate still waits for (empty: start)."""
        missing = [] if self.sim is not None else ["a mission"]
        n = self._pub_state.get_subscription_count()
        if n < self.node_cfg.min_state_subscribers:
            missing.append(f"{topics.STATE} subscribers {n} of {self.node_cfg.min_state_subscribers}")
        if self.node_cfg.lockstep and self.count_publishers(topics.COMMAND) < 1:
            missing.append(f"a {topics.COMMAND} publisher")
        if not self._recorder_ready:
            missing.append("the recorder's ready")
        if not self._first_plan:
            missing.append("the first plan")
        return missing

    def peers_ready(self) -> bool:
        return not self.missing_peers()

    def waited_out(self, now: float) -> bool:
        """Whether the start gate gives up on the missing peers: ``peer_timeout_s`` has passed since
        the first mission and no planner has said lately that it is preparing. A first compile of
        the planner's problems can take minutes on a machine that never built them."""
        return (now > self._mission_wall + self.node_cfg.peer_timeout_s
                and now - self._planner_heard_wall > PREPARING_SILENCE_S)

    def _on_plan(self, _raw: bytes) -> None:
        self._first_plan = True

    def _fail_without_first_plan(self) -> bool:
        """At the end of the wait: no first plan means no clock. Ends the run, saying why; returns whether."""
        if self._first_plan:
            return False
        waited_s = time.monotonic() - self._mission_wall
        self.start_failure = (f"no first plan {waited_s:.1f} s after the mission (peer_timeout_s "
                              f"{self.node_cfg.peer_timeout_s}): the clock was not started")
        self.get_logger().error(self.start_failure)
        self.wall_duration_s = 0.0
        self.done.set()
        return True

    def _warn_if_timed_out(self) -> None:
        missing = self.missing_peers()
        if missing:
            waited_s = time.monotonic() - self._mission_wall
            self.get_logger().warning(f"starting {waited_s:.1f} s after the mission (peer_timeout_s "
                                      f"{self.node_cfg.peer_timeout_s}) without {', '.join(missing)}")

    def _on_mission(self, mission: Mission) -> None:
        with self._lock:
            if self.sim is None:
                self._mission_wall = time.monotonic()  # the peers build from it: their wait starts here
                self.sim = Simulation(mission, self.cfg)
                self._command = self.sim.params.gravity_trim()
                self._pub_world.publish(convert.json_msg(self.sim.world_info()))
            elif self.done.is_set():
                return
            self.stop_s = mission.scenario.t_f_s + self.node_cfg.dwell_s
        self.get_logger().info(f"mission leg {mission.leg} ({mission.method}): target "
                               f"{tuple(round(v, 3) for v in mission.scenario.target_y)} by t = "
                               f"{mission.scenario.t_f_s:.2f} s; simulating to {self.stop_s:.2f} s")

    def _on_recorder_status(self, msg: DiagnosticArray) -> None:
        if any(name == "uuv_recorder" and message == "ready" and values.get("bag") == self.node_cfg.wait_for_recorder_bag
               for name, _l, message, values in convert.msg_to_diagnostics(msg)):
            self._recorder_ready = True

    def start(self) -> None:
        """Begin stepping (call once the nodes exist).

        Lockstep is event-driven: the command callback integrates and publishes
        the next state, so a step never crosses threads (a steady-clock
        watchdog applies the trim if no command comes). Real time runs a
        wall-paced stepping thread.
        """
        if self.node_cfg.lockstep:
            self._watchdog = topics.wall_timer(self, 0.02, self._lockstep_watchdog, self._group)
            return
        self._thread = threading.Thread(target=self._run_realtime_until_shutdown, name="uuv_sim_stepper", daemon=True)
        self._thread.start()

    def _lockstep_publish(self) -> None:
        t = self.sim.t_s
        self._expected_ns = convert.stamp_ns(convert.to_stamp(t))
        self._last_publish_wall = time.monotonic()
        self._publish(t)
        if t + 1e-9 >= self.stop_s:
            self.wall_duration_s = time.monotonic() - self._wall0
            self._expected_ns = -1
            self._watchdog.cancel()
            self.done.set()

    def _lockstep_step(self, u) -> None:
        self.sim.advance(u, self.dt)
        self._lockstep_publish()

    def _lockstep_watchdog(self) -> None:
        """Start once the peers are there; apply the trim when a command does not come."""
        if self.done.is_set() or self._stop.is_set():
            return
        now = time.monotonic()
        if not self._started:
            if self.sim is None:
                return  # nothing to simulate before a mission, however long the peers take
            if not (self.peers_ready() or self.waited_out(now)):
                self._ready_since = None  # a planner that spoke up again is waited for
            else:
                if self._ready_since is None:
                    self._ready_since = now  # matched publishers still need a moment to match back
                if now - self._ready_since >= 0.2:
                    if self._fail_without_first_plan():
                        self._watchdog.cancel()
                        return
                    self._warn_if_timed_out()
                    self._started = True
                    self._wall0 = now
                    self._lockstep_publish()
            return
        if self.feedback_dead:
            # finish the run on the documented hold, as fast as it computes (a command that comes
            # back answers the state in flight and lockstep resumes: see _on_command)
            trim = self.sim.params.gravity_trim()
            until = now + 0.015
            while not self.done.is_set() and self.feedback_dead and time.monotonic() < until:
                self._lockstep_step(trim)
            return
        if now - max(self._last_publish_wall, self._feedback_heard_wall) > self.node_cfg.command_timeout_s:
            self.command_timeouts += 1
            self.feedback_dead = True
            self.get_logger().error(f"no command for the state at t = {self.sim.t_s:.3f} s within "
                                    f"{self.node_cfg.command_timeout_s} s: the feedback is presumed dead; "
                                    "finishing the run on the gravity trim")
            self._lockstep_step(self.sim.params.gravity_trim())

    def _on_planner_heartbeat(self, _t_s: float) -> None:
        """The planner is at work (before the start: preparing its problems)."""
        self._planner_heard_wall = time.monotonic()

    def _on_feedback_heartbeat(self, t: float) -> None:
        """The feedback holds the state in flight for a planner at work: it is not dead."""
        if self._expected_ns >= 0 and abs(round(t * 1e9) - self._expected_ns) <= 1000:
            self._feedback_heard_wall = time.monotonic()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    # -- publishing -----------------------------------------------------------------------------
    def _publish(self, t: float) -> None:
        x_true = self.sim.true_state()
        self.history_t.append(t)
        self.history_x.append(x_true)
        self._pub_clock.publish(Clock(clock=convert.to_stamp(t)))
        if t + 1e-9 >= self._next_estimate_s:
            # at 0, then half a period off the planner's whole-second ticks
            period = self.node_cfg.estimate_period_s
            self._next_estimate_s = 0.5 * period if t < 1e-9 else self._next_estimate_s + period
            if self.sim.true_environment is not None:  # the current sensor, before the estimate of its stamp
                self._pub_current.publish(convert.current_msg(self.sim.measured_current_m_s(), t))
            est, unc = self.sim.obstacle_estimate()
            estimate = ObstacleEstimate(est, unc.position_halfwidth_m, unc.size_rel, next_update_s=self._next_estimate_s)
            self._pub_estimate.publish(convert.obstacle_estimate_msg(estimate, t))
            self._pub_estimate_markers.publish(convert.obstacle_estimate_markers(estimate, t))
        self._pub_truth.publish(convert.state_to_msg(x_true, t))
        self._pub_state.publish(convert.state_to_msg(self.sim.measured_state(), t))
        if t + 1e-9 >= self._next_marker_s:
            self._next_marker_s = t + 1.0 / self.node_cfg.marker_rate_hz
            current = None if self.sim.true_environment is None else self.sim.true_current_m_s()
            self._pub_markers.publish(convert.scene_markers(self.sim.true_output(), self.sim.true_obstacles, t,
                                                            self.sim.heave_m(), current))
            self._publish_frames(x_true, t)
        if np.any(self.sim.events != self._events_reported) or t + 1e-9 >= self.stop_s or t < 1e-9:
            self._events_reported = self.sim.events.copy()
            self._publish_status(t)

    def _publish_frames(self, x_true: np.ndarray, t: float) -> None:
        """``/tf`` and both bodies' odometry, from the true state (the scene the markers draw)."""
        theta, r, X, theta_rate = (float(x_true[k]) for k in _FRAME_STATE)
        heave = self.sim.heave_m()
        (x, d, _), (x_rate, d_rate, X_rate) = self.sim.true_output(), self.sim.true_output_velocity()
        self._pub_tf.publish(convert.vehicle_transforms(theta, r, X, heave, t))
        self._pub_odom.publish(convert.odometry_msg((x, -d), (x_rate, -d_rate), theta, theta_rate, convert.UUV_FRAME, t))
        self._pub_usv_odom.publish(convert.odometry_msg((X, heave), (X_rate, self.sim.heave_rate_m_s()), 0.0, 0.0,
                                                        convert.USV_FRAME, t))

    def _publish_status(self, t: float) -> None:
        slack, retension, stop = (int(v) for v in self.sim.events)
        level = "warn" if slack or stop or self.command_timeouts else "ok"
        wall = time.monotonic() - self._wall0  # the wall time since the clock started: the run's pacing
        self._pub_status.publish(convert.diagnostics_msg(
            "uuv_sim", level, "running" if t < self.stop_s else "finished",
            {"t_s": t, "slack_onsets": slack, "retensions": retension, "hull_stop_s": stop / self.cfg.physics_rate_hz,
             "command_timeouts": self.command_timeouts, "clearance_m": self.sim.clearance_m(),
             "states_published": len(self.history_t), "feedback_dead": int(self.feedback_dead),
             **({"wall_s": wall} if math.isfinite(wall) else {})}, t))

    # -- commands -----------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        try:
            t, u = convert.msg_to_command(msg)
        except convert.MessageError as exc:
            self.get_logger().error(f"rejected command: {exc}; holding the previous one")
            return
        if self.node_cfg.lockstep:
            if convert.stamp_ns(msg.header.stamp) != self._expected_ns or self.done.is_set():
                return  # an answer to another state (e.g. a watchdog hold): not ours to apply
            if self.feedback_dead:
                self.feedback_dead = False
                self.get_logger().warning(f"commands are back at t = {self.sim.t_s:.3f} s: lockstep resumes")
            self._lockstep_step(u)
            return
        with self._lock:
            self._command = u
            self._last_command_wall = time.monotonic()

    # -- real time ------------------------------------------------------------------------------------
    def _run_realtime_until_shutdown(self) -> None:
        """:meth:`_run_realtime`; a Ctrl-C (the context shut down under it) ends it quietly."""
        try:
            self._run_realtime()
        except Exception:
            if self.context.ok():
                raise
            self.done.set()

    def _run_realtime(self) -> None:
        """Zero-order hold of the latest command over each wall-clock tick."""
        while ((self.sim is None or (not self.peers_ready() and not self.waited_out(time.monotonic())))
               and not self._stop.is_set()):
            time.sleep(0.02)
        if self.sim is None:
            return
        trim = self.sim.params.gravity_trim()
        if self._fail_without_first_plan():
            return
        self._warn_if_timed_out()
        time.sleep(0.2)  # matched publishers still need a moment to match back (DDS discovery)
        wall0 = self._wall0 = time.monotonic()
        while not self._stop.is_set():
            t = self.sim.t_s
            self._publish(t)
            if t + 1e-9 >= self.stop_s:
                break
            delay = wall0 + (t + self.dt) / self.node_cfg.realtime_factor - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            with self._lock:
                u = self._command
                fresh = time.monotonic() - self._last_command_wall <= self.node_cfg.command_timeout_s
            if not fresh:
                self.command_timeouts += 1
                self.get_logger().error(f"no command for the state at t = {t:.3f} s within "
                                        f"{self.node_cfg.command_timeout_s} s: applying the gravity trim")
                u = trim
            self.sim.advance(u, self.dt)
        self.wall_duration_s = time.monotonic() - wall0
        self.done.set()


def main(args=None) -> int:
    return run_node("uuv_sim_node", SimNode, args, start=SimNode.start, done=lambda n: n.done.is_set())


if __name__ == "__main__":
    sys.exit(main())
