"""An operator on the graph: goals sent at given simulated times, and the mission node's answers.

``scripts/mission.py --goal T X D`` uses it to send the vehicle on to the next
litter item at sim time T; the tests use it to check that goals are planned
to, and bad ones refused. A goal is a ``geometry_msgs/PointStamped`` on
``/uuv/goal`` like any operator's tool would send (``ros2 topic pub`` included).
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from uuv_msgs_py import convert, topics


class GoalSender(Node):
    """Publishes ``goals[k] = (t_s, target_y)`` once ``/clock`` reaches ``t_s``; ``target_y``
    is ``(x, d)`` or ``(x, d, X)`` [m] (a goal carries x and depth; the vessel goes above it),
    or a ready ``PointStamped`` (to send malformed ones)."""

    def __init__(self, goals, **kwargs):
        super().__init__("uuv_operator", **kwargs)
        self.goals = sorted(goals, key=lambda g: g[0])
        self.sent: list[float] = []
        self.answers: list[tuple[float, int, str]] = []  # (t, level, message) of the mission node
        self._pub = topics.publisher(self, PointStamped, topics.GOAL)
        topics.subscription(self, Clock, topics.CLOCK, self._on_clock)
        topics.subscription(self, DiagnosticArray, topics.MISSION_STATUS, self._on_status)

    def _on_clock(self, msg: Clock) -> None:
        t = convert.from_stamp(msg.clock)
        while self.goals and t + 1e-9 >= self.goals[0][0]:
            t_goal, target = self.goals.pop(0)
            goal = target if isinstance(target, PointStamped) else convert.goal_msg((*target[:2], target[0]), t)
            self._pub.publish(goal)
            self.sent.append(t)
            self.get_logger().info(f"goal sent at t = {t:.2f} s")

    def _on_status(self, msg: DiagnosticArray) -> None:
        for _name, level, message, _values in convert.msg_to_diagnostics(msg):
            self.answers.append((convert.from_stamp(msg.header.stamp), level, message))
