"""uuv_method_node: a state-feedback method of the registry (MPPI, A*+PID+CBF) on the graph.

Each ``/uuv/state`` is answered with one ``/uuv/command`` of the same stamp,
computed by the method's controller (``uuv_planner.methods``, the same
object the Monte Carlo runs) and held over its control period. An unusable
state is answered with the gravity trim (``hold:bad-state``), as in the
feedback node. The planning methods (RA-SAA, RA-SAA+FB) run as planner node
plus feedback node instead.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from uuv_msgs_py import topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import answer_state, run_node

from uuv_feedback.tracker import HOLD_BAD_STATE
from uuv_sim.model import ModelParams
from uuv_sim.scenario import generate

from . import methods


@dataclass(frozen=True)
class MethodNodeConfig:
    """Method node settings.

    Attributes:
        method: a registry method that does not plan (``mppi``, ``astar-pid-cbf``, ...).
        control_period_s: the controller's period; its command is held in between [s].
        seed, eps: scenario seed (SPEC §2) and the uncertainty the method assumes.
    """

    method: str = "mppi"
    control_period_s: float = field(default=0.05, metadata={"range": (0.001, 10.0)})
    seed: int = field(default=17, metadata={"range": (0, 2**31 - 1)})
    eps: float = field(default=0.2, metadata={"range": (0.0, 0.99)})

    def __post_init__(self) -> None:
        if methods.get(self.method).publishes_plan:
            raise ValueError(f"method {self.method!r} plans: run it with the planner and feedback nodes")


class MethodNode(Node):
    PUBLISHES = (topics.COMMAND,)

    def __init__(self, **kwargs):
        super().__init__("uuv_method", **kwargs)
        self.cfg = declare_config(self, MethodNodeConfig)
        self.controller = methods.make_controller(self.cfg.method, self.cfg.eps)
        self.controller.reset(generate(self.cfg.seed), 1, np.random.default_rng(self.cfg.seed))
        self.trim = ModelParams().gravity_trim()
        self._held: np.ndarray | None = None
        self._next_s = 0.0
        self.modes: dict[str, int] = {}
        self.latencies_s: list[float] = []
        self._pub_cmd = topics.publisher(self, JointState, topics.COMMAND)
        topics.subscription(self, JointState, topics.STATE, self._on_state)

    def command(self, x: np.ndarray | None, t_s: float) -> tuple[np.ndarray, str]:
        """``(u, mode)`` for the measured state ``x`` at ``t_s`` (``None``: unusable)."""
        if x is None:
            return self.trim.copy(), HOLD_BAD_STATE
        if self._held is None or t_s + 1e-9 >= self._next_s:
            k = int(round(t_s / self.cfg.control_period_s))
            u = np.asarray(self.controller.command(k, t_s, x[None]), dtype=float).reshape(4)
            self._held = u if np.all(np.isfinite(u)) else self.trim.copy()
            self._next_s = t_s + self.cfg.control_period_s
        return self._held, self.cfg.method

    def _on_state(self, msg: JointState) -> None:
        answer_state(self, msg, self.command, self._pub_cmd)


def main(args=None) -> int:
    return run_node("uuv_method_node", MethodNode, args)


if __name__ == "__main__":
    sys.exit(main())
