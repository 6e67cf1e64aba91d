"""The simulator's plant: the hybrid tether model, substepped, with process noise.

* :func:`hybrid_substep` — one physics substep, backend-generic: the tether
  goes slack when the taut-model tension is <= 0 and catches the UUV again
  with momentum conserved (:func:`catch_tether`); RK4; noise; the hull stop.
* :class:`HybridPlant` — a batch of sampled plants on numpy rows, or one plant
  traced once into a compiled CasADi function (:func:`compiled_substeps`).
* :func:`run_plant` — the one plant loop (campaign, scripts): a policy of the
  rollouts' shape, ``(k, x (12, n)) -> u (4, n)``, held over each control step.

The batched taut-model rollouts of the planner and MPPI are
:mod:`uuv_sim.integrate`'s; the plant shares its RK4 and noise with them.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .integrate import Policy, add_process_noise, open_loop, rk4_step
from .model import (N_BODY_PARAMS, N_INPUT, N_STATE, NUMPY_OPS, PLANAR_TETHER, TETHER_3D, Ops, TetherIndex,
                    check_state, hull_stop, hybrid_rhs)
from .model3d import N_INPUT_3D, N_STATE_3D, hybrid_rhs_3d, param_view_3d
from .uncertainty import ModelBatch, NoiseConfig, process_std_3d


def catch_tether(s: list, slack, p, ops: Ops, at: TetherIndex = PLANAR_TETHER):
    """Re-tension a slack tether that the UUV has run out to.

    When ``r >= l`` and ``r_dot > l_dot`` the tether catches the UUV: a
    perfectly inelastic impact, so ``m r_dot + M_l l_dot`` is conserved and
    both move on at the common speed; ``r`` is put back on the tether length.
    Returns ``(state, caught)``. ``at``: where the state holds the tether.
    """
    r, l, r_d, l_d = at.r, at.l, at.r_dot, at.l_dot
    caught = ops.where(slack, ops.logical_and(s[r] >= s[l], s[r_d] > s[l_d]), False)
    v_common = (p.m * s[r_d] + p.M_l * s[l_d]) / (p.m + p.M_l)
    s = list(s)
    s[r] = ops.where(caught, s[l], s[r])
    s[r_d] = ops.where(caught, v_common, s[r_d])
    s[l_d] = ops.where(caught, v_common, s[l_d])
    return s, caught


@dataclass(frozen=True)
class PlantEvents:
    """Hybrid events during one :meth:`HybridPlant.advance` (substep counts per model).

    Attributes:
        slack_onsets: the tether went slack (tension <= 0).
        retensions: the tether caught the UUV again.
        end_stops: substeps the UUV spent held at the vessel (``r`` at ``min_radius_m``).
    """

    slack_onsets: np.ndarray
    retensions: np.ndarray
    end_stops: np.ndarray


def hybrid_substep(s: list, u: Sequence, p, slack, dW: Sequence | None, h: float, min_radius_m: float, ops: Ops,
                   t=0.0, three_d: bool = False):
    """One physics substep of the hybrid plant, backend-generic.

    The tether goes slack when the taut-model tension is <= 0; RK4 of the
    hybrid dynamics over ``h`` [s]; process noise ``dW`` (4 components:
    theta_dot, r_dot, l_dot, X_dot increments, or ``None``); re-tension by
    :func:`catch_tether`; the hull stop; ``t``: the substep's start in
    mission time [s] (a wave's clock). Returns ``(state, slack, (went_slack,
    caught, stopped))``. ``three_d``: a state and inputs of :mod:`uuv_sim.model3d` (still water, no
    wave), with six noise components.
    """
    rhs = (lambda z, slack_, _t: hybrid_rhs_3d(z, u, p, slack_, ops)) if three_d else \
        (lambda z, slack_, tz: hybrid_rhs(z, u, p, slack_, ops, tz))
    at = TETHER_3D if three_d else PLANAR_TETHER
    _, tension = rhs(s, slack, t)
    went_slack = ops.where(slack, False, tension <= 0.0)
    slack = ops.where(went_slack, True, slack)
    s = rk4_step(lambda z, tz: rhs(z, slack, tz)[0], s, h, t)
    if dW is not None:
        s = add_process_noise(s, dW, slack, ops, at)
    s, caught = catch_tether(s, slack, p, ops, at)
    slack = ops.where(caught, False, slack)
    s, stopped = hull_stop(s, min_radius_m, ops, at)
    s[at.l] = ops.where(slack, s[at.l], s[at.r])  # taut: the winch moves with the UUV
    s[at.l_dot] = ops.where(slack, s[at.l_dot], s[at.r_dot])
    return s, slack, (went_slack, caught, stopped)


def compiled_substeps(h: float, substeps: int, min_radius_m: float, water: bool = False):
    """:func:`hybrid_substep` for one model as a CasADi function of ``substeps`` substeps.

    ``(x[12], slack, p[13], u[4], dW[4, substeps]) -> (x[12, substeps],
    slack[1, substeps], p, u, events[3, substeps])``: the state and flag after
    each substep, and its slack onset, catch and hull stop (0/1);
    ``p`` holds the :class:`~uuv_sim.model.ParamView` fields in order, so one
    function serves every sampled plant. The equations are the same code as
    every other backend's; tracing them once takes the Python interpreter out
    of the 1 kHz loop.

    ``water``: ``p`` also holds the six current and wave entries, and a
    mission time ``t`` rides along after ``u`` (``(..., u, t, dW) -> (..., u,
    t[1, substeps], events)``, ``t`` advanced by ``h`` per substep). Without
    it the still-water function is the paper's, with none of their terms.
    """
    import casadi as ca

    from .model import ParamView, casadi_ops

    n_p = len(ParamView._fields) if water else N_BODY_PARAMS
    # symbol and function names are labels for printing only
    x, slack, u, dW = ca.SX.sym("x", N_STATE), ca.SX.sym("slack"), ca.SX.sym("u", N_INPUT), ca.SX.sym("dW", 4)  # pragma: no mutate
    p, t = ca.SX.sym("p", n_p), ca.SX.sym("t")  # pragma: no mutate
    s, slack_next, events = hybrid_substep(ca.vertsplit(x), ca.vertsplit(u), ParamView(*ca.vertsplit(p)), slack,
                                           ca.vertsplit(dW), h, min_radius_m, casadi_ops(), t if water else 0.0)
    flags = ca.vertcat(*(ca.if_else(e, 1, 0) for e in events))
    # p and u (and t) ride along as accumulated values, so they are passed once, not per substep
    if water:
        one = ca.Function("hybrid_substep_water", [x, slack, p, u, t, dW],  # pragma: no mutate
                          [ca.vertcat(*s), slack_next, p, u, t + h, flags])
        return one.mapaccum(f"hybrid_substeps_water_{substeps}", substeps, 5)
    one = ca.Function("hybrid_substep", [x, slack, p, u, dW],  # pragma: no mutate
                      [ca.vertcat(*s), slack_next, p, u, flags])
    return one.mapaccum(f"hybrid_substeps_{substeps}", substeps, 4)


class HybridPlant:
    """The simulated plant: hybrid tether model, RK4 substeps, process noise.

    A batch runs vectorised on numpy rows; one model runs the same
    :func:`hybrid_substep` traced into a CasADi function
    (:func:`compiled_substeps`, built once per substep count), which is what
    lets the simulator keep a 1 kHz physics rate far faster than real time.

    The winch cannot reel the UUV in through the hull: ``r`` stops at
    ``ModelParams.min_radius_m`` with its inward speed removed (an
    ``end_stop`` event, :func:`uuv_sim.model.hull_stop`), which keeps the
    simulation finite under any command.
    """

    def __init__(
        self,
        models: ModelBatch,
        x0: np.ndarray,
        noise: NoiseConfig,
        rng: np.random.Generator,
        physics_dt_s: float = 1e-3,
    ) -> None:
        self.min_radius_m = models.nominal.min_radius_m
        if not (math.isfinite(physics_dt_s) and 0.0 < physics_dt_s <= 0.05):
            raise ValueError("physics_dt_s must be in (0, 0.05] s")
        x0 = check_state(x0, "x0")
        self.models = models
        self.noise = noise
        self.rng = rng
        self.physics_dt_s = float(physics_dt_s)
        self._single = models.n == 1
        self.time_s = 0.0
        self._std = np.asarray(noise.process_std) * math.sqrt(self.physics_dt_s)
        self._water = models.environment is not None
        if self._single:
            self._p = type(models.view())(*(float(np.asarray(v).reshape(-1)[0]) for v in models.view()))
            self._x = x0.reshape(-1, N_STATE)[0].copy()
            values = np.array(self._p, dtype=float)
            self._p_vec = values if self._water else values[:N_BODY_PARAMS]
            self._slack = False
        else:
            self._p = models.view()
            self._s = list(np.broadcast_to(x0.reshape(-1, N_STATE).T, (N_STATE, models.n)).copy())
            self._slack = np.zeros(models.n, dtype=bool)

    @property
    def state(self) -> np.ndarray:
        """``(12,)`` for one model, ``(n, 12)`` for a batch."""
        return self._x.copy() if self._single else np.stack(self._s, axis=-1)

    @property
    def slack(self):
        return self._slack

    def advance(self, u: np.ndarray, duration_s: float) -> PlantEvents:
        """Hold input ``u`` [N] (``(4,)`` or ``(n, 4)``) for ``duration_s``."""
        u, substeps, h = _held_input(u, duration_s, self.physics_dt_s)
        t0 = self.time_s
        self.time_s += duration_s
        if self._single:
            return self._advance_single(u.reshape(-1), substeps, h, t0)
        uc = list(np.broadcast_to(u.reshape(-1, N_INPUT).T, (N_INPUT, self.models.n)))
        self._s, self._slack, events = _advance_rows(self._s, self._slack, uc, self._p, self._std, self.rng, substeps, h,
                                                     self.min_radius_m, t0)
        return events

    def _advance_single(self, u: np.ndarray, substeps: int, h: float, t0_s: float) -> PlantEvents:
        step = _native_substeps(substeps, round(h, 12), self.min_radius_m, self._water)  # built once per process
        # drawn substep by substep, component by component (the batch's order)
        dW = (self._std * self.rng.standard_normal((substeps, 4))).T if self._std.any() else np.zeros((4, substeps))
        if self._water:
            xs, slack, _, _, _, events = step(self._x, float(self._slack), self._p_vec, u, t0_s, dW)
        else:
            xs, slack, _, _, events = step(self._x, float(self._slack), self._p_vec, u, dW)
        self._x = xs[:, -1].copy()
        self._slack = bool(slack[0, -1] > 0.5)
        counts = events.sum(axis=1).round().astype(int)
        return PlantEvents(*(c.reshape(1) for c in counts))


def _held_input(u, duration_s: float, physics_dt_s: float) -> tuple[np.ndarray, int, float]:
    """``u`` checked finite, and the substeps (count, length [s]) that hold it for ``duration_s``."""
    u = np.asarray(u, dtype=float)
    if not np.all(np.isfinite(u)):
        raise ValueError("plant input contains NaN or inf")
    substeps = max(1, int(round(duration_s / physics_dt_s)))
    return u, substeps, duration_s / substeps


def _advance_rows(s: list, slack, u: list, p, std: np.ndarray, rng: np.random.Generator, substeps: int, h: float,
                  min_radius_m: float, t0_s: float, three_d: bool = False):
    """``substeps`` hybrid substeps of plants on numpy rows, process noise drawn substep by substep,
    component by component; returns ``(state, slack, PlantEvents)``."""
    n = len(s[0])
    counts = np.zeros((3, n), dtype=int)
    for j in range(substeps):
        dW = [std[i] * rng.standard_normal(n) for i in range(len(std))] if std.any() else None
        s, slack, events = hybrid_substep(s, u, p, slack, dW, h, min_radius_m, NUMPY_OPS, t0_s + j * h, three_d)
        for row, event in zip(counts, events):
            row += np.asarray(event, dtype=int)
    return s, slack, PlantEvents(*counts)


@functools.lru_cache(maxsize=16)
def _native_substeps(substeps: int, h: float, min_radius_m: float, water: bool = False):
    from .codegen import NativeFunction

    return NativeFunction(compiled_substeps(h, substeps, min_radius_m, water))


def run_plant(plant: HybridPlant, policy: Policy, steps: int, dt_s: float):
    """Drive ``plant`` for ``steps`` steps of ``dt_s``, holding ``u = policy(k, x)`` over each.

    The policy has the rollouts' shape (:data:`uuv_sim.integrate.Policy`): the
    true states state-major ``(12, n)`` in, inputs ``(4, n)`` (or ``(4,)``,
    shared) out [N]; it measures the state as it likes. Returns ``(states
    (n, steps + 1, 12), total PlantEvents)``.
    """
    n = plant.models.n
    states = [plant.state.reshape(n, N_STATE)]
    totals = np.zeros((3, n), dtype=int)
    for k in range(steps):
        u = np.asarray(policy(k, states[-1].T), dtype=float)
        ev = plant.advance(np.broadcast_to(u.reshape(N_INPUT, -1), (N_INPUT, n)).T, dt_s)
        totals += np.stack([ev.slack_onsets, ev.retensions, ev.end_stops])
        states.append(plant.state.reshape(n, N_STATE))
    return np.stack(states, axis=1), PlantEvents(*totals)


def simulate_open_loop(
    x0: np.ndarray,
    u: np.ndarray,
    models: ModelBatch,
    noise: NoiseConfig,
    rng: np.random.Generator,
    dt_s: float = 0.05,
    physics_dt_s: float = 1e-3,
):
    """Play an input sequence ``(steps, 4)`` on the hybrid plant of every model.

    Returns ``(states (n, steps + 1, 12), total PlantEvents)``.
    """
    plant = HybridPlant(models, x0, noise, rng, physics_dt_s)
    return run_plant(plant, open_loop(u), len(u), dt_s)


class HybridPlant3d:
    """The 3D model's simulated plants (:mod:`uuv_sim.model3d`): :func:`hybrid_substep` with ``three_d`` on
    numpy rows, one row per sampled plant (``m``, ``m_bar``, ``c`` of each, the rest ``params``'), with
    process noise of ``process_std`` on the six joint rates (the planar ``NoiseConfig.process_std``, the
    out-of-plane swing and sway taking the swing's and the surge's) [per √s].

    ``state``: ``(n, 18)``; ``advance(u (n, 6) or (6,), duration_s)`` holds the input, as :class:`HybridPlant`.
    """

    def __init__(self, params, m, m_bar, c, x0: np.ndarray, process_std: Sequence[float], rng: np.random.Generator,
                 physics_dt_s: float = 1e-3) -> None:
        if not (math.isfinite(physics_dt_s) and 0.0 < physics_dt_s <= 0.05):
            raise ValueError("physics_dt_s must be in (0, 0.05] s")
        m, m_bar, c = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (m, m_bar, c))
        self.n = int(m.shape[0])
        x0 = np.asarray(x0, dtype=float)
        if x0.shape not in ((N_STATE_3D,), (self.n, N_STATE_3D)) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be finite, (18,) or ({self.n}, 18), got {x0.shape}")
        std = process_std_3d(process_std)
        if len(std) != N_INPUT_3D or not all(math.isfinite(v) and v >= 0.0 for v in std):
            raise ValueError(f"process_std needs 4 (planar) or 6 finite entries >= 0, got {process_std!r}")
        self.params, self.rng, self.physics_dt_s = params, rng, float(physics_dt_s)
        self.min_radius_m = params.planar.min_radius_m
        self._p = param_view_3d(params, m=m, m_bar=m_bar, c=c)
        self._std = np.asarray(std) * math.sqrt(self.physics_dt_s)
        self._s = list(np.broadcast_to(x0.reshape(-1, N_STATE_3D).T, (N_STATE_3D, self.n)).copy())
        self._slack = np.zeros(self.n, dtype=bool)
        self.time_s = 0.0

    @property
    def state(self) -> np.ndarray:
        return np.stack(self._s, axis=-1)

    def advance(self, u: np.ndarray, duration_s: float) -> PlantEvents:
        u, substeps, h = _held_input(u, duration_s, self.physics_dt_s)
        uc = list(np.broadcast_to(u.reshape(-1, N_INPUT_3D).T, (N_INPUT_3D, self.n)))
        self._s, self._slack, events = _advance_rows(self._s, self._slack, uc, self._p, self._std, self.rng, substeps, h,
                                                     self.min_radius_m, self.time_s, three_d=True)
        self.time_s += duration_s
        return events
