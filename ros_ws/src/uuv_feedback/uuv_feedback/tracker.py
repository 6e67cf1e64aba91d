"""Plan tracking with safe fallbacks: the feedback node's logic, ROS-free.

Modes (reported with every command):

* ``track`` — ``mu = sat(u_ff(t) + K (x_nom(t) - x))`` on the plan in force;
* ``hold:no-plan`` — before any plan: gravity trim plus PD to the first measured
  position (velocities zero);
* ``hold:stale-plan`` — past the plan's end plus ``plan_timeout_s``: gravity
  trim plus PD to the plan's last point (velocities zero);
* ``hold:bad-state`` — a state that cannot be used (NaN, wrong shape): the
  gravity trim alone.

A received plan takes over at ``t0 + activation_latency_s`` (the lockstep
model of planner compute time; 0 in real time). A plan whose end is already
in the past is refused, like ros2_control's JointTrajectoryController.
The output is finite by construction; if it were not, the trim is sent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from uuv_msgs_py.types import Plan

from uuv_sim.model import ModelParams

from .law import FeedbackGains, FeedbackLaw

TRACK = "track"
HOLD_NO_PLAN = "hold:no-plan"
HOLD_STALE_PLAN = "hold:stale-plan"
HOLD_BAD_STATE = "hold:bad-state"


@dataclass(frozen=True)
class TrackerConfig:
    """Feedback node settings (ROS parameters of the same names).

    Attributes:
        plan_timeout_s: hold once the plan ended this long ago [s].
        activation_latency_s: a plan takes over this long after its start [s].

    The PD gains are not settings of the tracker: they are the mission's
    (:class:`uuv_sim.mission.Mission`), the same the planner's samples fly with.
    """

    plan_timeout_s: float = field(default=0.5, metadata={"range": (0.0, 60.0)})
    activation_latency_s: float = field(default=0.0, metadata={"range": (0.0, 10.0)})

    def __post_init__(self) -> None:
        if not (self.plan_timeout_s >= 0 and self.activation_latency_s >= 0):
            raise ValueError("timeouts and latencies must be >= 0")


class PlanTracker:
    """Holds the plan in force and turns measured states into commands."""

    def __init__(self, config: TrackerConfig = TrackerConfig(), params: ModelParams = ModelParams(),
                 gains: FeedbackGains = FeedbackGains()):
        self.config = config
        self.params = params
        self.law = FeedbackLaw(gains, params)
        self.trim = params.gravity_trim()
        self.active: Plan | None = None
        self.pending: list[tuple[float, Plan]] = []
        self.hold_reference: np.ndarray | None = None

    def offer(self, plan: Plan, now_s: float) -> str:
        """Queue a validated plan; returns '' or why it was refused."""
        if plan.t_end_s < now_s:
            return f"plan ends at {plan.t_end_s:.3f} s, in the past (now {now_s:.3f} s)"
        self.pending.append((plan.t0_s + self.config.activation_latency_s, plan))
        self.pending.sort(key=lambda item: item[0])
        return ""

    def _activate(self, t_s: float) -> None:
        due = [p for when, p in self.pending if when <= t_s + 1e-9]
        if due:
            self.active = due[-1]
            self.pending = [(w, p) for w, p in self.pending if w > t_s + 1e-9]

    @staticmethod
    def _at_rest(x: np.ndarray) -> np.ndarray:
        ref = np.array(x, dtype=float)
        ref[4:8] = 0.0
        return ref

    def command(self, x: np.ndarray | None, t_s: float) -> tuple[np.ndarray, str]:
        """``(u, mode)`` for the measured state ``x`` (``(12,)``, or ``None`` if unusable) at ``t_s``."""
        if x is None or np.shape(x) != (12,) or not np.all(np.isfinite(x)) or not math.isfinite(t_s):
            return self.trim.copy(), HOLD_BAD_STATE
        self._activate(t_s)
        plan = self.active
        if plan is None:
            if self.hold_reference is None:
                self.hold_reference = self._at_rest(x)
            u, mode = self.law(self.trim, self.hold_reference, x), HOLD_NO_PLAN
        elif t_s > plan.t_end_s + self.config.plan_timeout_s:
            self.hold_reference = self._at_rest(plan.nominal[-1])
            u, mode = self.law(self.trim, self.hold_reference, x), HOLD_STALE_PLAN
        else:
            u_ff, x_nom = plan.sample(t_s)
            self.hold_reference = self._at_rest(x_nom)
            u, mode = self.law(u_ff, x_nom, x), TRACK
        if not np.all(np.isfinite(u)):
            return self.trim.copy(), HOLD_BAD_STATE
        return u, mode
