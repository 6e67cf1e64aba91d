"""Parameter, obstacle and noise uncertainty (docs/design.md §1–2, paper Assumption 2).

Sampled models are arrays, not lists of objects, so that a batch feeds the
vectorised integrators and the planner's mapped CasADi problem directly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .environment import Environment, EnvironmentBatch, EnvironmentUncertainty, environments_from_uniforms
from .model import ModelParams, ParamView, param_view

# Uncertain model parameters, in the order of the planner's ``xi`` vector.
UNCERTAIN_PARAMS = ("m", "m_bar", "c")
SENSING_CHANNELS = ("all", "positions")  # which measured (q, q_dot) carry noise (NoiseConfig.sensing_channels)


@dataclass(frozen=True)
class ObstacleUncertainty:
    """How wrong an obstacle estimate may be (docs/design.md §2).

    Attributes:
        position_halfwidth_m: the true centre is uniform within ± this of the
            estimate, per axis [m].
        size_rel: the true radius is uniform within ± this fraction of the
            estimate [-].
    """

    position_halfwidth_m: float = 0.30
    size_rel: float = 0.10

    def __post_init__(self) -> None:
        if not (math.isfinite(self.position_halfwidth_m) and self.position_halfwidth_m >= 0.0):
            raise ValueError("position_halfwidth_m must be finite and >= 0")
        if not 0.0 <= self.size_rel < 1.0:
            raise ValueError("size_rel must be in [0, 1)")

    def scaled(self, factor: float) -> "ObstacleUncertainty":
        """The same uncertainty shrunk by ``factor`` in [0, 1] (a closer look)."""
        factor = min(max(float(factor), 0.0), 1.0)
        return ObstacleUncertainty(self.position_halfwidth_m * factor, self.size_rel * factor)


@dataclass(frozen=True)
class NoiseConfig:
    """Process and sensing noise intensities (docs/design.md §1).

    Attributes:
        process_std: diffusion ``D`` on the velocity states
            ``(theta_dot, r_dot, l_dot, X_dot)`` [rad/s/√s, m/s/√s, m/s/√s, m/s/√s].
            While the tether is taut the winch moves with the UUV, so ``l_dot``
            takes ``r_dot``'s increment; its own entry acts only when slack.
        sensing_std: noise on the feedback's measured ``(q, q_dot)`` per √s of
            the measurement interval [units of the state per √s].
        sensing_channels: which of the measured ``(q, q_dot)`` carry sensing noise: ``all``
            eight, or ``positions``, the four joint positions ``q`` (the velocities exact).
        sensing_shared: one increment per step shared by every noisy channel (the authors'
            scalar Wiener increment), instead of one per channel.
        sensing_relative: the noise scales the tracking error instead of adding to the state:
            the feedback sees the position error ``e (1 + w)``, ``w`` the increment, as in the
            authors' ``ControllerPID.m`` (:func:`measure` with ``reference``); a controller with
            no reference to track (MPPI) then sees the state exactly.
    """

    process_std: tuple[float, float, float, float] = (0.005, 0.01, 0.01, 0.005)
    sensing_std: float = 0.2
    sensing_channels: str = "all"
    sensing_shared: bool = False
    sensing_relative: bool = False

    def __post_init__(self) -> None:
        if len(self.process_std) != 4:
            raise ValueError("process_std needs 4 entries (theta_dot, r_dot, l_dot, X_dot)")
        if not all(math.isfinite(v) and v >= 0.0 for v in (*self.process_std, self.sensing_std)):
            raise ValueError("noise intensities must be finite and >= 0")
        if self.sensing_channels not in SENSING_CHANNELS:
            raise ValueError(f"sensing_channels must be one of {SENSING_CHANNELS}, got {self.sensing_channels!r}")
        for name in ("sensing_shared", "sensing_relative"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"NoiseConfig.{name} must be true or false, got {getattr(self, name)!r}")
        if self.sensing_relative and self.sensing_channels != "positions":
            raise ValueError("relative sensing noise scales the position errors: sensing_channels must be 'positions'")

    @staticmethod
    def off() -> "NoiseConfig":
        return NoiseConfig((0.0, 0.0, 0.0, 0.0), 0.0)

    @staticmethod
    def authors() -> "NoiseConfig":
        """The authors' code's noise (``makeStandardParameters.m``, ``ControllerPID.m``): no process
        noise (``W_effect`` 0), and one Wiener increment per step that scales the four position
        errors by ``1 + 0.2 dW``; the velocity errors are exact. The paper's text has process noise
        too; the ``authors`` profile follows the code."""
        return NoiseConfig((0.0, 0.0, 0.0, 0.0), 0.2, sensing_channels="positions", sensing_shared=True,
                           sensing_relative=True)

    def process_increments(self, rng: np.random.Generator, steps: int, n: int, dt_s: float) -> np.ndarray:
        """Wiener increments ``D dW`` for ``steps`` steps of ``n`` samples, shape ``(steps, 4, n)``."""
        return self.process_from_normals(rng.standard_normal((steps, 4, n)), dt_s)

    def sensing_noise(self, rng: np.random.Generator, steps: int, n: int, dt_s: float) -> np.ndarray:
        """Measurement noise on ``(q, q_dot)`` at each step, shape ``(steps, 8, n)``."""
        return self.sensing_from_normals(rng.standard_normal((steps, 8, n)), dt_s)

    def process_from_normals(self, z: np.ndarray, dt_s: float) -> np.ndarray:
        """``D dW`` from standard normals ``z`` ``(steps, 4, n)``: the one scaling of the process noise
        (the 3D model's ``(steps, 6, n)``, with :func:`process_std_3d`)."""
        std = self.process_std if np.shape(z)[1] == 4 else process_std_3d(self.process_std)
        return np.asarray(std).reshape(1, -1, 1) * math.sqrt(dt_s) * z

    def sensing_from_normals(self, z: np.ndarray, dt_s: float) -> np.ndarray:
        """The sensing noise from standard normals ``z`` ``(steps, 8, n)`` (the 3D model's: ``(steps, 12, n)``):
        channel 0's draw serves every channel when shared; the velocity channels, the second half, are zero
        for ``positions``."""
        z = np.asarray(z, dtype=float)
        if self.sensing_shared:
            z = np.broadcast_to(z[:, :1], z.shape)
        scale = self.sensing_std * math.sqrt(dt_s)
        if self.sensing_channels == "positions":
            channels = z.shape[1]
            positions = np.array([1.0] * (channels // 2) + [0.0] * (channels - channels // 2))  # q of (q, q_dot)
            return z * (scale * positions).reshape(1, channels, 1)
        return scale * z


def process_std_3d(process_std: Sequence[float]) -> tuple[float, ...]:
    """The 3D model's process noise ``(theta, r, l, X, phi, Y)`` from the planar four (six are kept):
    the swing across the plane takes the swing's, the vessel's sway its surge's."""
    std = tuple(float(v) for v in process_std)
    return (*std, std[0], std[3]) if len(std) == 4 else std


def measure(x: Sequence, noise: Sequence | None, reference: Sequence | None = None) -> list:
    """The state as the feedback sees it: ``(q, q_dot)`` plus sensing noise (8 components; the 3D model's 12).

    Component-wise (floats, numpy rows or CasADi symbols): the simulator's
    sensor, the campaign's and the planner's sampled closed loops all measure
    through this. With ``reference`` (the state the feedback tracks; relative noise,
    :attr:`NoiseConfig.sensing_relative`) the noise scales the error instead: the
    feedback's error ``reference - seen`` is ``(reference - x) (1 + noise)``.
    """
    if noise is None:
        return list(x)
    k = len(noise)
    if reference is None:
        return [x[j] + noise[j] for j in range(k)] + list(x[k:])
    return [x[j] - (reference[j] - x[j]) * noise[j] for j in range(k)] + list(x[k:])


@dataclass(frozen=True)
class ModelBatch:
    """``n`` sampled models: the uncertain parameters and each one's true obstacles.

    Attributes:
        nominal: the expected model; its other parameters are shared.
        m, m_bar, c: sampled masses [kg] and drag coefficient (c = c_r = c_theta)
            [N·s²/m²], shape ``(n,)``.
        obstacles: true obstacles of each sample, ``(n, K, 3)`` rows ``(x, d, radius)`` [m].
        environment: each sample's current and wave (:class:`EnvironmentBatch`),
            or ``None``: still water and a flat surface for all.
    """

    nominal: ModelParams
    m: np.ndarray
    m_bar: np.ndarray
    c: np.ndarray
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    environment: EnvironmentBatch | None = None

    def __post_init__(self) -> None:
        n = self.m.shape[0] if np.ndim(self.m) == 1 else -1
        for name in ("m", "m_bar", "c"):
            a = getattr(self, name)
            if np.ndim(a) != 1 or a.shape[0] != n:
                raise ValueError(f"ModelBatch.{name} must have shape (n,), got {np.shape(a)}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"ModelBatch.{name} contains NaN or inf")
        if np.any(self.m <= 0) or np.any(self.m_bar <= 0) or np.any(self.c < 0):
            raise ValueError("sampled masses must be positive and drag >= 0")
        obstacles = self.obstacles
        if obstacles.size == 0:
            object.__setattr__(self, "obstacles", np.zeros((n, 0, 3)))
        elif obstacles.ndim != 3 or obstacles.shape[0] != n or obstacles.shape[2] != 3:
            raise ValueError(f"obstacles must have shape (n, K, 3), got {obstacles.shape}")
        if self.environment is not None and (not isinstance(self.environment, EnvironmentBatch)
                                             or self.environment.n != n):
            raise ValueError(f"environment must be an EnvironmentBatch of {n} members, got {self.environment!r}")

    @property
    def n(self) -> int:
        return int(self.m.shape[0])

    def view(self) -> ParamView:
        """Parameters as the equations read them, uncertain ones as ``(n,)`` arrays."""
        return param_view(self.nominal, m=self.m, m_bar=self.m_bar, c=self.c, environment=self.environment)

    def with_environment(self, environment: EnvironmentBatch | None) -> "ModelBatch":
        """The same models in another water (``None``: still)."""
        return ModelBatch(self.nominal, self.m, self.m_bar, self.c, self.obstacles, environment)

    def xi(self) -> np.ndarray:
        """Uncertain parameters stacked as ``(3, n)`` rows (m, m_bar, c)."""
        return np.stack([self.m, self.m_bar, self.c])

    def subset(self, index) -> "ModelBatch":
        index = np.atleast_1d(np.arange(self.n)[index])
        return ModelBatch(self.nominal, self.m[index], self.m_bar[index], self.c[index],
                          self.obstacles[index], None if self.environment is None else self.environment.subset(index))

    @staticmethod
    def expected(nominal: ModelParams, obstacles: np.ndarray, n: int = 1,
                 environment: Environment | None = None) -> "ModelBatch":
        """``n`` copies of the expected model with the estimated obstacles (and environment)."""
        obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
        return ModelBatch(
            nominal,
            np.full(n, nominal.m),
            np.full(n, nominal.m_bar),
            np.full(n, nominal.c_r),
            np.broadcast_to(obstacles, (n, *obstacles.shape)).copy(),
            None if environment is None or environment.is_still else environment.batch(n),
        )


# the paper's CVaR level: the collision constraint bounds the mean of the worst 2 % of the samples
PAPER_ALPHA = 0.02


def check_alpha(alpha: float) -> float:
    """The CVaR level alpha, in ``(0, 1]`` (1: the mean of all samples); else a ``ValueError``."""
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.floating)):
        raise ValueError(f"alpha (the CVaR level) must be a number in (0, 1], got {alpha!r}")
    alpha = float(alpha)
    if not (math.isfinite(alpha) and 0.0 < alpha <= 1.0):
        raise ValueError(f"alpha (the CVaR level) must be in (0, 1], got {alpha}")
    return alpha


def check_eps(eps: float) -> float:
    eps = float(eps)
    if not (math.isfinite(eps) and 0.0 <= eps < 1.0):
        raise ValueError(f"eps (relative parameter uncertainty) must be in [0, 1), got {eps}")
    return eps


def sample_obstacles(
    rng: np.random.Generator,
    n: int,
    estimate: np.ndarray,
    uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
) -> np.ndarray:
    """``n`` draws of the true obstacles around ``estimate`` ``(K, 3)``: ``(n, K, 3)``."""
    k = np.asarray(estimate, dtype=float).reshape(-1, 3).shape[0]
    offsets = rng.uniform(-1.0, 1.0, size=(n, k, 2))
    return obstacles_from_uniforms(offsets, rng.uniform(-1.0, 1.0, size=(n, k)), estimate, uncertainty)


def obstacles_from_uniforms(offsets: np.ndarray, scales: np.ndarray, estimate: np.ndarray,
                            uncertainty: ObstacleUncertainty = ObstacleUncertainty()) -> np.ndarray:
    """The true obstacles ``(n, K, 3)`` that uniforms on [-1, 1] (``offsets`` ``(n, K, 2)``, ``scales``
    ``(n, K)``) stand for around ``estimate`` ``(K, 3)``: the one map from draws to obstacles."""
    estimate = np.asarray(estimate, dtype=float).reshape(-1, 3)
    n, k = scales.shape
    out = np.empty((n, k, 3))
    out[:, :, :2] = estimate[None, :, :2] + offsets * uncertainty.position_halfwidth_m
    out[:, :, 2] = estimate[None, :, 2] * (1.0 + scales * uncertainty.size_rel)
    return out


@dataclass(frozen=True)
class ModelUniforms:
    """The uniforms on [-1, 1] behind ``n`` sampled models, apart from any estimate: drawn once, they
    can be mapped through a later estimate (:func:`models_from_uniforms`; common random numbers).

    Attributes:
        parameters: ``(3, n)`` for ``m, m_bar, c``.
        obstacle_offsets: ``(n, K, 2)``; obstacle_scales: ``(n, K)``.
        environment: ``(5, n)`` (:func:`uuv_sim.environment.environments_from_uniforms`), or ``None``.
    """

    parameters: np.ndarray
    obstacle_offsets: np.ndarray
    obstacle_scales: np.ndarray
    environment: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.parameters.shape[1])

    @staticmethod
    def draw(rng: np.random.Generator, n: int, n_obstacles: int, water: bool,
             stratified_phase: bool = False) -> "ModelUniforms":
        """Draw them in the order :func:`sample_models` consumes ``rng`` (the same stream, the same models).

        ``stratified_phase``: the wave phases spread evenly, one in each of ``n`` equal slices of the
        cycle in random order (each still uniform over the cycle; drawn after the rest)."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n}")
        n = int(n)
        parameters = rng.uniform(-1.0, 1.0, size=(3, n))
        if n_obstacles:
            offsets = rng.uniform(-1.0, 1.0, size=(n, n_obstacles, 2))
            scales = rng.uniform(-1.0, 1.0, size=(n, n_obstacles))
        else:
            offsets, scales = np.zeros((n, 0, 2)), np.zeros((n, 0))
        environment = rng.uniform(-1.0, 1.0, size=(5, n)) if water else None
        if water and stratified_phase:
            environment[4] = -1.0 + 2.0 * (rng.permutation(n) + rng.uniform(0.0, 1.0, size=n)) / n
        return ModelUniforms(parameters, offsets, scales, environment)


def models_from_uniforms(
    draws: ModelUniforms,
    eps: float,
    obstacles: np.ndarray | None = None,
    nominal: ModelParams = ModelParams(),
    obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
    environment: Environment | None = None,
    environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
) -> ModelBatch:
    """The models ``draws`` stand for around these estimates (:func:`sample_models`'s arguments)."""
    eps = check_eps(eps)
    u = draws.parameters
    m = nominal.m * (1.0 + eps * u[0])
    m_bar = nominal.m_bar * (1.0 + eps * u[1])
    c = nominal.c_r * (1.0 + eps * u[2])
    if obstacles is None:
        obs = np.zeros((draws.n, 0, 3))
    else:
        obs = obstacles_from_uniforms(draws.obstacle_offsets, draws.obstacle_scales, obstacles, obstacle_uncertainty)
    if environment is not None and draws.environment is None:
        raise ValueError("these draws have no water: draw them with water=True to map an environment")
    water = None if environment is None else environments_from_uniforms(draws.environment, environment,
                                                                         environment_uncertainty)
    return ModelBatch(nominal, m, m_bar, c, obs, water)


def sample_models(
    rng: np.random.Generator,
    n: int,
    eps: float,
    obstacles: np.ndarray | None = None,
    nominal: ModelParams = ModelParams(),
    obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
    environment: Environment | None = None,
    environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
) -> ModelBatch:
    """Draw ``n`` models: ``m, m_bar, c`` uniform within ± ``eps`` of nominal.

    Args:
        rng: the only source of randomness.
        eps: relative half-width of the parameter distribution, in [0, 1).
        obstacles: estimated obstacles ``(K, 3)`` (x, d, radius) [m]; each
            sample gets its own true obstacles drawn around them.
        environment: the estimated current and wave; each sample gets its
            own drawn around it (:func:`uuv_sim.environment.sample_environments`,
            after the other draws, so a still-water draw is what it was
            before environments existed). ``None``: still water for all.
    """
    check_eps(eps)
    k = 0 if obstacles is None else np.asarray(obstacles, dtype=float).reshape(-1, 3).shape[0]
    draws = ModelUniforms.draw(rng, n, k, environment is not None)
    return models_from_uniforms(draws, eps, obstacles, nominal, obstacle_uncertainty, environment,
                                environment_uncertainty)
