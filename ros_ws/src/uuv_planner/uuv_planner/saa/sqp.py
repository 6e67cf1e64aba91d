"""A dense SQP for the SAA problem: damped BFGS, QPs by daqp, an l1-merit line search, an elastic mode.

The SAA problem is small and dense (about 100 variables and 13-23 rows at
N = 10) and every evaluation of its rows is a rollout of all samples, so what
pays is few iterations of few evaluations each: one row evaluation and one
Jacobian per iteration when the full step is taken. Each iteration solves

    min_d  1/2 d' B d + grad_f' d
    s.t.   lbg - g <= J d <= ubg - g,   lbw - w <= d <= ubw - w,   |d| <= radius

with daqp (a dual active-set solver for dense QPs, 2-3 ms here), where ``B``
is a damped (Powell) BFGS approximation of the Lagrangian's Hessian. If the
linearised rows admit no step, the elastic QP minimises their violation
instead (a slack per row, an l1 penalty). The step is accepted on a
non-monotone l1 merit ``f + nu * violation`` by backtracking (with a
second-order correction first); ``radius``, a box trust region, is set to
twice the step the line search took when it had to cut one, and grows with
full steps. Variables are scaled so that ``B`` starts as the identity, rows so
that none is steeper than ``max_row_gradient``. The solve ends when the KKT
residual (stationarity, primal feasibility) is below its tolerances.
docs/planner.md, "The SQP", has the settings and the measurements against IPOPT.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SqpOptions:
    """Settings of :class:`DenseSqp`.

    Attributes:
        max_iter: SQP iterations of a cold solve; ``warm_max_iter``: of a warm one.
        tol_stationarity: the Lagrangian's gradient, infinity norm, relative to
            ``1 + |lambda|_inf`` [objective units per variable unit].
        tol_feasibility: the largest row or bound violation of a solution [row units].
        max_line_search: halvings of a step before the iteration gives up on it.
        armijo: the merit decrease asked for, a fraction of its predicted decrease.
        merit_margin: the l1 penalty is kept at least this much above the largest multiplier.
        max_row_gradient: rows are scaled down so that none has a larger gradient (in the
            scaled variables) at the start.
        elastic_penalty: the elastic QP's price of a unit of (scaled) row violation.
        elastic_curvature: the elastic QP's curvature on its slacks (daqp needs one).
        min_curvature: Powell's damping: ``s'y >= min_curvature * s'Bs``.
        merit_memory: a step is accepted against the largest of this many previous merits.
        adaptive_radius: the trust region follows the line search (else: none).
        second_order_correction: try the corrected step when the full one is refused.
    """

    max_iter: int = 100
    warm_max_iter: int = 40
    tol_stationarity: float = 1e-3
    tol_feasibility: float = 1e-4
    max_line_search: int = 12
    armijo: float = 1e-4
    merit_margin: float = 1e-2
    max_row_gradient: float = 10.0
    elastic_penalty: float = 1e3
    elastic_curvature: float = 1e-4
    min_curvature: float = 0.2
    merit_memory: int = 4
    adaptive_radius: bool = True
    second_order_correction: bool = True

    def __post_init__(self) -> None:
        if self.max_iter < 1 or self.warm_max_iter < 1 or self.max_line_search < 1:
            raise ValueError("max_iter, warm_max_iter and max_line_search must be >= 1")
        if not (self.tol_stationarity > 0.0 and self.tol_feasibility > 0.0):
            raise ValueError("the SQP's tolerances must be positive")
        if not (0.0 < self.armijo < 0.5 and 0.0 < self.min_curvature < 1.0):
            raise ValueError("armijo must be in (0, 0.5), min_curvature in (0, 1)")
        if not (self.max_row_gradient > 0.0 and self.elastic_penalty > 0.0 and self.elastic_curvature > 0.0):
            raise ValueError("max_row_gradient, elastic_penalty and elastic_curvature must be positive")


@dataclass(frozen=True)
class SqpResult:
    """How a :meth:`DenseSqp.solve` ended.

    Attributes:
        w, f: the point and its objective; lam_x, lam_g: its multipliers (CasADi's signs: ``lam > 0`` at an
            upper bound, ``< 0`` at a lower one).
        hessian: the BFGS matrix at the end (the next warm solve's start).
        status: ``converged``, ``max_iterations``, ``budget``, ``line_search_failed`` or
            ``qp_failed``; iterations: SQP iterations made.
        stationarity, violation: the KKT residual at ``w`` (see :class:`SqpOptions`).
        stats: evaluation counts and times (``n_call_nlp_g``, ``t_wall_nlp_g``, ...).
    """

    w: np.ndarray
    f: float
    lam_x: np.ndarray
    lam_g: np.ndarray
    hessian: np.ndarray
    status: str
    iterations: int
    stationarity: float
    violation: float
    stats: dict

    @property
    def converged(self) -> bool:
        return self.status == "converged"


def bound_violation(v: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """How far each entry of ``v`` lies outside ``[lb, ub]`` (0 inside)."""
    return np.maximum(lb - v, 0.0) + np.maximum(v - ub, 0.0)


def damped_bfgs(B: np.ndarray, s: np.ndarray, y: np.ndarray, min_curvature: float) -> np.ndarray:
    """Powell's damped BFGS update of ``B`` with step ``s`` and gradient change ``y``: stays positive
    definite whatever the curvature ``s'y``."""
    Bs = B @ s
    sBs = float(s @ Bs)
    if not sBs > 0.0:
        return B
    sy = float(s @ y)
    if sy < min_curvature * sBs:
        theta = (1.0 - min_curvature) * sBs / (sBs - sy)
        y = theta * y + (1.0 - theta) * Bs
        sy = float(s @ y)
    return B - np.outer(Bs, Bs) / sBs + np.outer(y, y) / sy


class DenseSqp:
    """The SQP over a problem's row and derivative evaluations; built once (its two QPs), solved many times.

    Args:
        rows: ``(w, p) -> (f, g)``, the objective and the rows as numpy values.
        derivatives: ``(w, p) -> (df/dw, dg/dw)``, ``(n,)`` and ``(m, n)``.
        n, m: variables and rows.
    """

    def __init__(self, rows, derivatives, n: int, m: int, options: SqpOptions = SqpOptions()):
        import casadi as ca

        self.rows, self.derivatives = rows, derivatives
        self.n, self.m, self.options = int(n), int(m), options
        self._reset_counts()
        qp_options = {"error_on_fail": False}
        self._qp_solver = ca.conic("sqp_qp", "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)},
                                   qp_options)
        # elastic QP: variables (d, v), v >= 0 a slack per row: lbg - g - v <= J d, J d <= ubg - g + v
        self._elastic_solver = ca.conic("sqp_elastic_qp", "daqp",
                                        {"h": ca.Sparsity.dense(n + m, n + m), "a": ca.Sparsity.dense(2 * m, n + m)},
                                        qp_options)

    def _reset_counts(self) -> None:
        self._t_rows = self._t_jac = self._t_qp = 0.0
        self._n_rows = self._n_jac = self._n_qp = 0

    # -- evaluations, counted, in the scaled variables z = D w and rows R g ------------------
    def _eval_rows(self, z, p):
        t = time.perf_counter()
        f, g = self.rows(z / self._scale, p)
        self._t_rows += time.perf_counter() - t
        self._n_rows += 1
        return float(f), g * self._row_scale

    def _eval_derivatives(self, z, p):
        t = time.perf_counter()
        grad, J = self.derivatives(z / self._scale, p)
        self._t_jac += time.perf_counter() - t
        self._n_jac += 1
        return grad / self._scale, J * self._row_scale[:, None] / self._scale

    def _qp(self, B, grad, J, g, lbg, ubg, lbx, ubx):
        """The SQP step and its multipliers, or the elastic step when the linearised rows admit none
        (``elastic`` True), or ``None``."""
        t = time.perf_counter()
        sol = self._qp_solver(h=B, g=grad, a=J, lba=lbg - g, uba=ubg - g, lbx=lbx, ubx=ubx)
        self._t_qp += time.perf_counter() - t
        self._n_qp += 1
        if self._qp_solver.stats()["success"]:
            return (np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_a"]).ravel(),
                    np.asarray(sol["lam_x"]).ravel(), False)
        n, m = self.n, self.m
        H = np.zeros((n + m, n + m))
        H[:n, :n] = B
        # daqp is a dual method and needs a positive definite H: the slacks get a curvature far below
        # their price, which leaves the least-violation step as it was
        H[n:, n:] = np.eye(m) * self.options.elastic_curvature
        q = np.concatenate([grad, np.full(m, self.options.elastic_penalty)])
        A = np.zeros((2 * m, n + m))
        A[:m, :n] = A[m:, :n] = J
        A[:m, n:] = np.eye(m)   # J d + v >= lbg - g
        A[m:, n:] = -np.eye(m)  # J d - v <= ubg - g
        inf = np.full(m, np.inf)
        t = time.perf_counter()
        sol = self._elastic_solver(h=H, g=q, a=A, lba=np.concatenate([lbg - g, -inf]),
                                   uba=np.concatenate([inf, ubg - g]), lbx=np.concatenate([lbx, np.zeros(m)]),
                                   ubx=np.concatenate([ubx, inf]))
        self._t_qp += time.perf_counter() - t
        self._n_qp += 1
        if not self._elastic_solver.stats()["success"]:
            return None
        x, lam_a = np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_a"]).ravel()
        return x[:n], lam_a[:m] + lam_a[m:], np.asarray(sol["lam_x"]).ravel()[:n], True

    def solve(self, w0, p, lbw, ubw, lbg, ubg, lam_g0=None, hessian0=None, warm: bool = False,
              deadline_s: float | None = None, max_iterations: int | None = None,
              feasible_tol: float = 1e-3, initial_hessian_diagonal=None) -> SqpResult:
        """Solve from ``w0`` (clipped into its bounds); ``hessian0`` (a previous solve's BFGS matrix) or
        ``initial_hessian_diagonal`` seeds ``B``. With ``deadline_s`` (``time.monotonic()``) or
        ``max_iterations`` it stops there and returns the best iterate within ``feasible_tol`` of
        every bound (least objective), status ``budget``."""
        o = self.options
        self._reset_counts()
        started = time.perf_counter()
        # the variables scaled by the root of their curvature estimate, so that B starts as I (the knots'
        # curvature is ~1e-4 per N², the auxiliaries' far less); the rows so that none has a gradient
        # above max_row_gradient in them (from the first Jacobian)
        curvature = np.ones(self.n) if initial_hessian_diagonal is None else \
            np.asarray(initial_hessian_diagonal, dtype=float)
        D = self._scale = np.sqrt(curvature)
        self._row_scale = np.ones(self.m)
        lbw, ubw = np.asarray(lbw, dtype=float) * D, np.asarray(ubw, dtype=float) * D
        z = np.clip(np.asarray(w0, dtype=float) * D, lbw, ubw)
        f, g = self._eval_rows(z, p)
        grad, J = self._eval_derivatives(z, p)
        R = self._row_scale = np.minimum(1.0, o.max_row_gradient / np.maximum(np.max(np.abs(J), axis=1), 1e-12))
        g, J = g * R, J * R[:, None]
        lbg, ubg = np.asarray(lbg, dtype=float) * R, np.asarray(ubg, dtype=float) * R
        lam_g = np.zeros(self.m) if lam_g0 is None else np.asarray(lam_g0, dtype=float) / R
        lam_x = np.zeros(self.n)
        B = np.eye(self.n) if hessian0 is None else np.array(hessian0, dtype=float) / np.outer(D, D)
        finite = np.isfinite(lbw) & np.isfinite(ubw)
        radius = np.inf  # on the finite-bounded variables; set by the line search's refusals

        def unscaled_violation(g, z) -> float:
            return float(max(np.max(bound_violation(g, lbg, ubg) / R, initial=0.0),
                             np.max(bound_violation(z, lbw, ubw) / D, initial=0.0)))

        nu = 1.0
        merits: list[float] = []
        limit = o.warm_max_iter if warm else o.max_iter
        best = None
        status, stationarity, iterations = "max_iterations", math.inf, 0
        for k in range(limit + 1):
            violation = unscaled_violation(g, z)
            if violation <= feasible_tol and (best is None or f < best[0]):
                best = (f, z.copy(), lam_x.copy(), lam_g.copy())
            if k == limit:
                break
            if (max_iterations is not None and k >= max_iterations) or \
                    (deadline_s is not None and time.monotonic() >= deadline_s):
                status = "budget"
                break
            lbx, ubx = lbw - z, ubw - z
            lbx[finite], ubx[finite] = np.maximum(lbx[finite], -radius), np.minimum(ubx[finite], radius)
            step = self._qp(B, grad, J, g, lbg, ubg, lbx, ubx)
            if step is None:
                status = "qp_failed"
                break
            d, lam_qp, lam_x_qp, elastic = step
            lam_scale = 1.0 + float(np.max(np.abs(lam_qp), initial=0.0))
            # the QP's stationarity B d + grad + J' lam + lam_x = 0: at (z, lam_qp) the NLP's residual is -B d
            stationarity = float(np.max(np.abs(B @ d), initial=0.0)) / lam_scale
            radius_active = bool(np.any(np.abs(d[finite]) >= 0.999 * radius))
            if violation <= o.tol_feasibility and not elastic and not radius_active and \
                    stationarity <= o.tol_stationarity:
                lam_g, lam_x = lam_qp, lam_x_qp
                stationarity = float(np.max(np.abs(grad + J.T @ lam_g + lam_x), initial=0.0)) / lam_scale
                status = "converged"
                break
            # l1 merit: its penalty above every multiplier, its slope along d at most grad'd - nu * violation
            nu = max(nu, float(np.max(np.abs(lam_qp), initial=0.0)) * (1.0 + o.merit_margin) + o.merit_margin)
            viol_sum = float(np.sum(bound_violation(g, lbg, ubg)))
            merit = f + nu * viol_sum
            slope = min(float(grad @ d) - nu * viol_sum, 0.0)
            # non-monotone: against the worst of the last few merits (a step along curved active rows
            # may raise the merit once before it falls: the Maratos effect)
            reference = max([merit] + merits[-o.merit_memory:])
            merits.append(merit)
            alpha, accepted = 1.0, False
            for attempt in range(o.max_line_search):
                z_try = np.clip(z + alpha * d, lbw, ubw)
                f_try, g_try = self._eval_rows(z_try, p)
                merit_try = f_try + nu * float(np.sum(bound_violation(g_try, lbg, ubg)))
                if math.isfinite(merit_try) and merit_try <= reference + o.armijo * alpha * slope:
                    accepted = True
                    break
                if attempt == 0 and o.second_order_correction and math.isfinite(merit_try):
                    # second-order correction: the rows' curvature along d, taken into the QP's rows
                    corrected = self._qp(B, grad, J, g_try - J @ d, lbg, ubg, lbx, ubx)
                    if corrected is not None and not corrected[3]:
                        z_soc = np.clip(z + corrected[0], lbw, ubw)
                        f_soc, g_soc = self._eval_rows(z_soc, p)
                        merit_soc = f_soc + nu * float(np.sum(bound_violation(g_soc, lbg, ubg)))
                        if math.isfinite(merit_soc) and merit_soc <= reference + o.armijo * slope:
                            z_try, f_try, g_try, accepted = z_soc, f_soc, g_soc, True
                            break
                alpha *= 0.5
            iterations = k + 1
            if not accepted:
                status = "line_search_failed"
                break
            lam_new = lam_g + alpha * (lam_qp - lam_g)
            lam_x = lam_x + alpha * (lam_x_qp - lam_x)
            grad_new, J_new = self._eval_derivatives(z_try, p)
            s = z_try - z
            y = (grad_new + J_new.T @ lam_new) - (grad + J.T @ lam_new)
            B = damped_bfgs(B, s, y, o.min_curvature)
            z, f, g, grad, J, lam_g = z_try, f_try, g_try, grad_new, J_new, lam_new
            # the trust region follows the line search: after a refused step the next QP may try twice
            # what was taken; after full steps it grows again
            taken = float(np.max(np.abs(s[finite]), initial=0.0))
            if o.adaptive_radius:
                radius = max(2.0 * taken, 1e-8) if alpha < 1.0 else max(radius, 4.0 * taken)
        if status == "budget" and best is not None:
            f, z, lam_x, lam_g = best
        violation = unscaled_violation(g, z) if status != "budget" else violation
        stats = {
            "iter_count": iterations, "return_status": status, "success": status == "converged",
            "n_call_nlp_g": self._n_rows, "t_wall_nlp_g": self._t_rows,
            "n_call_nlp_jac_g": self._n_jac, "t_wall_nlp_jac_g": self._t_jac,
            "n_call_qp": self._n_qp, "t_wall_qp": self._t_qp, "t_wall_total": time.perf_counter() - started,
        }
        return SqpResult(z / D, f, lam_x * D, lam_g * R, B * np.outer(D, D), status, iterations, stationarity,
                         violation, stats)
