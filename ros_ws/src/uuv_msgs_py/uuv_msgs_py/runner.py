"""What every node shares: ``main()`` (init, build, report bad parameters, spin, shut down
cleanly) and the answer to a state (:func:`answer_state`)."""
from __future__ import annotations

import os
import sys
import time
from typing import Callable

from . import convert
from .executors import make_executor, spin_until


def run_node(name: str, factory: Callable, args=None, start: Callable | None = None,
             done: Callable[[object], bool] | None = None) -> int:
    """Run the node made by ``factory()`` on its own executor.

    The executor is :mod:`uuv_msgs_py.executors`' ``events`` one, or the one
    ``$UUV_EXECUTOR`` names (``events`` or ``single``).

    ``start(node)`` runs once the node exists; with ``done(node)`` the loop ends
    when it returns True (and lets the last messages out), else on Ctrl-C or
    shutdown (SIGINT or SIGTERM: rclpy's handlers), quietly even in the middle of
    starting up. A ValueError or parameter exception at construction is a bad
    configuration: printed, exit code 2.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    argv = list(args if args is not None else sys.argv)
    if wants_help(argv):
        print(usage(name, factory))
        return 0
    keep_discovery_local()
    rclpy.init(args=argv)
    try:
        node = factory()
    except (ValueError, FileExistsError, FileNotFoundError, rclpy.exceptions.ParameterException) as exc:
        print(f"{name}: bad configuration: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        rclpy.try_shutdown()
        return 0
    except Exception:
        if rclpy.ok():
            raise
        print(f"{name}: stopped while starting", file=sys.stderr)  # SIGTERM/SIGINT under the constructor
        return 0
    executor = make_executor(os.environ.get("UUV_EXECUTOR", "events"))
    executor.add_node(node)
    try:
        if start is not None:
            start(node)
        spin_until(executor, done=lambda: done is not None and done(node))
        if done is not None and rclpy.ok():
            for _ in range(10):  # let the last messages out
                executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise  # a real failure; one raised because the context shut down under it is the shutdown's
    finally:
        stop = getattr(node, "stop", None)
        if callable(stop):
            stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def keep_discovery_local() -> None:
    """DDS discovery on this machine only, unless the user set ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (docs/design.md §7)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def executable(package: str, name: str):
    """Where ``ros2 run package name`` finds the node: ``<prefix>/lib/<package>/<name>``.

    The prefix is the package's in the ament index (a colcon install, a
    sourced workspace) or, outside one, this Python's (``.venv``: the
    packages' ``setup.cfg`` puts their scripts in ``lib/<package>`` there too).
    A ``FileNotFoundError`` names the places looked in.
    """
    from pathlib import Path

    prefixes = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix

        try:
            prefixes.append(get_package_prefix(package))
        except (PackageNotFoundError, OSError):  # not indexed, or no AMENT_PREFIX_PATH at all
            pass
    except ImportError:
        pass
    prefixes.append(sys.prefix)
    candidates = [Path(prefix) / "lib" / package / name for prefix in prefixes]
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    raise FileNotFoundError(f"no executable {name} of package {package} in {', '.join(map(str, candidates))}")


def usage(name: str, node_class) -> str:
    """``--help`` of a node executable: what it is, and its parameters with types, defaults, ranges and units."""
    from .params import describe

    doc = (sys.modules[node_class.__module__].__doc__ or "").strip()
    lines = [f"usage: ros2 run <package> {name} [--ros-args -p NAME:=VALUE ... | --params-file FILE]", "", doc, "",
             "parameters (read at start; out of range or of the wrong type: exit 2 naming the parameter):"]
    for config in getattr(node_class, "CONFIGS", ()):
        lines.append(f" {config.__name__}:")
        lines += describe(config)
    lines += [f"  {line}" for line in getattr(node_class, "PARAMETER_HELP", ())]
    return "\n".join(lines)


def wants_help(argv) -> bool:
    """``-h``/``--help`` among the executable's own arguments (before ``--ros-args``)."""
    argv = list(argv)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    return "-h" in own or "--help" in own


def subscribe_json(node, topic: str, decode: Callable, on_value: Callable, callback_group=None):
    """Subscribe to a JSON document on ``topic`` (a ``std_msgs/String``): ``on_value(decode(document))``.

    A message that is not JSON, or that ``decode`` refuses (a ``ValueError``),
    is logged with its reason and skipped: the node keeps what it has. The
    mission (``decode = uuv_sim.mission.mission_from_dict``) travels this way.
    """
    from std_msgs.msg import String

    from . import topics

    def callback(msg: String) -> None:
        try:
            value = decode(convert.msg_to_json(msg, topic))
        except ValueError as exc:  # MessageError is one
            node.get_logger().error(f"ignored a message on {topic}: {exc}")
            return
        on_value(value)

    return topics.subscription(node, String, topic, callback, callback_group)


def subscribe_heartbeat(node, topic: str, on_stamp: Callable[[float], None], callback_group=None):
    """Subscribe to a heartbeat on ``topic`` (:func:`convert.heartbeat_msg`): ``on_stamp(t_s)``, the
    stamp of the state its sender is at work on. A message that is not one is logged and skipped."""
    from std_msgs.msg import Header

    from . import topics

    def callback(msg: Header) -> None:
        try:
            t_s = convert.msg_to_heartbeat(msg)
        except convert.MessageError as exc:
            node.get_logger().error(f"ignored a heartbeat on {topic}: {exc}")
            return
        on_stamp(t_s)

    return topics.subscription(node, Header, topic, callback, callback_group)


#: the answers' latencies a node keeps (``node.latencies_s``, a deque): the last ten minutes at 200 Hz
LATENCY_WINDOW = 120_000


def stamp_guard(node):
    """``node``'s :class:`types.StampGuard` (one per node, made on first use)."""
    from .types import StampGuard

    guard = getattr(node, "stamp_guard", None)
    if guard is None:
        guard = node.stamp_guard = StampGuard()
    return guard


def state_in_stream(node, t_s: float) -> bool:
    """Whether a state stamped ``t_s`` belongs to ``node``'s state stream (:class:`types.StampGuard`,
    one per node): a lone stamp far from the others (a forged 1e6 s) is refused and moves nothing."""
    return stamp_guard(node).accept(t_s)


def answer_state(node, msg, command: Callable, publisher, in_stream: bool | None = None) -> str:
    """Answer one ``/uuv/state`` message with one ``/uuv/command`` of the same stamp; returns the mode.

    ``command(x, t_s) -> (u, mode)`` gets the decoded state, or ``None`` for
    an unusable one (logged here; the command's safe fallback decides): one
    that does not decode, or whose stamp is not in the stream
    (:func:`state_in_stream`, checked here unless the caller says ``in_stream``).
    The wall latency goes to ``node.latencies_s``, the mode count to ``node.modes``;
    a change of mode is published on ``node.status`` (a :class:`topics.StatusPublisher`).
    """
    started = time.perf_counter()
    t = convert.from_stamp(msg.header.stamp)
    try:
        _, x = convert.msg_to_state(msg)
    except convert.MessageError as exc:
        node.get_logger().error(f"unusable state at t = {t:.3f} s ({exc}): commanding the safe fallback")
        x = None
    if x is not None and not (state_in_stream(node, t) if in_stream is None else in_stream):
        node.get_logger().error(f"state stamped t = {t:.3f} s is far from the stream's "
                                f"{node.stamp_guard.t_s} s: commanding the safe fallback")
        x = None
    u, mode = command(x, t)
    publisher.publish(convert.command_to_msg(u, t))
    if mode != getattr(node, "mode", None):
        node.mode = mode
        node.status.publish(convert.mode_msg(node.get_name(), mode, t))
    node.latencies_s.append(time.perf_counter() - started)
    node.modes[mode] = node.modes.get(mode, 0) + 1
    return mode
