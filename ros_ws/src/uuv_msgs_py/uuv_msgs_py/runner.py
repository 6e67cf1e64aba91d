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
    shutdown. A ValueError or parameter exception at construction is a bad
    configuration: printed, exit code 2.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args if args is not None else sys.argv)
    try:
        node = factory()
    except (ValueError, FileExistsError, FileNotFoundError, rclpy.exceptions.ParameterException) as exc:
        print(f"{name}: bad configuration: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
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
    finally:
        stop = getattr(node, "stop", None)
        if callable(stop):
            stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def answer_state(node, msg, command: Callable, publisher) -> str:
    """Answer one ``/uuv/state`` message with one ``/uuv/command`` of the same stamp; returns the mode.

    ``command(x, t_s) -> (u, mode)`` gets the decoded state, or ``None`` for
    an unusable one (logged here; the command's safe fallback decides). The
    wall latency goes to ``node.latencies_s``, the mode count to ``node.modes``.
    """
    started = time.perf_counter()
    t = convert.from_stamp(msg.header.stamp)
    try:
        _, x = convert.msg_to_state(msg)
    except convert.MessageError as exc:
        node.get_logger().error(f"unusable state at t = {t:.3f} s ({exc}): commanding the safe fallback")
        x = None
    u, mode = command(x, t)
    publisher.publish(convert.command_to_msg(u, t, mode))
    node.latencies_s.append(time.perf_counter() - started)
    node.modes[mode] = node.modes.get(mode, 0) + 1
    return mode
