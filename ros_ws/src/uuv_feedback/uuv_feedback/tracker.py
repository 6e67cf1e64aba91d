"""Plan tracking with safe fallbacks: the feedback node's logic, ROS-free.

Modes (reported with every command):

* ``track`` — ``mu = sat(u_ff(t) + F_I + K (x_nom(t) - x))`` on the plan in force
  (:class:`~uuv_feedback.law.FeedbackLaw`; its integral ``F_I`` is kept from
  one plan to the next: what it has learnt about the plant holds for the next);
* ``hold:no-plan`` — before any plan: gravity trim plus PD to the first
  measured position (velocities zero);
* ``hold:stale-plan`` — past the plan's end plus ``plan_timeout_s``: gravity
  trim plus PD to the plan's last point, with ``F_I`` as it was;
* ``hold:target`` — from the leg's arrival time ``t_f`` on, once a plan of the
  leg has been flown: station keeping at the target (:class:`StationKeeper`,
  docs/graph.md "Station keeping"), starting from the tracking law's ``F_I``;
  without a plan flown the vehicle keeps ``hold:no-plan``;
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

from uuv_sim.kinds import kind_of
from uuv_sim.model import ModelParams, output_map
from uuv_sim.model3d import ModelParams3d, output_map_3d

from .law import FeedbackGains, FeedbackLaw, IntegratingLaw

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
        integral_time_s: station keeping: the integral time ``T_i`` of each joint but the
            vessel's, ``K_I = K_P / T_i`` (the error clip and the bound are the mission's
            gains') [s].
        hold_stiffness_n_per_m: station keeping: the UUV thrusters' stiffness along the swing
            and the tether [N/m].
        hold_damping_ratio: station keeping: their damping ratio on the UUV's nominal mass [-].
        hold_approach_s: station keeping: time constant over which the UUV's goal glides from
            where it was at arrival to the target [s].

    The PD gains are not settings of the tracker: they are the mission's
    (:class:`uuv_sim.mission.Mission`), the same the planner's samples fly with.
    """

    plan_timeout_s: float = field(default=0.5, metadata={"range": (0.0, 60.0)})
    activation_latency_s: float = field(default=0.0, metadata={"range": (0.0, 10.0)})
    integral_time_s: float = field(default=1.5, metadata={"range": (0.05, 600.0)})
    hold_stiffness_n_per_m: float = field(default=800.0, metadata={"range": (0.0, 1e5)})
    hold_damping_ratio: float = field(default=0.7, metadata={"range": (0.0, 10.0)})
    hold_approach_s: float = field(default=1.5, metadata={"range": (0.01, 60.0)})

    def __post_init__(self) -> None:
        if not (self.plan_timeout_s >= 0 and self.activation_latency_s >= 0):
            raise ValueError("timeouts and latencies must be >= 0")
        if not (math.isfinite(self.integral_time_s) and self.integral_time_s > 0.0):
            raise ValueError(f"integral_time_s must be positive, got {self.integral_time_s}")


class StationKeeper:
    """Hold the UUV at a point: ``mu = sat(trim + F_I + K_P e - K_D q_dot)``, ``e = q_ref - q``.

    The one :class:`FeedbackLaw`, around the state that puts the UUV at the
    target ``(x_d, d_d)`` *seen from where the vessel is now*:
    ``theta_ref = atan2(X - x_d, d_d)``, ``r_ref = l_ref = |(X - x_d, d_d)|``,
    at rest, while the vessel goes to its own ``X_d``. The goal glides from
    where the UUV was at the start of the hold with the time constant
    ``hold_approach_s``. The feedforward is the expected model's rest trim at
    ``theta_ref`` (:meth:`ModelParams.rest_trim`), its radial load on the
    winch, plus, on the radial thruster, ``u_l(previous command) -
    f_l(measured)``: the force the winch has been asked for and does not yet
    deliver (its lag is 0.5 s, the thruster's 0.1 s), so the load moves to the
    winch as fast as the winch can take it. The thrusters' gains are a
    stiffness ``hold_stiffness_n_per_m`` and damping ratio
    ``hold_damping_ratio`` along the swing and the tether (per radian they
    scale with ``r``); the winch and vessel keep the mission's gains. The
    integral of every joint but the vessel's has ``K_I = K_P /
    integral_time_s``, starts from what it is given (the tracking law's, at
    arrival) and is kept from one target to the next. Why each of these:
    docs/graph.md, "Station keeping".

    With :class:`~uuv_sim.model3d.ModelParams3d` it keeps station in 3D (docs/model3d.md, "Station
    keeping in 3D"): the target is ``(x, y, d, X, Y)``, the reference puts the UUV there seen from the
    vessel's measured ``(X, Y)`` (:func:`~uuv_sim.model3d.joints_at_3d`), the swing across the plane
    has the swing's stiffness, damping and integral, and the feedforward is the 3D rest trim.
    """

    def __init__(self, gains: FeedbackGains, params: ModelParams | ModelParams3d,
                 config: TrackerConfig = TrackerConfig()):
        self.gains = gains
        self.params = params
        self.config = config
        self.kind = kind_of(params)
        self.target: tuple | None = None
        self.law: IntegratingLaw | None = None
        self.integral_n = np.zeros(self.kind.n_input)  # F_I [N]
        self._since_s: float | None = None
        self._start_uuv: np.ndarray | None = None  # the UUV's measured (x, d) at the start of the hold
        self._winch_command_n: np.ndarray | None = None  # u_l of the previous command [N]

    def hold(self, target_y, integral_n=None) -> None:
        """Hold the UUV at ``target_y[:2] = (x, d)`` and the vessel at ``target_y[2]``, at rest, from now on.

        ``integral_n``: ``F_I`` to start from (default: as it is). In 3D ``target_y`` is
        ``(x, y, d, X, Y)``.
        """
        kind = self.kind
        target = tuple(float(v) for v in target_y)
        if len(target) != kind.n_output:
            raise ValueError(f"the hold target has {kind.n_output} entries, got {target}")
        d_d = target[kind.depth_index]
        if not d_d > 0.0:
            raise ValueError(f"the hold target must be below the surface, got d = {d_d}")
        self.target = target
        self._since_s = None
        self._start_uuv = None
        self._winch_command_n = None
        k = self.config.hold_stiffness_n_per_m
        c = 2.0 * self.config.hold_damping_ratio * np.sqrt(k * self.params.m)
        if kind.three_d:  # the swing across the plane as the swing; the vessel's sway as its surge
            x_d, y_d, _, X_d, Y_d = target
            r = math.sqrt((X_d - x_d) ** 2 + (y_d - Y_d) ** 2 + d_d ** 2)
            base, swings, vessel = self.gains.in_3d(), (0, 4), (3, 5)
        else:
            x_d, _, X_d = target
            r = math.hypot(X_d - x_d, d_d)
            base, swings, vessel = self.gains, (0,), (3,)
        kp, kd = list(base.kp), list(base.kd)
        kp[1], kd[1] = k, c
        for i in swings:
            kp[i], kd[i] = k * r, c * r
        # the vessel's model is known exactly: nothing to learn, and its 1 s lag would ring
        ki = [0.0 if i in vessel else kp[i] / self.config.integral_time_s for i in range(kind.n_joint)]
        gains = FeedbackGains(tuple(kp), tuple(kd), tuple(ki), self.gains.integral_error_clip,
                              self.gains.integral_limit_fraction)
        if integral_n is not None:
            self.integral_n = np.array(integral_n, dtype=float)
        self.law = IntegratingLaw(FeedbackLaw(gains, self.params), self.integral_n)

    def _reference_3d(self, x: np.ndarray, t_s: float | None) -> np.ndarray:
        x_d, y_d, d_d, X_d, Y_d = self.target
        elapsed = 0.0 if (t_s is None or self._since_s is None) else max(t_s - self._since_s, 0.0)
        if self._start_uuv is not None:
            glide = math.exp(-elapsed / self.config.hold_approach_s)
            x_d = x_d + (self._start_uuv[..., 0] - x_d) * glide
            y_d = y_d + (self._start_uuv[..., 1] - y_d) * glide
            d_d = d_d + (self._start_uuv[..., 2] - d_d) * glide
        dx, dy = x[..., 3] - x_d, y_d - x[..., 5]  # as joints_at_3d reads them, from the measured vessel
        r = np.sqrt(dx * dx + dy * dy + d_d * d_d)
        theta, phi = np.arctan2(dx, d_d), np.arcsin(dy / r)
        ref = np.zeros(x.shape)
        ref[..., 0], ref[..., 1], ref[..., 2], ref[..., 3], ref[..., 4], ref[..., 5] = theta, r, r, X_d, phi, Y_d
        ref[..., 12:18] = self.params.rest_trim(theta, phi)
        return ref

    def reference(self, x: np.ndarray, t_s: float | None = None) -> np.ndarray:
        """The state to hold for the measured ``x`` (``(12,)`` or ``(n, 12)``) at ``t_s``: the UUV at
        the target as seen from the vessel's measured position, the vessel at its target, at rest."""
        if self.kind.three_d:
            return self._reference_3d(x, t_s)
        x_d, d_d, X_d = self.target
        elapsed = 0.0 if (t_s is None or self._since_s is None) else max(t_s - self._since_s, 0.0)
        if self._start_uuv is not None:  # the UUV's goal glides from where it arrived to the target
            glide = math.exp(-elapsed / self.config.hold_approach_s)
            x_d = x_d + (self._start_uuv[..., 0] - x_d) * glide
            d_d = d_d + (self._start_uuv[..., 1] - d_d) * glide
        dx = x[..., 3] - x_d
        theta = np.arctan2(dx, d_d)
        ref = np.zeros(x.shape)
        ref[..., 0] = theta
        ref[..., 1] = ref[..., 2] = np.hypot(dx, d_d)
        ref[..., 3] = X_d
        ref[..., 8:12] = self.params.rest_trim(theta)
        return ref

    def command(self, x: np.ndarray, t_s: float) -> np.ndarray:
        """``u`` for the measured state ``x``: ``(12,)``, or ``(n, 12)`` for a batch of plants
        (the campaign's dwell), each with its own integral."""
        x = np.asarray(x, dtype=float)
        three_d = self.kind.three_d
        if self._since_s is None:
            self._since_s = t_s
            self._start_uuv = output_map_3d(x)[..., :3] if three_d else output_map(x)[..., :2]
        ref = self.reference(x, t_s)
        n = self.kind.n_joint
        feedforward = ref[..., 2 * n:3 * n].copy()
        if self._winch_command_n is None:  # the first hold command: the winch is asked for the trim
            self._winch_command_n = feedforward[..., 2].copy()
        feedforward[..., 1] += self._winch_command_n - x[..., 2 * n + 2]  # the thruster fills the winch's lag
        u = self.law.step(feedforward, ref, x, t_s)
        self._winch_command_n = np.array(u[..., 2], dtype=float)
        self.integral_n = self.law.integral_n
        return u


class PlanTracker:
    """Holds the plan in force and turns measured states into commands: planar, or with
    :class:`~uuv_sim.model3d.ModelParams3d` the same modes on the 3D model's states ``(18,)``, its plans
    (``Plan.model_kind``) and targets ``(x, y, d, X, Y)``."""

    def __init__(self, config: TrackerConfig = TrackerConfig(), params: ModelParams | ModelParams3d = ModelParams(),
                 gains: FeedbackGains = FeedbackGains()):
        self.config = config
        self.params = params
        self.kind = kind_of(params)
        self.law = FeedbackLaw(gains, params)
        self.integrating = IntegratingLaw(self.law)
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
        vessel the target's vessel position (``hold:target``). A new leg's tracking starts from
        the integral the station keeper had."""
        self._target_y = tuple(float(v) for v in target_y)
        self.arrival_s = float(t_f_s)
        if self._holding:
            self.integrating.integral_n = self.keeper.integral_n.copy()
        self._holding = False
        self._flown_this_leg = False

    def set_gains(self, gains: FeedbackGains) -> None:
        self.law = FeedbackLaw(gains, self.params)
        self.integrating = IntegratingLaw(self.law, self.integrating.integral_n)
        self.keeper.gains = gains

    @property
    def integral_n(self) -> np.ndarray:
        """The law's integral state ``F_I`` [N] as it is now (the station keeper's while it holds)."""
        return (self.keeper.integral_n if self._holding else self.integrating.integral_n).copy()

    def offer(self, plan: Plan, now_s: float, not_before_s: float | None = None) -> str:
        """Queue a validated plan; returns '' or why it was refused. It takes over at its start, but
        no earlier than ``not_before_s`` (lockstep: its tick plus the simulated compute delay); without
        one, ``activation_latency_s`` after its start."""
        if plan.model_kind != self.kind.name:
            return f"a {plan.model_kind} plan, for a {self.kind.name} vehicle"
        if plan.t_end_s < now_s:
            return f"plan ends at {plan.t_end_s:.3f} s, in the past (now {now_s:.3f} s)"
        takes_over = (plan.t0_s + self.config.activation_latency_s if not_before_s is None
                      else max(plan.t0_s, not_before_s))
        self.pending.append((takes_over, plan))
        self.pending.sort(key=lambda item: item[0])
        return ""

    def _activate(self, t_s: float) -> None:
        due = [p for when, p in self.pending if when <= t_s + 1e-9]
        if due:
            self.active = due[-1]
            self._flown_this_leg = True
            self.pending = [(w, p) for w, p in self.pending if w > t_s + 1e-9]

    def _at_rest(self, x: np.ndarray) -> np.ndarray:
        ref = np.array(x, dtype=float)
        n = self.kind.n_joint
        ref[n:2 * n] = 0.0
        return ref

    def command(self, x: np.ndarray | None, t_s: float) -> tuple[np.ndarray, str]:
        """``(u, mode)`` for the measured state ``x`` (``(12,)``, 3D ``(18,)``, or ``None`` if unusable) at
        ``t_s``."""
        if (x is None or np.shape(x) != (self.kind.n_state,) or not np.all(np.isfinite(x))
                or not math.isfinite(t_s)):
            return self.trim.copy(), HOLD_BAD_STATE
        self._activate(t_s)
        plan = self.active
        if self.arrival_s is not None and t_s + 1e-9 >= self.arrival_s and self._flown_this_leg:
            if not self._holding:
                self.keeper.hold(self._target_y, integral_n=self.integrating.integral_n)
                self._holding = True
            u, mode = self.keeper.command(x, t_s), HOLD_TARGET
        elif plan is None:
            if self.hold_reference is None:
                self.hold_reference = self._at_rest(x)
            u, mode = self.law(self.trim, self.hold_reference, x), HOLD_NO_PLAN
        elif t_s > plan.t_end_s + self.config.plan_timeout_s:
            self.hold_reference = self._at_rest(plan.nominal[-1])
            u, mode = self.integrating.command(self.trim, self.hold_reference, x), HOLD_STALE_PLAN
        else:
            u_ff, x_nom = plan.sample(t_s)
            self.hold_reference = self._at_rest(x_nom)
            u, mode = self.integrating.step(u_ff, x_nom, x, t_s), TRACK
        if not np.all(np.isfinite(u)):
            return self.trim.copy(), HOLD_BAD_STATE
        return u, mode
