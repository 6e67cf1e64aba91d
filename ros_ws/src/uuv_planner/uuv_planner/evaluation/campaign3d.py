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
from uuv_sim.scenario import Scenario
from uuv_sim.model3d import ModelParams3d, output_map_3d, rest_state_3d
from uuv_sim.plant import HybridPlant3d
from uuv_sim.scene3d import ObstacleUncertainty3d, Scene3d, lift, sample_obstacles_3d
from uuv_sim.uncertainty import NoiseConfig, measure, sample_models


def run_cell_3d(controller, scene: Scene3d, eps: float, plants: int, seed: int, dt_s: float = 0.05,
                physics_dt_s: float = 0.01, params: ModelParams3d = ModelParams3d(),
                noise: NoiseConfig = NoiseConfig(), uncertainty: ObstacleUncertainty3d = ObstacleUncertainty3d(),
                dwell_s: float = 0.0) -> dict:
    """Fly ``controller`` (``reset(scene, n, rng)``, ``command(k, t_s, x (n, 18)) -> (n, 6)``) on ``plants``
    sampled plants of ``scene`` to its ``t_f`` and ``dwell_s`` beyond; returns per-plant lists of the
    docs/design.md §4 metrics at ``t_f`` (``final_error_m``, ``min_clearance_m``, ``collision``,
    ``energy_ns``, ``energy_n2s``), with a dwell the UUV's largest distance to the target over it and at
    its end (``dwell_max_error_m``, ``dwell_end_error_m``, over ``(x, y, d)``), and the paths
    ``paths_y (plants, steps + 1, 5)``."""
    rng = np.random.default_rng((int(seed), 3))
    models = sample_models(rng, plants, eps, None, params.planar)
    spheres, piles, seabed_depths = sample_obstacles_3d(rng, scene, uncertainty, plants)
    plant = HybridPlant3d(params, models.m, models.m_bar, models.c, rest_state_3d(scene.start_y, params),
                          noise.process_std, rng, physics_dt_s)
    controller.reset(scene, plants, np.random.default_rng((int(seed), 4)))
    steps = int(round((scene.t_f_s + dwell_s) / dt_s))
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
    paths = output_map_3d(states)
    cell = {"final_error_m": [r.final_error_m for r in rows], "min_clearance_m": [r.min_clearance_m for r in rows],
            "collision": [int(r.collision) for r in rows], "energy_ns": [r.energy_ns for r in rows],
            "energy_n2s": [r.energy_n2s for r in rows], "paths_y": paths}
    if dwell_s > 0.0:
        dwell = np.linalg.norm(paths[:, times >= scene.t_f_s - 1e-9, :3] - np.asarray(scene.target_y[:3]), axis=2)
        cell.update(dwell_max_error_m=dwell.max(axis=1).tolist(), dwell_end_error_m=dwell[:, -1].tolist())
    return cell


def run_campaign_3d(methods: list[str], scenarios: list[Scenario], locations: int, plants: int, eps: float,
                    seed: int = 0, figure_location: int | None = None, progress: bool = True) -> tuple[dict, dict]:
    """The 3D campaign (docs/model3d.md, "The campaign in 3D"): each method of ``methods`` (registry names that
    fly the 3D model) on the first ``locations`` of ``scenarios`` lifted out of their plane
    (:func:`~uuv_sim.scene3d.lift`), ``plants`` sampled plants each at ``eps``; location ``l``'s cell has
    seed ``1000 seed + l`` for every method, so all methods fly the same plants. Returns ``(cells, paths)``:
    per method the per-location rows of :func:`run_cell_3d`'s metrics, and the paths of
    ``figure_location``'s plants per method."""
    from tqdm import tqdm

    from .. import methods as registry

    cells, paths = {}, {}
    for name in methods:
        rows = []
        for location in tqdm(range(locations), desc=f"{name} in 3D", unit="location", disable=not progress):
            scene = lift(scenarios[location], location)
            controller = registry.make_controller(name, eps, model="3d")
            cell = run_cell_3d(controller, scene, eps, plants, seed=seed * 1000 + location)
            if location == figure_location:
                paths[name] = cell["paths_y"]
            rows.append({"location": location, **{k: v for k, v in cell.items() if k != "paths_y"},
                         "offline_s": controller.offline_time_s, "online_s": controller.online_time_s})
        cells[name] = rows
    return cells, paths
