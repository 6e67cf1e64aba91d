"""A*+PID+CBF: a geometric path, a PID to follow it, and a high-order CBF safety filter.

* **A\\*** on an 8-connected (x, d) grid around start, target and obstacle;
  the surface (d <= 0.1 m) and the seabed are walls, the expected obstacle is
  inflated by its expected radius plus ``clearance_m``. The path is pruned by
  line of sight and timed to ``t_f``. Two variants
  (:meth:`AStarCbfConfig.authors`, the default, and :meth:`AStarCbfConfig.tuned`):
  the authors' (``stepsFBwithCBF.m``) spreads the path uniformly in time,
  smooths the sampled reference with a Savitzky–Golay filter (window 19),
  gives zero velocity references, inflates by the radius only, and skips the
  CBF (applies the PID input) when its QP is infeasible; the tuned one times
  the path with a minimum-jerk profile with its velocities, inflates by
  0.2 m more, and keeps the CBF feasible with a slack. The vessel moves
  X0 -> Xd on the same timing. The (x, d, X) reference is turned into joint
  references (theta, r, l = r, X).
* **PID** in joint space (the authors' gains kp 800, kd 80, ki 100) plus
  gravity compensation ``(m_bar g sin theta, 0, -m_bar g cos theta, 0)``.
* **CBF** (docs/design.md §3): ``h = |e|² + 2(1/g0 + 1/g1) e·ė + 2/(g0 g1)(e·ë + |ė|²) - a²``
  with e the UUV's offset from the obstacle centre (relative degree 3 through
  the actuator lag), filtered by the QP
  ``min |W (u - u_pid)|² + rho s²  s.t.  L_f h + L_g h u + g2 h + s >= 0, bounds``.
  ``L_f h`` and ``L_g h`` are derived symbolically (CasADi) from the same
  expected model; the QP is solved by OSQP, set up once and updated per call.
"""
from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from uuv_sim.kinds import kind_of
from uuv_sim.model import NUMPY_OPS, ModelParams, casadi_ops, penetration
from uuv_sim.model3d import ModelParams3d, joints_at_3d
from uuv_sim.scenario import Scenario
from uuv_sim.scene3d import Scene3d, penetration_3d


@dataclass(frozen=True)
class AStarCbfConfig:
    """Settings (the authors' values where they exist; :meth:`tuned` for this project's variant).

    Attributes:
        grid_m: A* cell size [m].
        clearance_m: extra inflation of the obstacle beyond its radius [m].
        seabed_depth_m: the grid's bottom wall [m].
        kp, kd, ki: PID gains per joint [N/m or N/rad, N s/m, N/(m s)].
        gammas: CBF gains (g0, g1, g2) [1/s].
        slack_weight: penalty on the CBF slack (with ``cbf_slack``).
        dt_s: control step (for the integral term and the reference's samples) [s].
        timing: ``uniform`` (the authors': constant speed along the path, then a Savitzky–Golay
            filter of ``smoothing_window`` samples, zero velocity references) or ``min-jerk``.
        smoothing_window: the Savitzky–Golay window over the reference's samples (odd) [-].
        grid_3d_m: the cell of the 3D grid (:class:`AStarPidCbf3d`; 26-connected) [m].
        cbf_slack: keep the CBF QP feasible with a slack; else an infeasible QP is skipped
            (the PID input is applied), as the authors do.
    """

    grid_m: float = 0.1
    clearance_m: float = 0.0
    seabed_depth_m: float = 20.0
    kp: float = 800.0
    kd: float = 80.0
    ki: float = 100.0
    gammas: tuple = (10.0, 10.0, 1.0)
    slack_weight: float = 1e6
    dt_s: float = 0.05
    timing: str = "uniform"
    smoothing_window: int = 19
    cbf_slack: bool = False
    grid_3d_m: float = 0.2

    @staticmethod
    def authors() -> "AStarCbfConfig":
        return AStarCbfConfig()

    @staticmethod
    def tuned() -> "AStarCbfConfig":
        """The tuned variant: minimum-jerk timing, 0.2 m more inflation, a slack on the CBF row."""
        return AStarCbfConfig(clearance_m=0.2, timing="min-jerk", cbf_slack=True)

    def __post_init__(self) -> None:
        for name in ("grid_m", "grid_3d_m", "seabed_depth_m", "slack_weight", "dt_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"AStarCbfConfig.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("clearance_m", "kp", "kd", "ki"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"AStarCbfConfig.{name} must be finite and >= 0, got {getattr(self, name)!r}")
        if len(self.gammas) != 3 or not all(math.isfinite(g) and g > 0.0 for g in self.gammas):
            raise ValueError(f"AStarCbfConfig.gammas needs 3 positive gains (g0, g1, g2) [1/s], got {self.gammas!r}")
        if self.timing not in ("uniform", "min-jerk"):
            raise ValueError(f"AStarCbfConfig.timing is 'uniform' or 'min-jerk', got {self.timing!r}")
        if self.smoothing_window < 3 or self.smoothing_window % 2 == 0:
            raise ValueError(f"AStarCbfConfig.smoothing_window must be odd and >= 3, got {self.smoothing_window}")


def astar(start, goal, blocked: np.ndarray, origin, cell: float) -> list[tuple[float, ...]]:
    """A* on the boolean grid ``blocked`` to every neighbour (8 in 2D: ``blocked[i, j]``, i along x, j
    along d; 26 in 3D, ``(x, y, d)``), ``origin`` the position of cell 0."""
    dims = blocked.ndim

    def to_ij(p):
        return tuple(int(round((p[a] - origin[a]) / cell)) for a in range(dims))

    s, g = to_ij(start), to_ij(goal)
    shape = blocked.shape
    inside = lambda *c: all(0 <= c[a] < shape[a] for a in range(dims)) and not blocked[c]  # noqa: E731
    if not inside(*s) or not inside(*g):
        raise ValueError("start or goal is blocked or off the grid")
    moves = [(*d, math.hypot(*d)) for d in itertools.product((-1, 0, 1), repeat=dims) if any(d)]
    h = lambda c: math.hypot(*(c[a] - g[a] for a in range(dims)))  # noqa: E731
    best = {s: 0.0}
    parent = {s: None}
    frontier = [(h(s), 0.0, s)]
    while frontier:
        _f, cost, c = heapq.heappop(frontier)
        if c == g:
            break
        if cost > best[c]:
            continue
        for *d, step in moves:
            n = tuple(c[a] + d[a] for a in range(dims))
            if inside(*n) and cost + step < best.get(n, math.inf):
                best[n] = cost + step
                parent[n] = c
                heapq.heappush(frontier, (cost + step + h(n), cost + step, n))
    if g not in parent:
        raise ValueError("no path")
    path, c = [], g
    while c is not None:
        path.append(tuple(origin[a] + c[a] * cell for a in range(dims)))
        c = parent[c]
    path = path[::-1]
    path[0], path[-1] = tuple(start), tuple(goal)
    return path


def prune(path, free) -> np.ndarray:
    """Keep only the vertices needed for line of sight (``free(p, q)`` checks a segment)."""
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not free(path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return np.asarray(out)


def min_jerk(tau: np.ndarray):
    tau = np.clip(tau, 0.0, 1.0)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    ds = 30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4
    return s, ds


class CbfModel:
    """``h(x)``, ``L_f h(x)``, ``L_g h(x)`` of the expected taut model, for each obstacle: a circle
    ``(x, d, radius)`` of the planar model, a sphere ``(x, y, d, radius)`` of the 3D model."""

    def __init__(self, params: ModelParams | ModelParams3d, gammas):
        import casadi as ca

        ops = casadi_ops()
        kind = kind_of(params)
        self.n_input, k = kind.n_input, kind.n_position
        self.width = k + 1
        x = ca.SX.sym("x", kind.n_state)
        u = ca.SX.sym("u", kind.n_input)
        ob = ca.SX.sym("ob", k + 1)
        xdot = ca.vertcat(*kind.taut_rhs(ca.vertsplit(x), ca.vertsplit(u), params.view(), ops))
        y = ca.vertcat(*kind.output(ca.vertsplit(x), ops))
        p = y[0:k]
        v = ca.jtimes(p, x, xdot)  # velocity: independent of u
        a = ca.jtimes(v, x, xdot)  # acceleration: depends on the force states, not on u
        e = p - ob[0:k]
        g0, g1, _ = gammas
        h = (ca.dot(e, e) + 2 * (1 / g0 + 1 / g1) * ca.dot(e, v)
             + 2 / (g0 * g1) * (ca.dot(e, a) + ca.dot(v, v)) - ob[k] ** 2)
        hdot = ca.jtimes(h, x, xdot)  # affine in u through the actuator lag
        lgh = ca.jacobian(hdot, u)
        lfh = ca.substitute(hdot, u, ca.DM.zeros(kind.n_input))
        self.fn = ca.Function("cbf", [x, ob], [h, lfh, lgh])
        self._mapped: dict[int, object] = {}  # batch size -> fn mapped over it, built once

    def __call__(self, x: np.ndarray, ob: np.ndarray):
        """For states ``x (n, 12)`` (3D: ``(n, 18)``) and one obstacle ``ob``, ``(3,)`` (3D: ``(4,)``) for
        all or ``(n, 3)`` per plant."""
        n, w = x.shape[0], self.width
        if n not in self._mapped:
            self._mapped[n] = self.fn.map(n)
        h, lfh, lgh = self._mapped[n](x.T, np.broadcast_to(np.asarray(ob, float).reshape(-1, w).T, (w, n)))
        # map concatenates horizontally: L_g h of plant i is columns 4i .. 4i + 3
        return np.asarray(h).ravel(), np.asarray(lfh).ravel(), np.asarray(lgh).reshape(n, self.n_input)


class CbfQp:
    """The CBF filters of ``n`` plants as one OSQP problem, solved in one call per control step.

    Plant i: ``min |W(u_i - u_ref,i)|² + rho |s_i|²`` s.t. one CBF row per
    obstacle ``lgh_ij u_i + s_ij >= bound_ij`` and the input bounds, ``W`` the
    inputs' ranges. The plants' problems are independent, so the stacked
    problem is block diagonal and its solution is theirs. Its tolerance is
    absolute (``eps_rel`` 0, polished): a relative one would be relative to
    the largest plant's residual, and one plant's large slack then left the
    others 100s of N from their optimum. One call instead of ``n`` took the
    campaign's A*+PID+CBF cell (20 plants, location 50, eps 0.2) from 2.8 s
    to 0.6 s: OSQP's per-call overhead was the cost.

    Without slack (``slack=False``, the authors' rule) a plant's QP may be
    infeasible; that plant gets its clipped PID input, and it is counted
    (:attr:`infeasible`). A row no input in the box can meet is found before
    the solve (``max_u lgh_ij u < bound_ij``) and switched off, so one plant
    does not make the whole stack infeasible; with several obstacles their
    rows can still conflict, and then each plant is solved alone.
    """

    def __init__(self, params: ModelParams, n_obstacles: int, slack_weight: float, slack: bool = True,
                 n_plants: int = 1):
        import osqp

        self.slack = slack  # without it the slack is fixed at 0: the QP may be infeasible
        self.params, self.slack_weight = params, slack_weight
        self.lo, self.hi = params.u_min, params.u_max
        self.n_input = m = len(self.lo)  # 4 planar, 6 in 3D
        self.scale = np.maximum(np.abs(self.lo), np.abs(self.hi))
        self.k, self.n = k, n = n_obstacles, n_plants
        nv = m + k
        # solved in v = u / range and sigma = sqrt(rho) s, whose weights are all 1: in newtons the winch's and
        # the vessel's weights (1 / 6000²) sat 4 orders below the thrusters' and 8 below the slack's, and OSQP
        # stopped 100s of N short of the optimum
        block_p = sp.diags(np.full(nv, 2.0))
        block_a = sp.vstack([sp.hstack([sp.csr_matrix(np.ones((k, m))), sp.identity(k) / math.sqrt(slack_weight)]),
                             sp.identity(nv)])
        self.P = sp.block_diag([block_p] * n, format="csc")
        self.A = sp.block_diag([block_a] * n, format="csc")
        self._cbf_entries = self._locate(k, n)
        self.infeasible = 0  # plants' QPs skipped (infeasible or failed): their PID input was applied
        self._alone: CbfQp | None = None  # one plant's problem, for stacks whose rows conflict
        self.solver = osqp.OSQP()
        rows = n * (k + nv)
        self.solver.setup(self.P, np.zeros(n * nv), self.A, np.full(rows, -np.inf), np.full(rows, np.inf),
                          verbose=False, warm_starting=True, polishing=True, eps_abs=1e-6, eps_rel=0.0,
                          max_iter=20000)

    def _locate(self, k, n):
        """Indices into A's CSC data of each plant's k x 4 block of L_g h, ``(n, k, 4)`` (3D: 6)."""
        inputs = self.n_input
        nv, m = inputs + k, 2 * k + inputs
        idx = np.zeros((n, k, inputs), dtype=int)
        A = self.A
        for i in range(n):
            for j in range(inputs):
                col = i * nv + j
                for pos in range(A.indptr[col], A.indptr[col + 1]):
                    row = A.indices[pos] - i * m
                    if row < k:
                        idx[i, row, j] = pos
        return idx

    def solve(self, u_ref: np.ndarray, lgh: np.ndarray, bound: np.ndarray) -> np.ndarray:
        """``u_ref (n, 4)``, ``lgh (n, k, 4)``, ``bound (n, k)``: rows ``lgh u + s >= bound``; returns ``(n, 4)``."""
        n, k = self.n, self.k
        u_ref = np.asarray(u_ref, float).reshape(n, self.n_input)
        lgh = np.asarray(lgh, float).reshape(n, k, self.n_input)
        bound = np.asarray(bound, float).reshape(n, k)
        fallback = np.clip(u_ref, self.lo, self.hi)
        skip = np.zeros(n, bool)
        if not self.slack:  # a row no input in the box can meet: that plant's QP is infeasible
            reach = np.maximum(lgh * self.lo, lgh * self.hi).sum(axis=2)
            skip = ~np.all(np.isfinite(lgh), axis=(1, 2)) | np.any(~(reach >= bound), axis=1)
        ax = self.A.data.copy()
        ax[self._cbf_entries] = np.nan_to_num(lgh * self.scale)
        q = np.concatenate([-2.0 * u_ref / self.scale, np.zeros((n, k))], axis=1)
        lower = np.where(skip[:, None], -np.inf, np.nan_to_num(bound, nan=-np.inf))
        l = np.concatenate([lower, np.tile(self.lo / self.scale, (n, 1)), np.zeros((n, k))], axis=1)
        u = np.concatenate([np.full((n, k), np.inf), np.tile(self.hi / self.scale, (n, 1)),
                            np.full((n, k), np.inf) if self.slack else np.zeros((n, k))], axis=1)
        self.solver.update(q=q.ravel(), Ax=ax, l=l.ravel(), u=u.ravel())
        res = self.solver.solve(raise_error=False)  # a failed QP falls back to the clipped PID input
        x = None if res.x is None else np.asarray(res.x).reshape(n, self.n_input + k)[:, :self.n_input] * self.scale
        if res.info.status_val not in (1, 2) or x is None or not np.all(np.isfinite(x)):  # solved (inaccurately)
            if n == 1:
                self.infeasible += 1
                return fallback
            return self._each_alone(u_ref, lgh, bound)
        self.infeasible += int(skip.sum())
        return np.where(skip[:, None], fallback, np.clip(x, self.lo, self.hi))

    def _each_alone(self, u_ref, lgh, bound) -> np.ndarray:
        if self._alone is None:
            self._alone = CbfQp(self.params, self.k, self.slack_weight, self.slack, n_plants=1)
        before = self._alone.infeasible
        out = np.vstack([self._alone.solve(u_ref[i:i + 1], lgh[i:i + 1], bound[i:i + 1]) for i in range(self.n)])
        self.infeasible += self._alone.infeasible - before
        return out


class AStarPidCbf:
    name = "astar-pid-cbf"

    def __init__(self, config: AStarCbfConfig = AStarCbfConfig(), params: ModelParams = ModelParams()):
        self.config = config
        self.params = params
        self.cbf = CbfModel(params, config.gammas)
        self.offline_time_s = 0.0
        self.online_time_s = 0.0
        self.path = None

    def reset(self, scenario: Scenario, n: int, rng: np.random.Generator) -> None:
        t0 = time.perf_counter()
        cfg = self.config
        self.scenario = scenario
        self.n = n
        self.obstacles = scenario.obstacle_array
        (x0, d0, X0), (xd, dd, Xd) = scenario.start_y, scenario.target_y
        xs = [x0, xd] + [o[0] + s * (o[2] + 1.0) for o in self.obstacles for s in (-1, 1)]
        ds = [d0, dd] + [o[1] + s * (o[2] + 1.0) for o in self.obstacles for s in (-1, 1)]
        origin = (min(xs) - 1.5, 0.0)
        size = (max(xs) + 1.5 - origin[0], min(max(ds) + 1.5, cfg.seabed_depth_m))
        nx, nd = int(size[0] / cfg.grid_m) + 1, int(size[1] / cfg.grid_m) + 1
        gx = origin[0] + cfg.grid_m * np.arange(nx)[:, None]
        gd = origin[1] + cfg.grid_m * np.arange(nd)[None, :]
        inflated = [(x_o, d_o, a_o + cfg.clearance_m) for x_o, d_o, a_o in self.obstacles]
        blocked = np.zeros((nx, nd), bool) | (gd <= 0.1) | (gd >= cfg.seabed_depth_m)
        blocked |= penetration(gx, gd, inflated, NUMPY_OPS) > 0.0

        def free(p, q):
            pts = np.linspace(p, q, max(2, int(math.hypot(q[0] - p[0], q[1] - p[1]) / (cfg.grid_m / 2))))
            return bool(np.all(penetration(pts[:, 0], pts[:, 1], inflated, NUMPY_OPS) <= 0.0)
                        and np.all(pts[:, 1] > 0.1))

        raw = astar((x0, d0), (xd, dd), blocked, origin, cfg.grid_m)
        self.path = prune(raw, free)
        seg = np.hypot(*np.diff(self.path, axis=0).T)
        self.arc = np.concatenate([[0.0], np.cumsum(seg)])
        self.X0, self.Xd = X0, Xd
        self.integral = np.zeros((n, 4))
        self.qp = CbfQp(self.params, len(self.obstacles), cfg.slack_weight, cfg.cbf_slack, n_plants=n) if len(
            self.obstacles) else None
        self._timed = self._uniform_reference(scenario) if cfg.timing == "uniform" else None
        self.seen = np.broadcast_to(self.obstacles, (n, *self.obstacles.shape))  # the CBF's: the prior, until observed
        self.offline_time_s = time.perf_counter() - t0
        self.online_time_s = 0.0

    def observe_obstacles(self, estimate: np.ndarray, fraction: np.ndarray | None = None) -> None:
        """Each plant's obstacle estimate ``(n, K, 3)``: its CBF keeps it out of that one (the path stays)."""
        self.seen = np.asarray(estimate, float).reshape(self.n, -1, 3)

    def _uniform_reference(self, scenario: Scenario) -> np.ndarray:
        """The authors' timing: ``(x, d, X)`` at every control step, at constant speed along the
        path and the vessel's line, smoothed by a Savitzky–Golay filter; ``(steps + 1, 3)``."""
        from scipy.signal import savgol_filter

        steps = scenario.steps(self.config.dt_s)
        tau = np.linspace(0.0, 1.0, steps + 1)
        dist = tau * self.arc[-1]
        i = np.clip(np.searchsorted(self.arc, dist, side="right") - 1, 0, len(self.path) - 2)
        span = np.maximum(self.arc[i + 1] - self.arc[i], 1e-12)
        p = self.path[i] + ((dist - self.arc[i]) / span)[:, None] * (self.path[i + 1] - self.path[i])
        ref = np.column_stack([p, self.X0 + tau * (self.Xd - self.X0)])
        window = min(self.config.smoothing_window, len(ref) - (1 - len(ref) % 2))
        if window >= 5:
            ref = savgol_filter(ref, window, 2, axis=0, mode="interp")
        return ref

    def reference(self, t_s: float):
        """Joint reference ``(q_ref (4,), q_dot_ref (4,))`` at time ``t_s``."""
        if self._timed is not None:  # the authors': sampled positions, zero velocity references
            k = min(max(int(round(t_s / self.config.dt_s)), 0), len(self._timed) - 1)
            x_p, d, X = self._timed[k]
            dx = X - x_p
            r = math.hypot(dx, d)
            return np.array([math.atan2(dx, d), r, r, X]), np.zeros(4)
        t_f = self.scenario.t_f_s
        s, ds = min_jerk(np.array(t_s / t_f))
        L = self.arc[-1]
        dist = float(s) * L
        i = min(int(np.searchsorted(self.arc, dist, side="right")) - 1, len(self.path) - 2)
        frac = 0.0 if self.arc[i + 1] == self.arc[i] else (dist - self.arc[i]) / (self.arc[i + 1] - self.arc[i])
        p = self.path[i] + frac * (self.path[i + 1] - self.path[i])
        direction = (self.path[i + 1] - self.path[i]) / max(self.arc[i + 1] - self.arc[i], 1e-9)
        v = direction * float(ds) * L / t_f
        X = self.X0 + float(s) * (self.Xd - self.X0)
        Xv = float(ds) * (self.Xd - self.X0) / t_f
        dx, d = X - p[0], p[1]
        r = math.hypot(dx, d)
        theta = math.atan2(dx, d)
        ddx, dd = Xv - v[0], v[1]
        r_dot = (dx * ddx + d * dd) / r
        theta_dot = (d * ddx - dx * dd) / (r * r)
        return np.array([theta, r, r, X]), np.array([theta_dot, r_dot, r_dot, Xv])

    def tracked_positions(self, t_s: float) -> np.ndarray:
        """The joint positions its PID tracks at ``t_s`` (relative sensing noise scales the error to them)."""
        return self.reference(t_s)[0]

    def gravity(self, x: np.ndarray) -> np.ndarray:
        """The PID's gravity compensation at the measured states ``x (n, 12)``: ``(n, 4)`` [N]."""
        th = x[:, 0]
        return np.stack([self.params.m_bar * self.params.g * np.sin(th), np.zeros_like(th),
                         -self.params.m_bar * self.params.g * np.cos(th), np.zeros_like(th)], axis=1)

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        cfg = self.config
        n = self.cbf.n_input  # joints: 4, or 6 in 3D
        x = np.asarray(x, dtype=float).reshape(-1, 3 * n)
        q_ref, qd_ref = self.reference(t_s)
        err = q_ref - x[:, 0:n]
        self.integral += err * cfg.dt_s
        u_pid = self.gravity(x) + cfg.kp * err + cfg.kd * (qd_ref - x[:, n:2 * n]) + cfg.ki * self.integral
        u = np.clip(u_pid, self.params.u_min, self.params.u_max)
        if self.qp is not None:
            g2 = cfg.gammas[2]
            rows = [self.cbf(x, self.seen[:, j]) for j in range(self.seen.shape[1])]  # (h, L_f h, L_g h) per obstacle
            lgh = np.stack([r[2] for r in rows], axis=1)  # (n, K, 4)
            bound = np.stack([-(r[1] + g2 * r[0]) for r in rows], axis=1)  # (n, K)
            u = self.qp.solve(u_pid, lgh, bound)
        self.online_time_s += time.perf_counter() - t0
        return u


class AStarPidCbf3d(AStarPidCbf):
    """A*+PID+CBF on the 3D model (docs/model3d.md, "The baselines in 3D"), in a
    :class:`~uuv_sim.scene3d.Scene3d`, with the authors' timing.

    * **A\\*** on a 26-connected ``(x, y, d)`` grid of ``grid_3d_m`` cells around start, target and
      obstacles: the surface (``d <= 0.1`` m), the seabed plane, the spheres and the piles (each
      inflated by ``clearance_m``) are walls; the path is pruned by line of sight, spread uniformly
      over ``t_f`` and smoothed, as in the plane. The vessel moves ``(X0, Y0) -> (Xd, Yd)`` on the
      same timing; the reference is turned into the six joints (:func:`~uuv_sim.model3d.joints_at_3d`).
    * **PID** on the six joints with the authors' gains, plus the rest trim at the measured swing
      angles (:meth:`~uuv_sim.model3d.ModelParams3d.rest_trim`).
    * **CBF**: the planar construction on the UUV's 3D offset from each sphere's centre
      (:class:`CbfModel` of the 3D model), one row per sphere; piles and the seabed are walls of the
      grid only.
    """

    name = "astar-pid-cbf"

    def __init__(self, config: AStarCbfConfig = AStarCbfConfig(), params: ModelParams3d = ModelParams3d()):
        if config.timing != "uniform":
            raise ValueError("the 3D A*+PID+CBF times its path as the authors do (timing 'uniform')")
        super().__init__(config, params)

    def reset(self, scene: Scene3d, n: int, rng: np.random.Generator) -> None:
        t0 = time.perf_counter()
        cfg, cell = self.config, self.config.grid_3d_m
        self.scenario, self.n = scene, n
        spheres = [(x, y, d, a + cfg.clearance_m) for x, y, d, a in scene.spheres]
        piles = [(x, y, a + cfg.clearance_m) for x, y, a in scene.piles]
        start, goal = np.asarray(scene.start_y[:3]), np.asarray(scene.target_y[:3])
        corners = [start, goal] + [np.asarray(o[:3]) + s * (o[3] + 1.0) for o in scene.spheres for s in (-1, 1)]
        lo = np.min(corners, axis=0) - 1.5
        hi = np.max(corners, axis=0) + 1.5
        lo[2] = 0.0
        shape = tuple(int((hi[a] - lo[a]) / cell) + 1 for a in range(3))
        gx, gy, gd = (lo[a] + cell * np.arange(shape[a]).reshape([-1 if b == a else 1 for b in range(3)])
                      for a in range(3))

        def hit(x, y, d):
            return penetration_3d(x, y, d, spheres, piles, scene.seabed, NUMPY_OPS) > 0.0 if (
                spheres or piles or scene.seabed is not None) else np.zeros(np.broadcast(x, y, d).shape, bool)

        blocked = (gd <= 0.1) | hit(gx, gy, gd)

        def free(p, q):
            pts = np.linspace(p, q, max(2, int(np.linalg.norm(np.subtract(q, p)) / (cell / 2))))
            return bool(not np.any(hit(pts[:, 0], pts[:, 1], pts[:, 2])) and np.all(pts[:, 2] > 0.1))

        self.path = prune(astar(start, goal, blocked, lo, cell), free)
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.path, axis=0), axis=1))])
        self.vessel = (np.asarray(scene.start_y[3:]), np.asarray(scene.target_y[3:]))
        self.integral = np.zeros((n, 6))
        self.seen = np.broadcast_to(scene.sphere_array, (n, *scene.sphere_array.shape))
        self.qp = CbfQp(self.params, len(scene.spheres), cfg.slack_weight, cfg.cbf_slack, n_plants=n) if len(
            scene.spheres) else None
        self._timed = self._uniform_reference_3d(int(round(scene.t_f_s / cfg.dt_s)))
        self.offline_time_s = time.perf_counter() - t0
        self.online_time_s = 0.0

    def _uniform_reference_3d(self, steps: int) -> np.ndarray:
        """``(x, y, d, X, Y)`` at every control step: constant speed along the path and the vessel's line,
        Savitzky–Golay smoothed; ``(steps + 1, 5)``."""
        from scipy.signal import savgol_filter

        tau = np.linspace(0.0, 1.0, steps + 1)
        dist = tau * self.arc[-1]
        i = np.clip(np.searchsorted(self.arc, dist, side="right") - 1, 0, len(self.path) - 2)
        span = np.maximum(self.arc[i + 1] - self.arc[i], 1e-12)
        p = self.path[i] + ((dist - self.arc[i]) / span)[:, None] * (self.path[i + 1] - self.path[i])
        v0, v1 = self.vessel
        ref = np.column_stack([p, v0 + tau[:, None] * (v1 - v0)])
        window = min(self.config.smoothing_window, len(ref) - (1 - len(ref) % 2))
        if window >= 5:
            ref = savgol_filter(ref, window, 2, axis=0, mode="interp")
        return ref

    def reference(self, t_s: float):
        """Joint reference ``(q_ref (6,), q_dot_ref (6,))`` at ``t_s`` (zero velocity references)."""
        k = min(max(int(round(t_s / self.config.dt_s)), 0), len(self._timed) - 1)
        return np.array(joints_at_3d(self._timed[k])), np.zeros(6)

    def gravity(self, x: np.ndarray) -> np.ndarray:
        """The rest trim at the measured swing angles, ``(n, 6)`` [N]."""
        return self.params.rest_trim(x[:, 0], x[:, 4])
