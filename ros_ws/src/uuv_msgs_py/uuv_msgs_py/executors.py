"""The executors the graph spins on, in one place.

``events`` (default): rclpy's EventsExecutor (``rclpy.experimental``, shipped
with the pinned Jazzy rclpy). It dispatches each message from C++ as it
arrives instead of rebuilding a wait set in Python per wake-up, which took
the lockstep loop from ~6x to ~9x real time here. ``single``: the classic
SingleThreadedExecutor, kept for comparison and as a fallback. (rclpy's
MultiThreadedExecutor ran the 200 Hz loop at ~0.01x real time on 2 cores.)

Both are spun through :func:`spin_until` with a timeout, because the
EventsExecutor's ``spin()`` keeps the GIL while it waits; ``spin_once`` lets
it go.
"""
from __future__ import annotations

import threading
from typing import Callable

EXECUTOR_KINDS = ("events", "single")


def make_executor(kind: str = "events", context=None):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be one of {EXECUTOR_KINDS}, got {kind!r}")


def spin_until(executor, context=None, done: Callable[[], bool] = lambda: False, period_s: float = 0.1) -> None:
    """Spin until ``done()``, the context shuts down, or the executor is shut down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    context = context if context is not None else rclpy.get_default_context()
    try:
        while context.ok() and not done():
            executor.spin_once(timeout_sec=period_s)
    except (ExternalShutdownException, rclpy.exceptions.InvalidHandle):
        pass


def spin_in_thread(executor, context, name: str) -> tuple[threading.Thread, threading.Event]:
    """Spin ``executor`` on a daemon thread until the returned event is set."""
    stop = threading.Event()
    thread = threading.Thread(target=spin_until, args=(executor, context, stop.is_set), name=name, daemon=True)
    thread.start()
    return thread, stop
