"""uuv_recorder: record every topic of the graph into an MCAP bag (``--ros-args -p bag:=DIR``).

With ``expect_publishers`` (topics), it publishes a latched "ready" on
``/uuv/recorder/status`` once each of them has a publisher matched to it, so
that a simulator gated on it (``wait_for_recorder``) starts only when nothing
it and its peers publish can be missed. Under load, DDS discovery between
one pair of processes was seen to take longer than a whole mission.

SIGINT and SIGTERM close the bag cleanly (summary, footer, metadata.yaml).
After a hard kill, the chunks flushed so far are still readable with the
``mcap`` library (:func:`uuv_msgs_py.bag.read_mcap_messages`).
"""
from __future__ import annotations

import os
import signal
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from . import convert, topics
from .bag import Recorder
from .executors import make_executor, spin_until
from .runner import keep_discovery_local, usage, wants_help


class RecorderNode(Node):
    PARAMETER_HELP = ("bag (string, required): output bag folder; must not exist",
                      "flush_period_s (double, default 0.5): close the MCAP chunk and flush this often [wall s]",
                      "expect_publishers (string[], default []): announce ready once each has a publisher matched",
                      "foxglove_port (int, default 0, in [0, 65535]): serve every topic to Foxglove on this "
                      "WebSocket port; 0: no live view",
                      "use_sim_time (bool): stamp messages with /clock (the launcher sets it)")

    def __init__(self, **kwargs):
        super().__init__("uuv_recorder", **kwargs)
        path = self.declare_parameter("bag", "", ParameterDescriptor(description="output bag folder (must not exist)")).value
        flush = self.declare_parameter("flush_period_s", 0.5, ParameterDescriptor(
            description="close the MCAP chunk and flush this often [wall s]")).value
        port = self.declare_parameter("foxglove_port", 0, ParameterDescriptor(
            description="also serve every topic to Foxglove on this WebSocket port; 0: no live view",
            integer_range=[IntegerRange(from_value=0, to_value=65535, step=1)])).value
        expected = self.declare_parameter("expect_publishers", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="announce ready once each of these topics has a publisher matched")).value
        if not path:
            raise ValueError("parameter 'bag' (output folder) is required")
        self.expected = list(expected or [])
        unknown = [t for t in self.expected if t not in topics.TOPIC_TYPES]
        if unknown:
            raise ValueError(f"expect_publishers names topics that are not recorded: {unknown}")
        self.live_view = None
        if port:
            from .live_view import LiveView

            # channels named as the graph names its topics (namespace and remaps applied), like the bag
            self.live_view = LiveView({self.resolve_topic_name(t): ty for t, ty in topics.TOPIC_TYPES.items()}, port)
            self.get_logger().info(f"live view: Foxglove, open ws://127.0.0.1:{self.live_view.port}")
        self.recorder = Recorder(self, path, flush_period_s=flush, live_view=self.live_view)
        self.ready = False
        self._pub_status = topics.publisher(self, DiagnosticArray, topics.RECORDER_STATUS)
        self._ready_timer = topics.wall_timer(self, 0.02, self._check_ready)
        self.get_logger().info(f"recording to {path}")

    def _check_ready(self) -> None:
        if self.recorder.unmatched(self.expected):
            return
        self.ready = True
        self._ready_timer.cancel()
        self._pub_status.publish(convert.diagnostics_msg(
            "uuv_recorder", "ok", "ready", {"bag": str(self.recorder.path), "matched_topics": len(self.expected)}, 0.0))


def main(args=None) -> int:
    if wants_help(args if args is not None else sys.argv):
        print(usage("uuv_recorder", RecorderNode))
        return 0
    keep_discovery_local()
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
        if node.live_view is not None:
            node.live_view.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
