"""RA-SAA(+FB) as a controller: plan once offline (t = 0), then track; or replan online.

As in the paper's experiment: one SAA solve from the start over the whole
horizon with the expected obstacle, then the plan is applied open loop
(RA-SAA, K = 0) or tracked by the saturated PD law (RA-SAA+FB).
:class:`RaSaaOnline` is the paper's online phase: replanning at 1 Hz per plant.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from uuv_feedback.law import FeedbackGains, FeedbackLaw, IntegratingLaw
from uuv_feedback.tracker import StationKeeper
from uuv_sim.environment import Environment
from uuv_sim.model import ModelParams
from uuv_sim.model3d import ModelParams3d, rest_state_3d
from uuv_sim.scenario import Scenario
from uuv_sim.scene3d import ObstacleUncertainty3d, Scene3d
from uuv_sim.uncertainty import NoiseConfig, ObstacleUncertainty

from ..certify import CertifyConfig
from ..online import CertifiedInForce, ComputeBudget, OnlineConfig, judge_arrival, predict_state
from ..planner import Planner
from ..saa import PlanResult, SaaConfig, SolveRequest, draw_samples_3d, get_problem


class PlanFollower:
    """How an RA-SAA(+FB) controller flies its plan, planar or 3D, for ``n`` plants at once: the one law
    tracking the plan, each plant with its own integral (``tracking``); from ``t_f`` station keeping at
    the target (``keeper``, from the tracking law's integral); without a plan, the start held on the trim.
    A subclass sets ``plan``, ``t_f_s``, ``target_y``, ``hold``, ``law``, ``tracking``, ``keeper`` and
    ``params`` when it resets."""

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        n = self.law.n_joint
        x = np.asarray(x, dtype=float).reshape(-1, 3 * n)
        if self.plan is not None and t_s + 1e-9 >= self.t_f_s:  # the dwell: keep station at the target
            if not self._holding:
                self.keeper.hold(self.target_y, integral_n=self.tracking.integral_n)
                self._holding = True
            u = self.keeper.command(x, t_s)
        elif self.plan is None:  # no plan at all: hold the start (the safe fallback)
            u = self.law(self.params.gravity_trim(), np.broadcast_to(self.hold, x.shape), x)
        else:
            u_ff, x_nom = self.plan.sample(t_s)
            u = self.tracking.step(np.broadcast_to(u_ff, (x.shape[0], n)), np.broadcast_to(x_nom, x.shape), x, t_s)
        self.online_time_s += time.perf_counter() - t0
        return u


class RaSaa(PlanFollower):
    """``gains``: the feedback's gains, in the plan's closed-loop samples and in tracking (zero: RA-SAA).
    ``models_water``: told of a current or waves (:meth:`set_environment`), it plans in sampled water
    around them; else it plans for still water whatever it is told (the ablation's blind planner).
    ``noise``: the noise its samples draw (the plants' own, as the paper's planner knows it).
    ``cold_start``, ``retry_from_preplan``: where its solve starts and whether an infeasible one
    is retried (:class:`~uuv_planner.planner.Planner`). ``knot_period_s``: one knot of the
    feedforward per this many seconds of the horizon (the authors' ``input_prescale`` 8: 0.4 s),
    instead of the configuration's ``n_knots`` over any horizon."""

    def __init__(self, gains: FeedbackGains = FeedbackGains(), eps: float = 0.2, config: SaaConfig | None = None,
                 params: ModelParams = ModelParams(), name: str = "ra-saa-fb", models_water: bool = True,
                 noise: NoiseConfig = NoiseConfig(), cold_start: str = "trim", retry_from_preplan: bool = True,
                 knot_period_s: float | None = None):
        if knot_period_s is not None and not (math.isfinite(knot_period_s) and knot_period_s > 0.0):
            raise ValueError(f"knot_period_s must be a positive number of seconds or None, got {knot_period_s!r}")
        self.noise, self.cold_start, self.retry_from_preplan = noise, cold_start, retry_from_preplan
        self.knot_period_s = knot_period_s
        self.models_water = models_water
        self.environment = None
        self.config = SaaConfig(gains=gains) if config is None else config
        gains = self.config.gains
        self.name = name  # the registry's name of this method
        self.eps = eps
        self.params = params
        self.law = FeedbackLaw(gains, params)
        self.offline_time_s = 0.0
        self.online_time_s = 0.0
        self.result = None

    def set_alpha(self, alpha: float) -> None:
        """The CVaR level of the collision constraint (from the next :meth:`reset`)."""
        self.config = dataclasses.replace(self.config, alpha=alpha)

    def set_environment(self, estimate: Environment | None) -> None:
        """The mean current and wave the plants fly in (from the next :meth:`reset`)."""
        self.environment = estimate

    @property
    def planning_environment(self) -> Environment | None:
        return self.environment if self.models_water else None

    def problem_config(self, scenario: Scenario) -> SaaConfig:
        """The SAA settings of ``scenario``'s solve (its knots, with ``knot_period_s``)."""
        if self.knot_period_s is None:
            return self.config
        knots = max(1, int(round(scenario.t_f_s / self.knot_period_s)))
        return dataclasses.replace(self.config, n_knots=knots)

    def make_planner(self, scenario: Scenario, rng: np.random.Generator) -> Planner:
        """A planner of this method for ``scenario``."""
        return Planner(scenario, self.problem_config(scenario), self.eps, rng, self.params, noise=self.noise,
                       retry_from_preplan=self.retry_from_preplan, environment=self.planning_environment,
                       cold_start=self.cold_start)

    def tracked_positions(self, t_s: float) -> np.ndarray | None:
        """The joint positions ``(theta, r, l, X)`` its feedback tracks at ``t_s``, ``(4,)`` or ``(n, 4)``
        (relative sensing noise scales the error to them); ``None`` without a plan or in the dwell."""
        if self.plan is None or t_s + 1e-9 >= self.t_f_s:
            return None
        return np.asarray(self.plan.sample(t_s)[1], float)[:4]

    def reset(self, scenario: Scenario, n: int, rng: np.random.Generator) -> None:
        t0 = time.perf_counter()
        planner = self.make_planner(scenario, rng)
        self.offline_planner = planner
        self.track(planner.plan(scenario.initial_state(self.params), 0.0, warm=False), scenario)
        self.offline_time_s = time.perf_counter() - t0
        self.online_time_s = 0.0

    def track(self, result: PlanResult, scenario: Scenario) -> None:
        """Fly ``result``'s plan from the scenario's start, as :meth:`reset` flies its own (a mission's first
        plan: the feedback integral at zero; the dwell at the target after ``t_f``)."""
        self.result = result
        self.plan = result.plan
        self.hold = scenario.initial_state(self.params)  # the start, at rest
        self.t_f_s = scenario.t_f_s
        self.target_y = scenario.target_y
        self.keeper = StationKeeper(self.config.gains, self.params)  # after t_f, as the feedback node does
        self.tracking = IntegratingLaw(self.law)  # each plant's F_I, as the feedback node keeps it
        self._holding = False



class RaSaaOnline(RaSaa):
    """RA-SAA+FB online, the paper's second phase: every plant replans every ``period_s`` from its
    measured state, on its own obstacle estimate as it sharpens, through the :class:`Planner` the
    planner node runs, and tracks its newest plan with the feedback law.

    The first plan (t = 0) is the offline one, shared by all plants (they start alike). A replan
    that is not feasible leaves the plant on its last plan, as the node does. With
    ``compute_delay_s`` 0 plans apply at once; with a delay ``d`` (simulated seconds, so a cell stays
    reproducible) each replan at tick ``t_k`` plans from the state predicted at ``t_k + b``, ``b`` the
    budget that ``d`` leaves (:class:`~uuv_planner.online.ComputeBudget`), takes over there, and is
    discarded when ``d`` makes it late (:func:`~uuv_planner.online.judge_arrival`), as the node's
    delay compensation does. With ``certify``, the first plan and each
    replan are certified (:meth:`Planner.certify`), as the node certifies every plan, and an
    uncertified replan is used only while no certified plan of the plant still covers the tick (the
    node's ``keep-certified`` policy); every certification's bound is kept in :attr:`certifications`,
    one record per plant that flies the plan.

    The plants' planners share the built problems (the cache); each keeps its own warm start, the
    first from the shared plan's.
    """

    def __init__(self, gains: FeedbackGains = FeedbackGains(), eps: float = 0.2, config: SaaConfig | None = None,
                 params: ModelParams = ModelParams(), name: str = "ra-saa-fb-online", period_s: float = 1.0,
                 min_remaining_s: float = 1.0, certify: CertifyConfig | None = None, compute_delay_s: float = 0.0,
                 **planning):
        """``planning``: :class:`RaSaa`'s keywords (noise, cold start, retry, knots)."""
        super().__init__(gains, eps, config, params, name, **planning)
        if not (period_s > 0.0 and min_remaining_s > 0.0):
            raise ValueError(f"period_s and min_remaining_s must be > 0, got {period_s}, {min_remaining_s}")
        self.period_s, self.min_remaining_s, self.certify = period_s, min_remaining_s, certify
        self.certifications: list[dict] = []
        self.set_compute_delay(compute_delay_s)

    def set_compute_delay(self, compute_delay_s: float) -> None:
        """The simulated compute time of a replan [s] (0: plans apply at once)."""
        self.timing = OnlineConfig(delay_compensation=compute_delay_s > 0.0, compute_delay_s=float(compute_delay_s))

    def reset(self, scenario: Scenario, n: int, rng: np.random.Generator) -> None:
        super().reset(scenario, n, rng)
        t0 = time.perf_counter()
        self.scenario, self.n = scenario, n
        self.prior = ObstacleUncertainty()
        streams = rng.spawn(2 * n + 1)
        self.certifications = []
        self._certified = [CertifiedInForce() for _ in range(n)]
        if self.certify is not None and self.result.feasible:  # the shared first plan is flown too: certify it
            self.result = self.offline_planner.certify(self.result, streams[2 * n], self.certify)
            self.plan = self.result.plan
            self._record(range(n), 0.0, self.result)
            for gate in self._certified:
                gate.flown(self.result)
        self.planners = []
        for i in range(n):
            planner = self.make_planner(scenario, streams[i])
            planner.continue_from(self.offline_planner)  # the first replan warm-starts from the offline plan
            self.planners.append(planner)
        self._certify_rngs = streams[n:2 * n]
        self.plans = [self.plan] * n
        self._pending: list[tuple[float, object] | None] = [None] * n  # (start, plan) of a replan not yet in force
        self._budget = ComputeBudget(self.timing, self.period_s, self.config.dt_s, realtime=False)
        self.replans_accepted = self.replans_late = 0
        self.offline_planner.prepare_horizons()  # the replans' shorter horizons, built before the clock runs
        self._estimate = np.broadcast_to(scenario.obstacle_array, (n, *scenario.obstacle_array.shape))
        self._fraction = np.ones(n)
        self._next_tick = self.period_s
        self.replans = self.replans_feasible = 0
        self.offline_time_s += time.perf_counter() - t0

    def tracked_positions(self, t_s: float) -> np.ndarray | None:
        if self.plan is None or t_s + 1e-9 >= self.t_f_s:
            return None
        return np.stack([np.asarray(plan.sample(t_s)[1], float)[:4] for plan in self.plans])

    def observe_obstacles(self, estimate: np.ndarray, fraction: np.ndarray | None = None) -> None:
        self._estimate = np.asarray(estimate, float).reshape(self.n, -1, 3)
        if fraction is not None:
            self._fraction = np.asarray(fraction, float).reshape(self.n)

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1, 12)
        if (self.plan is not None and t_s + 1e-9 >= self._next_tick
                and self.t_f_s - self._next_tick >= self.min_remaining_s - 1e-9):
            t0 = time.perf_counter()
            self._replan(x, self._next_tick)
            self._next_tick = round(self._next_tick + self.period_s, 9)
            self.online_time_s += time.perf_counter() - t0
        if self.plan is None or t_s + 1e-9 >= self.t_f_s:
            return super().command(k, t_s, x)
        t0 = time.perf_counter()
        for i, pending in enumerate(self._pending):  # a delayed replan takes over at its start
            if pending is not None and pending[0] <= t_s + 1e-9:
                self.plans[i], self._pending[i] = pending[1], None
        samples = [plan.sample(t_s) for plan in self.plans]
        u_ff = np.stack([s[0] for s in samples])
        x_nom = np.stack([s[1] for s in samples])
        u = self.tracking.step(u_ff, x_nom, x, t_s)
        self.online_time_s += time.perf_counter() - t0
        return u

    def _replan(self, x: np.ndarray, tick: float) -> None:
        integral = np.broadcast_to(self.tracking.integral_n, (self.n, 4))
        delayed = self.timing.delay_compensation
        start = round(tick + self._budget.next(limit_s=self.t_f_s - tick - self.config.dt_s), 9) if delayed else tick
        for i, planner in enumerate(self.planners):
            planner.update_obstacles(self._estimate[i], self.prior.scaled(float(self._fraction[i])))
            x0, integral0 = (predict_state(planner, self.plans[i], x[i], integral[i], tick, start) if delayed
                             else (x[i], integral[i]))
            result = planner.plan(x0, start, integral_n=integral0, measured=True)
            self.replans += 1
            if not result.feasible or result.plan is None:
                continue
            self.replans_feasible += 1
            if self.certify is not None:
                result = planner.certify(result, self._certify_rngs[i], self.certify)
                self._record([i], tick, result)
            if not self._certified[i].admits(result, tick):
                continue  # keep-certified: the last certified plan still covers the tick
            if delayed:
                taken, late_by = judge_arrival(start, tick + self.timing.compute_delay_s, self.timing.late_tolerance_s)
                self.replans_late += late_by > 0.0
                if not taken:
                    continue  # discarded as late: the plant flies on
                self._pending[i] = (start, result.plan)
            else:
                self.plans[i] = result.plan
            self._certified[i].flown(result)
            self.replans_accepted += 1

    def _record(self, plants, t_s: float, result) -> None:
        """Keep a certification's bound for each plant whose plan it certified."""
        c = result.certification
        for i in plants:
            self.certifications.append({"plant": i, "t_s": t_s, "status": c.status,
                                        "bound": c.certified_collision_bound, "margin_m": c.margin_m})


class RaSaa3d(PlanFollower):
    """RA-SAA(+FB) on the 3D model (docs/model3d.md, "The planner in 3D"), in a
    :class:`~uuv_sim.scene3d.Scene3d`: one SAA solve from the start over the whole horizon, the
    problem of :mod:`uuv_planner.saa` on the 3D kind (its spheres, piles and sloping seabed, each
    sample's drawn around the scene's estimate), then the plan tracked by the one feedback law on the
    six joints, each plant with its own integral. After ``t_f`` it keeps station at the target
    (:class:`~uuv_feedback.tracker.StationKeeper` in 3D, from the tracking law's integral); without a
    plan it holds the start at the trim (the planar fallback).

    A cold solve that ends infeasible is retried once from the deterministic plan (N = 1, the expected
    model, no noise, the obstacles where they are expected), as the planar planner retries; the better
    of the two is flown (feasible first, then the lower objective), as the planar controller flies its
    own.
    """

    def __init__(self, gains: FeedbackGains = FeedbackGains(), eps: float = 0.2, config: SaaConfig | None = None,
                 params: ModelParams3d = ModelParams3d(), name: str = "ra-saa-fb", noise: NoiseConfig = NoiseConfig(),
                 uncertainty: ObstacleUncertainty3d = ObstacleUncertainty3d()):
        self.config = SaaConfig(gains=gains) if config is None else config
        self.eps, self.params, self.name, self.noise, self.uncertainty = eps, params, name, noise, uncertainty
        self.law = FeedbackLaw(self.config.gains, params)
        self.result: PlanResult | None = None
        self.plan = None
        self.offline_time_s = self.online_time_s = 0.0
        self.solves = 0

    def problem_config(self, scene: Scene3d) -> SaaConfig:
        """The SAA settings of ``scene``'s solve: its spheres and piles in the structure."""
        return dataclasses.replace(self.config, n_obstacles=len(scene.spheres), n_piles=len(scene.piles))

    def reset(self, scene: Scene3d, n: int, rng: np.random.Generator) -> None:
        t0 = time.perf_counter()
        cfg = self.problem_config(scene)
        steps = int(round(scene.t_f_s / cfg.dt_s))
        problem = get_problem(cfg, steps, self.params)
        self.hold = rest_state_3d(scene.start_y, self.params)
        samples = draw_samples_3d(rng, cfg.n_samples, self.eps, scene, steps, cfg.dt_s, self.noise, self.params,
                                  self.uncertainty)
        request = SolveRequest(self.hold, scene.target_y, steps, samples, np.zeros((0, 3)))
        result = problem.solve(request)
        self.solves = 1
        if not result.feasible and result.plan is not None:
            preplan = self._deterministic_plan(cfg, scene, steps)
            if preplan.plan is not None:
                again = problem.solve(dataclasses.replace(request, initial_u=preplan.plan.u))
                self.solves += 2
                if again.feasible or (again.plan is not None and again.status == result.status
                                      and again.objective < result.objective):
                    result = again
        self.result, self.plan, self.t_f_s, self.target_y = result, result.plan, scene.t_f_s, scene.target_y
        self.tracking = IntegratingLaw(self.law)
        self.keeper = StationKeeper(self.config.gains, self.params)
        self._holding = False
        self.offline_time_s = time.perf_counter() - t0
        self.online_time_s = 0.0

    def _deterministic_plan(self, cfg: SaaConfig, scene: Scene3d, steps: int) -> PlanResult:
        """The plan of the expected model without noise around the expected obstacles (N = 1), solved cold."""
        one = draw_samples_3d(np.random.default_rng(0), 1, 0.0, scene, steps, cfg.dt_s, NoiseConfig.off(), self.params,
                              ObstacleUncertainty3d(0.0, 0.0, 0.0))
        problem = get_problem(dataclasses.replace(cfg, n_samples=1), steps, self.params)
        return problem.solve(SolveRequest(self.hold, scene.target_y, steps, one, np.zeros((0, 3))))

