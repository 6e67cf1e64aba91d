"""MPPI (Williams et al.) on the shared model: batched rollouts, warm start, temperature, smoothing.

For each plant, ``samples`` perturbed input sequences of ``horizon`` steps are
rolled out with the *expected* model (``uuv_sim.integrate.rollout``, the one
Euler–Maruyama step), scored, and averaged with weights
``exp(-(S - min S) / lambda)``. The mean sequence is smoothed, its first input
applied, and it is shifted by one step as the next warm start. All plants and
samples form one numpy batch. Cost (the authors' code): state weight Q on
``y - y_d``, terminal weight P, input weight R = I/m², a penalty for being
inside an expected obstacle.

Two settings are registered (``uuv_planner.methods``): ``mppi``, tuned here
(64 samples x 100 steps, held noise, a moving average, a penalty per step
inside the obstacle, the energy as input cost), and ``mppi-authors``, the
authors' ``controllerMPPI.m`` / ``evaluateStates.m`` (:meth:`MppiConfig.authors`):
20 samples x 200 steps of white noise with std ``sqrt(R^-1) = m`` (120 N) per
input and step, Q = 100 and P = 10 000 on the output *and its velocity*
``(x, d, X, x_dot, d_dot, X_dot)``, one penalty of 1000² per trajectory that
enters an obstacle, the information-theoretic input cost
``sum_k dt (R u_k) . (u_k - v_k)`` of the mean ``u`` against the sample ``v``,
and a Savitzky–Golay filter (order 3, window 71) over the weighted mean.
The authors' input cost pairs ``u_k`` with ``u_{k+1} - v_{k+1}``; here the
indices are aligned. Their ``alpha_MPPI`` (the share of samples drawn
around zero instead of the mean) is 0 in their runs, so it is not modelled.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from uuv_sim.integrate import open_loop, rollout, rollout_3d
from uuv_sim.model import NUMPY_OPS, ModelParams, output, output_velocity, penetration
from uuv_sim.model3d import ModelParams3d, output_3d, output_velocity_3d
from uuv_sim.scene3d import penetration_3d
from uuv_sim.scenario import Scenario
from uuv_sim.uncertainty import ModelBatch


AUTHORS_GAMMA = 0.1  # the weight of the authors' MPPI input cost (their ``gamma``)


@dataclass(frozen=True)
class MppiConfig:
    """MPPI settings.

    Attributes:
        samples: perturbed sequences per plant and step.
        horizon: steps of each rollout (dt_s each).
        dt_s: control and rollout step [s].
        lambda_: temperature of the importance weights [cost units].
        noise_std_n: exploration std per input (u_theta, u_r, u_l, u_X) [N].
        q_weight, p_weight: running and terminal weights on |y - y_d|² [1/m²].
        collision_penalty: cost per step inside an expected obstacle.
        smoothing: width of the moving average over the mean sequence [steps]
            (``smoother="moving-average"``), or the Savitzky–Golay window
            (``smoother="savgol"``, odd, at least ``savgol_order + 2``).
        noise_hold_steps: each perturbation is held this many steps. White
            noise at 20 Hz is averaged away by the 0.1-1 s actuator lags, so the
            rollouts would barely differ; held noise explores [steps].
        smoother: ``moving-average`` or ``savgol`` (scipy.signal.savgol_filter, MATLAB
            ``sgolayfilt``'s polynomial fit at the edges).
        savgol_order: polynomial order of the Savitzky–Golay filter.
        velocity_weight: the weight of the output's velocity in Q and P, relative to
            the position's (0: positions only) [s²].
        collision_per: ``step`` (the penalty per step inside an obstacle) or
            ``trajectory`` (once per obstacle a trajectory enters, the authors').
        input_cost: ``energy`` (``sum dt |v|²/m²`` of each sample) or ``authors``
            (``sum w (R u) . (u - v)``, ``u`` the mean).
        input_cost_weight: ``w`` of the ``authors`` input cost: ``None``, the step ``dt_s``, or a
            fixed weight, the authors' ``gamma`` (0.1 in the ``authors`` profile) [-].
    """

    samples: int = 256
    horizon: int = 100
    dt_s: float = 0.05
    lambda_: float = 1000.0
    noise_std_n: tuple = (80.0, 80.0, 400.0, 400.0)
    q_weight: float = 100.0
    p_weight: float = 10000.0
    collision_penalty: float = 1000.0 ** 2
    smoothing: int = 5
    noise_hold_steps: int = 10
    smoother: str = "moving-average"
    savgol_order: int = 3
    velocity_weight: float = 0.0
    collision_per: str = "step"
    input_cost: str = "energy"
    input_cost_weight: float | None = None

    def __post_init__(self) -> None:
        choices = {"smoother": ("moving-average", "savgol"), "collision_per": ("step", "trajectory"),
                   "input_cost": ("energy", "authors")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"MppiConfig.{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        if self.smoother == "savgol" and not (self.smoothing % 2 == 1 and self.smoothing >= self.savgol_order + 2
                                              and self.smoothing <= self.horizon and self.savgol_order >= 0):
            raise ValueError(f"MppiConfig: a Savitzky–Golay window must be odd, >= order + 2 and <= the horizon, "
                             f"got window {self.smoothing}, order {self.savgol_order}, horizon {self.horizon}")
        if self.input_cost_weight is not None and not (math.isfinite(self.input_cost_weight)
                                                       and self.input_cost_weight >= 0.0):
            raise ValueError(f"MppiConfig.input_cost_weight must be None or finite and >= 0, "
                             f"got {self.input_cost_weight!r}")
        if not (math.isfinite(self.velocity_weight) and self.velocity_weight >= 0.0):
            raise ValueError(f"MppiConfig.velocity_weight must be finite and >= 0, got {self.velocity_weight!r}")
        for name in ("samples", "horizon", "smoothing", "noise_hold_steps"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"MppiConfig.{name} must be a positive integer, got {value!r}")
        for name in ("dt_s", "lambda_"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"MppiConfig.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("q_weight", "p_weight", "collision_penalty"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"MppiConfig.{name} must be finite and >= 0, got {getattr(self, name)!r}")
        if len(self.noise_std_n) != 4 or not all(math.isfinite(v) and v >= 0.0 for v in self.noise_std_n):
            raise ValueError(f"MppiConfig.noise_std_n needs 4 finite stds >= 0 [N], got {self.noise_std_n!r}")

    @staticmethod
    def authors(params: ModelParams = ModelParams(), gamma: float | None = AUTHORS_GAMMA) -> "MppiConfig":
        """The paper authors' setting (``controllerMPPI.m``): 20 samples x 200 steps, lambda 1000, white
        noise of std sqrt(R^-1) = m, Q = 100 and P = 10 000 on positions and velocities, a penalty of 1000²
        per trajectory entering an obstacle, their input cost weighted by ``gamma`` (``None``: by ``dt_s``,
        as the earlier version of their file), sgolay(3, 71)."""
        return MppiConfig(samples=20, horizon=200, lambda_=1000.0, noise_std_n=(params.m,) * 4, q_weight=100.0,
                          p_weight=10000.0, collision_penalty=1000.0 ** 2, smoothing=71, noise_hold_steps=1,
                          smoother="savgol", savgol_order=3, velocity_weight=1.0, collision_per="trajectory",
                          input_cost="authors", input_cost_weight=gamma)

    @staticmethod
    def strong() -> "MppiConfig":
        """1000 samples x 200 steps (>= 20 Hz for one plant here)."""
        return MppiConfig(samples=1000, horizon=200)


class Mppi:
    name = "mppi"
    n_state, n_input = 12, 4  # the planar model's

    def __init__(self, config: MppiConfig = MppiConfig(), params: ModelParams = ModelParams()):
        self.config = config
        self.params = params
        self.offline_time_s = 0.0
        self.online_time_s = 0.0
        self.u_min, self.u_max = np.asarray(params.u_min_n, float), np.asarray(params.u_max_n, float)

    def reset(self, scenario: Scenario, n: int, rng: np.random.Generator) -> None:
        cfg = self.config
        self.scenario = scenario
        self.n = n
        self.rng = rng
        self.target = np.asarray(scenario.target_y, dtype=float)
        self.obstacles = scenario.obstacle_array
        self._obstacle_rows = self.obstacles  # what the costs see: the prior until an estimate comes
        self.mean = np.broadcast_to(self.params.gravity_trim(), (n, cfg.horizon, 4)).copy()
        self.models = ModelBatch.expected(self.params, self.obstacles, n * cfg.samples)
        self.std = np.asarray(cfg.noise_std_n, dtype=float)
        self.offline_time_s = 0.0
        self.online_time_s = 0.0

    def observe_obstacles(self, estimate: np.ndarray, fraction: np.ndarray | None = None) -> None:
        """Each plant's obstacle estimate ``(n, K, 3)``: its rollouts are costed against it."""
        per_rollout = np.repeat(np.asarray(estimate, float).reshape(self.n, -1, 3), self.config.samples, axis=0)
        self._obstacle_rows = [tuple(per_rollout[:, k, j] for j in range(3)) for k in range(per_rollout.shape[1])]

    def costs(self, xs: np.ndarray, us: np.ndarray, mean: np.ndarray | None = None) -> np.ndarray:
        """Trajectory costs of rollouts ``xs (H+1, 12, B)``, ``us (H, 4, B)`` -> ``(B,)``; ``mean``: the mean
        sequence ``(H, 4, B)`` the samples were drawn around (the authors' input cost needs it)."""
        cfg = self.config
        states = list(xs.transpose(1, 0, 2))
        y = np.stack(self._output(states))  # (3, H+1, B); in 3D (5, H+1, B)
        err2 = np.sum((y - self.target[:, None, None]) ** 2, axis=0)  # (H+1, B)
        if cfg.velocity_weight:
            err2 = err2 + cfg.velocity_weight * np.sum(np.stack(self._output_velocity(states)) ** 2, axis=0)
        cost = cfg.q_weight * err2[1:-1].sum(axis=0) * cfg.dt_s + cfg.p_weight * err2[-1]
        m = self._mass_kg
        if cfg.input_cost == "authors" and mean is not None:
            weight = cfg.dt_s if cfg.input_cost_weight is None else cfg.input_cost_weight
            cost += np.sum(mean * (mean - us), axis=(0, 1)) / m ** 2 * weight
        else:
            cost += np.sum(us ** 2, axis=(0, 1)) / m ** 2 * cfg.dt_s
        inside = self._inside(y[:, 1:])
        if cfg.collision_per == "trajectory":
            cost += cfg.collision_penalty * np.any(inside, axis=0)
        else:
            cost += cfg.collision_penalty * np.sum(inside, axis=0)
        return np.where(np.isfinite(cost), cost, np.inf)

    # the model's part of the costs: its output and velocity, and whether an output is inside an obstacle
    def _output(self, states: list) -> list:
        return output(states, NUMPY_OPS)

    def _output_velocity(self, states: list) -> list:
        return output_velocity(states, NUMPY_OPS)

    def _inside(self, y: np.ndarray) -> np.ndarray:
        return penetration(y[0], y[1], self._obstacle_rows, NUMPY_OPS) > 0.0

    @property
    def _mass_kg(self) -> float:
        return self.params.m

    def _rollout(self, x0: np.ndarray, v: np.ndarray):
        """The expected model's rollouts ``x0 (B, 12)`` under ``v (H, 4, B)``."""
        return rollout(x0, open_loop(v), self.models, self.config.dt_s, self.config.horizon)

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        cfg = self.config
        n, K, H, I = self.n, cfg.samples, cfg.horizon, self.n_input
        # drawn in the rollout's layout (H, I, n, K): the reshape to (H, I, n*K) is free
        mean = self.mean.transpose(1, 2, 0)[..., None]  # (H, I, n, 1)
        std = self.std.reshape(1, I, 1, 1)
        hold = max(1, cfg.noise_hold_steps)
        blocks = -(-H // hold)
        draw = self.rng.standard_normal((blocks, I, n, K), dtype=np.float32)
        v = np.repeat(draw, hold, axis=0)[:H] * std + mean
        np.clip(v, self.u_min.reshape(1, I, 1, 1), self.u_max.reshape(1, I, 1, 1), out=v)
        x0 = np.repeat(np.asarray(x, dtype=float).reshape(n, self.n_state), K, axis=0)
        result = self._rollout(x0, v.reshape(H, I, n * K))
        mean_b = np.broadcast_to(mean, (H, I, n, K)).reshape(H, I, n * K) if cfg.input_cost == "authors" else None
        cost = self.costs(result.xs, result.us, mean_b).reshape(n, K)
        finite = np.isfinite(cost)
        low = np.min(np.where(finite, cost, np.inf), axis=1, keepdims=True)
        w = np.where(finite, np.exp(-(cost - np.where(np.isfinite(low), low, 0.0)) / cfg.lambda_), 0.0)
        total = w.sum(axis=1, keepdims=True)
        w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 1.0 / K)
        # weighted mean of the (clipped) sampled sequences = mean + weighted perturbation
        new_mean = np.einsum("nk,hink->nhi", w, v)
        if cfg.smoother == "savgol":  # the authors' sgolayfilt(.., 3, 71) along the horizon
            new_mean = savgol_filter(new_mean, cfg.smoothing, cfg.savgol_order, axis=1, mode="interp")
        elif cfg.smoothing > 1:  # centred moving average along the horizon (edges held)
            w_s = cfg.smoothing
            pad = w_s // 2
            padded = np.pad(new_mean, ((0, 0), (pad + 1, w_s - 1 - pad), (0, 0)), mode="edge")
            c = np.cumsum(padded, axis=1)
            new_mean = (c[:, w_s:] - c[:, :-w_s]) / w_s
        u = new_mean[:, 0].copy()
        self.mean = np.concatenate([new_mean[:, 1:], new_mean[:, -1:]], axis=1)  # warm start
        self.online_time_s += time.perf_counter() - t0
        return u


class Mppi3d(Mppi):
    """MPPI on the 3D model (``uuv_sim.model3d``), in a :class:`~uuv_sim.scene3d.Scene3d`: the same
    sampling, weighting, smoothing and warm start as :class:`Mppi` on six inputs; the costs on the 3D
    output ``(x, y, d, X, Y)`` and the 3D collision function over spheres, piles and the seabed.

    The out-of-plane inputs explore with their planar counterparts' stds (``u_phi`` with ``u_theta``'s,
    ``u_Y`` with ``u_X``'s). ``reset(scene, n, rng)`` and ``command(k, t_s, x (n, 18)) -> (n, 6)``.
    """

    name = "mppi-3d"
    n_state, n_input = 18, 6

    def __init__(self, config: MppiConfig = MppiConfig(), params=None):
        super().__init__(config, ModelParams3d() if params is None else params)

    def reset(self, scene, n: int, rng: np.random.Generator) -> None:
        cfg = self.config
        self.scenario = scene
        self.n = n
        self.rng = rng
        self.target = np.asarray(scene.target_y, dtype=float)
        self.mean = np.broadcast_to(self.params.gravity_trim(), (n, cfg.horizon, 6)).copy()
        std = tuple(cfg.noise_std_n)
        self.std = np.asarray((*std, std[0], std[3]), dtype=float)
        self.offline_time_s = 0.0
        self.online_time_s = 0.0

    def observe_obstacles(self, estimate: np.ndarray, fraction: np.ndarray | None = None) -> None:
        raise ValueError("Mppi3d costs its rollouts against the scene's obstacles; estimates are planar only")

    def _rollout(self, x0: np.ndarray, v: np.ndarray):
        with np.errstate(over="ignore", invalid="ignore"):  # a sample that diverges costs inf: weight 0
            return rollout_3d(x0, open_loop_3d(v), self.params.view(), x0.shape[0], self.config.dt_s,
                              self.config.horizon, None, self.params.planar.min_radius_m)

    def costs(self, xs: np.ndarray, us: np.ndarray, mean: np.ndarray | None = None) -> np.ndarray:
        """:meth:`Mppi.costs` of 3D rollouts ``xs (H+1, 18, B)``, ``us (H, 6, B)``."""
        with np.errstate(over="ignore", invalid="ignore"):
            return super().costs(xs, us, mean)

    def _output(self, states: list) -> list:
        return output_3d(states, NUMPY_OPS)

    def _output_velocity(self, states: list) -> list:
        return output_velocity_3d(states, NUMPY_OPS)

    def _inside(self, y: np.ndarray) -> np.ndarray:
        scene = self.scenario
        return penetration_3d(y[0], y[1], y[2], scene.spheres, scene.piles, scene.seabed, NUMPY_OPS) > 0.0

    @property
    def _mass_kg(self) -> float:
        return self.params.planar.m


def open_loop_3d(u: np.ndarray):
    """A 3D policy that plays a fixed sequence ``(steps, 6, n)``."""
    def policy(k: int, x: np.ndarray) -> np.ndarray:
        return u[k]

    return policy
