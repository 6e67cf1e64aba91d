"""``main()`` of every node: init, build, report bad parameters, spin, shut down cleanly."""
from __future__ import annotations

import os
import sys
from typing import Callable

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
