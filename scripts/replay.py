#!/usr/bin/env python3
"""Replay a bag onto the graph with /clock, --rate times faster (for Foxglove, or other nodes).

Example:
    python scripts/replay.py out/bag17 --rate 2.0 --domain-id 42
"""
from __future__ import annotations

import argparse
import math
import os
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag folder")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    ap.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID to publish on")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.rate) and args.rate > 0.0):
        ap.error(f"--rate must be a positive number, got {args.rate}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        ap.error(f"--domain-id must be in 0..232 (the DDS port range allows no more), got {args.domain_id}")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    import rclpy
    from rclpy.node import Node

    from uuv_msgs_py.bag import Player
    from uuv_msgs_py.executors import make_executor, spin_in_thread

    rclpy.init(args=["--ros-args"])
    node = Node("uuv_replay")
    try:
        player = Player(node, args.bag, args.rate)
    except (OSError, ValueError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    executor = make_executor("single")
    executor.add_node(node)
    spinner, stop = spin_in_thread(executor, node.context, "uuv_replay_spin")
    print(f"replaying {len(player.messages)} messages from {args.bag} at x{args.rate}", file=sys.stderr)
    try:
        sent = player.play()
    except KeyboardInterrupt:
        sent = -1
    stop.set()  # the spinner ends before the context does: no thread is left inside rclpy at exit
    spinner.join(timeout=5.0)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    print(f"sent {sent} messages", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
