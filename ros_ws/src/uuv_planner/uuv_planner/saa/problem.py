"""The SAA problem's solver side: pack a request, bound every row by name, solve, classify.

:class:`SaaProblem` is built once per structure (:func:`get_problem` caches it)
and solved many times: :meth:`SaaProblem.solve` packs a :class:`SolveRequest`
into the parameters, guesses from a plan on the step grid, hands an
:class:`~uuv_planner.saa.solvers.NlpStart` to the configured solver, keeps its
primal-dual point (:class:`WarmStart`) and classifies the result
(:class:`PlanResult`).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from uuv_msgs_py.types import Plan

from uuv_sim.environment import Environment
from uuv_sim.model import NUMPY_OPS, ModelParams, join, split
from uuv_sim.model3d import ModelParams3d

from ..cvar import cvar
from .config import _RU_AUX_MM_PER_M, SaaConfig, SolveRequest
from .sampling import SampleSet
from .result import STATUS_BUDGET, STATUS_FAILED, STATUS_FEASIBLE, STATUS_INFEASIBLE, PlanResult, WarmStart
from .solvers import SOLVER_CLASSES, NlpOutput, NlpStart, SolverError, compile_nlp
from .transcription import SaaTranscription, arrival_velocity, knot_matrix

class SaaProblem:
    """The solver of a :class:`SaaTranscription`: built once, solved many times.

    :meth:`solve` packs a new start state, target, horizon, obstacles, sampled
    models and noise into the parameters, guesses (from a plan on the step
    grid), keeps the previous primal-dual point as a typed
    :class:`WarmStart`, and classifies every result (:class:`PlanResult`).
    """

    def __init__(self, config: SaaConfig, steps_cap: int, params: ModelParams | ModelParams3d = ModelParams()):
        import casadi as ca

        t0 = time.perf_counter()
        self.transcription = t = SaaTranscription(config, steps_cap, params)
        self.kind = t.kind
        self.config, self.params, self.steps_cap, self.law = config, params, t.steps_cap, t.law
        self.variables, self.rows, self.epigraph = t.variables, t.rows, t.epigraph
        self.compiled_nlp = compiled = compile_nlp(t, config)
        self.solver = SOLVER_CLASSES[config.solver](t, config, compiled)
        warm = config.warm_solver or config.solver
        self.warm_solver = self.solver if warm == config.solver else SOLVER_CLASSES[warm](t, config, compiled)
        library = compiled.library
        self.compiled = library is not None
        self._rows_at = ca.external("nlp", library) if self.compiled else t.nlp  # (w, p) -> (f, g)
        # what reads a solution (its rows per sample, its trajectories): interpreted, 20 ms a solve at N = 10
        self._terms, self._report = ((ca.external("terms", library), ca.external("report", library))
                                     if self.compiled else (t.terms, t.report))
        self.build_time_s = time.perf_counter() - t0
        self._warm: WarmStart | None = None
        self.last_stats: dict = {}

    @property
    def warm_point(self) -> WarmStart | None:
        """The last solve's primal-dual point, the next warm start's (``None`` before any solve)."""
        return self._warm

    def restore(self, point: WarmStart | None) -> None:
        """Warm-start the next solve from ``point`` (a point of this problem): several planners may
        share one built problem and each keep its own warm start."""
        if point is not None and point.w.shape != (self.variables.size,):
            raise ValueError(f"warm start of {point.w.shape[0]} variables for a problem of {self.variables.size}")
        self._warm = point

    # -- parameter packing -------------------------------------------------
    def _water_parameters(self, samples: SampleSet, expected: Environment | None, t0_s: float, steps: int) -> dict:
        """The water blocks: each step's mission time (the frozen tail at ``t_f``), the samples' currents
        and waves ``(6, N)``, the nominal's current ``(v_0, s)``."""
        S, N = self.steps_cap, self.config.n_samples
        times = t0_s + self.config.dt_s * np.minimum(np.arange(S), steps)
        water = samples.models.environment
        env = water.stack() if water is not None else np.zeros((6, N))
        estimate = Environment() if expected is None else expected
        return {"t_s": times, "env": env,
                "current": (estimate.current_surface_m_s, estimate.current_shear_per_s)}

    def _pack(self, values: dict) -> np.ndarray:
        parts = []
        for name, shape in self.transcription.parameters:
            a = np.asarray(values[name], dtype=float).reshape(shape)
            parts.append(a.ravel(order="F"))
        return np.concatenate(parts)

    def parameters(self, x0, target_y, steps: int, samples: SampleSet, t0_s: float = 0.0, integral0_n=None,
                   obstacle_margin_m: float = 0.0, expected_environment: Environment | None = None,
                   knot_grid: tuple[int, int] | None = None) -> np.ndarray:
        """The NLP's parameter vector ``p`` of a solve (:class:`SolveRequest`'s fields, checked by :meth:`solve`)."""
        cfg = self.config
        S, N = self.steps_cap, cfg.n_samples
        active = np.zeros(S)
        active[:steps] = 1.0
        kind = self.kind
        process = np.zeros((S, kind.n_joint, N))
        sensing = np.zeros((S, kind.n_sensed, N))
        process[:steps] = samples.process[:steps]
        sensing[:steps] = samples.sensing[:steps]
        if kind.three_d:  # packed (uuv_sim.kinds); the margin inflates the radii
            obs = (samples.obstacle_rows + obstacle_margin_m * kind.radius_mask(cfg.n_obstacles, cfg.n_piles)).T
        else:
            inflated = samples.models.obstacles + np.array([0.0, 0.0, obstacle_margin_m])
            obs = inflated.reshape(N, -1).T if cfg.n_obstacles else np.zeros((0, N))
        return self._pack({
            "x0": x0, "y_d": target_y, "knots": knot_matrix(cfg.n_knots, S, steps, knot_grid), "dt": cfg.dt_s * active,
            "active": active,
            # sample i's noise sits in columns i*S .. i*S + S - 1
            "xi": samples.models.xi(), "dW": process.transpose(1, 2, 0).reshape(kind.n_joint, N * S),
            "nz": sensing.transpose(1, 2, 0).reshape(kind.n_sensed, N * S), "obs": obs,
            "integral0": np.zeros(kind.n_input) if integral0_n is None else integral0_n,
            **(self._water_parameters(samples, expected_environment, t0_s, steps) if self.transcription.water else {}),
        })

    # -- solve -----------------------------------------------------------------
    def solve(self, request: SolveRequest) -> PlanResult:
        """Plan ``request.steps`` steps from ``request.x0`` to ``request.target_y`` (see :class:`SolveRequest`).

        With lazy rows (``SaaConfig.lazy_rows``) a solution that breaks one is solved again, with
        every row in, from its own inputs; the result says so (``lazy_rows_broken``).
        """
        started = time.perf_counter()
        result = self._solve(request, started)
        broken = self._lazy_rows_broken(result)
        if not broken:
            return result
        again = get_problem(self.config.eager, request.steps, self.params)
        retry = dataclasses.replace(request, warm=False, initial_u=result.plan.u)
        result = again._solve(retry, started)
        self.last_stats = again.last_stats
        return dataclasses.replace(result, lazy_rows_broken=broken)

    def nlp_start(self, request: SolveRequest) -> NlpStart:
        """What the solver is handed for ``request`` (checked by :meth:`solve`): the parameters, the
        guess from the request's inputs on the step grid, every bound set by name."""
        cfg = self.config
        S, K = self.steps_cap, cfg.n_knots
        r = request
        target_y, steps, samples, margin = r.target_y, r.steps, r.samples, r.obstacle_margin_m
        # converted once for the four CasADi calls of a solve
        p = parameter_matrix(self.parameters(r.x0, target_y, steps, samples, r.t0_s, r.integral0_n, margin,
                                             r.expected_environment, r.knot_grid))
        knots = knot_matrix(K, S, steps, r.knot_grid)
        trim = self.params.gravity_trim()
        u_guess = np.tile(trim, (steps, 1)) if r.initial_u is None else np.asarray(r.initial_u, float)[:steps]
        counts = knots.sum(axis=1)
        used = counts > 0
        U0 = np.tile(trim[:, None], (1, K))
        U0[:, used] = (u_guess.T @ knots[:, :steps].T)[:, used] / counts[used]
        lbU = np.tile(self.params.u_min[:, None], (1, K))
        ubU = np.tile(self.params.u_max[:, None], (1, K))
        lbU[:, ~used] = ubU[:, ~used] = trim[:, None]  # unused knots are fixed
        U0 = np.clip(U0, lbU, ubU)
        knots_n = {"knots_n": U0.ravel(order="F")}
        w0 = self.variables.fill(knots_n, 0.0)
        if self.epigraph:  # s starts at the worst sample's risk (the RU row is then met)
            sups, _, sups_b, *_ = self._terms(w0, p)
            worst = {"collision": sups, "seabed": sups_b}
            w0 = self.variables.fill({**knots_n, **{f"s_{name}_mm": _RU_AUX_MM_PER_M * float(np.max(np.asarray(
                worst[name]))) for name in self.transcription.cvar_names}}, 0.0)
        # the objective's bound starts at the guess's objective (its row met, with the bound at 0 it reads it)
        excess = self._rows_at(w0, p)[1][self.rows["objective_excess"]]
        w0[self.variables["objective_bound"]] = float(np.asarray(excess).item())
        terminal = cfg.terminal
        bounds = ({"terminal_mean_distance_m": terminal.delta_m, "terminal_mean_speed_m_s": terminal.delta_v_m_s}
                  if terminal.form == "authors" else {"terminal_mean_sq_error_m2": terminal.delta_m2})
        use_warm = r.warm and self._warm is not None
        return NlpStart(
            w0=w0, p=p,
            lbw=self.variables.fill({"knots_n": lbU.ravel(order="F")}, -np.inf),
            ubw=self.variables.fill({"knots_n": ubU.ravel(order="F")}, np.inf),
            lbg=self.rows.fill({}, -np.inf), ubg=self.rows.fill(bounds, 0.0),  # every other row: <= 0
            warm=self._warm if use_warm else None, budget=r.budget, feasibility_tol=cfg.feasibility_tol,
            curvature=self._curvature(counts))

    def _lazy_rows_broken(self, result: PlanResult) -> tuple[str, ...]:
        """The lazy rows a solution breaks: the final depth's (the only lazy row), as its row reads it."""
        if not self.config.lazy_rows or result.plan is None:
            return ()
        limit = self.config.terminal.min_final_depth_m - self.config.feasibility_tol
        return () if result.final_depth_row_m >= limit else ("final_depth_m",)

    def _solve(self, request: SolveRequest, started: float) -> PlanResult:
        r = request
        target_y, obstacles, steps, samples = r.target_y, r.expected_obstacles, r.steps, r.samples
        precheck = self._precheck(r.x0, target_y, steps, samples, obstacles)
        if precheck:
            return self._no_plan(STATUS_INFEASIBLE, precheck, target_y, obstacles, started)
        margin = r.obstacle_margin_m
        if not (math.isfinite(margin) and margin >= 0.0):
            return self._no_plan(STATUS_INFEASIBLE, f"obstacle margin must be >= 0 m, got {margin!r}",
                                 target_y, obstacles, started)
        if r.knot_grid is not None and not (0 <= r.knot_grid[0] and r.knot_grid[0] + steps <= r.knot_grid[1]):
            return self._no_plan(STATUS_INFEASIBLE, f"knot grid {r.knot_grid} does not hold {steps} steps",
                                 target_y, obstacles, started)
        start = self.nlp_start(request)
        use_warm = start.warm is not None
        solver = self.warm_solver if use_warm else self.solver
        try:
            out = solver.solve(start)
            if solver is not self.solver and not out.success and not out.budget_stopped:
                # the warm solver did not converge (a hard replan): the cold one solves it, from the
                # same start, so a plan is never worse for the faster solver having tried first
                out = dataclasses.replace(self.solver.solve(start), fallback_from=solver.name)
        except SolverError as exc:
            return self._no_plan(STATUS_FAILED, f"solver error: {exc}", target_y, obstacles, started)
        self.last_stats = out.stats
        self._warm = out.point
        result = self._classify(out, start.p, steps, target_y, obstacles, started, use_warm, r.t0_s)
        if out.budget_stopped:
            result = dataclasses.replace(
                result, status=STATUS_BUDGET if result.feasible else result.status,
                reason=(f"budget reached after {result.iterations} iterations: the best feasible iterate"
                        if result.feasible else f"budget reached, no feasible iterate ({result.reason})"))
        return dataclasses.replace(result, obstacle_margin_m=float(margin)) if margin else result

    def _curvature(self, counts: np.ndarray) -> np.ndarray:
        """A diagonal estimate of the Lagrangian's Hessian: the energy's ``2 dt n_k / m²`` on each knot's
        inputs (``n_k`` steps in knot k; as if the feedback did not answer the feedforward), and a
        thousandth of the least of them on the objective's bound and the auxiliaries, which enter
        linearly."""
        per_knot = 2.0 * self.config.dt_s * counts / (self.params.m * self.params.m)
        knots = np.repeat(per_knot, self.kind.n_input)  # U is (4, K), stacked by columns: knot k's inputs together
        floor = 1e-3 * float(np.min(per_knot[per_knot > 0.0], initial=1.0))
        return self.variables.fill({"knots_n": np.maximum(knots, floor)}, floor)

    def _precheck(self, x0, target_y, steps, samples, obstacles) -> str:
        cfg = self.config
        kind = self.kind
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (kind.n_state,) or not np.all(np.isfinite(x0)) or x0[1] <= 0.0:
            return f"start state must be {kind.n_state} finite values with r > 0, got {x0}"
        if len(target_y) != kind.n_output or not all(math.isfinite(v) for v in target_y):
            return f"target must be {kind.n_output} finite values, got {target_y}"
        terminal = cfg.terminal
        depth = target_y[kind.depth_index]
        if depth < terminal.min_final_depth_m:
            return f"target depth {depth:.2f} m is above the surface limit {terminal.min_final_depth_m} m"
        if depth > terminal.seabed_depth_m:
            return f"target depth {depth:.2f} m is below the seabed at {terminal.seabed_depth_m} m"
        for j, (x_o, d_o, a_o) in enumerate(obstacles):
            dist = math.hypot(target_y[0] - x_o, target_y[1] - d_o)
            if dist <= a_o:
                return f"target lies inside obstacle {j} ({dist:.2f} m from its centre, radius {a_o:.2f} m)"
        if not 1 <= steps <= self.steps_cap:
            return f"horizon of {steps} steps outside 1..{self.steps_cap}"
        if samples.n != cfg.n_samples or samples.steps < steps:
            return f"need {cfg.n_samples} samples with noise for {steps} steps"
        if kind.three_d:
            width = kind.obstacle_width(cfg.n_obstacles, cfg.n_piles)
            rows = samples.obstacle_rows
            if rows is None or rows.shape != (cfg.n_samples, width) or not np.all(np.isfinite(rows)):
                return (f"problem built for {cfg.n_obstacles} spheres and {cfg.n_piles} piles: each sample's "
                        f"obstacles are {width} finite values (uuv_sim.kinds)")
        elif samples.models.obstacles.shape[1] != cfg.n_obstacles:
            return f"problem built for {cfg.n_obstacles} obstacles, samples have {samples.models.obstacles.shape[1]}"
        if samples.models.environment is not None and not cfg.water:
            return "the samples carry currents and waves, the problem has no water (SaaConfig.water)"
        return ""

    def _no_plan(self, status, reason, target_y, obstacles, started) -> PlanResult:
        nan = math.nan
        return PlanResult(
            status=status, reason=reason, closed_loop=self.config.closed_loop, plan=None, samples=None, knots=None,
            solve_time_s=time.perf_counter() - started, iterations=0, objective=nan, cvar_m=nan, var_m=nan,
            cvar_exact_m=nan, seabed_cvar_m=nan, terminal_mean_sq_error_m2=nan, terminal_mean_distance_m=nan,
            terminal_mean_speed_m_s=nan, final_depth_min_m=nan, solver_status="not solved",
            warm_started=False, target_y=target_y, obstacles=obstacles)

    def _classify(self, out: NlpOutput, p, steps, target_y, obstacles, started, warm, t0_s) -> PlanResult:
        cfg = self.config
        w_opt = out.point.w
        N = cfg.n_samples
        kind = self.kind
        n_state = kind.n_state
        u_steps, x_nom, trajs, exact, objective = (np.asarray(v) for v in self._report(w_opt, p))
        sups, sq_errs, sups_b, distances, speeds, depths = (np.asarray(v).ravel()
                                                            for v in self._terms(w_opt, p))
        # IPOPT relaxes bounds by ~1e-8 relative; what is published is within them
        u = np.clip(u_steps[:, :steps].T, self.params.u_min, self.params.u_max)
        nominal = np.vstack([np.asarray(p[:n_state]).ravel(), x_nom[:, :steps].T])
        samples = np.concatenate(
            [np.broadcast_to(nominal[0], (N, 1, n_state)),
             trajs.reshape(n_state, N, self.steps_cap).transpose(1, 2, 0)[:, :steps]], axis=1)
        cvar_c, var_c = cvar(sups, cfg.alpha)
        cvar_x, _ = cvar(np.asarray(exact).ravel(), cfg.alpha)
        cvar_b = cvar(sups_b, cfg.alpha)[0]
        mean_sq = float(np.mean(sq_errs))
        # reported as the definitions read (exact norms); the constraints hold their smooth upper bounds
        mean_distance = float(np.mean(np.sqrt(sq_errs)))
        arrival = arrival_velocity(split(samples[:, -1]), NUMPY_OPS, self.transcription.water,
                                   self.config.terminal.water_speed, kind)
        mean_speed = float(np.mean(np.linalg.norm(join(arrival), axis=1)))
        terminal = cfg.terminal
        tol = cfg.feasibility_tol
        violations = []
        if not cvar_c <= tol:
            violations.append(f"collision CVaR {cvar_c:.3f} m > 0")
        if not cvar_b <= tol:
            violations.append(f"seabed CVaR {cvar_b:.3f} m > 0")
        if terminal.form == "authors":
            final_depth = float(np.min(depths))
            if not mean_distance <= terminal.delta_m + tol:
                violations.append(f"mean terminal distance {mean_distance:.3f} m > delta_m {terminal.delta_m} m")
            if not mean_speed <= terminal.delta_v_m_s + tol:
                violations.append(f"mean terminal speed {mean_speed:.3f} m/s > {terminal.delta_v_m_s} m/s")
        elif kind.three_d:
            final_depth = float(kind.output(list(nominal[-1]), NUMPY_OPS)[kind.depth_index])
        else:
            final_depth = float(nominal[-1, 1] * math.cos(nominal[-1, 0]))
            if not mean_sq <= terminal.delta_m2 + tol:
                violations.append(f"mean squared terminal error {mean_sq:.3f} m² > delta_M {terminal.delta_m2} m²")
        if not final_depth >= terminal.min_final_depth_m - tol:
            violations.append(f"final depth {final_depth:.3f} m above {terminal.min_final_depth_m} m")
        solver_status = out.solver_status if not out.fallback_from else \
            f"{out.solver_status} (after {out.fallback_from} did not converge)"
        finite = np.all(np.isfinite(u)) and np.all(np.isfinite(nominal))
        if not finite:
            status, reason = STATUS_FAILED, f"non-finite plan ({solver_status})"
        elif violations:
            status, reason = STATUS_INFEASIBLE, "; ".join(violations) + f" ({solver_status})"
        elif not out.success and not out.limit_reached:
            status, reason = STATUS_INFEASIBLE, f"solver stopped: {solver_status}"
        else:
            status, reason = STATUS_FEASIBLE, "" if out.success else f"constraints met, {solver_status}"
        plan = Plan(t0_s, cfg.dt_s, u, nominal) if finite else None
        return PlanResult(
            status=status, reason=reason, closed_loop=cfg.closed_loop, plan=plan, samples=samples,
            knots=w_opt[self.variables["knots_n"]].reshape(cfg.n_knots, kind.n_input),
            solve_time_s=time.perf_counter() - started, iterations=out.iterations,
            objective=float(objective.item()), cvar_m=cvar_c, var_m=var_c, cvar_exact_m=cvar_x, seabed_cvar_m=cvar_b,
            terminal_mean_sq_error_m2=mean_sq, terminal_mean_distance_m=mean_distance,
            terminal_mean_speed_m_s=mean_speed, final_depth_min_m=float(np.min(depths)), final_depth_row_m=final_depth,
            solver_status=solver_status, warm_started=warm, target_y=target_y,
            obstacles=obstacles)


def parameter_matrix(p: np.ndarray):
    """``p`` as a CasADi ``DM``, through the buffer protocol: 1.7 ms for the 29 475 parameters of an
    N = 10 problem over 200 steps, where CasADi converts a numpy argument in 2.2 ms at every call, and
    a solve makes four (7 ms a solve, 5 % of a warm replan)."""
    import casadi as ca

    return ca.DM(memoryview(np.ascontiguousarray(p, dtype=float)))


_CACHE: dict = {}


def get_problem(config: SaaConfig, steps: int, params: ModelParams | ModelParams3d = ModelParams()) -> SaaProblem:
    """The cached problem for this structure (built on first use)."""
    key = (config, config.steps_cap(steps), params)
    if key not in _CACHE:
        _CACHE[key] = SaaProblem(config, config.steps_cap(steps), params)
    return _CACHE[key]
