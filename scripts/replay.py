#!/usr/bin/env python3
"""Replay a bag onto the graph with /clock, --rate times faster (for Foxglove, or other nodes).

Example:
    python scripts/replay.py out/bag17 --rate 2.0 --domain-id 42
"""
from __future__ import annotations

import argparse
import os
import sys
import threading


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag folder")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    ap.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID to publish on")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    import rclpy
    from rclpy.node import Node

    from uuv_msgs_py.bag import Player

    rclpy.init(args=["--ros-args"])
    node = Node("uuv_replay")
    player = Player(node, args.bag, args.rate)
    spinner = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spinner.start()
    print(f"replaying {len(player.messages)} messages from {args.bag} at x{args.rate}", file=sys.stderr)
    try:
        sent = player.play()
    except KeyboardInterrupt:
        sent = -1
    node.destroy_node()
    rclpy.try_shutdown()
    print(f"sent {sent} messages", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
