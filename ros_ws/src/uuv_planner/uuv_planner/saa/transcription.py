"""The symbolic SAA problem: variables, parameters and constraint rows, each by name.

:class:`SaaTranscription` builds, once per structure, the step functions
(the nominal, one closed-loop sample), rolls them over the horizon, and names
every block of the NLP's variables, parameters and rows (:class:`Layout`).
The formulation and what makes it fast are in docs/planner.md.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from uuv_feedback.law import FeedbackLaw
from uuv_sim.kinds import PLANAR, ModelKind, kind_of
from uuv_sim.model import ModelParams, casadi_ops, param_view, smooth_ramp, wave_heave
from uuv_sim.model3d import ModelParams3d
from uuv_sim.uncertainty import measure

from .config import _RU_AUX_MM_PER_M, ROLLOUT_TOWER_BASE, SaaConfig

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


def knot_matrix(n_knots: int, steps_cap: int, steps: int, grid: tuple[int, int] | None = None) -> np.ndarray:
    """``(K, S_cap)`` 0/1 matrix: which knot holds each of the first ``steps`` steps.

    ``grid`` ``None``: the knots spread over those steps. ``(flown, horizon)``: the knots sit at fixed
    times of a horizon of ``horizon`` steps of which ``flown`` are past, so a replan keeps its
    predecessor's knots (the elapsed ones unused, the current one shortened)."""
    P = np.zeros((n_knots, steps_cap))
    if grid is None:
        k_eff = min(n_knots, steps)
        idx = (np.arange(steps) * k_eff) // steps
    else:
        flown, horizon = (int(v) for v in grid)
        if flown < 0 or flown + steps > horizon:
            raise ValueError(f"a knot grid of {horizon} steps holds no {steps} steps after {flown}")
        k_eff = min(n_knots, horizon)
        idx = ((flown + np.arange(steps)) * k_eff) // horizon
    P[idx, np.arange(steps)] = 1.0
    return P


def arrival_velocity(x: Sequence, ops, water: bool, frame: str = "vessel", kind: ModelKind = PLANAR) -> list:
    """The velocity the terminal speed bound reads, 3 components [m/s] of a state's components (the 3D
    kind's: its ``dy/dt``, 5; it flies still water only).

    Still water: ``dy/dt``, the UUV's and the vessel's (the paper's). In water the vessel's own
    velocity is left out: a wave of unknown phase surges it by +-0.3 m/s and heaves it by +-0.4 m/s
    at 0.2 m, more than the bound, and no plan can cancel it. ``frame`` (``TerminalConfig.water_speed``):
    ``vessel``, relative to its vessel, ``(dx/dt - X_dot, dd/dt, 0)``: arrival means the UUV holds
    still under its vessel; ``ground``, the UUV's ``(dx/dt, dd/dt, 0)`` without the heave: it holds
    still at its target.
    """
    v = kind.output_velocity(x, ops)
    if not water:
        return v
    return [v[0] - x[7] if frame == "vessel" else v[0], v[1], 0.0 * v[2]]


_NORM_SMOOTHING_M = 1e-3  # the authors' terminal norms are sqrt(|v|² + this²) [m, m/s]


class SaaTranscription:
    """The symbolic problem of :class:`SaaConfig` for horizons up to ``steps_cap`` steps.

    Builds the step functions (nominal, one closed-loop sample), rolls them
    over time, and names every block: the variables (:attr:`variables`), the
    parameters (:attr:`parameters`) and the constraint rows (:attr:`rows`).
    ``nlp(w, p) -> (f, g)`` is what the solver solves; ``terms`` and
    ``report`` evaluate a solution's sample rows and trajectories.
    """

    def __init__(self, config: SaaConfig, steps_cap: int, params: ModelParams | ModelParams3d = ModelParams()):
        import casadi as ca

        self.config = config
        self.params = params
        #: the model the problem is written on (:mod:`uuv_sim.kinds`; from the parameters' type)
        self.kind = kind = kind_of(params)
        if kind.three_d and config.water:
            raise ValueError("the 3D problem flies still water only (SaaConfig.water off)")
        if config.n_piles and not kind.three_d:
            raise ValueError("piles are obstacles of the 3D problem only")
        N_STATE, N_INPUT, n_joint = kind.n_state, kind.n_input, kind.n_joint
        self.steps_cap = S = int(steps_cap)
        self.law = FeedbackLaw(config.gains, params)
        N, K, Ko = config.n_samples, config.n_knots, config.n_obstacles
        n_obs = kind.obstacle_width(Ko, config.n_piles)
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
        x_next = ca.vertcat(*kind.step(ca.vertsplit(x), ca.vertsplit(u), nominal_p, dt, None, ops, params.min_radius_m))
        nominal_step = ca.Function("nominal_step", [x, u, dt] + ([current] if water else []), [x_next],
                                   {"is_diff_in": [True, True, False] + ([False] if water else [])})

        x_nom = ca.SX.sym("x_nom", N_STATE)
        xi = ca.SX.sym("xi", 3)
        dW = ca.SX.sym("dW", n_joint)
        nz = ca.SX.sym("nz", kind.n_sensed)
        obs = ca.SX.sym("obs", n_obs)
        # a sample's state: the plant's, and the feedback law's integral F_I [N] when it has one
        self.integral = integral = self.law.has_integral
        n_aug = N_STATE + (N_INPUT if integral else 0)
        xa = ca.SX.sym("x_sample", n_aug)
        xs = ca.vertsplit(xa)[:N_STATE]
        f_i = ca.vertsplit(xa)[N_STATE:] if integral else None
        seen = measure(xs, ca.vertsplit(nz), ca.vertsplit(x_nom) if config.sensing_relative else None)
        mu = self.law.components(ca.vertsplit(u), ca.vertsplit(x_nom), seen, ops, f_i)
        env = ca.SX.sym("env", 6)
        p_i = kind.view(params, m=xi[0], m_bar=xi[1], c=xi[2], environment=ca.vertsplit(env) if water else None)
        xs_next = kind.step(xs, mu, p_i, dt, ca.vertsplit(dW), ops, params.min_radius_m, t if water else 0.0)
        if integral:
            xs_next = list(xs_next) + self.law.integral_step(f_i, ca.vertsplit(x_nom), seen, dt, ops)
        y_next = kind.output(xs_next, ops, wave_heave(p_i, t + dt, ops)[0] if water else 0.0)
        energy = dt * sum(m * m for m in mu) / (params.m * params.m)
        collision = kind.collision(y_next, obs, Ko, config.n_piles, ops)
        collision = ca.SX(-1e3) if collision is None else collision
        sample_step = ca.Function(
            "sample_step",
            [xa, x_nom, u, xi, dW, nz, obs, dt] + ([env, t] if water else []),
            [ca.vertcat(*xs_next), energy, collision, y_next[kind.depth_index]],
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
        DW = ca.MX.sym("dW", n_joint, S)
        NZ = ca.MX.sym("nz", kind.n_sensed, S)
        OBS = ca.MX.sym("obs", n_obs)
        DT = ca.MX.sym("dt", 1, S)
        W = ca.MX.sym("active", 1, S)
        YD = ca.MX.sym("y_d", kind.n_output)
        ENV = ca.MX.sym("env", 6)
        T = ca.MX.sym("t", 1, S)
        water_in = [ENV, T] if water else []
        traj, energy_k, coll_k, depth_k = sample_roll(
            X0, Xnom_prev, Us, XI, DW, NZ, ca.repmat(OBS, 1, S), DT, *([ca.repmat(ENV, 1, S), T] if water else []))
        traj = traj[:N_STATE, :]  # the plant's states (F_I is the law's)

        exact_sup = config.time_sup == "exact"

        def smooth_sup(values):  # over the active steps (``W``)
            if exact_sup:
                return ca.mmax(values + (W - 1.0) * 1e6)
            top = ca.mmax(values)
            return top + ca.log(ca.sum2(W * ca.exp(beta * (values - top)))) / beta

        # arrival is judged on the wave-free position, relative to the pivot's mean height: no plan can
        # cancel the heave of a wave whose phase it does not know (0.2 m at 0.4 m/s; docs/environment.md, "The
        # planner samples the water"); collisions above are judged on the true position, heave included
        x_f = ca.vertsplit(traj[:, S - 1])
        y_f = ca.vertcat(*kind.output(x_f, ops))
        sq_err = ca.sumsqr(y_f - YD)
        # the authors' norms, smoothed from above: sqrt(|v|² + eps²) >= |v|, by at most eps
        distance = ca.sqrt(sq_err + _NORM_SMOOTHING_M ** 2)
        speed = ca.sqrt(ca.sumsqr(ca.vertcat(*arrival_velocity(x_f, ops, water, terminal.water_speed, kind)))
                        + _NORM_SMOOTHING_M ** 2)
        outs = [ca.sum2(energy_k), smooth_sup(coll_k), sq_err, ca.mmax(coll_k + (W - 1.0) * 1e6),
                smooth_sup(depth_k - seabed), distance, speed, y_f[kind.depth_index]]
        sample_terms = ca.Function(  # every sample starts at the parameter x0: only the nominal and U_steps vary
            "sample_terms", [X0, Xnom_prev, Us, XI, DW, NZ, OBS, DT] + water_in + [W, YD], outs,
            {"is_diff_in": [False, True, True] + [False] * (5 + len(water_in) + 2)})
        self.sample_terms = sample_terms  # one sample's rows, for measurements (tools/thread_map.py)
        sample_trajectory = ca.Function("sample_trajectory", [X0, Xnom_prev, Us, XI, DW, NZ, OBS, DT] + water_in,
                                        [traj])
        self.sample_trajectory = sample_trajectory  # one sample's closed-loop states (12, S)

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
            ("x0", (N_STATE, 1)), ("y_d", (kind.n_output, 1)), ("knots", (K, S)), ("dt", (1, S)),
            ("active", (1, S)), ("xi", (3, N)), ("dW", (n_joint, S * N)), ("nz", (kind.n_sensed, S * N)),
            ("obs", (n_obs, N)),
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
        d_final = kind.output(ca.vertsplit(x_nom_traj[:, S - 1]), ops)[kind.depth_index]
        risks = [sups, sups_b]
        self.rows = Layout()
        g = []

        def row(name, expr):
            self.rows.add(name, expr.shape[0])
            g.append(expr)

        row("objective_excess", objective - objective_bound)
        eager = "final_depth_m" not in config.lazy_rows  # else checked on the solution (SaaProblem)
        if terminal.form == "authors":
            row("terminal_mean_distance_m", ca.sum1(distances) / N)
            row("terminal_mean_speed_m_s", ca.sum1(speeds) / N)
            if eager:
                row("final_depth_m", terminal.min_final_depth_m - depths)  # every sample below the surface limit
        else:  # paper-squared
            row("terminal_mean_sq_error_m2", sum(sq_errs) / N)
            if eager:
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
            joint = top if exact_sup else top + ca.log(ca.exp(beta * (risks[0] - top))
                                                   + ca.exp(beta * (risks[1] - top))) / beta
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

