"""MPPI (Williams et al.) on the shared model: batched rollouts, warm start, temperature, smoothing.

For each plant, ``samples`` perturbed input sequences of ``horizon`` steps are
rolled out with the *expected* model (``uuv_sim.integrate.rollout``, the one
Euler–Maruyama step), scored, and averaged with weights
``exp(-(S - min S) / lambda)``. The mean sequence is smoothed, its first input
applied, and it is shifted by one step as the next warm start. All plants and
samples form one numpy batch. Cost (the authors' code): state weight Q on
``y - y_d``, terminal weight P, input weight R = I/m², a penalty for being
inside an expected obstacle.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from uuv_sim.integrate import open_loop, rollout
from uuv_sim.model import NUMPY_OPS, ModelParams, output, penetration
from uuv_sim.scenario import Scenario
from uuv_sim.uncertainty import ModelBatch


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
        smoothing: width of the moving average over the mean sequence [steps].
        noise_hold_steps: each perturbation is held this many steps. White
            noise at 20 Hz is averaged away by the 0.1-1 s actuator lags, so the
            rollouts would barely differ; held noise explores [steps].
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

    def __post_init__(self) -> None:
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
    def authors() -> "MppiConfig":
        """The paper authors' setting: 20 samples, 200-step horizon, lambda 1000."""
        return MppiConfig(samples=20, horizon=200)

    @staticmethod
    def strong() -> "MppiConfig":
        """1000 samples x 200 steps (>= 20 Hz for one plant here)."""
        return MppiConfig(samples=1000, horizon=200)


class Mppi:
    name = "mppi"

    def __init__(self, config: MppiConfig = MppiConfig(), params: ModelParams = ModelParams()):
        self.config = config
        self.params = params
        self.offline_time_s = 0.0
        self.online_time_s = 0.0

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

    def observe_obstacles(self, estimate: np.ndarray) -> None:
        """Each plant's obstacle estimate ``(n, K, 3)``: its rollouts are costed against it."""
        per_rollout = np.repeat(np.asarray(estimate, float).reshape(self.n, -1, 3), self.config.samples, axis=0)
        self._obstacle_rows = [tuple(per_rollout[:, k, j] for j in range(3)) for k in range(per_rollout.shape[1])]

    def costs(self, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
        """Trajectory costs of rollouts ``xs (H+1, 12, B)``, ``us (H, 4, B)`` -> ``(B,)``."""
        cfg = self.config
        y = np.stack(output(list(xs.transpose(1, 0, 2)), NUMPY_OPS))  # (3, H+1, B)
        err2 = np.sum((y - self.target[:, None, None]) ** 2, axis=0)  # (H+1, B)
        cost = cfg.q_weight * err2[1:-1].sum(axis=0) * cfg.dt_s + cfg.p_weight * err2[-1]
        cost += np.sum(us ** 2, axis=(0, 1)) / self.params.m ** 2 * cfg.dt_s
        inside = penetration(y[0, 1:], y[1, 1:], self._obstacle_rows, NUMPY_OPS) > 0.0
        cost += cfg.collision_penalty * np.sum(inside, axis=0)
        return np.where(np.isfinite(cost), cost, np.inf)

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        cfg = self.config
        n, K, H = self.n, cfg.samples, cfg.horizon
        # drawn in the rollout's layout (H, 4, n, K): the reshape to (H, 4, n*K) is free
        mean = self.mean.transpose(1, 2, 0)[..., None]  # (H, 4, n, 1)
        std = self.std.reshape(1, 4, 1, 1)
        hold = max(1, cfg.noise_hold_steps)
        blocks = -(-H // hold)
        draw = self.rng.standard_normal((blocks, 4, n, K), dtype=np.float32)
        v = np.repeat(draw, hold, axis=0)[:H] * std + mean
        np.clip(v, self.params.u_min.reshape(1, 4, 1, 1), self.params.u_max.reshape(1, 4, 1, 1), out=v)
        x0 = np.repeat(np.asarray(x, dtype=float).reshape(n, 12), K, axis=0)
        result = rollout(x0, open_loop(v.reshape(H, 4, n * K)), self.models, cfg.dt_s, H)
        cost = self.costs(result.xs, result.us).reshape(n, K)
        finite = np.isfinite(cost)
        low = np.min(np.where(finite, cost, np.inf), axis=1, keepdims=True)
        w = np.where(finite, np.exp(-(cost - np.where(np.isfinite(low), low, 0.0)) / cfg.lambda_), 0.0)
        total = w.sum(axis=1, keepdims=True)
        w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 1.0 / K)
        # weighted mean of the (clipped) sampled sequences = mean + weighted perturbation
        new_mean = np.einsum("nk,hink->nhi", w, v)
        if cfg.smoothing > 1:  # centred moving average along the horizon (edges held)
            w_s = cfg.smoothing
            pad = w_s // 2
            padded = np.pad(new_mean, ((0, 0), (pad + 1, w_s - 1 - pad), (0, 0)), mode="edge")
            c = np.cumsum(padded, axis=1)
            new_mean = (c[:, w_s:] - c[:, :-w_s]) / w_s
        u = new_mean[:, 0].copy()
        self.mean = np.concatenate([new_mean[:, 1:], new_mean[:, -1:]], axis=1)  # warm start
        self.online_time_s += time.perf_counter() - t0
        return u
