"""What a solve of the SAA problem is given: its settings, its samples, its request.

:class:`SaaConfig` fixes a problem's structure (built once per value);
:class:`SolveRequest` is everything else one solve needs (start, target,
horizon, guesses, budget), so a solve can be repeated or certified from it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from uuv_feedback.law import FeedbackGains
from uuv_sim.environment import Environment
from uuv_sim.mission import TerminalConfig
from uuv_sim.uncertainty import PAPER_ALPHA, check_alpha

from .sampling import SampleSet
from .sqp import SqpOptions

_RU_AUX_MM_PER_M = 1000.0

# ``mapaccum`` nests a rollout in unrolled loops of at most this many steps; every level slices and
# copies the stacked inputs and recomputes the level below for a reverse sweep. 20 makes 200 steps two
# levels (CasADi's default 10 makes three): cold solves 11-16 % shorter, the same plans bit for bit
# (docs/planner.md, "Structure for speed"). 40 was no faster and doubled the compile time.
ROLLOUT_TOWER_BASE = 20

# the NLP grows linearly in N (N = 50 builds in ~2 s, solves in ~1.6 s here); beyond this it would take
# minutes to build and gigabytes to hold, which no replanning period allows
MAX_SAMPLES = 500

# the NLP solvers behind ``SaaProblem`` (``SaaConfig.solver``): each one maps a solver start to a
# solver output (``uuv_planner.saa.solvers``); IPOPT is the reference every other is measured against
SOLVERS = ("ipopt", "sqp")
# rows that may be left out of the NLP and checked on its solution instead (``SaaConfig.lazy_rows``)
LAZY_ROWS = ("final_depth_m",)
# how a sample's supremum over time enters its risk (``SaaConfig.time_sup``)
TIME_SUPS = ("smooth", "exact")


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
        time_sup: how a sample's ``sup_t`` over its steps enters the CVaR: ``smooth``, the
            log-sum-exp above (differentiable, up to ``ln(S) / sharpness`` conservative) or
            ``exact``, the maximum itself, as the authors' ``fmincon`` problem has it (a kink
            where the worst step changes; IPOPT takes the active step's gradient).
        sensing_relative: the samples' sensing noise scales their tracking error
            (:attr:`uuv_sim.uncertainty.NoiseConfig.sensing_relative`; the planner sets it from its noise).
        cvar_smoothing_m: with ``alpha N > 1``, the width over which the
            Rockafellar–Uryasev ``max(v - s, 0)`` is rounded (from above, so
            the constraint stays conservative) [m].
        n_obstacles: obstacles in the problem structure (in 3D: spheres).
        n_piles: vertical cylinders in the structure of a 3D problem (a planar one has none).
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
        solver: the NLP solver (one of ``SOLVERS``): ``ipopt`` (interior point, limited-memory
            Hessian; the reference) or ``sqp`` (:mod:`uuv_planner.saa.sqp`, with ``sqp``'s settings).
        warm_solver: the solver of warm-started solves (replans, certification's re-solves);
            ``None``: ``solver``. A cold solve decides which way round the obstacle a plan goes,
            a warm one refines it, so each may take the solver that does its part best.
        lazy_rows: rows left out of the NLP and checked on its solution (of
            ``LAZY_ROWS``): if the solution breaks one, the solve is repeated
            with every row in, from that solution's inputs. ``final_depth_m``
            (every sample's final depth below the surface limit) is never
            active when the target lies deeper than the terminal tolerance,
            and is 10 of the 23 rows at N = 10 (docs/planner.md, "Lazy rows").
    """

    n_samples: int = 10
    dt_s: float = 0.05
    n_knots: int = 25
    alpha: float = PAPER_ALPHA
    terminal: TerminalConfig = field(default_factory=TerminalConfig)
    gains: FeedbackGains = field(default_factory=FeedbackGains)
    sharpness_per_m: float = 40.0
    time_sup: str = "smooth"
    sensing_relative: bool = False
    cvar_smoothing_m: float = 0.01
    n_obstacles: int = 1
    n_piles: int = 0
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
    solver: str = "ipopt"
    warm_solver: str | None = None
    lazy_rows: tuple[str, ...] = ()
    sqp: SqpOptions = field(default_factory=SqpOptions)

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
        if self.time_sup not in TIME_SUPS:
            raise ValueError(f"time_sup must be one of {TIME_SUPS}, got {self.time_sup!r}")
        if not (math.isfinite(self.cvar_smoothing_m) and self.cvar_smoothing_m > 0.0):
            raise ValueError("cvar_smoothing_m must be positive")
        if not 0 <= self.ipopt_print_level <= 12:
            raise ValueError("ipopt_print_level must be in 0..12")
        if not all(math.isfinite(v) and v > 0.0 for v in (self.tol, self.acceptable_tol, self.warm_tol,
                                                          self.warm_acceptable_tol)):
            raise ValueError("IPOPT's tolerances must be positive")
        if int(self.lbfgs_history) != self.lbfgs_history or not 1 <= self.lbfgs_history <= 200:
            raise ValueError(f"lbfgs_history must be a whole number in 1..200, got {self.lbfgs_history}")
        if self.solver not in SOLVERS or self.warm_solver not in (None, *SOLVERS):
            raise ValueError(f"solver and warm_solver must be one of {SOLVERS}, got {self.solver!r}, "
                             f"{self.warm_solver!r}")
        if not isinstance(self.lazy_rows, tuple) or not set(self.lazy_rows) <= set(LAZY_ROWS):
            raise ValueError(f"lazy_rows must be a tuple of {LAZY_ROWS}, got {self.lazy_rows!r}")
        if int(self.n_piles) != self.n_piles or self.n_piles < 0:
            raise ValueError(f"n_piles must be a whole number >= 0, got {self.n_piles!r}")
        if (self.n_obstacles < 0 or self.horizon_bucket_steps < 1 or self.max_iter < 1
                or self.warm_iteration_steps < 1):
            raise ValueError("n_obstacles >= 0, horizon_bucket_steps >= 1, max_iter >= 1 and warm_iteration_steps "
                             ">= 1 required")

    @property
    def eager(self) -> "SaaConfig":
        """The same problem with every row in the NLP (a lazy row's fallback)."""
        return dataclasses.replace(self, lazy_rows=())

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



@dataclass(frozen=True)
class SolveRequest:
    """One solve of an SAA problem: where from, where to, on which samples, from which guess.

    Attributes:
        x0: the start state ``(12,)``; ``t0_s``: its mission time [s].
        target_y: the target output ``(x, d, X)`` [m].
        steps: the horizon [steps of ``SaaConfig.dt_s``].
        samples: N sampled models with noise for at least ``steps`` steps.
        expected_obstacles: the obstacle estimate ``(K, 3)`` (reported).
        initial_u: initial guess on the dt grid ``(steps, 4)`` [N] (``None``: the gravity trim).
        warm: also reuse the problem's previous primal-dual point.
        integral0_n: the feedback law's integral ``F_I`` ``(4,)`` [N] at the start (every sample
            starts from it; ``None``: zero). Ignored by a law without one.
        obstacle_margin_m: added to every sampled obstacle's radius [m] (a parameter: nothing
            is rebuilt); certification's tightening.
        expected_environment: the current estimate the nominal flies (a problem with ``water``;
            ``None``: still). The samples' own currents and waves are ``samples.models.environment``.
        budget: stop at it and return the best feasible iterate seen, status ``budget`` (an
            anytime solve); ``None``: the solver's own limits only.
        measured_start: ``x0`` is a measurement, not a known start: the solve ignores it, the
            validation of its plan draws each fresh plant's start around ``x0``.
        knot_grid: ``(flown, horizon)`` [steps]: the knots at fixed times of a horizon of which
            ``flown`` steps are past (:func:`~uuv_planner.saa.transcription.knot_matrix`); ``None``:
            spread over the remaining steps.
    """

    x0: np.ndarray
    target_y: tuple[float, float, float]
    steps: int
    samples: SampleSet
    expected_obstacles: np.ndarray
    initial_u: np.ndarray | None = None
    warm: bool = False
    t0_s: float = 0.0
    integral0_n: np.ndarray | None = None
    obstacle_margin_m: float = 0.0
    expected_environment: Environment | None = None
    budget: SolveBudget | None = None
    measured_start: bool = False
    knot_grid: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "x0", np.asarray(self.x0, dtype=float))
        object.__setattr__(self, "target_y", tuple(float(v) for v in self.target_y))
        object.__setattr__(self, "expected_obstacles",
                           np.asarray(self.expected_obstacles, dtype=float).reshape(-1, 3))
        if self.integral0_n is not None:
            object.__setattr__(self, "integral0_n", np.asarray(self.integral0_n, dtype=float))
