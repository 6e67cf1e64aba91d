"""The NLP solvers behind :class:`~uuv_planner.saa.problem.SaaProblem`, one small interface.

A solver is built once for a transcription and maps an :class:`NlpStart` (guess,
parameters, bounds, warm start, budget) to an :class:`NlpOutput` (point,
multipliers, how it ended). The problem packs, bounds and classifies; the solver
only solves. :class:`IpoptSolver` is the reference; ``SaaConfig.solver`` picks
one from :data:`SOLVER_CLASSES`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from uuv_sim.threads import one_blas_thread

from ..codegen import NLPSOL_OPTIONS, compiled_nlp
from .config import SaaConfig, SolveBudget
from .sqp import DenseSqp
from .result import WarmStart
from .transcription import SaaTranscription


@dataclass(frozen=True)
class NlpStart:
    """One NLP solve's numbers.

    Attributes:
        w0: the initial guess ``(n_w,)``; p: the parameters (a CasADi ``DM``, converted once).
        lbw, ubw: the variables' bounds; lbg, ubg: the rows' bounds.
        warm: the previous primal-dual point to start from (``None``: a cold start).
        budget: an anytime solve's budget (``None``: the solver's own limits).
        feasibility_tol: what an iterate may violate and still count as feasible (the budget's keeper).
        curvature: a diagonal estimate of the Lagrangian's Hessian ``(n_w,)`` (the SQP's first
            BFGS matrix in a cold solve; IPOPT ignores it).
    """

    w0: np.ndarray
    p: object
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    warm: WarmStart | None = None
    budget: SolveBudget | None = None
    feasibility_tol: float = 1e-3
    curvature: np.ndarray | None = None


@dataclass(frozen=True)
class NlpOutput:
    """How one NLP solve ended.

    Attributes:
        point: the solution (or the budget's best iterate) with its multipliers.
        solver_status: the solver's own word (IPOPT's ``return_status``).
        success: the solver met its tolerances.
        limit_reached: it stopped at an iteration, wall-time or budget limit (its point is
            then judged on its constraints like any other).
        budget_stopped: it stopped at the request's :class:`SolveBudget`.
        iterations: iterations made.
        stats: the solver's own statistics (counts and per-function times; ``bench.py`` reads them).
        fallback_from: the solver that tried first and did not converge (empty: none).
    """

    point: WarmStart
    solver_status: str
    success: bool
    limit_reached: bool
    budget_stopped: bool
    iterations: int
    stats: dict
    fallback_from: str = ""


class SolverError(RuntimeError):
    """The solver could not evaluate the problem (a NaN in a function, a crash)."""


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



# IPOPT's words for a solve that stopped at a limit rather than at a solution
_IPOPT_LIMITS = ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded", "User_Requested_Stop")


def _ipopt_options(config: SaaConfig) -> dict:
    return {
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


def _solver_name(config: SaaConfig) -> str:
    return "saa_closed_loop" if config.closed_loop else "saa_open_loop"


@dataclass(frozen=True)
class CompiledNlp:
    """A transcription's functions as every solver calls them: IPOPT's (``nlp_g``, ``nlp_jac_g``, ...,
    from ``oracle``, an IPOPT ``nlpsol`` of the transcription) and the shared object they and the
    readers are compiled into (``library``; ``None``: interpreted). Built once per problem, so one
    compile serves all its solvers."""

    oracle: object
    library: str | None

    def function(self, name: str):
        """One of IPOPT's functions (``nlp``: the transcription's ``(w, p) -> (f, g)``), compiled if it can be."""
        import casadi as ca

        if self.library is not None:
            return ca.external(name, self.library)
        return self.oracle.get_function(name)


def compile_nlp(transcription: SaaTranscription, config: SaaConfig) -> CompiledNlp:
    """The transcription's :class:`CompiledNlp` (generated and compiled on first use, cached on disk)."""
    import casadi as ca

    one_blas_thread()  # before IPOPT's OpenBLAS loads: its idle worker would spin on the other core
    t, name = transcription, _solver_name(config)
    oracle = ca.nlpsol(name, "ipopt", t.nlp, _ipopt_options(config))
    library = compiled_nlp(oracle, t.nlp, (t.terms, t.report), name) if config.compile else None
    return CompiledNlp(oracle, library)


class IpoptSolver:
    """IPOPT with a limited-memory Hessian: a cold solver and a warm one (docs/planner.md, IPOPT settings).

    It loads its functions from the problem's shared object (``compiled.library``), or interprets the
    transcription.
    """

    name = "ipopt"

    def __init__(self, transcription: SaaTranscription, config: SaaConfig, compiled: CompiledNlp):
        import casadi as ca

        t = transcription
        source = t.nlp if compiled.library is None else compiled.library
        opts = _ipopt_options(config)
        name = _solver_name(config)
        # an anytime solve's keeper of the best iterate: armed per solve, idle otherwise
        self._keeper = _iterate_keeper(t.variables.size, t.rows.size)
        opts["iteration_callback"] = self._keeper
        self._cold = ca.nlpsol(name, "ipopt", source, opts)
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
        self._warm = ca.nlpsol(f"{name}_warm", "ipopt", source, warm)

    def solve(self, start: NlpStart) -> NlpOutput:
        args = dict(x0=start.w0, p=start.p, lbx=start.lbw, ubx=start.ubw, lbg=start.lbg, ubg=start.ubg)
        solver = self._cold if start.warm is None else self._warm
        if start.warm is not None:
            args["lam_x0"], args["lam_g0"] = start.warm.lam_x, start.warm.lam_g
        budget = start.budget
        self._keeper.arm(budget, (start.lbw, start.ubw, start.lbg, start.ubg), start.feasibility_tol)
        try:
            sol = solver(**args)
        except RuntimeError as exc:  # CasADi raises on NaN in evaluation etc.
            raise SolverError(str(exc)) from exc
        finally:
            best, self._keeper.budget = self._keeper.best, None
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        stopped = budget is not None and status == "User_Requested_Stop"
        if stopped and best is not None:  # the anytime answer: the best iterate, not the last
            point = WarmStart(*best)
        else:
            point = WarmStart(*(np.asarray(sol[k]).ravel() for k in ("x", "lam_x", "lam_g")))
        return NlpOutput(point, status, bool(stats.get("success", False)), status in _IPOPT_LIMITS, stopped,
                         int(stats.get("iter_count", 0)), stats)


class SqpSolver:
    """The dense SQP (:class:`~uuv_planner.saa.sqp.DenseSqp`) on the transcription's compiled rows and
    Jacobian: the same shared object as IPOPT's (generated alike, so one compile serves both).

    The SQP minimises the mean energy itself: the epigraph's bound (a variable) and its row, which
    IPOPT needs, are taken out, the energy read from that row at a zero bound. A warm solve starts from
    the previous point's multipliers and BFGS matrix.
    """

    name = "sqp"

    def __init__(self, transcription: SaaTranscription, config: SaaConfig, compiled: CompiledNlp):
        t = transcription
        rows = t.nlp if compiled.library is None else compiled.function("nlp")
        jacobian = compiled.function("nlp_jac_g")
        n, m = t.variables.size, t.rows.size
        self._bound = t.variables["objective_bound"].start  # the epigraph's variable, and its row
        self._energy_row = t.rows["objective_excess"].start
        self._kept = np.delete(np.arange(n), self._bound)  # the SQP's variables
        self._rows_kept = np.delete(np.arange(m), self._energy_row)
        self._n = n

        def full(z):
            w = np.zeros(self._n)
            w[self._kept] = z
            return w  # the bound at 0: the energy row reads the energy

        def sqp_rows(z, p):
            _, g = rows(full(z), p)
            g = np.asarray(g).ravel()
            return float(g[self._energy_row]), g[self._rows_kept]

        def sqp_derivatives(z, p):
            _, J = jacobian(full(z), p)
            J = np.asarray(J)[:, self._kept]
            return J[self._energy_row], J[self._rows_kept]

        self._sqp = DenseSqp(sqp_rows, sqp_derivatives, n - 1, m - 1, config.sqp)

    def solve(self, start: NlpStart) -> NlpOutput:
        warm = start.warm
        budget = start.budget or SolveBudget()
        kept, rows_kept = self._kept, self._rows_kept
        hessian = None if warm is None or warm.hessian is None else warm.hessian
        try:
            r = self._sqp.solve(start.w0[kept], start.p, start.lbw[kept], start.ubw[kept],
                                start.lbg[rows_kept], start.ubg[rows_kept],
                                lam_g0=None if warm is None else warm.lam_g[rows_kept], hessian0=hessian,
                                warm=warm is not None, deadline_s=budget.deadline_s,
                                max_iterations=budget.max_iterations, feasible_tol=start.feasibility_tol,
                                initial_hessian_diagonal=None if start.curvature is None else start.curvature[kept])
        except RuntimeError as exc:  # CasADi raises on NaN in evaluation etc.
            raise SolverError(str(exc)) from exc
        w = np.zeros(self._n)
        w[kept] = r.w
        w[self._bound] = r.f  # the epigraph's bound met with equality (the SQP's objective is the energy)
        lam_x = np.zeros(self._n)
        lam_x[kept] = r.lam_x
        lam_g = np.zeros(len(start.lbg))
        lam_g[rows_kept] = r.lam_g
        lam_g[self._energy_row] = 1.0  # d(bound)/d(excess): the epigraph row's multiplier at any solution
        return NlpOutput(WarmStart(w, lam_x, lam_g, r.hessian), r.status, r.converged,
                         r.status in ("max_iterations", "budget"), r.status == "budget", r.iterations,
                         {**r.stats, "stationarity": r.stationarity, "violation": r.violation})


SOLVER_CLASSES = {"ipopt": IpoptSolver, "sqp": SqpSolver}
