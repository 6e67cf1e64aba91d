"""Topic names, message types and QoS of the graph (docs/design.md §5). The one place they are defined.

Names are relative: a graph's nodes share a namespace (``NAMESPACE`` by
default, so the topics are ``/uuv/state``, ``/uuv/command``, ...), and two
vehicles run side by side in one ROS domain under ``/uuv1`` and ``/uuv2``.
``/clock``, ``/tf`` and ``/diagnostics`` are absolute, as ROS tools expect; a
graph in another namespace remaps each to ``<namespace>/clock``, ... (:func:`remaps`),
so two simulators' clocks, frames and statuses never mix.
"""
from __future__ import annotations

import threading

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NAMESPACE = "/uuv"  # the default namespace of a graph
CLOCK = "/clock"
STATE = "state"  # measured state (sensing noise), sensor_msgs/JointState, effort = f
GROUND_TRUTH = "ground_truth"  # the simulator's true state, for scoring
COMMAND = "command"  # sensor_msgs/JointState, effort = u; stamp = the state it answers
PLAN = "plan"  # trajectory_msgs/JointTrajectory: positions/velocities = nominal, effort = feedforward
PLAN_PATH = "plan/path"  # nav_msgs/Path of the nominal UUV path (frame "world", z up = -depth)
PLAN_SAMPLES = "plan/samples"  # visualization_msgs/MarkerArray: the plan's sampled closed-loop paths (the tube)
PLANNER_STATUS = "planner/status"  # diagnostic_msgs/DiagnosticArray, one per replan tick
# uuv_interfaces/PlannerTick, one per replan tick: the lockstep handshake and the solve's figures
PLANNER_TICK = "planner/tick"
FEEDBACK_STATUS = "feedback/status"
# sensor_msgs/JointState, effort = the feedback law's integral F_I [N] with which it answered the state of the
# same stamp: a replan's samples start from it, as the vehicle does
FEEDBACK_INTEGRAL = "feedback/integral"
SIM_STATUS = "sim/status"  # slack events, hull stops, sim time
OBSTACLE_ESTIMATE = "obstacles/estimate"  # uuv_interfaces/ObstacleEstimate: the estimate in force, latched
OBSTACLE_MARKERS = "obstacles/estimate/markers"  # visualization_msgs/MarkerArray: the estimate drawn (view only)
MARKERS = "markers"  # vessel, UUV, tether, true obstacle for Foxglove
MISSION = "mission"  # std_msgs/String (latched), JSON of uuv_sim.mission.Mission: what every node builds from
MISSION_STATUS = "mission/status"  # diagnostic_msgs/DiagnosticArray: goals accepted or refused, and why
GOAL = "goal"  # geometry_msgs/PointStamped, frame "world" (z up = -depth): go there next
WORLD = "sim/world"  # std_msgs/String (latched), JSON: the simulator's truth (true model, obstacles) for scoring
# geometry_msgs/TwistStamped, frame "world": the current at the UUV as its sensor reads it (linear.x, m/s),
# at the obstacle estimate's stamps, in water only
CURRENT = "sim/current"
# diagnostic_msgs/DiagnosticArray (latched): "ready" once the recorder has matched every
# publisher it was told to expect; the simulator's start gate waits for it
RECORDER_STATUS = "recorder/status"
# every node's status also goes here, as ROS tools expect (rqt's monitor, Foxglove's diagnostics panel),
# on change and again every STATUS_REPEAT_PERIOD_S of the node's clock (as diagnostic_updater does)
DIAGNOSTICS = "/diagnostics"
STATUS_REPEAT_PERIOD_S = 1.0
# tf2_msgs/TFMessage: world -> usv -> uuv from the simulator's true state (convert.vehicle_transforms),
# at the markers' rate
TF = "/tf"
# tf2_msgs/TFMessage (latched): world -> section, the plane of the planar model turned onto a 3D panel's
# ground plane (convert.section_transform), where Foxglove's "publish point" clicks
TF_STATIC = "/tf_static"
ODOM = "odom"  # nav_msgs/Odometry of the UUV (child frame "uuv"), true, at the markers' rate
USV_ODOM = "usv/odom"  # nav_msgs/Odometry of the vessel's pivot (child frame "usv"), true, at the markers' rate
#: absolute names, remapped into a graph's namespace off the default one
GLOBAL_TOPICS = (CLOCK, TF, TF_STATIC, DIAGNOSTICS)
# std_msgs/Header, lockstep liveness in wall time (not recorded: how many there are depends on the machine's
# speed, not on the run). A solve may take longer than a silence may last: while the planner works on a tick
# it says so every HEARTBEAT_PERIOD_S (stamp = the tick's state), and while the feedback holds a state for a
# planner that says so, it tells the simulator (stamp = that state). A silent peer is presumed dead.
PLANNER_HEARTBEAT = "planner/heartbeat"
FEEDBACK_HEARTBEAT = "feedback/heartbeat"
HEARTBEAT_PERIOD_S = 0.5

TOPIC_TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    STATE: "sensor_msgs/msg/JointState",
    GROUND_TRUTH: "sensor_msgs/msg/JointState",
    COMMAND: "sensor_msgs/msg/JointState",
    PLAN: "trajectory_msgs/msg/JointTrajectory",
    PLAN_PATH: "nav_msgs/msg/Path",
    PLAN_SAMPLES: "visualization_msgs/msg/MarkerArray",
    PLANNER_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    PLANNER_TICK: "uuv_interfaces/msg/PlannerTick",
    FEEDBACK_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    FEEDBACK_INTEGRAL: "sensor_msgs/msg/JointState",
    SIM_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    OBSTACLE_ESTIMATE: "uuv_interfaces/msg/ObstacleEstimate",
    OBSTACLE_MARKERS: "visualization_msgs/msg/MarkerArray",
    MARKERS: "visualization_msgs/msg/MarkerArray",
    MISSION: "std_msgs/msg/String",
    MISSION_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    GOAL: "geometry_msgs/msg/PointStamped",
    WORLD: "std_msgs/msg/String",
    CURRENT: "geometry_msgs/msg/TwistStamped",
    TF: "tf2_msgs/msg/TFMessage",
    TF_STATIC: "tf2_msgs/msg/TFMessage",
    ODOM: "nav_msgs/msg/Odometry",
    USV_ODOM: "nav_msgs/msg/Odometry",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}

# Every message matters in lockstep: reliable, with room for a burst. A reader
# may fall this many messages behind before it loses one: the planner's intake
# can lag the 200 Hz loop by up to the activation latency (0.3 s = 60 states)
# before the loop waits for it, and a lost tick state would change the run.
STREAM_DEPTH = 400
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# The plan in force, the obstacle estimate and the mission: late joiners get the last one.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The obstacle estimate: latched too, but deep enough that a reader lagging the
# loop (by up to the activation latency) never loses the estimate a tick needs
# (see uuv_planner.planner_node.estimate_in_force).
ESTIMATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The planner's answers: a recorder (or a feedback) that matches late still gets
# every tick's status (one a tick: 100 is 100 s of mission at 1 Hz). Under load
# a --processes recorder was seen to match the planner only after a 4 s mission.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# /clock and the scene markers go at the loop rate (and 10 Hz): a recorder that falls behind
# for a moment must lose none of them either (at depth 10 it lost 59 of 2142 clocks)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
HEARTBEAT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
VIS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

TOPIC_QOS = {
    CLOCK: CLOCK_QOS,
    TF: VIS_QOS,
    TF_STATIC: LATCHED_QOS,
    ODOM: VIS_QOS,
    USV_ODOM: VIS_QOS,
    DIAGNOSTICS: STATUS_QOS,
    PLAN: LATCHED_QOS,
    OBSTACLE_ESTIMATE: ESTIMATE_QOS,
    OBSTACLE_MARKERS: ESTIMATE_QOS,
    MISSION: LATCHED_QOS,
    MARKERS: VIS_QOS,
    PLAN_PATH: LATCHED_QOS,
    PLAN_SAMPLES: LATCHED_QOS,
    PLANNER_STATUS: STATUS_QOS,
    PLANNER_TICK: STATUS_QOS,
    MISSION_STATUS: STATUS_QOS,
    WORLD: LATCHED_QOS,
    CURRENT: ESTIMATE_QOS,
    RECORDER_STATUS: LATCHED_QOS,
    PLANNER_HEARTBEAT: HEARTBEAT_QOS,
    FEEDBACK_HEARTBEAT: HEARTBEAT_QOS,
}


class StatusPublisher:
    """A node's ``DiagnosticArray`` status: on its own topic (recorded, once per change) and on
    ``/diagnostics``, where the last one is also repeated every :data:`STATUS_REPEAT_PERIOD_S` of
    the node's clock, stamped anew, so that a monitor does not mark a quiet node stale (as
    diagnostic_updater does). ``hardware_id`` is the node's fully qualified name (two vehicles'
    nodes stay apart)."""

    def __init__(self, node, topic: str):
        from diagnostic_msgs.msg import DiagnosticArray

        self._node = node
        self._own = publisher(node, DiagnosticArray, topic)
        self._all = publisher(node, DiagnosticArray, DIAGNOSTICS)
        self.hardware_id = node.get_fully_qualified_name()
        self._last = None
        self._lock = threading.Lock()
        self._timer = node.create_timer(STATUS_REPEAT_PERIOD_S, self._repeat)

    def publish(self, msg) -> None:
        for status in msg.status:
            status.hardware_id = self.hardware_id
        self._own.publish(msg)
        with self._lock:
            self._all.publish(msg)
            self._last = msg

    def _repeat(self) -> None:
        with self._lock:
            if self._last is None:
                return
            self._last.header.stamp = self._node.get_clock().now().to_msg()
            self._all.publish(self._last)


def resolve(topic: str, namespace: str = NAMESPACE) -> str:
    """The absolute name of ``topic`` in a graph under ``namespace`` (``/clock`` is remapped off the default)."""
    namespace = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if topic in GLOBAL_TOPICS:
        return topic if namespace in ("", NAMESPACE) else f"{namespace}{topic}"
    return topic if topic.startswith("/") else f"{namespace}/{topic}"


def remaps(namespace: str = NAMESPACE) -> list[str]:
    """ROS arguments that put a node into the graph under ``namespace`` (after ``--ros-args``)."""
    args = ["-r", f"__ns:={'/' + namespace.strip('/')}"]
    for topic in GLOBAL_TOPICS:
        if resolve(topic, namespace) != topic:
            args += ["-r", f"{topic}:={resolve(topic, namespace)}"]
    return args


def qos_for(topic: str) -> QoSProfile:
    return TOPIC_QOS.get(topic, STREAM_QOS)


def publisher(node, msg_type, topic: str):
    """A publisher with this topic's QoS and no QoS-event handlers.

    rclpy adds default incompatible-QoS handlers to every endpoint; each is one
    more entity the executor walks on every wait (measured: most of the cost of
    the 200 Hz loop). Our QoS are fixed here, so they are not needed.
    """
    from rclpy.event_handler import PublisherEventCallbacks

    return node.create_publisher(msg_type, topic, qos_for(topic),
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def wall_timer(node, period_s: float, callback, callback_group=None):
    """A timer on the steady clock: watchdogs and flushes keep wall time under ``use_sim_time`` too."""
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period_s, guarded(node, callback, "timer"), callback_group=callback_group,
                             clock=Clock(clock_type=ClockType.STEADY_TIME))


def guarded(node, callback, what: str):
    """``callback`` that cannot kill its node: an exception is logged, counted in
    ``node.callback_errors`` and swallowed, and the node lives on (one raised
    because the node is shutting down is swallowed quietly)."""
    def call(*args):
        try:
            return callback(*args)
        except Exception as exc:  # noqa: BLE001 - the node's edge: nothing may escape a callback
            if not node.context.ok():
                return None  # shutting down (Ctrl-C) under the callback: the failure is the shutdown's
            node.callback_errors = getattr(node, "callback_errors", 0) + 1
            node.get_logger().error(f"{what} callback failed ({exc!r}); the node carries on")
            return None

    return call


def subscription(node, msg_type, topic: str, callback, callback_group=None, raw: bool = False):
    """A subscription with this topic's QoS, no QoS-event handlers (see :func:`publisher`) and a
    callback guarded at the node's edge (:func:`guarded`)."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    return node.create_subscription(msg_type, topic, guarded(node, callback, topic), qos_for(topic),
                                    callback_group=callback_group, raw=raw,
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
