"""A campaign cell in 3D (docs/model3d.md, "A cell in 3D"): one controller, one scene, sampled true plants.

The plants' masses and drag are drawn as the planar campaign draws them
(:func:`uuv_sim.uncertainty.sample_models`, ``m``, ``m_bar`` and ``c`` uniform
within ± ``eps``), their obstacles and seabed around the scene's estimate
(:func:`uuv_sim.scene3d.sample_obstacles_3d`), and each flies the 3D hybrid plant
(:class:`uuv_sim.plant.HybridPlant3d`) with process noise; the controller
sees the state through the planar sensor's noise (:func:`uuv_sim.uncertainty.measure`
on the twelve ``(q, q_dot)`` channels). Every number is reproducible from ``seed``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from uuv_sim.metrics import run_metrics_3d
from uuv_sim.model3d import ModelParams3d, output_map_3d, rest_state_3d
from uuv_sim.plant import HybridPlant3d
from uuv_sim.scene3d import ObstacleUncertainty3d, Scene3d, sample_obstacles_3d
from uuv_sim.uncertainty import NoiseConfig, measure, sample_models


def run_cell_3d(controller, scene: Scene3d, eps: float, plants: int, seed: int, dt_s: float = 0.05,
                physics_dt_s: float = 0.01, params: ModelParams3d = ModelParams3d(),
                noise: NoiseConfig = NoiseConfig(), uncertainty: ObstacleUncertainty3d = ObstacleUncertainty3d()
                ) -> dict:
    """Fly ``controller`` (``reset(scene, n, rng)``, ``command(k, t_s, x (n, 18)) -> (n, 6)``) on ``plants``
    sampled plants of ``scene`` to its ``t_f``; returns per-plant lists of the docs/design.md §4 metrics
    (``final_error_m``, ``min_clearance_m``, ``collision``, ``energy_ns``, ``energy_n2s``) and the paths
    ``paths_y (plants, steps + 1, 5)``."""
    rng = np.random.default_rng((int(seed), 3))
    models = sample_models(rng, plants, eps, None, params.planar)
    spheres, piles, seabed_depths = sample_obstacles_3d(rng, scene, uncertainty, plants)
    plant = HybridPlant3d(params, models.m, models.m_bar, models.c, rest_state_3d(scene.start_y, params),
                          noise.process_std, rng, physics_dt_s)
    controller.reset(scene, plants, np.random.default_rng((int(seed), 4)))
    steps = int(round(scene.t_f_s / dt_s))
    sensing = noise.sensing_from_normals(rng.standard_normal((steps, 12, plants)), dt_s)
    states = [plant.state]
    for k in range(steps):
        seen = np.stack(measure(list(plant.state.T), list(sensing[k])), axis=-1)
        plant.advance(controller.command(k, k * dt_s, seen), dt_s)
        states.append(plant.state)
    states = np.stack(states, axis=1)  # (plants, steps + 1, 18)
    times = dt_s * np.arange(steps + 1)
    rows = []
    for i in range(plants):
        seabed = None if scene.seabed is None else dataclasses.replace(scene.seabed, depth_m=float(seabed_depths[i]))
        rows.append(run_metrics_3d(times, states[i], scene.target_y, spheres[i], piles[i], seabed, scene.t_f_s))
    return {"final_error_m": [r.final_error_m for r in rows], "min_clearance_m": [r.min_clearance_m for r in rows],
            "collision": [int(r.collision) for r in rows], "energy_ns": [r.energy_ns for r in rows],
            "energy_n2s": [r.energy_n2s for r in rows], "paths_y": output_map_3d(states)}
