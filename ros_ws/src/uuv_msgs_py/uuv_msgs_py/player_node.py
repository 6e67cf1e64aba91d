"""uuv_player: republish a bag onto the graph with /clock (``-p bag:=DIR -p rate:=2.0``)."""
from __future__ import annotations

import sys
import threading

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node

from .bag import Player
from .runner import keep_discovery_local, usage, wants_help


class PlayerNode(Node):
    PARAMETER_HELP = ("bag (string, required): the bag folder to play",
                      "rate (double, default 1.0, in [0.01, 1000.0]): playback speed factor")

    def __init__(self, **kwargs):
        super().__init__("uuv_player", **kwargs)
        path = self.declare_parameter("bag", "", ParameterDescriptor(description="bag folder to play")).value
        rate = self.declare_parameter("rate", 1.0, ParameterDescriptor(
            description="playback speed factor", floating_point_range=[
                FloatingPointRange(from_value=0.01, to_value=1000.0, step=0.0)])).value
        if not path:
            raise ValueError("parameter 'bag' is required")
        self.player = Player(self, path, rate)


def main(args=None) -> int:
    if wants_help(args if args is not None else sys.argv):
        print(usage("uuv_player", PlayerNode))
        return 0
    keep_discovery_local()
    rclpy.init(args=args if args is not None else sys.argv)
    try:
        node = PlayerNode()
    except (ValueError, FileNotFoundError) as exc:
        print(f"uuv_player: {exc}", file=sys.stderr)
        rclpy.shutdown()
        return 2
    stop = threading.Event()
    spinner = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spinner.start()
    try:
        sent = node.player.play(stop)
        print(f"uuv_player: sent {sent} messages", file=sys.stderr)
    except KeyboardInterrupt:
        stop.set()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
