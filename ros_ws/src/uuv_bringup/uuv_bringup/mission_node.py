"""uuv_mission_node: owns the mission, publishes it latched, and takes new goals.

The mission comes from ``mission_file`` (a YAML file, see
:mod:`uuv_bringup.missions`) or, without one, from the generator's ``seed``
flown by ``method`` at ``eps``. It is published on ``/uuv/mission`` and every
other node builds from it.

A goal on ``/uuv/goal`` (``geometry_msgs/PointStamped`` in ``world``, z up =
-depth) starts a new leg from the latest measured state: same world, model,
method and gains, the new target, arrival after the SPEC §2 horizon for that
distance. A goal that is not finite, above the surface, below the seabed or
inside an obstacle is refused, with the reason on ``/uuv/mission/status``
and in the log; the mission in force stays, so the vehicle goes on with its
plan or keeps its hold.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from uuv_msgs_py import convert, topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import run_node

from uuv_sim import mission_topic
from uuv_sim.mission import Mission, goal_problem
from uuv_sim.model import output_map

from uuv_planner import methods

from . import missions


@dataclass(frozen=True)
class MissionNodeConfig:
    """Mission node settings.

    Attributes:
        mission_file: a mission YAML; empty: the seeded mission of seed, method and eps.
        seed: scenario seed of the SPEC §2 generator (without mission_file).
        method: a method of the registry (without mission_file).
        eps: relative model uncertainty (without mission_file).
    """

    mission_file: str = ""
    seed: int = field(default=17, metadata={"range": (0, 2**31 - 1)})
    method: str = methods.DEFAULT
    eps: float = field(default=0.2, metadata={"range": (0.0, 0.99)})


def load_mission(cfg: MissionNodeConfig) -> Mission:
    return missions.load(cfg.mission_file) if cfg.mission_file else missions.seeded(cfg.seed, cfg.method, cfg.eps)


class MissionNode(Node):
    PUBLISHES = (topics.MISSION, topics.MISSION_STATUS)

    def __init__(self, **kwargs):
        super().__init__("uuv_mission", **kwargs)
        self.cfg = declare_config(self, MissionNodeConfig)
        self.mission = load_mission(self.cfg)
        self._pub_mission = topics.publisher(self, String, topics.MISSION)
        self._pub_status = topics.publisher(self, DiagnosticArray, topics.MISSION_STATUS)
        self._last_state: bytes | None = None
        # raw: a state is decoded only when a goal needs it
        topics.subscription(self, JointState, topics.STATE, self._on_state, raw=True)
        topics.subscription(self, PointStamped, topics.GOAL, self._on_goal)
        self.refused: list[str] = []
        self._publish("ok", f"leg {self.mission.leg}: {self.mission.name or 'mission'}", 0.0)

    def _publish(self, level: str, message: str, t_s: float) -> None:
        self._pub_mission.publish(mission_topic.mission_to_msg(self.mission))
        self._status(level, message, t_s)

    def _status(self, level: str, message: str, t_s: float) -> None:
        sc = self.mission.scenario
        self._pub_status.publish(convert.diagnostics_msg("uuv_mission", level, message, {
            "leg": self.mission.leg, "method": self.mission.method, "target_y": list(sc.target_y),
            "t_f_s": sc.t_f_s}, t_s))

    def _on_state(self, raw: bytes) -> None:
        self._last_state = raw

    def _on_goal(self, msg: PointStamped) -> None:
        """Accept the goal as the next leg, or refuse it and say why (never raises)."""
        try:
            target = convert.msg_to_goal(msg)
            reason = goal_problem(target, self.mission.scenario.obstacles, self.mission.terminal)
            if reason:
                raise ValueError(f"target {reason}")
            if self._last_state is None:
                raise ValueError("no measured state yet to start the leg from")
            t, x = convert.msg_to_state(deserialize_message(self._last_state, JointState))
            mission = missions.checked(self.mission.with_goal(tuple(float(v) for v in output_map(x)), target, t))
        except ValueError as exc:  # MessageError is one
            self.refused.append(str(exc))
            self.get_logger().error(f"refused goal: {exc}; the mission in force stays")
            t_now = convert.raw_header_stamp_s(self._last_state) if self._last_state is not None else 0.0
            self._status("warn", f"refused goal: {exc}", t_now)
            return
        self.mission = mission
        self.get_logger().info(f"goal accepted: leg {mission.leg} from t = {t:.2f} s to "
                               f"{tuple(round(v, 3) for v in target)} by t = {mission.scenario.t_f_s:.2f} s")
        self._publish("ok", f"leg {mission.leg}: goal accepted", t)


def main(args=None) -> int:
    return run_node("uuv_mission_node", MissionNode, args)


if __name__ == "__main__":
    sys.exit(main())
