"""uuv_recorder: record every topic of the graph into an MCAP bag (``--ros-args -p bag:=DIR``).

SIGINT and SIGTERM close the bag cleanly (summary, footer, metadata.yaml).
After a hard kill, the chunks flushed so far are still readable with the
``mcap`` library (:func:`uuv_msgs_py.bag.read_mcap_messages`).
"""
from __future__ import annotations

import os
import signal
import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from .bag import Recorder
from .executors import make_executor, spin_until


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("uuv_recorder", **kwargs)
        path = self.declare_parameter("bag", "", ParameterDescriptor(description="output bag folder (must not exist)")).value
        flush = self.declare_parameter("flush_period_s", 0.5, ParameterDescriptor(
            description="close the MCAP chunk and flush this often [wall s]")).value
        if not path:
            raise ValueError("parameter 'bag' (output folder) is required")
        self.recorder = Recorder(self, path, flush_period_s=flush)
        self.get_logger().info(f"recording to {path}")


def main(args=None) -> int:
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        node = RecorderNode(parameter_overrides=[rclpy.Parameter("use_sim_time", value=True)])
    except (ValueError, FileExistsError) as exc:
        print(f"uuv_recorder: {exc}", file=sys.stderr)
        rclpy.shutdown()
        return 2
    stop = {"flag": False}

    def on_signal(signum, _frame):
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    executor = make_executor(os.environ.get("UUV_EXECUTOR", "events"))
    executor.add_node(node)
    try:
        spin_until(executor, done=lambda: stop["flag"])
    finally:
        node.recorder.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
