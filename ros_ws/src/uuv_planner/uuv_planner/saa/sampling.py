"""The samples of an SAA solve: N sampled models and their noise, fresh or kept across replans.

:func:`draw_samples` draws a fresh :class:`SampleSet` for one solve. With
common random numbers a planner keeps a :class:`SampleDraws` instead (the
standard uniforms and normals behind the set, apart from any estimate) and
maps it through the current estimate at each replan, its noise shifted by the
steps flown. Each replan is then still an SAA over N i.i.d. draws of the
current estimate's distribution, and consecutive replans solve nearly the same
problem, so a warm start meets its own optimum (docs/planner.md, "Common
random numbers").
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uuv_sim.environment import Environment, EnvironmentUncertainty
from uuv_sim.kinds import THREE_D, pack_obstacles_3d
from uuv_sim.model import ModelParams
from uuv_sim.model3d import ModelParams3d
from uuv_sim.scene3d import ObstacleUncertainty3d, Scene3d, sample_obstacles_3d
from uuv_sim.uncertainty import (ModelBatch, ModelUniforms, NoiseConfig, ObstacleUncertainty, models_from_uniforms,
                                 sample_models)


@dataclass(frozen=True)
class SampleSet:
    """The N sampled models of one solve and their fixed noise.

    Attributes:
        models: parameters and true obstacles of each sample.
        process: process noise increments ``D dW``, ``(S, 4, N)`` (3D: ``(S, 6, N)``).
        sensing: sensing noise on the measured ``(q, q_dot)``, ``(S, 8, N)`` (3D: ``(S, 12, N)``).
        obstacle_rows: the 3D problem's obstacles of each sample, packed as it reads them ``(N, width)``
            (:mod:`uuv_sim.kinds`); ``None`` for the planar problem, whose are ``models.obstacles``.
    """

    models: ModelBatch
    process: np.ndarray
    sensing: np.ndarray
    obstacle_rows: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.models.n

    @property
    def steps(self) -> int:
        return int(self.process.shape[0])


@dataclass(frozen=True)
class SampleDraws:
    """The standard random numbers behind N samples over a horizon, from mission time ``t0_s``.

    Attributes:
        models: the uniforms of the models, their obstacles and water (:class:`ModelUniforms`).
        process: standard normals of the process noise ``(S, 4, N)``, row ``k`` at ``t0_s + k dt_s``.
        sensing: standard normals of the sensing noise ``(S, 8, N)``.
        t0_s: the mission time of row 0 [s]; dt_s: the step [s].
    """

    models: ModelUniforms
    process: np.ndarray
    sensing: np.ndarray
    t0_s: float
    dt_s: float

    @property
    def n(self) -> int:
        return self.models.n

    @staticmethod
    def draw(rng: np.random.Generator, n: int, n_obstacles: int, steps: int, water: bool, t0_s: float,
             dt_s: float, stratified_phase: bool = False) -> "SampleDraws":
        """Draw them (in :func:`draw_samples`'s order of the stream: models, process, sensing);
        ``stratified_phase``: see :meth:`ModelUniforms.draw`."""
        models = ModelUniforms.draw(rng, n, n_obstacles, water, stratified_phase)
        process = rng.standard_normal((steps, 4, models.n))
        sensing = rng.standard_normal((steps, 8, models.n))
        return SampleDraws(models, process, sensing, float(t0_s), float(dt_s))

    def offset(self, t_s: float) -> int | None:
        """The noise row of mission time ``t_s`` (``None``: not on this draw's step grid)."""
        k = (t_s - self.t0_s) / self.dt_s
        return int(round(k)) if abs(k - round(k)) < 1e-6 and round(k) >= 0 else None

    def covers(self, t_s: float, steps: int, n: int, n_obstacles: int, water: bool) -> bool:
        """These draws hold ``n`` samples of this structure for ``steps`` steps from ``t_s``."""
        k = self.offset(t_s)
        return (k is not None and k + steps <= self.process.shape[0] and self.n == n
                and self.models.obstacle_scales.shape[1] == n_obstacles and (self.models.environment is not None) == water)

    def realise(
        self,
        t_s: float,
        steps: int,
        eps: float,
        obstacles: np.ndarray,
        noise: NoiseConfig = NoiseConfig(),
        params: ModelParams = ModelParams(),
        obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
        environment: Environment | None = None,
        environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
    ) -> SampleSet:
        """The samples these draws stand for around the current estimates, their noise from ``t_s``
        for ``steps`` steps (a ``ValueError`` if ``t_s`` is off the grid or past the draws)."""
        k = self.offset(t_s)
        if k is None or k + steps > self.process.shape[0]:
            raise ValueError(f"draws from t = {self.t0_s} s over {self.process.shape[0]} steps do not hold "
                             f"{steps} steps from t = {t_s} s")
        models = models_from_uniforms(self.models, eps, obstacles, params, obstacle_uncertainty, environment,
                                      environment_uncertainty)
        return SampleSet(models, noise.process_from_normals(self.process[k:k + steps], self.dt_s),
                         noise.sensing_from_normals(self.sensing[k:k + steps], self.dt_s))


def draw_samples(
    rng: np.random.Generator,
    n: int,
    eps: float,
    obstacles: np.ndarray,
    steps: int,
    dt_s: float,
    noise: NoiseConfig = NoiseConfig(),
    params: ModelParams = ModelParams(),
    obstacle_uncertainty: ObstacleUncertainty = ObstacleUncertainty(),
    environment: Environment | None = None,
    environment_uncertainty: EnvironmentUncertainty = EnvironmentUncertainty(),
    stratified_phase: bool = False,
) -> SampleSet:
    """Sample N models around the estimate (and their currents and waves around ``environment``,
    when given) and their noise for ``steps`` steps; ``stratified_phase``: the waves' phases spread
    evenly over the cycle (:meth:`ModelUniforms.draw`)."""
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ValueError(f"dt_s must be positive, got {dt_s}")
    k = np.asarray(obstacles, dtype=float).reshape(-1, 3).shape[0]
    draws = SampleDraws.draw(rng, n, k, steps, environment is not None, 0.0, dt_s, stratified_phase)
    return draws.realise(0.0, steps, eps, obstacles, noise, params, obstacle_uncertainty, environment,
                         environment_uncertainty)


def draw_samples_3d(
    rng: np.random.Generator,
    n: int,
    eps: float,
    scene: Scene3d,
    steps: int,
    dt_s: float,
    noise: NoiseConfig = NoiseConfig(),
    params: ModelParams3d = ModelParams3d(),
    uncertainty: ObstacleUncertainty3d = ObstacleUncertainty3d(),
) -> SampleSet:
    """N samples of the 3D problem: masses and drag as :func:`draw_samples` draws them (uniform within
    ± ``eps``), their spheres, piles and seabed around ``scene``'s estimate
    (:func:`~uuv_sim.scene3d.sample_obstacles_3d`), and their process and sensing noise on the six
    joints for ``steps`` steps."""
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ValueError(f"dt_s must be positive, got {dt_s}")
    models = sample_models(rng, n, eps, None, params.planar)
    spheres, piles, depth = sample_obstacles_3d(rng, scene, uncertainty, n)
    slopes = None if scene.seabed is None else (scene.seabed.slope_x, scene.seabed.slope_y)
    process = noise.process_from_normals(rng.standard_normal((steps, THREE_D.n_joint, n)), dt_s)
    sensing = noise.sensing_from_normals(rng.standard_normal((steps, THREE_D.n_sensed, n)), dt_s)
    return SampleSet(models, process, sensing, pack_obstacles_3d(spheres, piles, depth, slopes))
