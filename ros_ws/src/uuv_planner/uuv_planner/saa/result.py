"""What a solve of the SAA problem returns: a classified :class:`PlanResult`, never an exception."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from uuv_msgs_py.types import Plan

from ..certify import Certification

STATUS_FEASIBLE = "feasible"
STATUS_INFEASIBLE = "infeasible"
STATUS_FAILED = "failed"
STATUS_BUDGET = "budget"  # stopped by its budget; the best feasible iterate it had seen, constraints met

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
        final_depth_row_m: the final depth the final-depth row bounds: the shallowest sample's
            (``authors``) or the nominal's (``paper-squared``) [m].
        retry: ``""``, or how a re-solve from the deterministic N = 1 plan ended
            (``feasible`` / ``infeasible``) after this problem's first solve was not feasible.
        obstacle_margin_m: added to every sampled obstacle's radius in the problem [m].
        certification: what validation on fresh samples certified (``None``: not certified).
        lazy_rows_broken: the lazy rows (``SaaConfig.lazy_rows``) the first solution broke, so the
            solve was repeated with every row in (empty: none broken, or none lazy).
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
    lazy_rows_broken: tuple[str, ...] = ()
    final_depth_row_m: float = math.nan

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
            **({"lazy_rows_broken": list(self.lazy_rows_broken)} if self.lazy_rows_broken else {}),
            **({} if self.certification is None else self.certification.summary()),
        }


@dataclass(frozen=True)
class WarmStart:
    """A solve's primal-dual point, the next solve's warm start; ``hessian``: the SQP's BFGS matrix
    (``None`` from IPOPT, whose limited-memory Hessian stays inside it)."""

    w: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    hessian: np.ndarray | None = None

