"""Messages <-> typed core objects, written once (docs/design.md §5).

Every ``msg_to_*`` validates and raises :class:`MessageError` with a clear
reason; nothing malformed gets past it.

Coordinates for visualisation: frame ``world``, x horizontal, z up, so a
UUV at depth d is at z = -d.
"""
from __future__ import annotations

import json
import math

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Quaternion, TransformStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from tf2_msgs.msg import TFMessage
from uuv_interfaces.msg import Obstacle, PlannerTick
from uuv_interfaces.msg import ObstacleEstimate as ObstacleEstimateMsg
from visualization_msgs.msg import Marker, MarkerArray

from .layout import JOINT_NAMES, JOINT_NAMES_3D, N_JOINT, N_STATE_3D
from .types import ObstacleEstimate, Plan, TickAnswer

FRAME = "world"


class MessageError(ValueError):
    """A message that does not meet the interface contract."""


# -- time -------------------------------------------------------------------
def to_stamp(t_s: float) -> Time:
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_stamp(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def to_duration(t_s: float) -> Duration:
    ns = int(round(t_s * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_duration(d) -> float:
    return d.sec + d.nanosec * 1e-9


# -- state and command ---------------------------------------------------------
def _check_joint_names(names, what: str, expected: tuple = JOINT_NAMES) -> None:
    if tuple(names) != expected:
        raise MessageError(f"{what}: joint names must be {list(expected)}, got {list(names)}")


def _finite(values, what: str, n: int) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape != (n,):
        raise MessageError(f"{what}: expected {n} values, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise MessageError(f"{what}: contains NaN or inf")
    return a


def raw_header_stamp_s(cdr: bytes) -> float:
    """Header stamp of a serialized stamped message, read without deserializing [s].

    CDR: 4-byte encapsulation header, then ``std_msgs/Header.stamp`` (int32 sec,
    uint32 nanosec) first in the message.
    """
    import struct

    little = cdr[1] == 1  # encapsulation id 0x0001 = CDR little endian
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", cdr, 4)
    return sec + nanosec * 1e-9


def state_to_msg(x: np.ndarray, t_s: float) -> JointState:
    """State -> JointState: position = q, velocity = q_dot, effort = f. A planar state ``(12,)`` names
    the joints :data:`~uuv_msgs_py.layout.JOINT_NAMES`; a 3D one ``(18,)`` (``uuv_sim.model3d``, the same
    three blocks of six) :data:`~uuv_msgs_py.layout.JOINT_NAMES_3D`."""
    x = np.asarray(x, dtype=float)
    joints = JOINT_NAMES_3D if x.shape == (N_STATE_3D,) else JOINT_NAMES
    n = len(joints)
    msg = JointState()
    msg.header.stamp = to_stamp(t_s)
    msg.header.frame_id = FRAME
    msg.name = list(joints)
    msg.position = x[0:n].tolist()
    msg.velocity = x[n:2 * n].tolist()
    msg.effort = x[2 * n:3 * n].tolist()
    return msg


def msg_to_state(msg: JointState, joints: tuple = JOINT_NAMES) -> tuple[float, np.ndarray]:
    """JointState -> ``(t_s, x)``, ``(12,)`` for the planar ``joints`` (the default) or ``(18,)`` for
    :data:`~uuv_msgs_py.layout.JOINT_NAMES_3D`; rejects other names, lengths, NaN, ``r <= 0``."""
    _check_joint_names(msg.name, "state", joints)
    n = len(joints)
    x = np.concatenate([
        _finite(msg.position, "state position", n),
        _finite(msg.velocity, "state velocity", n),
        _finite(msg.effort, "state effort", n),
    ])
    if x[1] <= 0.0:
        raise MessageError(f"state: tether radius r must be > 0, got {x[1]}")
    return from_stamp(msg.header.stamp), x


def command_to_msg(u: np.ndarray, t_s: float) -> JointState:
    """Input ``u (4,)`` [N] -> JointState (effort), in the frame of the state it answers.

    The mode that made it is on the node's status and ``/diagnostics`` when
    it changes (:func:`mode_msg`), not in the command.
    """
    msg = JointState()
    msg.header.stamp = to_stamp(t_s)
    msg.header.frame_id = FRAME
    msg.name = list(JOINT_NAMES)
    msg.effort = np.asarray(u, dtype=float).tolist()
    return msg


def _stamped_effort(msg: JointState, what: str) -> tuple[float, np.ndarray]:
    """``(stamp [s], effort (4,))`` of a JointState over the joints; a :class:`MessageError` otherwise."""
    try:
        names, effort, t = msg.name, msg.effort, from_stamp(msg.header.stamp)
    except (AttributeError, TypeError) as exc:
        raise MessageError(f"{what}: not a JointState ({exc})") from None
    _check_joint_names(names, what)
    return t, _finite(effort, f"{what} effort", N_JOINT)


def msg_to_command(msg: JointState) -> tuple[float, np.ndarray]:
    return _stamped_effort(msg, "command")


def integral_to_msg(integral_n: np.ndarray, t_s: float) -> JointState:
    """The feedback law's integral ``F_I (4,)`` [N] with which the state stamped ``t_s`` was answered (effort)."""
    return command_to_msg(integral_n, t_s)


def msg_to_integral(msg: JointState) -> tuple[float, np.ndarray]:
    """``(stamp [s], F_I (4,) [N])`` of :func:`integral_to_msg`; a :class:`MessageError` says what is wrong."""
    return _stamped_effort(msg, "feedback integral")


# -- plan ------------------------------------------------------------------------
def plan_to_msg(plan: Plan) -> JointTrajectory:
    """Plan -> JointTrajectory: ``S + 1`` points; effort of point k is ``u_k`` (the last repeats).

    Header stamp = plan start (``t0_s``); ``time_from_start`` = ``k dt``. The
    nominal force states are not carried: the feedback has no force gain. A 3D plan
    (``Plan.model_kind``) names the six joints :data:`~uuv_msgs_py.layout.JOINT_NAMES_3D`.
    """
    joints = JOINT_NAMES_3D if plan.model_kind == "3d" else JOINT_NAMES
    n = len(joints)
    msg = JointTrajectory()
    msg.header.stamp = to_stamp(plan.t0_s)
    msg.header.frame_id = FRAME
    msg.joint_names = list(joints)
    for k in range(plan.steps + 1):
        pt = JointTrajectoryPoint()
        pt.positions = plan.nominal[k, 0:n].tolist()
        pt.velocities = plan.nominal[k, n:2 * n].tolist()
        pt.effort = plan.u[min(k, plan.steps - 1)].tolist()
        pt.time_from_start = to_duration(k * plan.dt_s)
        msg.points.append(pt)
    return msg


# Plans are bounded: no plan may hold more points than an hour at 20 Hz, nor leave the physical
# workspace (the feedback would command toward it, and a 10^5-point plan stalled the loop for 5 s).
MAX_PLAN_POINTS = 72_001
# ... and no serialized plan may be larger than its most points can take: each point holds at most four
# 4-vectors (4-byte length + 4 doubles) and a time (8 bytes); the header and joint names well under 1 KiB.
# A larger payload is refused before it is deserialized (10^5 points took 1.3 s to deserialize).
MAX_PLAN_BYTES = 1024 + MAX_PLAN_POINTS * (4 * (4 + 4 * 8) + 8)
PLAN_LIMITS = {"positions": (math.pi, 200.0, 200.0, 1000.0),  # |theta| [rad], r, l [m] (tether), |X| [m]
               "velocities": (10.0, 20.0, 20.0, 20.0),  # [rad/s, m/s]
               "effort": (1e5, 1e5, 1e5, 1e5)}  # [N]
#: a 3D plan's: phi as theta, Y as X
PLAN_LIMITS_3D = {field: (*limits, limits[0], limits[3]) for field, limits in PLAN_LIMITS.items()}


def max_plan_bytes(joints: tuple = JOINT_NAMES) -> int:
    """:data:`MAX_PLAN_BYTES` of a plan of ``joints`` (a 3D plan's points hold 6-vectors)."""
    n = len(joints)
    return 1024 + MAX_PLAN_POINTS * (4 * (4 + n * 8) + 8)


def raw_to_plan(raw: bytes, joints: tuple = JOINT_NAMES) -> Plan:
    """A serialized ``JointTrajectory`` -> Plan (:func:`msg_to_plan`), refusing one larger than
    ``MAX_PLAN_BYTES`` (a 3D plan's: :func:`max_plan_bytes`) before paying for its deserialization;
    a :class:`MessageError` says why."""
    from rclpy.serialization import deserialize_message

    limit = MAX_PLAN_BYTES if joints == JOINT_NAMES else max_plan_bytes(joints)
    if len(raw) > limit:
        raise MessageError(f"plan: {len(raw)} bytes, more than {MAX_PLAN_POINTS} points can take ({limit})")
    try:
        msg = deserialize_message(raw, JointTrajectory)
    except Exception as exc:  # noqa: BLE001 - rclpy raises its own kinds for corrupt CDR
        raise MessageError(f"plan: does not deserialize ({exc})") from None
    return msg_to_plan(msg, joints=joints)


def msg_to_plan(msg: JointTrajectory, dt_tolerance_s: float = 1e-6, joints: tuple = JOINT_NAMES) -> Plan:
    """JointTrajectory -> Plan, following JointTrajectoryController's rules; ``joints``: the planar
    model's (the default) or :data:`~uuv_msgs_py.layout.JOINT_NAMES_3D` for a 3D plan.

    Rejects: wrong joint names; fewer than 2 or more than ``MAX_PLAN_POINTS``
    points; wrong vector lengths; NaN/inf; values outside ``PLAN_LIMITS``
    (``PLAN_LIMITS_3D``); ``time_from_start`` not strictly increasing; unevenly
    spaced points (the plan is a zero-order-hold grid).
    """
    _check_joint_names(msg.joint_names, "plan", joints)
    n = len(joints)
    limits = PLAN_LIMITS if joints == JOINT_NAMES else PLAN_LIMITS_3D
    points = msg.points
    if len(points) < 2:
        raise MessageError(f"plan: needs at least 2 points, got {len(points)}")
    if len(points) > MAX_PLAN_POINTS:
        raise MessageError(f"plan: at most {MAX_PLAN_POINTS} points, got {len(points)}")
    times = np.array([from_duration(p.time_from_start) for p in points])
    if not np.all(np.diff(times) > 0.0):
        k = int(np.argmin(np.diff(times)))
        raise MessageError(f"plan: time_from_start must increase strictly (point {k + 1}: {times[k + 1]} <= {times[k]})")
    dts = np.diff(times)
    dt = round(float(dts.mean()), 9)  # stamps have ns resolution
    if np.max(np.abs(dts - dt)) > dt_tolerance_s + 1e-9 * dt:
        raise MessageError("plan: points must be evenly spaced in time")
    nominal = np.zeros((len(points), 3 * n))
    u = np.zeros((len(points) - 1, n))
    for k, p in enumerate(points):
        nominal[k, 0:n] = _finite(p.positions, f"plan point {k} positions", n)
        nominal[k, n:2 * n] = _finite(p.velocities, f"plan point {k} velocities", n)
        effort = _finite(p.effort, f"plan point {k} effort", n)
        if k < len(points) - 1:
            u[k] = effort
    if np.any(nominal[:, 1] <= 0.0):
        raise MessageError("plan: nominal tether radius r must be > 0")
    for field, values in (("positions", nominal[:, 0:n]), ("velocities", nominal[:, n:2 * n]), ("effort", u)):
        beyond = np.abs(values) > np.array(limits[field])
        if np.any(beyond):
            k, j = (int(i) for i in np.argwhere(beyond)[0])
            raise MessageError(f"plan: point {k} {field}[{joints[j]}] = {values[k, j]:.6g} is beyond "
                               f"{limits[field][j]:g}")
    t0 = from_stamp(msg.header.stamp) + float(times[0])
    return Plan(t0, dt, u, nominal)


# -- diagnostics -------------------------------------------------------------------
LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR}


def diagnostics_msg(name: str, level: str, message: str, values: dict, t_s: float) -> DiagnosticArray:
    """One status of node ``name`` (also its ``hardware_id``); numbers in ``values`` stay parseable numbers."""
    msg = DiagnosticArray()
    msg.header.stamp = to_stamp(t_s)
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message, hardware_id=name)
    status.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    msg.status = [status]
    return msg


def _fmt(v) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


MODE_MESSAGE = "mode"


def mode_msg(name: str, mode: str, t_s: float) -> DiagnosticArray:
    """Node ``name`` commands in ``mode`` from the state at ``t_s`` on (holds are warnings)."""
    return diagnostics_msg(name, "warn" if mode.startswith("hold") else "ok", MODE_MESSAGE, {"mode": mode, "t_s": t_s},
                           t_s)


PLAN_TAKEN_MESSAGE = "plan taken"


def plan_taken_msg(name: str, plan_t0_s: float, t_s: float) -> DiagnosticArray:
    """Node ``name`` flies the plan that starts at ``plan_t0_s`` from the state at ``t_s`` on."""
    return diagnostics_msg(name, "ok", PLAN_TAKEN_MESSAGE, {"plan_t0_s": plan_t0_s, "t_s": t_s}, t_s)


def modes_at(times, changes) -> list[str]:
    """The mode in force at each of ``times``, from ``changes``: ``(t_s, mode)`` sorted by time ('' before any)."""
    import bisect

    stamps = [t for t, _mode in changes]
    return [changes[k - 1][1] if (k := bisect.bisect_right(stamps, float(t) + 1e-9)) else "" for t in times]


# status values a reader takes as numbers (DiagnosticArray values are strings): a status that says
# otherwise is refused whole, as a corrupt message is
STATUS_NUMBERS = frozenset({"t_s", "tick_s", "next_tick_s", "plan_t0_s", "solve_time_s", "late_by_s",
                            "certified_collision_bound", "hull_stop_s", "clearance_m", "wall_s"})
STATUS_COUNTS = frozenset({"slack_onsets", "retensions", "command_timeouts", "states_published", "feedback_dead",
                           "iterations"})


def msg_to_diagnostics(msg: DiagnosticArray) -> list[tuple[str, int, str, dict]]:
    """``(name, level, message, values)`` of each status; a :class:`MessageError` if a value of
    :data:`STATUS_NUMBERS` is not a number or one of :data:`STATUS_COUNTS` not a count."""
    out = []
    for s in msg.status:
        values = {kv.key: kv.value for kv in s.values}
        for key, value in values.items():
            if key in STATUS_NUMBERS or key in STATUS_COUNTS:
                try:
                    number = float(value)
                except ValueError:
                    raise MessageError(f"status {s.name!r}: {key} = {value[:40]!r} is not a number") from None
                if key in STATUS_COUNTS and not (math.isfinite(number) and number >= 0 and number == int(number)):
                    raise MessageError(f"status {s.name!r}: {key} = {value[:40]!r} is not a count")
        out.append((s.name, int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                    s.message, values))
    return out


# -- the planner's lockstep answers ------------------------------------------------------
_NONE_TIME = -1.0  # in the human-readable status, "no such tick / no plan" (DiagnosticArray values are strings)


def tick_answer_values(answer: TickAnswer) -> dict:
    """The answer as key-values of the planner's human-readable status (and the bag's); the lockstep
    handshake itself is the typed :func:`tick_msg` on ``/uuv/planner/tick``."""
    def wire(v):
        return _NONE_TIME if v is None else float(v)

    return {"tick_s": float(answer.tick_s), "next_tick_s": wire(answer.next_tick_s), "plan_t0_s": wire(answer.plan_t0_s)}



MAX_REASON_CHARS = 500  # a tick's reason is cut to this: an exception's text can be long
# The figures a tick message carries beside its answer, in uuv_interfaces/msg/PlannerTick's field order
TICK_FIELDS = ("tick_s", "next_tick_s", "plan_t0_s", "solve_time_s", "iterations", "cvar_m",
               "terminal_mean_sq_error_m2", "feasible", "certified_collision_bound")


def tick_msg(answer: TickAnswer, solve_time_s: float = math.nan, iterations: int = 0,
             cvar_m: float = math.nan, terminal_mean_sq_error_m2: float = math.nan,
             feasible: bool = False, certified_collision_bound: float = math.nan, status: str = "",
             reason: str = "") -> PlannerTick:
    """A tick's answer and its solve's figures as a ``uuv_interfaces/PlannerTick`` (decoded by
    :func:`msg_to_tick`); NaN = none. ``certified_collision_bound``: the plan's certified
    P(collision) bound, NaN when it was not certified."""
    def none_nan(v):
        return math.nan if v is None else float(v)

    return PlannerTick(header=Header(stamp=to_stamp(answer.tick_s)), tick_s=float(answer.tick_s),
                       next_tick_s=none_nan(answer.next_tick_s), plan_t0_s=none_nan(answer.plan_t0_s),
                       solve_time_s=float(solve_time_s), iterations=_iterations(iterations),
                       cvar_m=float(cvar_m), terminal_mean_sq_error_m2=float(terminal_mean_sq_error_m2),
                       feasible=bool(feasible), certified_collision_bound=float(certified_collision_bound),
                       status=str(status), reason=str(reason)[:MAX_REASON_CHARS])


def _iterations(n) -> int:
    """A solver's iteration count as the message's ``uint32`` (0 when there is none)."""
    n = float(n) if n is not None else 0.0
    return int(min(n, 2**32 - 1)) if math.isfinite(n) and n > 0 else 0


def msg_to_tick(msg: PlannerTick) -> tuple[TickAnswer, dict[str, float]]:
    """The answer and the figures (floats, NaN = none) in a tick message; a :class:`MessageError` if it is not one.
    The outcome's words (``msg.status``, ``msg.reason``) are the message's own strings."""
    if not isinstance(msg, PlannerTick):
        raise MessageError(f"planner tick: expected a uuv_interfaces/PlannerTick, got {type(msg).__name__}")
    values = {k: float(getattr(msg, k)) for k in TICK_FIELDS}
    if not math.isfinite(values["tick_s"]):
        raise MessageError(f"planner tick: the tick answered must be a time, got {values['tick_s']}")
    try:
        answer = TickAnswer(*(None if math.isnan(values[k]) else values[k]
                              for k in ("tick_s", "next_tick_s", "plan_t0_s")))
    except (TypeError, ValueError) as exc:
        raise MessageError(f"planner tick: bad answer {values!r}: {exc}") from None
    return answer, values


def heartbeat_msg(t_s: float, who: str) -> Header:
    """``who`` is at work on the state stamped ``t_s`` (``topics.PLANNER_HEARTBEAT``, ``FEEDBACK_HEARTBEAT``)."""
    return Header(stamp=to_stamp(t_s), frame_id=who)


def msg_to_heartbeat(msg: Header) -> float:
    """The stamp [s] of the state a heartbeat is about; a :class:`MessageError` if it is not one."""
    if not isinstance(msg, Header):
        raise MessageError(f"heartbeat: expected a std_msgs/Header, got {type(msg).__name__}")
    return from_stamp(msg.stamp)


# -- obstacles ------------------------------------------------------------------------
def obstacle_estimate_msg(est: ObstacleEstimate, t_s: float) -> ObstacleEstimateMsg:
    """The estimate as a ``uuv_interfaces/ObstacleEstimate`` stamped ``t_s`` (decoded by
    :func:`msg_to_obstacle_estimate`)."""
    msg = ObstacleEstimateMsg(position_halfwidth_m=float(est.position_halfwidth_m), size_rel=float(est.size_rel),
                              next_update_s=float(est.next_update_s))
    msg.header.stamp, msg.header.frame_id = to_stamp(t_s), FRAME
    msg.obstacles = [Obstacle(x_m=float(x), depth_m=float(d), radius_m=float(a))
                     for x, d, a in np.asarray(est.obstacles, dtype=float).reshape(-1, 3)]
    return msg


def msg_to_obstacle_estimate(msg: ObstacleEstimateMsg) -> tuple[float, ObstacleEstimate]:
    """``(stamp [s], estimate)`` of :func:`obstacle_estimate_msg`; a :class:`MessageError` says what is wrong."""
    if not isinstance(msg, ObstacleEstimateMsg):
        raise MessageError(f"obstacle estimate: expected a uuv_interfaces/ObstacleEstimate, got {type(msg).__name__}")
    if not msg.obstacles:
        raise MessageError("obstacle estimate: no obstacles")
    rows = np.array([(o.x_m, o.depth_m, o.radius_m) for o in msg.obstacles], dtype=float)
    if not np.all(np.isfinite(rows)) or np.any(rows[:, 2] <= 0.0):
        raise MessageError("obstacle estimate: non-finite or non-positive values")
    halfwidth, size_rel, next_s = float(msg.position_halfwidth_m), float(msg.size_rel), float(msg.next_update_s)
    if not (halfwidth >= 0.0 and math.isfinite(halfwidth) and 0.0 <= size_rel < 1.0):
        raise MessageError(f"obstacle estimate: uncertainty out of range (halfwidth {halfwidth}, size_rel {size_rel})")
    t = from_stamp(msg.header.stamp)
    if math.isnan(next_s) or next_s == -math.inf or (math.isfinite(next_s) and next_s <= t):
        raise MessageError(f"obstacle estimate: next update at {next_s} s is not after its stamp {t} s")
    return t, ObstacleEstimate(rows, halfwidth, size_rel, next_s)


def obstacle_estimate_markers(est: ObstacleEstimate, t_s: float) -> MarkerArray:
    """The estimate drawn (view only: ``topics.OBSTACLE_MARKERS``). Per obstacle ``k`` (frame ``world``,
    z = -depth): ns ``estimate``, a SPHERE of the estimated size at the estimated centre, shown
    until the next estimate; ns ``estimate_uncertainty``, a CUBE, the square of the x-z plane the
    true centre lies in; ns ``estimate_bound``, a SPHERE, the largest the obstacle can be."""
    arr = MarkerArray()
    in_force = est.next_update_s - t_s if math.isfinite(est.next_update_s) else 0.0
    for k, (x, d, a) in enumerate(np.asarray(est.obstacles).reshape(-1, 3)):
        centre = Point(x=float(x), y=0.0, z=-float(d))
        m = _marker("estimate", k, Marker.SPHERE, t_s, (0.2, 0.4, 1.0, 0.35))
        m.pose.position = centre
        m.scale.x = m.scale.y = m.scale.z = 2.0 * float(a)
        m.lifetime = to_duration(max(in_force, 0.0))
        box = _marker("estimate_uncertainty", k, Marker.CUBE, t_s, (1.0, 0.3, 0.2, 0.15))
        box.pose.position = centre
        box.scale.x = box.scale.z = 2.0 * est.position_halfwidth_m
        box.scale.y = 0.02
        box.lifetime = m.lifetime
        bound = _marker("estimate_bound", k, Marker.SPHERE, t_s, (1.0, 0.3, 0.2, 0.12))
        bound.pose.position = centre
        bound.scale.x = bound.scale.y = bound.scale.z = 2.0 * float(a) * (1.0 + est.size_rel)
        bound.lifetime = m.lifetime
        arr.markers += [m, box, bound]
    return arr


def current_msg(current_m_s: float, t_s: float) -> TwistStamped:
    """A current measurement [m/s] along the world's x as ``geometry_msgs/TwistStamped`` (``linear.x``)."""
    msg = TwistStamped()
    msg.header.stamp = to_stamp(t_s)
    msg.header.frame_id = FRAME
    msg.twist.linear.x = float(current_m_s)
    return msg


def msg_to_current(msg: TwistStamped) -> tuple[float, float]:
    """``(stamp [s], current [m/s])`` of :func:`current_msg`; a :class:`MessageError` says what is wrong."""
    try:
        value, t = float(msg.twist.linear.x), from_stamp(msg.header.stamp)
        frame = msg.header.frame_id
    except (AttributeError, TypeError, ValueError) as exc:
        raise MessageError(f"current: not a TwistStamped ({exc})") from None
    if frame != FRAME:
        raise MessageError(f"current: frame {frame!r}, expected {FRAME!r}")
    if not (math.isfinite(value) and abs(value) <= 5.0) or not math.isfinite(t):
        raise MessageError(f"current: {value!r} m/s is not a finite speed within 5 m/s")
    return t, value


def plan_samples_markers(samples_y: np.ndarray, t_s: float) -> MarkerArray:
    """The plan's N sampled closed-loop UUV paths ``(N, T, 3)`` rows ``(x, d, X)``: the tube, one LINE_STRIP each."""
    arr = MarkerArray()
    clear = Marker()
    clear.header.stamp = to_stamp(t_s)
    clear.header.frame_id = FRAME
    clear.action = Marker.DELETEALL
    arr.markers.append(clear)
    for k, path in enumerate(np.asarray(samples_y)):
        m = _marker("plan_samples", k, Marker.LINE_STRIP, t_s, (0.3, 0.8, 0.4, 0.45))
        m.scale.x = 0.02
        m.points = [Point(x=float(x), y=0.0, z=-float(d)) for x, d, _X in path]
        arr.markers.append(m)
    return arr


# -- visualisation ------------------------------------------------------------------------
def _marker(ns: str, mid: int, mtype: int, t_s: float, rgba) -> Marker:
    m = Marker()
    m.header.stamp = to_stamp(t_s)
    m.header.frame_id = FRAME
    m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color = ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
    return m


def scene_markers(y: np.ndarray, true_obstacles: np.ndarray, t_s: float, heave_m: float = 0.0,
                  current_m_s: float | None = None) -> MarkerArray:
    """Vessel (cube on the surface), UUV (sphere), tether (line) and the true obstacles (spheres);
    in water also the surface at the vessel's heave (a line) and the current at the UUV (an arrow,
    1 m per 0.1 m/s). ``y = (x, d, X)`` with ``d`` below the mean surface."""
    x_uuv, depth, X = (float(v) for v in y)
    heave_m = float(heave_m)
    arr = MarkerArray()
    vessel = _marker("vessel", 0, Marker.CUBE, t_s, (0.9, 0.5, 0.1, 1.0))
    vessel.pose.position = Point(x=X, y=0.0, z=0.2 + heave_m)
    vessel.scale.x, vessel.scale.y, vessel.scale.z = 2.0, 1.0, 0.4
    uuv = _marker("uuv", 0, Marker.SPHERE, t_s, (1.0, 0.9, 0.1, 1.0))
    uuv.pose.position = Point(x=x_uuv, y=0.0, z=-depth)
    uuv.scale.x = uuv.scale.y = uuv.scale.z = 0.4
    tether = _marker("tether", 0, Marker.LINE_STRIP, t_s, (0.8, 0.8, 0.8, 1.0))
    tether.points = [Point(x=X, y=0.0, z=heave_m), Point(x=x_uuv, y=0.0, z=-depth)]
    tether.scale.x = 0.03
    arr.markers = [vessel, uuv, tether]
    if current_m_s is not None:
        surface = _marker("surface", 0, Marker.LINE_STRIP, t_s, (0.3, 0.6, 1.0, 0.8))
        surface.points = [Point(x=X - 15.0, y=0.0, z=heave_m), Point(x=X + 15.0, y=0.0, z=heave_m)]
        surface.scale.x = 0.02
        arrow = _marker("current", 0, Marker.ARROW, t_s, (0.2, 0.8, 1.0, 1.0))
        arrow.points = [Point(x=x_uuv, y=0.0, z=-depth + 0.6),
                        Point(x=x_uuv + 10.0 * float(current_m_s), y=0.0, z=-depth + 0.6)]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.05, 0.15, 0.2  # shaft, head width, head length
        arr.markers += [surface, arrow]
    for k, (x, d, a) in enumerate(np.asarray(true_obstacles).reshape(-1, 3)):
        m = _marker("obstacle_truth", k, Marker.SPHERE, t_s, (0.5, 0.5, 0.5, 0.8))
        m.pose.position = Point(x=float(x), y=0.0, z=-float(d))
        m.scale.x = m.scale.y = m.scale.z = 2.0 * float(a)
        arr.markers.append(m)
    return arr


# -- frames ------------------------------------------------------------------------------
USV_FRAME = "usv"  # the vessel at its pivot (the winch): x along the track, z up; it does not pitch
UUV_FRAME = "uuv"  # the vehicle, z along the tether towards the pivot, x the swing direction (theta increasing backwards)


def _about_y(angle_rad: float) -> Quaternion:
    """The rotation by ``angle_rad`` about the y axis (which points out of the x-z plane of the planar model)."""
    return Quaternion(x=0.0, y=math.sin(0.5 * angle_rad), z=0.0, w=math.cos(0.5 * angle_rad))


def vehicle_transforms(theta_rad: float, r_m: float, X_m: float, heave_m: float, t_s: float) -> TFMessage:
    """``world -> usv -> uuv`` at ``t_s``, from the swing angle, the tether's radius and the vessel's
    position (the state's ``theta``, ``r``, ``X``) and the vessel's heave (up positive).

    ``usv`` is the pivot at ``(X, 0, heave)`` in ``world`` (x along the track, z up = -depth); ``uuv``
    hangs ``r`` below it at angle ``theta``, at ``(-r sin theta, 0, -r cos theta)``, turned by
    ``theta`` about y so that its z axis points along the tether to the pivot: the axes of its radial
    and swing thrusters (``u_r``, ``u_theta``)."""
    theta, r = float(theta_rad), float(r_m)
    return _vessel_and_vehicle((float(X_m), 0.0, float(heave_m)), (-r * math.sin(theta), 0.0, -r * math.cos(theta)),
                               _about_y(theta), t_s)


def _vessel_and_vehicle(usv_xyz, uuv_xyz, uuv_rotation: Quaternion, t_s: float) -> TFMessage:
    """``world -> usv`` at ``usv_xyz`` (unrotated) and ``usv -> uuv`` at ``uuv_xyz``, turned by ``uuv_rotation``."""
    usv = TransformStamped(child_frame_id=USV_FRAME)
    usv.header.stamp, usv.header.frame_id = to_stamp(t_s), FRAME
    t = usv.transform.translation
    t.x, t.y, t.z = usv_xyz
    usv.transform.rotation.w = 1.0
    uuv = TransformStamped(child_frame_id=UUV_FRAME)
    uuv.header.stamp, uuv.header.frame_id = usv.header.stamp, USV_FRAME
    t = uuv.transform.translation
    t.x, t.y, t.z = uuv_xyz
    uuv.transform.rotation = uuv_rotation
    return TFMessage(transforms=[usv, uuv])


def _about_x(angle_rad: float) -> Quaternion:
    return Quaternion(x=math.sin(0.5 * angle_rad), y=0.0, z=0.0, w=math.cos(0.5 * angle_rad))


def _product(a: Quaternion, b: Quaternion) -> Quaternion:
    """The rotation ``a`` after ``b`` (Hamilton product ``a b``)."""
    return Quaternion(w=a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, x=a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                      y=a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, z=a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w)


def vehicle_transforms_3d(theta_rad: float, phi_rad: float, r_m: float, X_m: float, Y_m: float, t_s: float
                          ) -> TFMessage:
    """``world -> usv -> uuv`` of the 3D model (``uuv_sim.model3d``): ``usv`` at ``(X, Y, 0)``; ``uuv`` at
    ``r e_r`` from it, ``(-r sin theta cos phi, r sin phi, -r cos theta cos phi)`` in ``world`` (z up),
    turned by ``R_y(theta) R_x(phi)`` so that its z axis points along the tether to the pivot and its x
    axis against the swing direction ``e_theta``, as the planar :func:`vehicle_transforms` does at
    ``phi = 0``."""
    theta, phi, r = float(theta_rad), float(phi_rad), float(r_m)
    offset = (-r * math.sin(theta) * math.cos(phi), r * math.sin(phi), -r * math.cos(theta) * math.cos(phi))
    return _vessel_and_vehicle((float(X_m), float(Y_m), 0.0), offset, _product(_about_y(theta), _about_x(phi)), t_s)


SECTION_FRAME = "section"  # world turned +90 degrees about x: its x-y plane is the world's x-z plane


def section_transform() -> TFMessage:
    """``world -> section`` (static): a 3D panel displaying ``section`` shows the planar model's x-z
    plane as its ground plane, where Foxglove's publish tools click (uuv_msgs_py.live_view)."""
    tf = TransformStamped(child_frame_id=SECTION_FRAME)
    tf.header.frame_id = FRAME
    half = math.sqrt(0.5)
    tf.transform.rotation = Quaternion(x=half, y=0.0, z=0.0, w=half)
    return TFMessage(transforms=[tf])


def section_to_world(point) -> tuple[float, float, float]:
    """A point of :data:`SECTION_FRAME` in ``world``, by :func:`section_transform`'s rotation:
    ``(x, y, z) -> (x, -z, y)``."""
    x, y, z = (float(v) for v in point)
    return x, -z, y


def odometry_msg(position_m, velocity_m_s, angle_rad: float, angle_rate_rad_s: float, child_frame: str,
                 t_s: float) -> Odometry:
    """A body's pose and twist (REP 105): position ``(x, z)`` in ``world`` [m] (z up = -depth), its
    velocity ``(x_dot, z_dot)`` in ``world`` [m/s], turned about y by ``angle_rad`` (rate
    ``angle_rate_rad_s``); the twist is expressed in ``child_frame``, as Odometry's convention has it."""
    msg = Odometry(child_frame_id=child_frame)
    msg.header.stamp, msg.header.frame_id = to_stamp(t_s), FRAME
    (px, pz), (vx, vz), a = (float(v) for v in position_m), (float(v) for v in velocity_m_s), float(angle_rad)
    msg.pose.pose.position.x, msg.pose.pose.position.z = px, pz
    msg.pose.pose.orientation = _about_y(a)
    # the world velocity in the body's axes: R_y(a)^T v
    msg.twist.twist.linear.x = math.cos(a) * vx - math.sin(a) * vz
    msg.twist.twist.linear.z = math.sin(a) * vx + math.cos(a) * vz
    msg.twist.twist.angular.y = float(angle_rate_rad_s)
    return msg


def path_msg(outputs: np.ndarray, t_s: float) -> Path:
    """Nominal UUV path ``(T, 3)`` rows ``(x, d, X)`` -> nav_msgs/Path in the x-z plane."""
    msg = Path()
    msg.header.stamp = to_stamp(t_s)
    msg.header.frame_id = FRAME
    for x, d, _ in np.asarray(outputs):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position = Point(x=float(x), y=0.0, z=-float(d))
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def json_msg(info: dict) -> String:
    """A JSON document (finite numbers only) in a ``std_msgs/String``: the mission and the world."""
    return String(data=json.dumps(info, allow_nan=False))


def msg_to_json(msg: String, what: str) -> dict:
    """The JSON object in ``msg``; a :class:`MessageError` if it is not one."""
    try:
        value = json.loads(msg.data)
    except (ValueError, TypeError, RecursionError) as exc:
        raise MessageError(f"{what}: not JSON ({exc})") from None
    if not isinstance(value, dict):
        raise MessageError(f"{what}: a JSON object is expected, got {type(value).__name__}")
    return value


def goal_msg(target_y, t_s: float = 0.0) -> PointStamped:
    """A goal ``(x, d, X)`` as a point in the world frame (z up = -depth; the vessel goes above it)."""
    msg = PointStamped()
    msg.header.stamp = to_stamp(t_s)
    msg.header.frame_id = FRAME
    msg.point = Point(x=float(target_y[0]), y=0.0, z=-float(target_y[1]))
    return msg


def msg_to_goal(msg: PointStamped) -> tuple[float, float, float]:
    """The target ``(x, d, X = x)`` of a goal; a :class:`MessageError` for another frame or a non-finite point."""
    if msg.header.frame_id not in (FRAME, ""):
        raise MessageError(f"goal: frame {msg.header.frame_id!r}, expected {FRAME!r}")
    x, y, z = msg.point.x, msg.point.y, msg.point.z
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise MessageError(f"goal: point ({x}, {y}, {z}) is not finite")
    if y != 0.0:
        raise MessageError(f"goal: the motion is in the x-z plane, got y = {y}")
    return (float(x), float(-z), float(x))
