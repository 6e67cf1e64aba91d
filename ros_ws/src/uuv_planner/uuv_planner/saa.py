"""RA-SAA(+FB): the paper's problem SOCP+FB, built once, solved many times.

Decision variable: a piecewise-constant feedforward ``u`` on ``n_knots`` knots.
The nominal trajectory is ``u`` rolled out with the expected model; each of N
sampled models is rolled out in closed loop with the one feedback law
``mu = sat(u + K (x_nom - x_i - noise))``. Problem::

    min   mean_i  sum_k |mu_ik|²_R dt                       (R = I / m²)
    s.t.  CVaR_alpha( sup_t C_i ) <= 0                      collision
          CVaR_alpha( sup_t d_i - seabed ) <= 0             seabed (optional)
          terminal constraint (``TerminalConfig``: ``authors`` or ``paper-squared``)
          u_min <= u <= u_max

CVaR is exact in two forms: the worst sample when ``alpha N <= 1``, one
Rockafellar–Uryasev auxiliary otherwise; ``sup_t`` is a log-sum-exp, an upper
bound of the maximum, so both smooth constraints are conservative.

After acados' model -> problem -> solver split, :class:`SaaTranscription`
builds the symbolic problem once per structure and names its variables,
parameters and constraint rows (:class:`Layout`); :class:`SaaProblem` is its
solver: it packs parameters, sets every bound by name, keeps the previous
primal-dual point (:class:`WarmStart`) and classifies the result
(:class:`PlanResult`). The formulation, the structure that makes it fast and
the IPOPT settings are explained in docs/planner.md.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Sequence
from dataclasses import dataclass, field

import numpy as np
from uuv_msgs_py.types import Plan

from uuv_feedback.law import FeedbackGains, FeedbackLaw
from uuv_sim.integrate import em_step
from uuv_sim.mission import TerminalConfig
from uuv_sim.threads import one_blas_thread
from uuv_sim.model import (
    N_INPUT, N_STATE, NUMPY_OPS, ModelParams, casadi_ops, join, output, output_velocity, param_view, penetration,
    smooth_ramp, split, wave_heave,
)
from uuv_sim.environment import Environment, EnvironmentUncertainty
from uuv_sim.uncertainty import (
    ModelBatch,
    NoiseConfig,
    ObstacleUncertainty,
    measure,
    sample_models,
)

from .certify import Certification
from .codegen import NLPSOL_OPTIONS, compiled_nlp
from .cvar import check_alpha, cvar

_RU_AUX_MM_PER_M = 1000.0

STATUS_FEASIBLE = "feasible"
STATUS_INFEASIBLE = "infeasible"
STATUS_FAILED = "failed"
STATUS_BUDGET = "budget"  # stopped by its budget; the best feasible iterate it had seen, constraints met


# ``mapaccum`` nests a rollout in unrolled loops of at most this many steps; every level slices and
# copies the stacked inputs and recomputes the level below for a reverse sweep. 20 makes 200 steps two
# levels (CasADi's default 10 makes three): cold solves 11-16 % shorter, the same plans bit for bit
# (docs/planner.md, "Structure for speed"). 40 was no faster and doubled the compile time.
ROLLOUT_TOWER_BASE = 20

# the NLP grows linearly in N (N = 50 builds in ~2 s, solves in ~1.6 s here); beyond this it would take
# minutes to build and gigabytes to hold, which no replanning period allows
MAX_SAMPLES = 500


@dataclass(frozen=True)
class SaaConfig:
    """Settings of the SAA problem (paper Table 2 and docs/design.md §3 defaults).

    Attributes:
        n_samples: sampled models N in the problem.
        dt_s: Euler–Maruyama step [s].
        n_knots: knots of the piecewise-constant feedforward over the horizon.
        alpha: CVaR risk level.
        terminal: what arrival means: the form and its bounds, the final depth
            and the seabed (:class:`uuv_sim.mission.TerminalConfig`; the seabed
            is a second CVaR constraint ``d <= seabed``).
        gains: feedback gains; ``FeedbackGains.open_loop()`` gives RA-SAA.
        sharpness_per_m: log-sum-exp sharpness of ``sup_t`` [1/m].
        cvar_smoothing_m: with ``alpha N > 1``, the width over which the
            Rockafellar–Uryasev ``max(v - s, 0)`` is rounded (from above, so
            the constraint stays conservative) [m].
        n_obstacles: obstacles in the problem structure.
        horizon_bucket_steps: problems are built for step caps rounded up to this.
        max_iter, tol, acceptable_tol: IPOPT termination.
        warm_iteration_steps: IPOPT's iteration limit for a warm-started solve
            (a replan, a certification's re-solve), counted in iterations ×
            steps of the horizon built, so that a warm solve fits about the same
            time at every horizon: 12 000 is 60 iterations over 200 steps (0.7 s
            at N = 10) and ``max_iter`` over 40. Warm replans take a median of
            12–23 iterations; over 200 steps those that reach 60 mostly ended
            infeasible after 300 (3–4 s). A replan stopped at its limit is
            judged on its constraints like any other.
        warm_tol, warm_acceptable_tol: IPOPT's tolerances for a warm solve
            (accepted after 2 iterations at the second): a replan starts near
            its optimum and is flown for one period. Against the cold solve's
            1e-4 / 1e-3 (after 5): 13 % less online compute on 4 of the
            authors' locations, the same collisions and final errors, energy
            within 0.3 % (docs/planner.md, IPOPT settings).
        lbfgs_history: pairs kept by IPOPT's limited-memory Hessian. 20 against
            IPOPT's 6: the cold N = 10 solves of bench.py's scenarios took
            0.53 s on average against 0.79 s over 15 draws (the longest 1.5 s
            against 2.4 s), the warm ones 0.16 s against 0.24 s, the cold
            N = 50 ones 1.8 s against 2.6 s (median).
        max_wall_time_s: IPOPT wall-clock limit per solve [s].
        ipopt_print_level: IPOPT's console output, 0 (none) to 12 (5: one line per iteration).
        feasibility_tol: slack allowed when classifying a solution feasible
            [m for CVaR, m² for the terminal bound].
        compile: generate C for the NLP and load it compiled (cached on disk,
            see :mod:`uuv_planner.codegen`); falls back to CasADi's interpreter.
        water: the problem carries currents and waves: each sample
            its own current and wave as parameters, the nominal the estimated
            current. Off, the problem is the paper's still-water one, term for
            term (and as fast).
    """

    n_samples: int = 10
    dt_s: float = 0.05
    n_knots: int = 25
    alpha: float = 0.02
    terminal: TerminalConfig = field(default_factory=TerminalConfig)
    gains: FeedbackGains = field(default_factory=FeedbackGains)
    sharpness_per_m: float = 40.0
    cvar_smoothing_m: float = 0.01
    n_obstacles: int = 1
    horizon_bucket_steps: int = 40
    max_iter: int = 300
    warm_iteration_steps: int = 12_000
    warm_tol: float = 1e-3
    warm_acceptable_tol: float = 1e-2
    tol: float = 1e-4
    acceptable_tol: float = 1e-3
    lbfgs_history: int = 20
    max_wall_time_s: float = 60.0
    ipopt_print_level: int = 0
    feasibility_tol: float = 1e-3
    compile: bool = True
    water: bool = False

    def __post_init__(self) -> None:
        if int(self.n_samples) != self.n_samples or not 1 <= self.n_samples <= MAX_SAMPLES:
            raise ValueError(f"n_samples must be a whole number in 1..{MAX_SAMPLES}, got {self.n_samples}")
        if not (math.isfinite(self.dt_s) and 0.0 < self.dt_s <= 0.5):
            raise ValueError("dt_s must be in (0, 0.5] s")
        if int(self.n_knots) != self.n_knots or self.n_knots < 1:
            raise ValueError("n_knots must be a positive integer")
        check_alpha(self.alpha)
        if not isinstance(self.terminal, TerminalConfig):
            raise ValueError(f"terminal must be a TerminalConfig, got {self.terminal!r}")
        if not self.sharpness_per_m > 0.0:
            raise ValueError("sharpness_per_m must be positive")
        if not (math.isfinite(self.cvar_smoothing_m) and self.cvar_smoothing_m > 0.0):
            raise ValueError("cvar_smoothing_m must be positive")
        if not 0 <= self.ipopt_print_level <= 12:
            raise ValueError("ipopt_print_level must be in 0..12")
        if not all(math.isfinite(v) and v > 0.0 for v in (self.tol, self.acceptable_tol, self.warm_tol,
                                                          self.warm_acceptable_tol)):
            raise ValueError("IPOPT's tolerances must be positive")
        if int(self.lbfgs_history) != self.lbfgs_history or not 1 <= self.lbfgs_history <= 200:
            raise ValueError(f"lbfgs_history must be a whole number in 1..200, got {self.lbfgs_history}")
        if (self.n_obstacles < 0 or self.horizon_bucket_steps < 1 or self.max_iter < 1
                or self.warm_iteration_steps < 1):
            raise ValueError("n_obstacles >= 0, horizon_bucket_steps >= 1, max_iter >= 1 and warm_iteration_steps "
                             ">= 1 required")

    def warm_max_iter(self, steps_cap: int) -> int:
        """The warm solver's iteration limit for a build of ``steps_cap`` steps (1 .. ``max_iter``)."""
        return int(min(self.max_iter, max(1, self.warm_iteration_steps // max(int(steps_cap), 1))))

    @property
    def closed_loop(self) -> bool:
        """The samples fly the plan under the PD feedback (RA-SAA+FB); else open loop (RA-SAA).
        Which method that is, is the registry's to say (``uuv_planner.methods``)."""
        return not self.gains.is_open_loop

    def steps_cap(self, steps: int) -> int:
        b = self.horizon_bucket_steps
        return int(math.ceil(steps / b) * b)


@dataclass(frozen=True)
class SampleSet:
    """The N sampled models of one solve and their fixed noise.

    Attributes:
        models: parameters and true obstacles of each sample.
        process: process noise increments ``D dW``, ``(S, 4, N)``.
        sensing: sensing noise on the measured ``(q, q_dot)``, ``(S, 8, N)``.
    """

    models: ModelBatch
    process: np.ndarray
    sensing: np.ndarray

    @property
    def n(self) -> int:
        return self.models.n

    @property
    def steps(self) -> int:
        return int(self.process.shape[0])


def draw_samples(
    rng: np.random.Generator,
    n: int,
    eps: float,
    obstacles: np.ndarray,
    steps: int,
    dt_s: float,
    noise: NoiseConfig = NoiseConfig(),
    params: ModelParams = ModelParams(),
    obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
    environment: Environment | None = None,
    environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
) -> SampleSet:
    """Sample N models around the estimate (and their currents and waves around ``environment``,
    when given) and their noise for ``steps`` steps."""
    models = sample_models(rng, n, eps, obstacles, params, obstacle_uncertainty, environment,
                           environment_uncertainty)
    return SampleSet(
        models,
        noise.process_increments(rng, steps, n, dt_s),
        noise.sensing_noise(rng, steps, n, dt_s),
    )


@dataclass(frozen=True)
class PlanResult:
    """Outcome of one solve: never raised, always classified.

    Attributes:
        status: ``feasible``, ``budget`` (the solve reached its :class:`SolveBudget`; the plan
            is its best feasible iterate and meets the constraints), ``infeasible`` (best plan
            returned) or ``failed``.
        reason: why, in words (empty when feasible).
        closed_loop: the samples flew the plan under the PD feedback.
        plan: the feedforward and nominal trajectory, or ``None`` when no
            plan could be made (pre-checks, solver crash).
        samples: the N sampled closed-loop trajectories, ``(N, S + 1, 12)``.
        cvar_m: CVaR of the smooth ``sup_t C`` over the N samples [m] (<= 0 safe).
        var_m: the Rockafellar–Uryasev ``s`` (VaR) at that CVaR [m].
        cvar_exact_m: the same with the exact maximum over time steps [m].
        terminal_mean_sq_error_m2: ``mean_i |y_i(t_f) - y_d|²`` [m²].
        terminal_mean_distance_m: ``mean_i |y_i(t_f) - y_d|`` [m].
        terminal_mean_speed_m_s: ``mean_i |dy_i/dt(t_f)|`` [m/s].
        final_depth_min_m: the shallowest sample's final depth [m].
        retry: ``""``, or how a re-solve from the deterministic N = 1 plan ended
            (``feasible`` / ``infeasible``) after this problem's first solve was not feasible.
        obstacle_margin_m: added to every sampled obstacle's radius in the problem [m].
        certification: what validation on fresh samples certified (``None``: not certified).
    """

    status: str
    reason: str
    closed_loop: bool
    plan: Plan | None
    samples: np.ndarray | None
    knots: np.ndarray | None
    solve_time_s: float
    iterations: int
    objective: float
    cvar_m: float
    var_m: float
    cvar_exact_m: float
    seabed_cvar_m: float
    terminal_mean_sq_error_m2: float
    terminal_mean_distance_m: float
    terminal_mean_speed_m_s: float
    final_depth_min_m: float
    solver_status: str
    warm_started: bool
    target_y: tuple[float, float, float]
    obstacles: np.ndarray
    retry: str = ""
    obstacle_margin_m: float = 0.0
    certification: Certification | None = None

    @property
    def feasible(self) -> bool:
        """The plan meets every constraint (a budget-limited solve's best iterate included)."""
        return self.status in (STATUS_FEASIBLE, STATUS_BUDGET)

    def summary(self) -> dict:
        return {
            "status": self.status,
            "reason": self.reason,
            "closed_loop": self.closed_loop,
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "objective": self.objective,
            "cvar": self.cvar_m,
            "var": self.var_m,
            "cvar_exact": self.cvar_exact_m,
            "seabed_cvar": self.seabed_cvar_m,
            "terminal_mean_sq_error": self.terminal_mean_sq_error_m2,
            "terminal_mean_distance": self.terminal_mean_distance_m,
            "terminal_mean_speed": self.terminal_mean_speed_m_s,
            "final_depth_min": self.final_depth_min_m,
            "solver_status": self.solver_status,
            "warm_started": self.warm_started,
            "retry": self.retry,
            "obstacle_margin_m": self.obstacle_margin_m,
            **({} if self.certification is None else self.certification.summary()),
        }


class Layout:
    """Named consecutive blocks of a vector: the NLP's variables or its constraint rows.

    Bounds and guesses are set by name (:meth:`fill`), so no value is matched
    to its row by position, and adding a row cannot shift another's bound.
    """

    def __init__(self) -> None:
        self.blocks: dict[str, slice] = {}
        self.size = 0

    def add(self, name: str, size: int) -> slice:
        if name in self.blocks:
            raise ValueError(f"block {name!r} twice")
        self.blocks[name] = slice(self.size, self.size + int(size))
        self.size += int(size)
        return self.blocks[name]

    def __getitem__(self, name: str) -> slice:
        return self.blocks[name]

    def fill(self, values: dict, default: float) -> np.ndarray:
        """A vector of ``default`` with the named blocks set (an unknown name is a ``KeyError``)."""
        out = np.full(self.size, default, dtype=float)
        for name, value in values.items():
            out[self.blocks[name]] = value
        return out


@dataclass(frozen=True)
class SolveBudget:
    """How long one solve may run before it returns the best feasible iterate it has seen.

    Attributes:
        deadline_s: a ``time.monotonic()`` instant (wall clock, the node on real time); ``None``: none.
        max_iterations: IPOPT iterations (deterministic: lockstep and the campaign); ``None``: none.
    """

    deadline_s: float | None = None
    max_iterations: int | None = None

    def __post_init__(self) -> None:
        if self.max_iterations is not None and self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if self.deadline_s is not None and not math.isfinite(self.deadline_s):
            raise ValueError(f"deadline_s must be finite, got {self.deadline_s}")


def _iterate_keeper(n_x: int, n_g: int):
    """IPOPT's intermediate callback for an anytime solve: it keeps the best iterate that meets the
    bounds within a tolerance (least objective), or else the least violating one, and stops IPOPT at
    the budget (returning 1 asks IPOPT to stop: ``User_Requested_Stop``)."""
    import casadi as ca

    class IterateKeeper(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.arm(None, None, 0.0)
            self.construct("saa_iterate_keeper", {})

        def arm(self, budget, bounds, tol: float) -> None:
            """Before a solve: its budget (``None``: keep nothing, stop never) and its bounds."""
            self.budget, self.bounds, self.tol = budget, bounds, tol
            self.iterations, self.best, self.best_key = 0, None, (math.inf, math.inf)

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "stop"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(n_x)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(n_g)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            budget = self.budget
            if budget is None:
                return [0]
            x, f, g = (np.asarray(arg[k]).ravel() for k in (0, 1, 2))
            lbx, ubx, lbg, ubg = self.bounds
            violation = max(0.0, float(np.max(lbg - g, initial=0.0)), float(np.max(g - ubg, initial=0.0)),
                            float(np.max(lbx - x, initial=0.0)), float(np.max(x - ubx, initial=0.0)))
            key = (0.0, float(f[0])) if violation <= self.tol else (violation, float(f[0]))
            if self.iterations > 0 and key < self.best_key:  # iteration 0 is the guess
                self.best_key = key
                self.best = (x.copy(), np.asarray(arg[3]).ravel().copy(), np.asarray(arg[4]).ravel().copy())
            self.iterations += 1
            out = ((budget.max_iterations is not None and self.iterations > budget.max_iterations)
                   or (budget.deadline_s is not None and time.monotonic() >= budget.deadline_s))
            return [1 if out else 0]

    return IterateKeeper()


@dataclass(frozen=True)
class WarmStart:
    """A solve's primal-dual point, the next solve's IPOPT warm start."""

    w: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray


def knot_matrix(n_knots: int, steps_cap: int, steps: int) -> np.ndarray:
    """``(K, S_cap)`` 0/1 matrix spreading the knots over the first ``steps`` steps."""
    P = np.zeros((n_knots, steps_cap))
    k_eff = min(n_knots, steps)
    idx = (np.arange(steps) * k_eff) // steps
    P[idx, np.arange(steps)] = 1.0
    return P


def arrival_velocity(x: Sequence, ops, water: bool) -> list:
    """The velocity the terminal speed bound reads, 3 components [m/s] of a state's components.

    Still water: ``dy/dt``, the UUV's and the vessel's (the paper's). In water the UUV's
    velocity relative to its vessel, ``(dx/dt - X_dot, dd/dt, 0)`` without the heave: a wave of
    unknown phase surges the vessel by +-0.3 m/s and heaves it by +-0.4 m/s at 0.2 m, more than the
    bound, and no plan can cancel it; arrival means the UUV holds still under its vessel.
    """
    v = output_velocity(x, ops)
    return [v[0] - x[7], v[1], 0.0 * v[2]] if water else v


_NORM_SMOOTHING_M = 1e-3  # the authors' terminal norms are sqrt(|v|² + this²) [m, m/s]


class SaaTranscription:
    """The symbolic problem of :class:`SaaConfig` for horizons up to ``steps_cap`` steps.

    Builds the step functions (nominal, one closed-loop sample), rolls them
    over time, and names every block: the variables (:attr:`variables`), the
    parameters (:attr:`parameters`) and the constraint rows (:attr:`rows`).
    ``nlp(w, p) -> (f, g)`` is what the solver solves; ``terms`` and
    ``report`` evaluate a solution's sample rows and trajectories.
    """

    def __init__(self, config: SaaConfig, steps_cap: int, params: ModelParams = ModelParams()):
        import casadi as ca

        self.config = config
        self.params = params
        self.steps_cap = S = int(steps_cap)
        self.law = FeedbackLaw(config.gains, params)
        N, K, Ko = config.n_samples, config.n_knots, config.n_obstacles
        ops = casadi_ops()
        beta = config.sharpness_per_m
        terminal = config.terminal
        seabed = terminal.seabed_depth_m

        # --- step functions (SX): one nominal step, one closed-loop sample step
        x = ca.SX.sym("x", N_STATE)
        u = ca.SX.sym("u", N_INPUT)
        dt = ca.SX.sym("dt")
        # with ``water``: the nominal flies the estimated current (flat water: a wave of unknown phase
        # has zero mean), each sample its own current and wave, at each step's mission time ``t``
        self.water = water = config.water
        current = ca.SX.sym("current", 2)
        t = ca.SX.sym("t")
        nominal_p = param_view(params, environment=[current[0], current[1], 0.0, 0.0, 0.0, 0.0]) if water \
            else params.view()
        x_next = ca.vertcat(*em_step(ca.vertsplit(x), ca.vertsplit(u), nominal_p, dt, None, ops, params.min_radius_m))
        nominal_step = ca.Function("nominal_step", [x, u, dt] + ([current] if water else []), [x_next],
                                   {"is_diff_in": [True, True, False] + ([False] if water else [])})

        x_nom = ca.SX.sym("x_nom", N_STATE)
        xi = ca.SX.sym("xi", 3)
        dW = ca.SX.sym("dW", 4)
        nz = ca.SX.sym("nz", 8)
        obs = ca.SX.sym("obs", 3 * Ko)
        # a sample's state: the plant's, and the feedback law's integral F_I [N] when it has one
        self.integral = integral = self.law.has_integral
        n_aug = N_STATE + (N_INPUT if integral else 0)
        xa = ca.SX.sym("x_sample", n_aug)
        xs = ca.vertsplit(xa)[:N_STATE]
        f_i = ca.vertsplit(xa)[N_STATE:] if integral else None
        seen = measure(xs, ca.vertsplit(nz))
        mu = self.law.components(ca.vertsplit(u), ca.vertsplit(x_nom), seen, ops, f_i)
        env = ca.SX.sym("env", 6)
        p_i = param_view(params, m=xi[0], m_bar=xi[1], c=xi[2], environment=ca.vertsplit(env) if water else None)
        xs_next = em_step(xs, mu, p_i, dt, ca.vertsplit(dW), ops, params.min_radius_m, t if water else 0.0)
        if integral:
            xs_next = list(xs_next) + self.law.integral_step(f_i, ca.vertsplit(x_nom), seen, dt, ops)
        y_next = output(xs_next, ops, wave_heave(p_i, t + dt, ops)[0] if water else 0.0)
        energy = dt * sum(m * m for m in mu) / (params.m * params.m)
        rows = [(obs[3 * j], obs[3 * j + 1], obs[3 * j + 2]) for j in range(Ko)]
        collision = penetration(y_next[0], y_next[1], rows, ops) if Ko else ca.SX(-1e3)
        sample_step = ca.Function(
            "sample_step",
            [xa, x_nom, u, xi, dW, nz, obs, dt] + ([env, t] if water else []),
            [ca.vertcat(*xs_next), energy, collision, y_next[1]],
            # the decision variables reach a sample through its state, the nominal and the feedforward only
            {"is_diff_in": [True, True, True, False, False, False, False, False] + ([False, False] if water else [])},
        )

        tower = {"base": ROLLOUT_TOWER_BASE}
        nominal_roll = nominal_step.mapaccum("nominal_roll", S, 1, tower)
        sample_roll = sample_step.mapaccum("sample_roll", S, [0], [0], tower)

        # --- one sample's contribution: rows that depend on its rollout only
        X0 = ca.MX.sym("x0", n_aug)
        Xnom_prev = ca.MX.sym("x_nom_prev", N_STATE, S)
        Us = ca.MX.sym("u_steps", N_INPUT, S)
        XI = ca.MX.sym("xi", 3)
        DW = ca.MX.sym("dW", 4, S)
        NZ = ca.MX.sym("nz", 8, S)
        OBS = ca.MX.sym("obs", 3 * Ko)
        DT = ca.MX.sym("dt", 1, S)
        W = ca.MX.sym("active", 1, S)
        YD = ca.MX.sym("y_d", 3)
        ENV = ca.MX.sym("env", 6)
        T = ca.MX.sym("t", 1, S)
        water_in = [ENV, T] if water else []
        traj, energy_k, coll_k, depth_k = sample_roll(
            X0, Xnom_prev, Us, XI, DW, NZ, ca.repmat(OBS, 1, S), DT, *([ca.repmat(ENV, 1, S), T] if water else []))
        traj = traj[:N_STATE, :]  # the plant's states (F_I is the law's)

        def smooth_sup(values):
            top = ca.mmax(values)
            return top + ca.log(ca.sum2(W * ca.exp(beta * (values - top)))) / beta

        # arrival is judged on the wave-free position, relative to the pivot's mean height: no plan can
        # cancel the heave of a wave whose phase it does not know (0.2 m at 0.4 m/s; docs/environment.md, "The
        # planner samples the water"); collisions above are judged on the true position, heave included
        x_f = ca.vertsplit(traj[:, S - 1])
        y_f = ca.vertcat(*output(x_f, ops))
        sq_err = ca.sumsqr(y_f - YD)
        # the authors' norms, smoothed from above: sqrt(|v|² + eps²) >= |v|, by at most eps
        distance = ca.sqrt(sq_err + _NORM_SMOOTHING_M ** 2)
        speed = ca.sqrt(ca.sumsqr(ca.vertcat(*arrival_velocity(x_f, ops, water))) + _NORM_SMOOTHING_M ** 2)
        outs = [ca.sum2(energy_k), smooth_sup(coll_k), sq_err, ca.mmax(coll_k + (W - 1.0) * 1e6),
                smooth_sup(depth_k - seabed), distance, speed, y_f[1]]
        sample_terms = ca.Function(  # every sample starts at the parameter x0: only the nominal and U_steps vary
            "sample_terms", [X0, Xnom_prev, Us, XI, DW, NZ, OBS, DT] + water_in + [W, YD], outs,
            {"is_diff_in": [False, True, True] + [False] * (5 + len(water_in) + 2)})
        sample_trajectory = ca.Function("sample_trajectory", [X0, Xnom_prev, Us, XI, DW, NZ, OBS, DT] + water_in,
                                        [traj])

        # --- the NLP (MX)
        U = ca.MX.sym("U", N_INPUT, K)
        self.variables = Layout()
        self.variables.add("knots_n", N_INPUT * K)
        decision = [ca.vec(U)]
        self.epigraph = config.alpha * N > 1.0 + 1e-12
        cvar_names = ["collision", "seabed"] if self.epigraph else []
        aux = []
        if self.epigraph:  # Rockafellar–Uryasev: one s per CVaR constraint
            # s is carried in millimetres: in metres its steps are ~1e3 times
            # larger than the knots' (N), and IPOPT's limited-memory Hessian,
            # which starts from one scalar for all variables, did not converge
            raw = [ca.MX.sym(f"s_{name}_mm") for name in cvar_names]
            for name in cvar_names:
                self.variables.add(f"s_{name}_mm", 1)
            decision += raw
            aux = [s_j / _RU_AUX_MM_PER_M for s_j in raw]
        # the objective in epigraph form: IPOPT minimises a bound t with the row mean energy - t <= 0
        objective_bound = ca.MX.sym("objective_bound")
        self.variables.add("objective_bound", 1)
        decision.append(objective_bound)
        layout = [
            ("x0", (N_STATE, 1)), ("y_d", (3, 1)), ("knots", (K, S)), ("dt", (1, S)), ("active", (1, S)),
            ("xi", (3, N)), ("dW", (4, S * N)), ("nz", (8, S * N)), ("obs", (3 * Ko, N)),
        ] + ([("integral0", (N_INPUT, 1))] if integral else []) \
          + ([("t_s", (1, S)), ("env", (6, N)), ("current", (2, 1))] if water else [])
        syms = {name: ca.MX.sym(name, *shape) for name, shape in layout}
        self.parameters = layout  # (name, shape) of each block of p, in order
        U_steps = ca.mtimes(U, syms["knots"])
        x_nom_traj = nominal_roll(syms["x0"], U_steps, syms["dt"],
                                  *([ca.repmat(syms["current"], 1, S)] if water else []))  # x_1 .. x_S
        x_nom_prev = ca.horzcat(syms["x0"], x_nom_traj[:, : S - 1])
        # sample i's rollout inputs; its noise sits in columns i*S .. i*S + S - 1
        start = ca.vertcat(syms["x0"], syms["integral0"]) if integral else syms["x0"]  # every sample's
        rollouts = [
            (start, x_nom_prev, U_steps, syms["xi"][:, i], syms["dW"][:, i * S:(i + 1) * S],
             syms["nz"][:, i * S:(i + 1) * S], syms["obs"][:, i], syms["dt"])
            + ((syms["env"][:, i], syms["t_s"]) if water else ())
            for i in range(N)
        ]
        terms = [sample_terms(*args, syms["active"], syms["y_d"]) for args in rollouts]
        energies, sq_errs, exact = ([o[j] for o in terms] for j in (0, 2, 3))
        sups = ca.vertcat(*(o[1] for o in terms))
        sups_b = ca.vertcat(*(o[4] for o in terms))
        distances, speeds, depths = (ca.vertcat(*(o[j] for o in terms)) for j in (5, 6, 7))
        objective = sum(energies) / N
        d_final = output(ca.vertsplit(x_nom_traj[:, S - 1]), ops)[1]
        risks = [sups, sups_b]
        self.rows = Layout()
        g = []

        def row(name, expr):
            self.rows.add(name, expr.shape[0])
            g.append(expr)

        row("objective_excess", objective - objective_bound)
        if terminal.form == "authors":
            row("terminal_mean_distance_m", ca.sum1(distances) / N)
            row("terminal_mean_speed_m_s", ca.sum1(speeds) / N)
            row("final_depth_m", terminal.min_final_depth_m - depths)  # every sample below the surface limit
        else:  # paper-squared
            row("terminal_mean_sq_error_m2", sum(sq_errs) / N)
            row("final_depth_m", terminal.min_final_depth_m - d_final)  # the nominal below the surface limit
        if self.epigraph:
            for name, s_j, risk in zip(cvar_names, aux, risks):
                excess = smooth_ramp(risk - s_j, config.cvar_smoothing_m, ops)  # >= max(risk - s, 0)
                row(f"cvar_{name}_m", s_j + ca.sum1(excess) / (config.alpha * N))
        else:
            # alpha N <= 1: CVaR_alpha over N equally likely samples is their
            # maximum, so "every sample's sup <= 0" is the same constraint, and
            # the seabed joins the collision row of each sample through one
            # more smooth max (no extra rows; bound ln(2S) / sharpness).
            top = ca.fmax(risks[0], risks[1])
            joint = top + ca.log(ca.exp(beta * (risks[0] - top)) + ca.exp(beta * (risks[1] - top))) / beta
            row("sample_risk_m", joint)  # one row per sample
        w = ca.vertcat(*decision)
        p = ca.vertcat(*[ca.vec(syms[name]) for name, _ in layout])
        # Reverse mode for every derivative: rows are few (N + 2), columns are
        # the 4 x n_knots inputs; CasADi's heuristic picks forward mode past
        # N ~ 30, which costs 100 sweeps through every sample.
        nlp = ca.Function("nlp", [w, p], [objective_bound, ca.vertcat(*g)], ["x", "p"], ["f", "g"],
                          {"ad_weight": 1.0, "ad_weight_sp": 1.0})
        if self.variables.size != w.shape[0] or self.rows.size != nlp.size1_out("g"):
            raise RuntimeError("the variable or row layout does not match the NLP it names")
        self.cvar_names = cvar_names
        self.nlp = nlp
        # diagnostics evaluated at a solution: sample rows and trajectories
        self.terms = ca.Function("terms", [w, p], [sups, ca.vertcat(*sq_errs), sups_b, distances, speeds, depths])
        trajs = [sample_trajectory(*args) for args in rollouts]
        self.report = ca.Function(
            "report", [w, p], [U_steps, x_nom_traj, ca.horzcat(*trajs), ca.vertcat(*exact), objective]
        )


class SaaProblem:
    """The solver of a :class:`SaaTranscription`: built once, solved many times.

    :meth:`solve` packs a new start state, target, horizon, obstacles, sampled
    models and noise into the parameters, guesses (from a plan on the step
    grid), keeps the previous primal-dual point as a typed
    :class:`WarmStart`, and classifies every result (:class:`PlanResult`).
    """

    def __init__(self, config: SaaConfig, steps_cap: int, params: ModelParams = ModelParams()):
        import casadi as ca

        t0 = time.perf_counter()
        self.transcription = t = SaaTranscription(config, steps_cap, params)
        self.config, self.params, self.steps_cap, self.law = config, params, t.steps_cap, t.law
        self.variables, self.rows, self.epigraph = t.variables, t.rows, t.epigraph
        nlp = t.nlp
        opts = {
            "ipopt.hessian_approximation": "limited-memory",
            "ipopt.limited_memory_max_history": int(config.lbfgs_history),
            "ipopt.tol": config.tol,
            "ipopt.acceptable_tol": config.acceptable_tol,
            "ipopt.acceptable_iter": 5,
            "ipopt.max_iter": config.max_iter,
            "ipopt.max_wall_time": config.max_wall_time_s,
            "ipopt.print_level": config.ipopt_print_level,
            "ipopt.sb": "yes",
            "print_time": False,
            "error_on_fail": False,
            **NLPSOL_OPTIONS,
        }
        name = "saa_closed_loop" if config.closed_loop else "saa_open_loop"
        one_blas_thread()  # before IPOPT's OpenBLAS loads: its idle worker would spin on the other core
        library = compiled_nlp(ca.nlpsol(name, "ipopt", nlp, opts), nlp, (t.terms, t.report), name) \
            if config.compile else None
        self.compiled = library is not None
        source = library if self.compiled else nlp
        # an anytime solve's keeper of the best iterate: armed per solve, idle otherwise
        self._keeper = _iterate_keeper(t.variables.size, t.rows.size)
        opts["iteration_callback"] = self._keeper
        self._solver = ca.nlpsol(name, "ipopt", source, opts)
        self._rows_at = ca.external("nlp", library) if self.compiled else nlp  # (w, p) -> (f, g)
        warm = dict(opts)
        warm.update({
            "ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
            "ipopt.mu_init": 1e-4,
            "ipopt.max_iter": config.warm_max_iter(t.steps_cap),
            "ipopt.tol": config.warm_tol,
            "ipopt.acceptable_tol": config.warm_acceptable_tol,
            "ipopt.acceptable_iter": 2,
        })
        self._warm_solver = ca.nlpsol(f"{name}_warm", "ipopt", source, warm)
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
                   obstacle_margin_m: float = 0.0, expected_environment: Environment | None = None) -> np.ndarray:
        """The NLP's parameter vector ``p`` of a solve (:meth:`solve`'s arguments, checked there)."""
        cfg = self.config
        S, N = self.steps_cap, cfg.n_samples
        active = np.zeros(S)
        active[:steps] = 1.0
        process = np.zeros((S, 4, N))
        sensing = np.zeros((S, 8, N))
        process[:steps] = samples.process[:steps]
        sensing[:steps] = samples.sensing[:steps]
        inflated = samples.models.obstacles + np.array([0.0, 0.0, obstacle_margin_m])
        obs = inflated.reshape(N, -1).T if cfg.n_obstacles else np.zeros((0, N))
        return self._pack({
            "x0": x0, "y_d": target_y, "knots": knot_matrix(cfg.n_knots, S, steps), "dt": cfg.dt_s * active,
            "active": active,
            # sample i's noise sits in columns i*S .. i*S + S - 1
            "xi": samples.models.xi(), "dW": process.transpose(1, 2, 0).reshape(4, N * S),
            "nz": sensing.transpose(1, 2, 0).reshape(8, N * S), "obs": obs,
            "integral0": np.zeros(N_INPUT) if integral0_n is None else integral0_n,
            **(self._water_parameters(samples, expected_environment, t0_s, steps) if self.transcription.water else {}),
        })

    # -- solve -----------------------------------------------------------------
    def solve(
        self,
        x0: np.ndarray,
        target_y,
        steps: int,
        samples: SampleSet,
        expected_obstacles: np.ndarray,
        initial_u: np.ndarray | None = None,
        warm: bool = False,
        t0_s: float = 0.0,
        integral0_n=None,
        obstacle_margin_m: float = 0.0,
        expected_environment: Environment | None = None,
        budget: SolveBudget | None = None,
    ) -> PlanResult:
        """Plan ``steps`` steps from ``x0`` to ``target_y``.

        Args:
            samples: N sampled models with noise for at least ``steps`` steps.
            expected_obstacles: the obstacle estimate ``(K, 3)`` (reported).
            initial_u: initial guess on the dt grid ``(steps, 4)`` (default trim).
            warm: also reuse the previous solve's primal-dual point.
            integral0_n: the feedback law's integral ``F_I`` [N] now (every sample starts
                from it; default zero). Ignored by a law without one.
            obstacle_margin_m: added to every sampled obstacle's radius [m] (a parameter:
                nothing is rebuilt); certification's tightening.
            expected_environment: the current estimate the nominal flies (a problem
                with ``water``; default still). The samples' own currents and waves are
                ``samples.models.environment`` (``None``: still water for all).
            budget: stop at it and return the best feasible iterate seen, status ``budget``
                (an anytime solve); ``None``: IPOPT's own limits only.
        """
        cfg = self.config
        S, K = self.steps_cap, cfg.n_knots
        started = time.perf_counter()
        target_y = tuple(float(v) for v in target_y)
        obstacles = np.asarray(expected_obstacles, dtype=float).reshape(-1, 3)
        precheck = self._precheck(x0, target_y, steps, samples, obstacles)
        if precheck:
            return self._no_plan(STATUS_INFEASIBLE, precheck, target_y, obstacles, started)

        if not (math.isfinite(obstacle_margin_m) and obstacle_margin_m >= 0.0):
            return self._no_plan(STATUS_INFEASIBLE, f"obstacle margin must be >= 0 m, got {obstacle_margin_m!r}",
                                 target_y, obstacles, started)
        # converted once for the four CasADi calls of a solve
        p = parameter_matrix(self.parameters(x0, target_y, steps, samples, t0_s, integral0_n, obstacle_margin_m,
                                             expected_environment))
        knots = knot_matrix(K, S, steps)
        trim = self.params.gravity_trim()
        u_guess = np.tile(trim, (steps, 1)) if initial_u is None else np.asarray(initial_u, float)[:steps]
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
        lbw = self.variables.fill({"knots_n": lbU.ravel(order="F")}, -np.inf)
        ubw = self.variables.fill({"knots_n": ubU.ravel(order="F")}, np.inf)
        lbg = self.rows.fill({}, -np.inf)
        terminal = cfg.terminal
        bounds = ({"terminal_mean_distance_m": terminal.delta_m, "terminal_mean_speed_m_s": terminal.delta_v_m_s}
                  if terminal.form == "authors" else {"terminal_mean_sq_error_m2": terminal.delta_m2})
        ubg = self.rows.fill(bounds, 0.0)  # every other row: <= 0
        args = dict(x0=w0, p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
        use_warm = warm and self._warm is not None
        solver = self._warm_solver if use_warm else self._solver
        if use_warm:
            args["lam_x0"], args["lam_g0"] = self._warm.lam_x, self._warm.lam_g
        self._keeper.arm(budget, (lbw, ubw, lbg, ubg), cfg.feasibility_tol)
        try:
            sol = solver(**args)
        except RuntimeError as exc:  # CasADi raises on NaN in evaluation etc.
            return self._no_plan(STATUS_FAILED, f"solver error: {exc}", target_y, obstacles, started)
        finally:
            best, self._keeper.budget = self._keeper.best, None
        stats = solver.stats()
        self.last_stats = stats  # IPOPT's counts and per-function times of this solve (bench.py reads them)
        stopped = budget is not None and stats.get("return_status") == "User_Requested_Stop"
        if stopped and best is not None:  # the anytime answer: the best iterate, not the last
            w_opt, lam_x, lam_g = best
        else:
            w_opt, lam_x, lam_g = (np.asarray(sol[k]).ravel() for k in ("x", "lam_x", "lam_g"))
        self._warm = WarmStart(w_opt, lam_x, lam_g)
        result = self._classify(w_opt, p, stats, steps, target_y, obstacles, started, use_warm, t0_s)
        if stopped:
            result = dataclasses.replace(
                result, status=STATUS_BUDGET if result.feasible else result.status,
                reason=(f"budget reached after {result.iterations} iterations: the best feasible iterate"
                        if result.feasible else f"budget reached, no feasible iterate ({result.reason})"))
        return dataclasses.replace(result, obstacle_margin_m=float(obstacle_margin_m)) if obstacle_margin_m else result

    def _precheck(self, x0, target_y, steps, samples, obstacles) -> str:
        cfg = self.config
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (N_STATE,) or not np.all(np.isfinite(x0)) or x0[1] <= 0.0:
            return f"start state must be 12 finite values with r > 0, got {x0}"
        if not all(math.isfinite(v) for v in target_y):
            return "target is not finite"
        terminal = cfg.terminal
        if target_y[1] < terminal.min_final_depth_m:
            return f"target depth {target_y[1]:.2f} m is above the surface limit {terminal.min_final_depth_m} m"
        if target_y[1] > terminal.seabed_depth_m:
            return f"target depth {target_y[1]:.2f} m is below the seabed at {terminal.seabed_depth_m} m"
        for j, (x_o, d_o, a_o) in enumerate(obstacles):
            dist = math.hypot(target_y[0] - x_o, target_y[1] - d_o)
            if dist <= a_o:
                return f"target lies inside obstacle {j} ({dist:.2f} m from its centre, radius {a_o:.2f} m)"
        if not 1 <= steps <= self.steps_cap:
            return f"horizon of {steps} steps outside 1..{self.steps_cap}"
        if samples.n != cfg.n_samples or samples.steps < steps:
            return f"need {cfg.n_samples} samples with noise for {steps} steps"
        if samples.models.obstacles.shape[1] != cfg.n_obstacles:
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

    def _classify(self, w_opt, p, stats, steps, target_y, obstacles, started, warm, t0_s) -> PlanResult:
        cfg = self.config
        N = cfg.n_samples
        u_steps, x_nom, trajs, exact, objective = (np.asarray(v) for v in self._report(w_opt, p))
        sups, sq_errs, sups_b, distances, speeds, depths = (np.asarray(v).ravel()
                                                            for v in self._terms(w_opt, p))
        # IPOPT relaxes bounds by ~1e-8 relative; what is published is within them
        u = np.clip(u_steps[:, :steps].T, self.params.u_min, self.params.u_max)
        nominal = np.vstack([np.asarray(p[:N_STATE]).ravel(), x_nom[:, :steps].T])
        samples = np.concatenate(
            [np.broadcast_to(nominal[0], (N, 1, N_STATE)),
             trajs.reshape(N_STATE, N, self.steps_cap).transpose(1, 2, 0)[:, :steps]], axis=1)
        cvar_c, var_c = cvar(sups, cfg.alpha)
        cvar_x, _ = cvar(np.asarray(exact).ravel(), cfg.alpha)
        cvar_b = cvar(sups_b, cfg.alpha)[0]
        mean_sq = float(np.mean(sq_errs))
        # reported as the definitions read (exact norms); the constraints hold their smooth upper bounds
        mean_distance = float(np.mean(np.sqrt(sq_errs)))
        arrival = arrival_velocity(split(samples[:, -1]), NUMPY_OPS, self.transcription.water)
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
        else:
            final_depth = float(nominal[-1, 1] * math.cos(nominal[-1, 0]))
            if not mean_sq <= terminal.delta_m2 + tol:
                violations.append(f"mean squared terminal error {mean_sq:.3f} m² > delta_M {terminal.delta_m2} m²")
        if not final_depth >= terminal.min_final_depth_m - tol:
            violations.append(f"final depth {final_depth:.3f} m above {terminal.min_final_depth_m} m")
        solver_status = str(stats.get("return_status", "unknown"))
        finite = np.all(np.isfinite(u)) and np.all(np.isfinite(nominal))
        if not finite:
            status, reason = STATUS_FAILED, f"non-finite plan ({solver_status})"
        elif violations:
            status, reason = STATUS_INFEASIBLE, "; ".join(violations) + f" ({solver_status})"
        elif not stats.get("success", False) and solver_status not in ("Maximum_Iterations_Exceeded",
                                                                       "Maximum_WallTime_Exceeded",
                                                                       "User_Requested_Stop"):
            status, reason = STATUS_INFEASIBLE, f"solver stopped: {solver_status}"
        else:
            status, reason = STATUS_FEASIBLE, "" if stats.get("success", False) else f"constraints met, {solver_status}"
        plan = Plan(t0_s, cfg.dt_s, u, nominal) if finite else None
        return PlanResult(
            status=status, reason=reason, closed_loop=cfg.closed_loop, plan=plan, samples=samples,
            knots=w_opt[self.variables["knots_n"]].reshape(cfg.n_knots, N_INPUT),
            solve_time_s=time.perf_counter() - started, iterations=int(stats.get("iter_count", 0)),
            objective=float(objective.item()), cvar_m=cvar_c, var_m=var_c, cvar_exact_m=cvar_x, seabed_cvar_m=cvar_b,
            terminal_mean_sq_error_m2=mean_sq, terminal_mean_distance_m=mean_distance,
            terminal_mean_speed_m_s=mean_speed, final_depth_min_m=float(np.min(depths)),
            solver_status=solver_status, warm_started=warm, target_y=target_y,
            obstacles=obstacles)


def parameter_matrix(p: np.ndarray):
    """``p`` as a CasADi ``DM``, through the buffer protocol: 1.7 ms for the 29 475 parameters of an
    N = 10 problem over 200 steps, where CasADi converts a numpy argument in 2.2 ms at every call, and
    a solve makes four (7 ms a solve, 5 % of a warm replan)."""
    import casadi as ca

    return ca.DM(memoryview(np.ascontiguousarray(p, dtype=float)))


_CACHE: dict = {}


def get_problem(config: SaaConfig, steps: int, params: ModelParams = ModelParams()) -> SaaProblem:
    """The cached problem for this structure (built on first use)."""
    key = (config, config.steps_cap(steps), params)
    if key not in _CACHE:
        _CACHE[key] = SaaProblem(config, config.steps_cap(steps), params)
    return _CACHE[key]
