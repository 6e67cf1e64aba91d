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
from dataclasses import dataclass, field

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from . import convert, topics
from .bag import Recorder
from .executors import make_executor, spin_until
from .params import declare_config
from .runner import keep_discovery_local, usage, wants_help


@dataclass(frozen=True)
class RecorderConfig:
    """The recorder's settings (read at start-up; a running recorder refuses changes).

    Attributes:
        bag: output bag folder; required, and must not exist.
        flush_period_s: close the MCAP chunk and flush this often: at most this much is lost
            to a hard kill [wall s].
        foxglove_port: serve every topic to Foxglove on this WebSocket port; 0: no live view.
    """

    bag: str = ""
    flush_period_s: float = field(default=0.5, metadata={"range": (0.05, 60.0)})
    foxglove_port: int = field(default=0, metadata={"range": (0, 65535)})

    def __post_init__(self) -> None:
        if not self.bag:
            raise ValueError("parameter 'bag' (output folder) is required")
        if not 0.05 <= self.flush_period_s <= 60.0:
            raise ValueError(f"flush_period_s must be in [0.05, 60] s, got {self.flush_period_s}")


class RecorderNode(Node):
    CONFIGS = (RecorderConfig,)
    PARAMETER_HELP = ("expect_publishers (string[], default []): announce ready once each has a publisher matched",
                      "use_sim_time (bool): stamp messages with /clock (the launcher sets it)")

    def __init__(self, **kwargs):
        super().__init__("uuv_recorder", **kwargs)
        # validated before anything is created on disk: a bad value leaves no stray bag folder
        self.cfg = declare_config(self, RecorderConfig)
        path, flush, port = self.cfg.bag, self.cfg.flush_period_s, self.cfg.foxglove_port
        expected = self.declare_parameter("expect_publishers", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="announce ready once each of these topics has a publisher matched", read_only=True)).value
        self.expected = list(expected or [])
        unknown = [t for t in self.expected if t not in topics.TOPIC_TYPES]
        if unknown:
            raise ValueError(f"expect_publishers names topics that are not recorded: {unknown}")
        self.live_view = None
        if port:
            from .live_view import ClientGoals, LiveView

            # a client's goal goes on the graph's goal topic, where the mission node validates it
            self._pub_goal = topics.publisher(self, PointStamped, topics.GOAL)
            goals = ClientGoals(self.resolve_topic_name(topics.GOAL), self._publish_client_goal,
                                self.get_logger().warning)
            # channels named as the graph names its topics (namespace and remaps applied), like the bag
            self.live_view = LiveView({self.resolve_topic_name(t): ty for t, ty in topics.TOPIC_TYPES.items()}, port,
                                      goals=goals)
            self.get_logger().info(f"live view: Foxglove, open ws://127.0.0.1:{self.live_view.port}")
        self.recorder = Recorder(self, path, flush_period_s=flush, live_view=self.live_view)
        self.ready = False
        self._pub_status = topics.publisher(self, DiagnosticArray, topics.RECORDER_STATUS)
        self._ready_timer = topics.wall_timer(self, 0.02, self._check_ready)
        self.get_logger().info(f"recording to {path}")

    def _publish_client_goal(self, frame_id: str, point) -> None:
        msg = PointStamped()
        msg.header.stamp, msg.header.frame_id = self.get_clock().now().to_msg(), frame_id
        msg.point.x, msg.point.y, msg.point.z = point
        self.get_logger().info(f"live view: a client's goal {point} in {frame_id!r}, passed to the mission node")
        self._pub_goal.publish(msg)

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
    except (ValueError, FileExistsError, rclpy.exceptions.ParameterException) as exc:
        print(f"uuv_recorder: bad configuration: {exc}", file=sys.stderr)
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
