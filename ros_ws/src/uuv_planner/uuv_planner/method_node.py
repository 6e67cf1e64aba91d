"""uuv_method_node: a state-feedback method of the registry (MPPI, A*+PID+CBF) on the graph.

Each ``/uuv/state`` is answered with one ``/uuv/command`` of the same stamp,
computed by the method's controller (``uuv_planner.methods``, the same
object the Monte Carlo runs) and held over its control period. The method,
its uncertainty and the scenario are the mission's (``/uuv/mission``): the
controller is made from the first mission, and reset for each later leg
(with the leg's start as its time zero). An unusable state is answered with
the gravity trim (``hold:bad-state``), as in the feedback node. The planning
methods (RA-SAA, RA-SAA+FB) run as planner node plus feedback node instead.
"""
from __future__ import annotations

import dataclasses
import sys
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from uuv_msgs_py import topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import LATENCY_WINDOW, answer_state, run_node, stamp_guard, subscribe_json

from uuv_feedback.tracker import HOLD_BAD_STATE
from uuv_sim.mission import Mission, mission_for_graph, state_window_s

from . import methods


@dataclass(frozen=True)
class MethodNodeConfig:
    """Method node settings.

    Attributes:
        control_period_s: the controller's period; its command is held in between [s].
        rng_seed: seed of the controller's own randomness (MPPI's perturbations).
    """

    control_period_s: float = field(default=0.05, metadata={"range": (0.001, 10.0)})
    rng_seed: int = field(default=1, metadata={"range": (0, 2**31 - 1)})


class MethodNode(Node):
    CONFIGS = (MethodNodeConfig,)  # its parameters (``--help`` lists them)
    PUBLISHES = (topics.COMMAND, topics.FEEDBACK_STATUS, topics.DIAGNOSTICS)

    def __init__(self, **kwargs):
        super().__init__("uuv_method", **kwargs)
        self.cfg = declare_config(self, MethodNodeConfig)
        self.rng = np.random.default_rng(self.cfg.rng_seed)
        self.mission: Mission | None = None
        self.controller = None
        self.trim: np.ndarray | None = None
        self._held: np.ndarray | None = None
        self._next_s = 0.0
        self.modes: dict[str, int] = {}
        self.latencies_s: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self._pub_cmd = topics.publisher(self, JointState, topics.COMMAND)
        # it stands in the feedback's place: its mode changes go where the feedback's do
        self.status = topics.StatusPublisher(self, topics.FEEDBACK_STATUS)
        self.mode: str | None = None
        subscribe_json(self, topics.MISSION, mission_for_graph, self._on_mission)

    def _on_mission(self, mission: Mission) -> None:
        method = methods.get(mission.method) if mission.method in methods.REGISTRY else None
        if method is None or method.publishes_plan:
            self.get_logger().error(f"ignored a mission for {mission.method!r}: this node runs the methods "
                                    f"that do not plan ({', '.join(n for n in methods.names() if not methods.get(n).publishes_plan)})")
            return
        first = self.controller is None
        if first or mission.method != self.mission.method:
            self.controller = methods.make_controller(mission.method, mission.eps)
        # the controllers count time from their scenario's start: a leg is a scenario from its start
        leg = dataclasses.replace(mission.scenario, t_f_s=mission.scenario.t_f_s - mission.start_s)
        self.controller.reset(leg, 1, self.rng)
        self.mission, self.trim, self._held = mission, mission.model.gravity_trim(), None
        stamp_guard(self).limit_to(*state_window_s(mission))
        if first:  # ready to answer states: subscribing says so to the simulator
            topics.subscription(self, JointState, topics.STATE, self._on_state)

    def command(self, x: np.ndarray | None, t_s: float) -> tuple[np.ndarray, str]:
        """``(u, mode)`` for the measured state ``x`` at ``t_s`` (``None``: unusable)."""
        if x is None:
            return self.trim.copy(), HOLD_BAD_STATE
        if self._held is None or t_s + 1e-9 >= self._next_s:
            t_leg = t_s - self.mission.start_s
            k = int(round(t_leg / self.cfg.control_period_s))
            u = np.asarray(self.controller.command(k, t_leg, x[None]), dtype=float).reshape(4)
            self._held = u if np.all(np.isfinite(u)) else self.trim.copy()
            self._next_s = t_s + self.cfg.control_period_s
        return self._held, self.mission.method

    def _on_state(self, msg: JointState) -> None:
        answer_state(self, msg, self.command, self._pub_cmd)


def main(args=None) -> int:
    return run_node("uuv_method_node", MethodNode, args)


if __name__ == "__main__":
    sys.exit(main())
