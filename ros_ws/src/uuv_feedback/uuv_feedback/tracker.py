"""Plan tracking with safe fallbacks: the feedback node's logic, ROS-free.

Modes (reported with every command):

* ``track`` — ``mu = sat(u_ff(t) + K (x_nom(t) - x))`` on the plan in force;
* ``hold:no-plan`` — before any plan: gravity trim plus PD to the first measured
  position (velocities zero);
* ``hold:stale-plan`` — past the plan's end plus ``plan_timeout_s``: gravity
  trim plus PD to the plan's last point (velocities zero);
* ``hold:target`` — from the leg's arrival time ``t_f`` on, once a plan of the
  leg has been flown (without one the vehicle never set off: it keeps
  ``hold:no-plan`` rather than head for the target on no path): station keeping
  at the target (:class:`StationKeeper`): the PD law to the target at rest,
  feedforward the expected model's gravity trim plus a bounded integral of
  the joint error, which takes up what the expected model gets wrong (the
  true plant's mass and buoyancy);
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

from uuv_sim.model import ModelParams, rest_state

from .law import FeedbackGains, FeedbackLaw

TRACK = "track"
HOLD_NO_PLAN = "hold:no-plan"
HOLD_STALE_PLAN = "hold:stale-plan"
HOLD_BAD_STATE = "hold:bad-state"
HOLD_TARGET = "hold:target"


@dataclass(frozen=True)
class TrackerConfig:
    """Feedback node settings (ROS parameters of the same names).

    Attributes:
        plan_timeout_s: hold once the plan ended this long ago [s].
        activation_latency_s: a plan takes over this long after its start [s].
        integral_time_s: station keeping: the integral time ``T_i`` of each joint,
            ``K_I = K_P / T_i`` [s].
        integral_limit_fraction: station keeping: the integral term of each actuator is
            bounded by this fraction of its bound (anti-windup) [-].
        integral_error_clip: station keeping: each joint's error is clipped to this before it
            is integrated [rad or m].
        hold_stiffness_n_per_m: station keeping: the UUV thrusters' stiffness along the swing
            and the tether [N/m].
        hold_damping_ratio: station keeping: their damping ratio on the UUV's nominal mass [-].

    The PD gains are not settings of the tracker: they are the mission's
    (:class:`uuv_sim.mission.Mission`), the same the planner's samples fly with.
    """

    plan_timeout_s: float = field(default=0.5, metadata={"range": (0.0, 60.0)})
    activation_latency_s: float = field(default=0.0, metadata={"range": (0.0, 10.0)})
    integral_time_s: float = field(default=1.5, metadata={"range": (0.05, 600.0)})
    integral_limit_fraction: float = field(default=0.25, metadata={"range": (0.0, 1.0)})
    integral_error_clip: float = field(default=0.1, metadata={"range": (0.0, 10.0)})
    hold_stiffness_n_per_m: float = field(default=800.0, metadata={"range": (0.0, 1e5)})
    hold_damping_ratio: float = field(default=0.7, metadata={"range": (0.0, 10.0)})

    def __post_init__(self) -> None:
        if not (self.plan_timeout_s >= 0 and self.activation_latency_s >= 0):
            raise ValueError("timeouts and latencies must be >= 0")
        if not (math.isfinite(self.integral_time_s) and self.integral_time_s > 0.0):
            raise ValueError(f"integral_time_s must be positive, got {self.integral_time_s}")
        if not 0.0 <= self.integral_limit_fraction <= 1.0:
            raise ValueError(f"integral_limit_fraction must be in [0, 1], got {self.integral_limit_fraction}")


class StationKeeper:
    """Hold the UUV at a point: ``mu = sat(trim + K_I ∫e dt + K_P e - K_D q_dot)``, ``e = q_ref - q``.

    The law is the one :class:`FeedbackLaw` around the rest state of the
    target (:func:`uuv_sim.model.rest_state`), with station-keeping gains on
    the UUV's thrusters: a stiffness ``hold_stiffness_n_per_m`` and damping
    ratio ``hold_damping_ratio`` in metres *along* the swing and the tether
    (the swing's gains are per radian, so they scale with the tether length
    ``r``: ``K_P,theta = k r``). The paper's tracking gains (800 N/rad on the
    swing) leave a 3 m pendulum with a damping ratio near 0.05: any motion at
    arrival swings on for the whole dwell. The winch and the vessel keep the
    mission's gains. The integral, per joint, with ``K_I = K_P /
    integral_time_s``, integrates the error clipped to
    ``integral_error_clip`` and is clamped so that its force stays within
    ``integral_limit_fraction`` of the actuator's bound (no wind-up). It is
    kept from one target to the next: what it has learnt about the plant
    (its weight in the water) still holds there.
    """

    MAX_STEP_S = 0.1  # a longer gap between states (a pause) integrates as this much

    def __init__(self, gains: FeedbackGains, params: ModelParams, config: TrackerConfig = TrackerConfig()):
        self.gains = gains
        self.params = params
        self.config = config
        self.trim = params.gravity_trim()
        self.reference: np.ndarray | None = None
        self.law: FeedbackLaw | None = None
        self.integral = np.zeros(4)  # ∫ e dt per joint [rad s, m s]
        self._last_t: float | None = None

    def hold(self, target_y, vessel_x_m: float | None = None) -> None:
        """Hold the UUV at ``target_y[:2] = (x, d)`` from now on, the vessel at ``vessel_x_m``
        (default ``target_y[2]``), both at rest."""
        x, d, X = (float(v) for v in target_y)
        self.reference = rest_state((x, d, X if vessel_x_m is None else float(vessel_x_m)), self.params)
        k = self.config.hold_stiffness_n_per_m
        c = 2.0 * self.config.hold_damping_ratio * np.sqrt(k * self.params.m)
        r = float(self.reference[1])
        kp, kd = list(self.gains.kp), list(self.gains.kd)
        kp[0], kd[0], kp[1], kd[1] = k * r, c * r, k, c
        self.law = FeedbackLaw(FeedbackGains(tuple(kp), tuple(kd)), self.params)
        self._ki = np.asarray(kp, dtype=float) / self.config.integral_time_s
        self._ki[3] = 0.0  # the vessel's model is known exactly: nothing to learn, and its 1 s lag would ring
        limit = self.config.integral_limit_fraction * np.maximum(np.abs(self.params.u_min), np.abs(self.params.u_max))
        with np.errstate(divide="ignore", invalid="ignore"):  # a joint without gain integrates nothing
            self._integral_bound = np.where(self._ki > 0.0, limit / self._ki, 0.0)
        self._last_t = None

    def command(self, x: np.ndarray, t_s: float) -> np.ndarray:
        """``u`` for the measured state ``x``: ``(12,)``, or ``(n, 12)`` for a batch of plants
        (the campaign's dwell), each with its own integral."""
        x = np.asarray(x, dtype=float)
        if np.shape(self.integral) != x[..., :4].shape:
            self.integral = np.zeros(x[..., :4].shape)
        dt = 0.0 if self._last_t is None else min(max(t_s - self._last_t, 0.0), self.MAX_STEP_S)
        self._last_t = t_s
        # the error is clipped before it is integrated: a large transient (arriving off target)
        # is the PD's to take out; the integral only learns the small steady offset it leaves
        clip = self.config.integral_error_clip
        self.integral = self.integral + np.clip(self.reference[:4] - x[..., :4], -clip, clip) * dt
        self.integral = np.clip(self.integral, -self._integral_bound, self._integral_bound)
        return self.law(self.trim + self._ki * self.integral, np.broadcast_to(self.reference, x.shape), x)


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
        self.keeper = StationKeeper(gains, params, config)
        self.arrival_s: float | None = None  # the leg's t_f: station keeping from then on
        self._target_y: tuple | None = None
        self._holding = False
        self._flown_this_leg = False  # a plan of the current leg has taken over

    def arrive(self, target_y, t_f_s: float) -> None:
        """The leg's target and arrival time: from ``t_f_s`` on, the UUV holds the target and the
        vessel the position it arrived at (``hold:target``)."""
        self._target_y = tuple(float(v) for v in target_y)
        self.arrival_s = float(t_f_s)
        self._holding = False
        self._flown_this_leg = False

    def set_gains(self, gains: FeedbackGains) -> None:
        self.law = FeedbackLaw(gains, self.params)
        self.keeper.gains = gains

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
            self._flown_this_leg = True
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
        if self.arrival_s is not None and t_s + 1e-9 >= self.arrival_s and self._flown_this_leg:
            if not self._holding:
                self.keeper.hold(self._target_y)
                self._holding = True
            u, mode = self.keeper.command(x, t_s), HOLD_TARGET
        elif plan is None:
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
