"""Planning a scenario online: shrinking-horizon replanning and honest validation.

:class:`Planner` holds the mission (target, ``t_f``) and the obstacle
estimate, draws fresh samples for each solve from its generator, and replans
from a measured state over the remaining horizon, warm-started from the
previous plan shifted in time. The low-rate planner node calls it.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
from uuv_msgs_py.types import Plan

from uuv_feedback.law import FeedbackLaw
from uuv_sim.integrate import rollout
from uuv_sim.metrics import signed_clearance
from uuv_sim.environment import Environment, EnvironmentUncertainty
from uuv_sim.model import NUMPY_OPS, ModelParams, output_map
from uuv_sim.scenario import Scenario
from uuv_sim.uncertainty import NoiseConfig, ObstacleUncertainty, check_eps, measure

from .cvar import cvar
from .certify import STATUS_CERTIFIED, STATUS_UNCERTIFIED, Certification, CertifyConfig, clopper_pearson_upper
from .saa import (
    STATUS_INFEASIBLE, PlanResult, SaaConfig, SampleDraws, SampleSet, SolveBudget, SolveRequest, draw_samples, get_problem,
)


COLD_STARTS = ("trim", "preplan", "open-water-preplan")  # where a solve with no plan behind it starts (Planner's cold_start)
_OUT_OF_REACH = np.array([0.0, -1.0e4, 0.0])  # an obstacle row no path comes near: (x, d, radius) [m]


@dataclass(frozen=True)
class Validation:
    """Out-of-sample behaviour of a plan on fresh sampled models.

    Attributes:
        n: fresh samples rolled out in closed loop.
        cvar_m, var_m: empirical CVaR_alpha and VaR of ``sup_t C`` (exact max) [m].
        collisions: how many of the ``n`` paths enter their true obstacle.
        terminal_error_mean_m: mean ``|y(t_f) - y_d|`` [m].
        terminal_mean_sq_error_m2: mean ``|y(t_f) - y_d|²`` [m²].
        terminal_speed_mean_m_s: mean ``|dy/dt(t_f)|`` [m/s].
        spread_m: RMS distance of the UUV paths from their mean path [m].
        collided: which of the ``n`` plants collided, ``(n,)`` bool: plant by plant, so two plans
            validated from the same generator (the same plants) can be paired.
    """

    n: int
    alpha: float
    cvar_m: float
    var_m: float
    collisions: int
    terminal_error_mean_m: float
    terminal_mean_sq_error_m2: float
    terminal_speed_mean_m_s: float
    spread_m: float
    collided: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool), repr=False, compare=False)

    @property
    def collision_rate(self) -> float:
        """The fraction of the ``n`` paths that enter their true obstacle."""
        return self.collisions / self.n

    def collision_bound(self, beta: float = 0.05) -> float:
        """The one-sided ``1 - beta`` Clopper–Pearson upper bound on P(collision) these samples certify."""
        return clopper_pearson_upper(self.collisions, self.n, beta)


def closed_loop(plan: Plan, law: FeedbackLaw, models, x0, process, sensing, integral0_n=None,
                relative_sensing: bool = False):
    """Roll ``plan`` on ``models`` with the feedback law (numpy, batched); ``integral0_n``: the law's
    integral state ``F_I`` [N] at the start (default zero), as in the SAA's samples. The models'
    waves run on the plan's clock (``plan.t0_s``). ``relative_sensing``: ``sensing`` scales the
    tracking error (:attr:`NoiseConfig.sensing_relative`)."""
    return closed_loop_with_integral(plan, law, models, x0, process, sensing, integral0_n, relative_sensing)[0]


def closed_loop_with_integral(plan: Plan, law: FeedbackLaw, models, x0, process, sensing, integral0_n=None,
                              relative_sensing: bool = False):
    """:func:`closed_loop`, and the law's integral ``F_I`` at the end, ``(4, n)`` [N]."""
    integral = [np.zeros(models.n) + (0.0 if integral0_n is None else float(integral0_n[i])) for i in range(4)]

    def policy(k, x):  # plan entries are scalars shared by all samples: numpy broadcasts them
        seen = measure(list(x), list(sensing[k]), plan.nominal[k] if relative_sensing else None)
        if not law.has_integral:
            return law.components(plan.u[k], plan.nominal[k], seen, NUMPY_OPS)
        mu = law.components(plan.u[k], plan.nominal[k], seen, NUMPY_OPS, integral)
        integral[:] = law.integral_step(integral, plan.nominal[k], seen, plan.dt_s, NUMPY_OPS)
        return mu

    return rollout(x0, policy, models, plan.dt_s, plan.steps, process, plan.t0_s), np.array(integral)


def validate_plan(
    plan: Plan,
    target_y,
    obstacles: np.ndarray,
    rng: np.random.Generator,
    n: int,
    eps: float,
    config: SaaConfig,
    params: ModelParams = ModelParams(),
    noise: NoiseConfig = NoiseConfig(),
    obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
    environment: Environment | None = None,
    environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
    integral0_n=None,
    measured_start: bool = False,
) -> Validation:
    """Roll the plan in closed loop on ``n`` fresh samples: what the SAA promised, checked (in
    currents and waves drawn around ``environment``, when given). ``integral0_n``: the feedback
    law's integral ``F_I`` [N] at the plan's start, as the SAA's samples had it (default zero).

    ``measured_start``: the plan starts from a measured state (a replan), so the vehicle is not
    exactly there: each fresh plant starts at the measurement minus its own draw of the sensing
    noise on ``(q, q_dot)`` (:meth:`NoiseConfig.sensing_noise` over the plan's ``dt_s``, the
    campaign's measurement interval; the node's 200 Hz states are less noisy, so it is
    conservative there). The SAA's samples all start from the measurement, as in the paper; the
    validation is what judges the plan against where the vehicle may be."""
    fresh = draw_samples(rng, n, eps, obstacles, plan.steps, plan.dt_s, noise, params, obstacle_uncertainty,
                         environment, environment_uncertainty)
    x0 = np.asarray(plan.nominal[0], dtype=float)
    if measured_start and not noise.sensing_relative:  # drawn after the samples, so an exact start's
        x0 = np.repeat(x0[None, :], n, axis=0)           # validation is what it was
        x0[:, :8] -= noise.sensing_noise(rng, 1, n, plan.dt_s)[0].T
    result = closed_loop(plan, FeedbackLaw(config.gains, params), fresh.models, x0, fresh.process,
                         fresh.sensing, integral0_n, noise.sensing_relative)
    y = result.outputs
    sup_c = signed_clearance(y[:, 1:], fresh.models.obstacles[:, None]).max(axis=1)
    c, v = cvar(sup_c, config.alpha)
    err = np.linalg.norm(y[:, -1] - np.asarray(target_y), axis=1)
    speed = np.linalg.norm(result.final_output_velocity, axis=1)
    spread = float(np.sqrt(np.mean(np.sum((y[:, :, :2] - y[:, :, :2].mean(axis=0)) ** 2, axis=2))))
    return Validation(n, config.alpha, c, v, int(np.sum(sup_c > 0.0)), float(err.mean()),
                      float(np.mean(err ** 2)), float(speed.mean()), spread, sup_c > 0.0)


class Planner:
    """RA-SAA(+FB) for one scenario: plan, replan over the shrinking horizon, validate."""

    def __init__(
        self,
        scenario: Scenario,
        config: SaaConfig = SaaConfig(),
        eps: float = 0.2,
        rng: np.random.Generator | None = None,
        params: ModelParams = ModelParams(),
        noise: NoiseConfig = NoiseConfig(),
        obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
        retry_from_preplan: bool = True,
        environment: Environment | None = None,
        environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
        cold_start: str = "trim",
        common_random_numbers: bool = False,
        stratified_wave_phase: bool = False,
        fixed_knots: bool = False,
    ):
        """``environment``: the estimated current and wave, around which each solve draws its samples'
        (the problem then has ``water``); ``None``: planning for still water (blind to any current).
        ``cold_start``: where a solve with no plan behind it starts. ``trim``: the gravity trim (the
        campaign's); ``preplan``: the deterministic N = 1 plan, solved first (in a blocked scene it
        cuts the iterations; in an open one it costs the preplan: docs/planner.md, "Status, warm start and retry");
        ``open-water-preplan``: the deterministic N = 1 plan with the obstacles left out, as the
        authors' ``planningAndSimulateSAA.m`` always starts (``consider_collision`` false).
        ``noise``: the samples' process and sensing noise (relative sensing noise sets the problem's
        ``sensing_relative``).
        ``common_random_numbers``: a leg's replans keep its first solve's standard draws, mapped
        through the current estimates, the noise shifted by the steps flown (:class:`SampleDraws`);
        off, every solve draws fresh samples (docs/planner.md, "Common random numbers").
        ``fixed_knots``: a leg's replans keep its first solve's knots at their times (the elapsed
        ones unused) instead of spreading all of them over the remaining horizon, so the previous
        plan is exactly a plan of the replan's problem (docs/planner.md, "Common random numbers").
        ``stratified_wave_phase``: in water, the samples' wave phases spread evenly over the cycle
        (docs/environment.md, "The planner samples the water")."""
        if cold_start not in COLD_STARTS:
            raise ValueError(f"cold_start must be one of {COLD_STARTS}, got {cold_start!r}")
        if environment is not None:
            config = dataclasses.replace(config, water=True)
        if noise.sensing_relative != config.sensing_relative:
            config = dataclasses.replace(config, sensing_relative=noise.sensing_relative)
        if len(scenario.obstacles) != config.n_obstacles:
            raise ValueError(f"config is for {config.n_obstacles} obstacles, scenario has {len(scenario.obstacles)}")
        self.scenario = scenario
        self.config = config
        self.eps = check_eps(eps)
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.params = params
        self.noise = noise
        self.obstacle_uncertainty = obstacle_uncertainty
        self.environment = environment
        self.environment_uncertainty = environment_uncertainty
        self.obstacles = scenario.obstacle_array
        self.last: PlanResult | None = None
        self.problem = get_problem(config, scenario.steps(config.dt_s), params)
        self.retry_from_preplan = retry_from_preplan
        self.cold_start = cold_start
        if cold_start != "trim":  # every cold solve starts from it (a retry's is built by prepare_horizons)
            self._preplan_problem(scenario.steps(config.dt_s))
        self._cold_next = False
        self.obstacle_margin_m = 0.0  # on every sampled obstacle's radius; certification moves it
        self._solved: SolveRequest | None = None  # what the last plan was solved from
        self._warm_point = None  # this planner's own warm start: planners of one structure share its problem
        self.common_random_numbers = bool(common_random_numbers)
        self.stratified_wave_phase = bool(stratified_wave_phase)
        self.fixed_knots = bool(fixed_knots)
        self._knot_origin: tuple[float, int] | None = None  # the leg's first solve: its time and horizon
        self._draws: SampleDraws | None = None  # the leg's kept draws (common random numbers)

    def continue_from(self, other: "Planner") -> None:
        """Replan next from ``other``'s last plan, its primal-dual point and its certification margin, as
        if this planner had made it (a planner of the same problem): each plant's planner from the plan
        all plants share."""
        if other.config != self.config or other.params != self.params:
            raise ValueError("continue from a planner of the same problem")
        self.last, self._warm_point, self.obstacle_margin_m = other.last, other._warm_point, other.obstacle_margin_m
        self._draws, self._knot_origin = other._draws, other._knot_origin

    def prepare_horizons(self) -> int:
        """Build now every shorter horizon's problem a replan of this leg will use, and the full
        horizon's deterministic problem a failed cold solve retries from, so that no replan waits for
        a build: the node and the baselines call it before their clock runs. Returns how many horizons
        were fetched (cached ones cost a lookup: 0.1-0.2 s each from the compiled cache, 10-20 s each
        to compile at N = 10).

        Without it, the first retry builds the retry's problem: a planner that never retries never
        compiles it, which on an empty cache saves a compile per planner."""
        bucket = self.config.horizon_bucket_steps
        caps = range(bucket, self.config.steps_cap(self.scenario.steps(self.config.dt_s)) + 1, bucket)
        for cap in caps:
            get_problem(self.config, cap, self.params)
        if self.retry_from_preplan:
            self._preplan_problem(self.scenario.steps(self.config.dt_s))
        return len(caps)

    def retarget(self, scenario: Scenario) -> None:
        """Plan toward ``scenario``'s target and arrival time from the next call on.

        The next solve starts cold (the previous plan still seeds the inputs),
        since the old multipliers belong to another target.
        """
        self.scenario = scenario
        self._cold_next = True
        self._draws = None
        self._knot_origin = None

    def remaining_steps(self, t_s: float) -> int:
        return int(math.floor((self.scenario.t_f_s - t_s) / self.config.dt_s + 1e-9))

    def update_obstacles(self, estimate: np.ndarray, uncertainty: ObstacleUncertainty) -> None:
        """A new obstacle estimate and its uncertainty (e.g. a closer look)."""
        self.obstacles = np.asarray(estimate, dtype=float).reshape(-1, 3)
        self.obstacle_uncertainty = uncertainty

    def update_environment(self, estimate: Environment) -> None:
        """A new estimate of the current (and wave), e.g. from the current sensor; a planner built for
        still water (``environment=None``) stays blind to it."""
        if self.environment is None:
            raise ValueError("this planner plans for still water: build it with an environment to model one")
        self.environment = estimate

    def plan(self, x: np.ndarray, t_s: float = 0.0, warm: bool = True, integral_n=None,
             measured: bool = False, budget: SolveBudget | None = None) -> PlanResult:
        """Plan from state ``x`` at time ``t_s`` to ``t_f``, warm-started from the last plan;
        ``integral_n``: the feedback law's integral ``F_I`` [N] now (default zero); ``measured``:
        ``x`` is a measurement (sensing noise), not the known start, and validation
        (:meth:`validate`, :meth:`certify`) draws each fresh plant's start around it; ``budget``:
        an anytime solve, which returns its best feasible iterate at the budget (status ``budget``;
        no retry then: the budget is spent)."""
        steps = self.remaining_steps(t_s)
        # the smallest built horizon that holds the remaining steps (cached): an iteration's cost is
        # proportional to the horizon built, so a shrinking horizon gets cheaper. Every horizon's problem
        # has the same variables and rows, so the warm start carries over.
        self.problem = get_problem(self.config, max(steps, 1), self.params)
        warm = warm and not self._cold_next
        self._cold_next = False
        samples = self._samples(t_s, max(steps, 1))
        previous = self.last.plan if (warm and self.last is not None) else None
        if previous is not None:
            self.problem.restore(self._warm_point)
        initial_u = previous.shifted_inputs(t_s, steps) if previous is not None and steps > 0 else None
        from_preplan = previous is None and self.cold_start != "trim" and steps > 0
        if from_preplan:
            preplan = self._deterministic_plan(np.asarray(x, float), t_s, steps, integral_n,
                                               open_water=self.cold_start == "open-water-preplan")
            initial_u = None if preplan.plan is None else preplan.plan.u
        request = SolveRequest(x, self.scenario.target_y, steps, samples, self.obstacles, initial_u=initial_u,
                               warm=previous is not None, t0_s=t_s, integral0_n=integral_n,
                               obstacle_margin_m=self.obstacle_margin_m, expected_environment=self.environment,
                               budget=budget, measured_start=bool(measured), knot_grid=self._knot_grid(t_s, steps))
        result = self.problem.solve(request)
        # a cold solve that fails has no plan behind it: retry. A warm replan that fails leaves the last
        # plan in force (the node and the campaign keep it), and the retry's cold solves take seconds
        if (result.status == STATUS_INFEASIBLE and result.plan is not None and self.retry_from_preplan
                and not result.warm_started and not from_preplan and budget is None):  # (a solve from the preplan is its retry)
            result = self._retry_from_preplan(request, result)
        if result.plan is not None:
            self.last = result
            self._solved = dataclasses.replace(request, budget=None)
        self._warm_point = self.problem.warm_point
        return result

    def _knot_grid(self, t_s: float, steps: int) -> tuple[int, int] | None:
        """With ``fixed_knots``: the leg's knot grid at ``t_s`` (set by the leg's first solve)."""
        if not self.fixed_knots or steps < 1:
            return None
        if self._knot_origin is not None:
            t0, horizon = self._knot_origin
            flown = (t_s - t0) / self.config.dt_s
            if abs(flown - round(flown)) < 1e-6 and 0 <= round(flown) and round(flown) + steps <= horizon:
                return int(round(flown)), horizon
        self._knot_origin = (float(t_s), int(steps))
        return 0, int(steps)

    def _samples(self, t_s: float, steps: int) -> SampleSet:
        """A solve's samples: fresh, or the leg's kept draws mapped through the current estimates."""
        cfg = self.config
        if not self.common_random_numbers:
            return draw_samples(self.rng, cfg.n_samples, self.eps, self.obstacles, steps, cfg.dt_s, self.noise,
                                self.params, self.obstacle_uncertainty, self.environment, self.environment_uncertainty,
                                self.stratified_wave_phase)
        water = self.environment is not None
        if self._draws is None or not self._draws.covers(t_s, steps, cfg.n_samples, cfg.n_obstacles, water):
            self._draws = SampleDraws.draw(self.rng, cfg.n_samples, cfg.n_obstacles, steps, water, t_s, cfg.dt_s,
                                           self.stratified_wave_phase)
        return self._draws.realise(t_s, steps, self.eps, self.obstacles, self.noise, self.params,
                                   self.obstacle_uncertainty, self.environment, self.environment_uncertainty)

    def certify(self, result: PlanResult, rng: np.random.Generator,
                config: CertifyConfig = CertifyConfig()) -> PlanResult:
        """Certify this planner's last plan: validate it on fresh samples and, while its bound is above
        ``config.risk_target``, re-solve with a margin on every sampled obstacle and validate again.

        Each round draws ``config.validation_samples`` fresh plants from the
        planner's uncertainty (``rng``) and bounds P(collision) at
        ``config.beta_per_round``, so every round's bound holds together with
        probability ``>= 1 - beta`` and the one reported is valid whichever
        round it comes from. With ``search`` ``bisect``, the margin is doubled
        from ``first_margin_m`` until a plan certifies, then bisected toward
        the smallest margin that does, while rounds and ``budget_s`` last; a
        margin that leaves no feasible plan before any certified is a
        ceiling, and the margin is bisected between the largest uncertified
        one and it. With ``step``, it moves from the plan's carried margin by
        ``step_m`` (:class:`CertifyConfig`). Re-solves reuse
        the plan's sampled models and warm-start; nothing is rebuilt.

        Returns the plan kept, with its :class:`Certification`: the
        certified plan of least margin, or (``uncertified``) the plan of
        lowest bound. It becomes the planner's last plan, and its margin the
        next replan's.
        """
        started = time.perf_counter()
        if result.plan is None or result is not self.last:
            raise ValueError("certify the planner's last plan (one with a trajectory)")
        solved = self._solved
        self.problem.restore(self._warm_point)
        beta = config.beta_per_round
        rounds = 0
        last_round_s = 0.0

        def judge(candidate):
            nonlocal rounds
            validation = self.validate(candidate, rng, config.validation_samples)
            rounds += 1
            return clopper_pearson_upper(validation.collisions, validation.n, beta), validation

        def time_left() -> bool:
            return rounds < config.max_rounds and time.perf_counter() - started + last_round_s <= config.budget_s

        def solve(margin):
            return self.problem.solve(dataclasses.replace(solved, initial_u=result.plan.u, warm=True,
                                                          obstacle_margin_m=margin))

        bound, validation = judge(result)
        tried = [(bound, result, validation)]
        certified = tried[0] if bound <= config.risk_target else None
        if config.search == "step":
            carried, step = result.obstacle_margin_m, config.step_m
            validated = [result.plan.u]

            def new_plan(margin):
                """``(plan, feasible)`` at ``margin``, solved from the plan's own point; the plan is
                ``None`` when the solve returns one already validated (the margin's rows inactive)."""
                self.problem.restore(self._warm_point)
                candidate = solve(margin)
                if not candidate.feasible:
                    return None, False
                if any(np.allclose(candidate.plan.u, u, rtol=0.0, atol=1e-6) for u in validated):
                    return None, True
                validated.append(candidate.plan.u)
                return candidate, True

            # one step down, kept if it certifies too; only from a bound with room (at most half the target):
            # nearer the target a step down mostly fails, and costs a round a replan
            if certified is not None and carried > 0.0 and bound <= 0.5 * config.risk_target and time_left():
                candidate = new_plan(max(carried - step, 0.0))[0]
                if candidate is not None:
                    bound, validation = judge(candidate)
                    tried.append((bound, candidate, validation))
                    certified = tried[-1] if bound <= config.risk_target else certified
            low, ceiling = carried, None  # up by steps; below a margin that leaves no plan, halve the gap
            while certified is None and time_left():
                if ceiling is None:
                    margin = min(low + step, config.max_margin_m)
                    if margin <= low:
                        break
                elif ceiling - low < 0.25 * step:
                    break
                else:
                    margin = 0.5 * (low + ceiling)
                round_start = time.perf_counter()
                candidate, feasible = new_plan(margin)
                if not feasible:
                    ceiling = margin
                    continue
                if candidate is not None:
                    bound, validation = judge(candidate)
                    tried.append((bound, candidate, validation))
                    last_round_s = time.perf_counter() - round_start
                    if bound <= config.risk_target:
                        certified = tried[-1]
                        break
                low = margin
            return self._keep(tried, certified, config, rounds, started)
        # bisection bracket: the largest margin that did not certify, the least that did. A plan that
        # certifies with the margin carried from the last replan brackets [0, that margin], so the
        # margin can come down again as the vehicle leaves the obstacle behind.
        low = 0.0 if certified is not None else result.obstacle_margin_m
        high = result.obstacle_margin_m if certified is not None else None
        ceiling = None  # the least margin that left no feasible plan, while none certified
        resolution = 0.25 * config.first_margin_m
        margin = min(max(2.0 * low, low + config.first_margin_m), config.max_margin_m)
        while time_left():
            if certified is not None:  # bisect down toward the least margin that certifies
                if high - low < resolution:
                    break
                margin = 0.5 * (low + high)
            round_start = time.perf_counter()
            candidate = solve(margin)
            if candidate.feasible:
                bound, validation = judge(candidate)
                tried.append((bound, candidate, validation))
                if bound <= config.risk_target:
                    certified, high = tried[-1], margin
                else:
                    low = margin
            elif certified is None:  # more margin leaves no feasible plan: look below it
                ceiling = margin
            else:
                low = margin
            last_round_s = time.perf_counter() - round_start
            if certified is None:  # climb: double up to the largest margin, or halve the gap below a ceiling
                if ceiling is not None:
                    if ceiling - low < resolution:
                        break
                    margin = 0.5 * (low + ceiling)
                elif margin >= config.max_margin_m:
                    break
                else:
                    margin = min(2.0 * margin, config.max_margin_m)
        return self._keep(tried, certified, config, rounds, started)

    def _keep(self, tried, certified, config: CertifyConfig, rounds: int, started: float) -> PlanResult:
        """The end of a certification: the certified plan, or the tried one of lowest bound."""
        bound, kept, validation = certified if certified is not None else min(tried, key=lambda t: t[0])
        certification = Certification(
            status=STATUS_CERTIFIED if certified is not None else STATUS_UNCERTIFIED,
            certified_collision_bound=bound, validation_collision_rate=validation.collision_rate,
            margin_m=kept.obstacle_margin_m, n_samples_used=self.config.n_samples, rounds=rounds,
            time_s=time.perf_counter() - started, beta=config.beta, risk_target=config.risk_target)
        kept = dataclasses.replace(kept, certification=certification)
        self.last = kept
        self._warm_point = self.problem.warm_point
        self.obstacle_margin_m = kept.obstacle_margin_m
        return kept

    def _preplan_problem(self, steps: int):
        """The deterministic N = 1 problem of this structure (cached like every problem)."""
        return get_problem(dataclasses.replace(self.config, n_samples=1), steps, self.params)

    def _deterministic_plan(self, x, t_s, steps, integral_n=None, open_water: bool = False) -> PlanResult:
        """The deterministic plan (N = 1, the expected model, no noise), solved cold; ``open_water``:
        with the obstacles left out (moved out of reach: the problem's structure keeps its rows)."""
        # the expected model in the estimated current, on flat water (a wave of unknown phase has zero mean)
        expected = None if self.environment is None else dataclasses.replace(self.environment, wave_amplitude_m=0.0)
        obstacles = self.obstacles
        if open_water:
            obstacles = np.tile(_OUT_OF_REACH, (len(self.obstacles), 1))
        deterministic = draw_samples(np.random.default_rng(0), 1, 0.0, obstacles, max(steps, 1),
                                     self.config.dt_s, NoiseConfig(process_std=(0.0,) * 4, sensing_std=0.0),
                                     self.params, ObstacleUncertainty(0.0, 0.0), expected,
                                     EnvironmentUncertainty.none())
        return self._preplan_problem(steps).solve(SolveRequest(
            x, self.scenario.target_y, steps, deterministic, obstacles, t0_s=t_s, integral0_n=integral_n,
            expected_environment=self.environment))

    def _retry_from_preplan(self, request: SolveRequest, first: PlanResult) -> PlanResult:
        """The authors' remedy: re-solve ``request`` cold from the deterministic plan; the better of the
        two solves is kept (feasible first, then the lower objective)."""
        preplan = self._deterministic_plan(request.x0, request.t0_s, request.steps, request.integral0_n)
        if preplan.plan is None:
            return dataclasses.replace(first, retry="infeasible")
        again = self.problem.solve(dataclasses.replace(request, initial_u=preplan.plan.u, warm=False))
        if again.feasible or (again.plan is not None and again.status == first.status
                              and again.objective < first.objective):
            return dataclasses.replace(again, retry=again.status)
        return dataclasses.replace(first, retry=again.status)

    @property
    def solved_request(self) -> SolveRequest | None:
        """What the last plan was solved from (``None`` before any plan): solving it again gives that plan."""
        return self._solved

    @property
    def start_integral_n(self) -> np.ndarray | None:
        """The feedback law's integral ``F_I`` [N] that the last plan was solved, and is validated, from
        (``None``: zero, or no plan yet)."""
        solved = self._solved
        return None if solved is None or solved.integral0_n is None else np.array(solved.integral0_n, dtype=float)

    def validate(self, result: PlanResult, rng: np.random.Generator, n: int = 1000) -> Validation:
        """Validate a plan of this planner's last start on ``n`` fresh samples, from that start's
        state and feedback integral: the closed loop its SAA solved (certification validates
        every candidate this way), from starts drawn around a measured state."""
        if result.plan is None:
            raise ValueError(f"nothing to validate: {result.status} ({result.reason})")
        solved = self._solved
        return validate_plan(result.plan, self.scenario.target_y, self.obstacles, rng, n, self.eps, self.config,
                             self.params, self.noise, self.obstacle_uncertainty, self.environment,
                             self.environment_uncertainty, None if solved is None else solved.integral0_n,
                             solved is not None and solved.measured_start)

    def nominal_outputs(self, result: PlanResult) -> np.ndarray:
        return output_map(result.plan.nominal)
