"""uuv_mission_node: owns the mission, publishes it latched, and takes new goals.

The mission comes from ``mission_file`` (a YAML file, see
:mod:`uuv_bringup.missions`) or, without one, from the generator's ``seed``
flown by ``method`` at ``eps``. It is published on ``/uuv/mission`` and every
other node builds from it.

A goal on ``/uuv/goal`` (``geometry_msgs/PointStamped`` in ``world``, z up =
-depth) starts a new leg from the next measured state: same world, model,
method and gains, the new target, arrival after the docs/design.md §2 horizon for that
distance. The node listens to ``/uuv/state`` only while a goal waits for its
start (the 200 Hz stream would otherwise cost the loop about a fifth of its
speed in one process). A goal that is not finite, above the surface, below the seabed,
beyond the tether (``max_tether_m``), inside an obstacle, or out of reach in a leg of at most
``MAX_LEG_S`` at the actuators' limits is refused, with the reason on ``/uuv/mission/status``
and in the log; the mission in force stays, so the vehicle goes on with its
plan or keeps its hold.
"""
from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import dataclass, field

from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from uuv_msgs_py import convert, topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import run_node, stamp_guard, state_in_stream

from uuv_sim.mission import Mission, for_graph, goal_problem, state_window_s
from uuv_sim.model import output_map
from uuv_sim.uncertainty import PAPER_ALPHA

from uuv_planner import methods

from . import missions


@dataclass(frozen=True)
class MissionNodeConfig:
    """Mission node settings.

    Attributes:
        mission_file: a mission YAML; empty: the seeded mission of seed, method and eps.
        seed: scenario seed of the generator (docs/design.md §2) (without mission_file).
        method: a method of the registry (without mission_file).
        eps: relative model uncertainty (without mission_file).
        current_m_s: surface current of the seeded mission [m/s] (without mission_file).
        waves_m: wave amplitude of the seeded mission [m] (without mission_file).
        alpha: the seeded mission's CVaR level (``Mission.alpha``; without mission_file) [-].
    """

    mission_file: str = ""
    seed: int = field(default=17, metadata={"range": (0, 2**31 - 1)})
    method: str = methods.DEFAULT
    eps: float = field(default=0.2, metadata={"range": (0.0, 0.99)})
    current_m_s: float = field(default=0.0, metadata={"range": (0.0, 1.0)})
    waves_m: float = field(default=0.0, metadata={"range": (0.0, 1.0)})
    alpha: float = field(default=PAPER_ALPHA, metadata={"range": (1e-4, 1.0)})


GOAL_STATE_TIMEOUT_S = 5.0  # a goal waits this long (wall) for the state its leg starts from


def load_mission(cfg: MissionNodeConfig) -> Mission:
    if cfg.mission_file:
        return for_graph(missions.load(cfg.mission_file))
    return missions.seeded(cfg.seed, cfg.method, cfg.eps, cfg.current_m_s, cfg.waves_m, cfg.alpha)


class MissionNode(Node):
    CONFIGS = (MissionNodeConfig,)  # its parameters (``--help`` lists them)
    PUBLISHES = (topics.MISSION, topics.MISSION_STATUS, topics.DIAGNOSTICS)

    def __init__(self, **kwargs):
        super().__init__("uuv_mission", **kwargs)
        self.cfg = declare_config(self, MissionNodeConfig)
        self.mission = load_mission(self.cfg)
        self._pub_mission = topics.publisher(self, String, topics.MISSION)
        self._pub_status = topics.StatusPublisher(self, topics.MISSION_STATUS)
        self._pending: tuple | None = None  # (target, wall time) of a goal waiting for a state
        self._state_sub = None
        topics.subscription(self, PointStamped, topics.GOAL, self._on_goal)
        topics.wall_timer(self, 0.1, self._check_pending)
        self.refused: deque[str] = deque(maxlen=100)  # the latest refusals (a goal flood grows nothing)
        self.implausible_states = 0  # states a pending goal passed over: stamped outside the mission's time
        self._last_t_s = 0.0
        self._guard_to_leg()
        self._publish("ok", f"leg {self.mission.leg}: {self.mission.name or 'mission'}", 0.0)

    def _guard_to_leg(self) -> None:
        """A leg starts from a state of the leg in force: from its start to its arrival and the longest dwell."""
        earliest, latest = state_window_s(self.mission)
        stamp_guard(self).limit_to(max(earliest, self.mission.start_s - 1e-9), latest)

    def _publish(self, level: str, message: str, t_s: float) -> None:
        self._pub_mission.publish(convert.json_msg(self.mission.to_dict()))
        self._status(level, message, t_s)

    def _status(self, level: str, message: str, t_s: float) -> None:
        sc = self.mission.scenario
        self._pub_status.publish(convert.diagnostics_msg("uuv_mission", level, message, {
            "leg": self.mission.leg, "method": self.mission.method, "target_y": list(sc.target_y),
            "t_f_s": sc.t_f_s}, t_s))

    def _refuse(self, reason: str) -> None:
        self.refused.append(reason)
        self.get_logger().error(f"refused goal: {reason}; the mission in force stays")
        self._status("warn", f"refused goal: {reason}", self._last_t_s)

    def _on_goal(self, msg: PointStamped) -> None:
        """Check the goal now; it becomes the next leg at the next measured state (never raises)."""
        try:
            target = convert.msg_to_goal(msg)
            reason = goal_problem(target, self.mission.scenario.obstacles, self.mission.terminal,
                                  self.mission.model)
            if reason:
                raise ValueError(f"target {reason}")
        except ValueError as exc:  # MessageError is one
            self._refuse(str(exc))
            return
        self._pending = (target, time.monotonic())  # a newer goal replaces one still waiting
        if self._state_sub is None:
            stamp_guard(self).forget()  # it was away from the stream since the last goal
            # raw: only the one state a leg starts from is decoded
            self._state_sub = topics.subscription(self, JointState, topics.STATE, self._on_state, raw=True)

    def _on_state(self, raw: bytes) -> None:
        if self._pending is None:
            return
        target, _since = self._pending
        try:
            t, x = convert.msg_to_state(deserialize_message(raw, JointState))
        except ValueError as exc:
            self._pending = None
            self._refuse(str(exc))
            return
        if not state_in_stream(self, t):
            # not a state of this leg's time (a forged 1e6 s stamp once moved the mission there), or one
            # far from the stream's: the goal waits for one that is, or times out
            self.implausible_states += 1
            return
        self._pending = None  # the timer drops the subscription (not from inside its own callback)
        try:
            self._last_t_s = t
            mission = missions.checked(self.mission.with_goal(tuple(float(v) for v in output_map(x)), target, t))
        except ValueError as exc:
            self._refuse(str(exc))
            return
        self.mission = mission
        self._guard_to_leg()
        self.get_logger().info(f"goal accepted: leg {mission.leg} from t = {t:.2f} s to "
                               f"{tuple(round(v, 3) for v in target)} by t = {mission.scenario.t_f_s:.2f} s")
        self._publish("ok", f"leg {mission.leg}: goal accepted", t)

    def _check_pending(self) -> None:
        if self._pending is not None and time.monotonic() - self._pending[1] > GOAL_STATE_TIMEOUT_S:
            self._pending = None
            self._refuse(f"no measured state within {GOAL_STATE_TIMEOUT_S} s to start the leg from")
        if self._pending is None:
            self._stop_listening()

    def _stop_listening(self) -> None:
        if self._state_sub is not None:
            self.destroy_subscription(self._state_sub)
            self._state_sub = None


def main(args=None) -> int:
    return run_node("uuv_mission_node", MissionNode, args)


if __name__ == "__main__":
    sys.exit(main())
