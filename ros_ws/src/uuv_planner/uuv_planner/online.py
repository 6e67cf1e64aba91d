"""What the planner node runs, ROS-free: its settings and the rules of the online phase that the node and the campaign share (docs/graph.md, "Two phases").

- :func:`predict_state`: where the vehicle will be when a replan takes over, from the measured state,
  flying the plan in force under the feedback law on the expected model (the planner's closed loop);
- :class:`ComputeBudget`: how long a replan may take, ``b``: on the wall clock the recent solve times'
  quantile plus a margin, bounded by the period; in lockstep and in the campaign the simulated compute
  delay, so that a run is reproducible from its seeds;
- :func:`judge_arrival`: the gate that takes a plan ready by its start (within a tolerance) and
  discards a later one, with how late it was;
- :class:`CertifiedInForce`: the ``keep-certified`` rule, with "certified until" the end of the last
  certified plan flown in the leg.
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from uuv_msgs_py.types import Plan

from uuv_feedback.law import FeedbackLaw
from uuv_sim.uncertainty import ModelBatch

from .certify import SEARCHES, CertifyConfig
from .planner import COLD_STARTS, Planner, closed_loop_with_integral
from .saa import SOLVERS, PlanResult

UNCERTIFIED_POLICIES = ("keep-certified", "fly-flagged")


@dataclass(frozen=True)
class OnlineConfig:
    """Planner settings (ROS parameters of the same names); what to plan for is the mission.

    Attributes:
        n_samples: sampled models per solve.
        n_knots: knots of the feedforward over the remaining horizon.
        rng_seed: seed of the planner's samples (reproducible replans).
        compile: use the compiled NLP (codegen cache).
        realtime: the graph runs on the wall clock (solves can be late).
        certify: certify every feasible plan before it is flown
            (:meth:`Planner.certify`): validated on fresh samples, tightened
            by an obstacle margin until its collision bound meets ``risk_target``.
        risk_target: the P(collision) a plan must be certified to [1].
        certify_samples: fresh closed-loop samples per validation round.
        certify_budget_s: wall time for a certification's rounds; in
            lockstep it is not applied (the rounds alone end it), so a
            replay certifies the same on any machine [wall s].
        certify_search: how the margin is searched (``CertifyConfig.search``): ``bisect`` (the
            reference), or ``step``, which fits a replan's tick (1–2 rounds when the carried
            margin was right).
        uncertified_policy: what an uncertified plan does. ``keep-certified``
            (the default): it is not published while the last certified plan
            still covers the tick; that plan stays in force, and the status says
            so. With no certified plan in force, or with ``fly-flagged``, it is
            published, and its status is ``warn`` with its bound.
        cold_start: where a solve with no plan behind it starts: ``trim`` (the default, the
            campaign's), ``preplan`` (the deterministic N = 1 plan, solved first: fewer iterations
            in a blocked scene such as the harbour mission's, more in an open one) or
            ``open-water-preplan`` (that plan with the obstacles left out: the authors' start).
        delay_compensation: the two-phase online mode (the default on the wall clock): a leg's
            first plan is solved before its clock starts, and each replan at tick ``t_k`` is
            planned from the state predicted at ``t_k + b`` (:func:`predict_state`) and starts
            there; a plan ready after its start by more than ``late_tolerance_s`` is discarded.
            Off, a replan plans from the tick's state and starts at the tick (lockstep's default,
            whose recorded runs it keeps).
        compute_delay_s: lockstep, with ``delay_compensation``: the simulated compute time of a
            replan; ``b`` is this, bounded by the period [sim s].
        budget_quantile, budget_margin_s, budget_window: on the wall clock ``b`` is the
            ``budget_quantile`` of the last ``budget_window`` replans' wall times plus
            ``budget_margin_s``, bounded by the period [1, s, replans].
        late_tolerance_s: how late after its start a plan is still taken [s].
        solver, warm_solver: the NLP solver of cold solves and of warm ones (replans, certification's
            re-solves): ``ipopt`` (the reference) or ``sqp``; ``warm_solver`` ``same``: ``solver``'s
            (``SaaConfig.solver``, ``SaaConfig.warm_solver``; docs/planner.md, "Solvers").
        lazy_final_depth: leave the final-depth rows out of the NLP and check them on the
            solution, re-solving with them in when one is broken (``SaaConfig.lazy_rows``).
        common_random_numbers: a leg's replans keep its first solve's standard draws, mapped
            through the current estimates (``Planner``'s ``common_random_numbers``).
        fixed_knots: a leg's replans keep its first solve's knots at their times (``Planner``'s
            ``fixed_knots``).
    """

    n_samples: int = field(default=10, metadata={"range": (1, 500)})
    n_knots: int = field(default=25, metadata={"range": (1, 400)})
    rng_seed: int = field(default=1, metadata={"range": (0, 2**31 - 1)})
    compile: bool = True
    realtime: bool = False
    certify: bool = False
    risk_target: float = field(default=CertifyConfig.risk_target, metadata={"range": (1e-4, 0.5)})
    certify_samples: int = field(default=CertifyConfig.validation_samples, metadata={"range": (100, 100000)})
    certify_budget_s: float = field(default=0.8, metadata={"range": (0.01, 600.0)})
    certify_search: str = field(default=CertifyConfig.search, metadata={"choices": SEARCHES})
    uncertified_policy: str = field(default="keep-certified", metadata={"choices": UNCERTIFIED_POLICIES})
    cold_start: str = field(default="trim", metadata={"choices": COLD_STARTS})
    delay_compensation: bool = False
    compute_delay_s: float = field(default=0.0, metadata={"range": (0.0, 600.0)})
    budget_quantile: float = field(default=0.9, metadata={"range": (0.5, 1.0)})
    budget_margin_s: float = field(default=0.1, metadata={"range": (0.0, 60.0)})
    budget_window: int = field(default=10, metadata={"range": (1, 1000)})
    late_tolerance_s: float = field(default=0.05, metadata={"range": (0.0, 10.0)})
    solver: str = field(default="ipopt", metadata={"choices": SOLVERS})
    warm_solver: str = field(default="same", metadata={"choices": ("same", *SOLVERS)})
    lazy_final_depth: bool = False
    common_random_numbers: bool = False
    fixed_knots: bool = False

    def __post_init__(self) -> None:
        if self.uncertified_policy not in UNCERTIFIED_POLICIES:
            raise ValueError(f"uncertified_policy must be one of {UNCERTIFIED_POLICIES}, got {self.uncertified_policy!r}")
        if self.cold_start not in COLD_STARTS:
            raise ValueError(f"cold_start must be one of {COLD_STARTS}, got {self.cold_start!r}")
        if self.solver not in SOLVERS or self.warm_solver not in ("same", *SOLVERS):
            raise ValueError(f"solver must be one of {SOLVERS} and warm_solver 'same' or one of them, got "
                             f"{self.solver!r}, {self.warm_solver!r}")
        if self.certify_search not in SEARCHES:
            raise ValueError(f"certify_search must be one of {SEARCHES}, got {self.certify_search!r}")
        if self.certify:
            self.certify_config()  # refuses settings that could never certify

    def certify_config(self) -> CertifyConfig:
        """The certification the node runs (its budget only on the wall clock)."""
        return CertifyConfig(validation_samples=self.certify_samples, risk_target=self.risk_target,
                             budget_s=self.certify_budget_s if self.realtime else 1e9, search=self.certify_search)


def predict_state(planner: Planner, plan: Plan | None, x: np.ndarray, integral_n, t_from_s: float,
                  t_to_s: float) -> tuple[np.ndarray, np.ndarray | None]:
    """The state and feedback integral at ``t_to_s``, from the measured ``x`` and ``integral_n`` at
    ``t_from_s``, flying ``plan`` (the plan in force) under the planner's feedback law on the expected
    model in the expected current, without noise: the closed loop of the planner's samples
    (:func:`closed_loop_with_integral`), over steps of at most the plan's ``dt_s``. No plan, or no
    time to cover: the measurement itself."""
    x = np.asarray(x, dtype=float)
    law = FeedbackLaw(planner.config.gains, planner.params)
    integral = None if integral_n is None or not law.has_integral else np.asarray(integral_n, float)
    span = t_to_s - t_from_s
    if plan is None or span <= 1e-12:
        return x.copy(), integral
    steps = max(1, math.ceil(span / plan.dt_s - 1e-9))
    h = span / steps
    samples = [plan.sample(t_from_s + k * h) for k in range(steps + 1)]
    segment = Plan(t_from_s, h, np.stack([u for u, _ in samples[:-1]]), np.stack([xn for _, xn in samples]))
    water = None if planner.environment is None else dataclasses.replace(planner.environment, wave_amplitude_m=0.0)
    models = ModelBatch.expected(planner.params, planner.obstacles, 1, water)
    result, final_integral = closed_loop_with_integral(segment, law, models, x, None, np.zeros((steps, 8, 1)),
                                                       integral)
    return result.xs[-1, :, 0].copy(), (None if integral is None else final_integral[:, 0].copy())


class ComputeBudget:
    """The time ``b`` a replan may take before its plan takes over [s].

    On the wall clock (``realtime``) it adapts: the ``budget_quantile`` of the last
    ``budget_window`` replans' wall times plus ``budget_margin_s`` (half a period before any),
    rounded up to the plan's step and bounded by the period. In lockstep it is ``compute_delay_s``
    under the same bound: what the simulated compute delay leaves, the same on every machine.
    """

    def __init__(self, config: OnlineConfig, period_s: float, dt_s: float, realtime: bool):
        if not (period_s > 0.0 and dt_s > 0.0):
            raise ValueError(f"period_s and dt_s must be > 0, got {period_s}, {dt_s}")
        self.config, self.period_s, self.dt_s, self.realtime = config, period_s, dt_s, realtime
        self.recent: deque[float] = deque(maxlen=config.budget_window)

    def record(self, wall_s: float) -> None:
        """A replan's wall time (solve and certification) [s]."""
        if math.isfinite(wall_s) and wall_s >= 0.0:
            self.recent.append(float(wall_s))

    def next(self, limit_s: float = math.inf) -> float:
        """``b`` for the next replan [s]: a whole number of plan steps, at least one, at most the period
        and at most ``limit_s`` (what must be left of the horizon for the plan)."""
        if self.realtime:
            wanted = (float(np.quantile(list(self.recent), self.config.budget_quantile)) + self.config.budget_margin_s
                      if self.recent else 0.5 * self.period_s)
        else:
            wanted = self.config.compute_delay_s
        steps = math.ceil(round(min(wanted, self.period_s) / self.dt_s, 9))
        most = math.floor(round(min(self.period_s, limit_s) / self.dt_s, 9))
        return max(1, min(steps, most)) * self.dt_s


def judge_arrival(start_s: float, ready_s: float, tolerance_s: float) -> tuple[bool, float]:
    """Whether a plan that starts at ``start_s`` and is ready at ``ready_s`` is taken: ``(taken, late by
    [s])``, taken when it is late by at most ``tolerance_s``."""
    late_by = ready_s - start_s
    return late_by <= tolerance_s + 1e-9, late_by


class CertifiedInForce:
    """The ``keep-certified`` rule: while a certified plan of the leg still covers a tick, an
    uncertified replan is not flown. "Covers" means the tick lies before that plan's end
    (``Plan.t_end_s``, the leg's arrival). ``fly-flagged`` flies every plan."""

    def __init__(self, policy: str = "keep-certified"):
        if policy not in UNCERTIFIED_POLICIES:
            raise ValueError(f"uncertified_policy must be one of {UNCERTIFIED_POLICIES}, got {policy!r}")
        self.policy = policy
        self.until_s = -math.inf

    def new_leg(self) -> None:
        self.until_s = -math.inf

    def admits(self, result: PlanResult, t_s: float) -> bool:
        """Whether ``result``'s plan may be flown from ``t_s``: it is certified (or not certified at all),
        or no certified plan still covers ``t_s``, or the policy flies uncertified plans flagged."""
        c = result.certification
        if c is None or c.certified or self.policy == "fly-flagged":
            return True
        return not self.until_s > t_s

    def flown(self, result: PlanResult) -> None:
        """``result``'s plan is flown: a certified one covers the leg to its end."""
        if result.certification is not None and result.certification.certified and result.plan is not None:
            self.until_s = max(self.until_s, result.plan.t_end_s)
