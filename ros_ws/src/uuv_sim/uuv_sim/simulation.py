"""The simulated world of one mission, ROS-free: plant, sensor, obstacle perception.

One model is drawn from the uncertainty (seeded) and is the truth: its
masses, drag and true obstacles. The sensor adds noise to ``(q, q_dot)``. The
obstacle estimate starts at the scenario's prior and converges to the truth as
the UUV gets closer: error and stated uncertainty both scale by
``clearance(t) / clearance(0)`` (docs/design.md §2, from the authors' code).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from uuv_msgs_py.layout import N_JOINT_3D

from .plant import HybridPlant, HybridPlant3d, PlantEvents
from .environment import Environment
from .metrics import world_outputs
from .model import SCALAR_OPS, current_map, heave_map, output_velocity, penetration, split
from .mission import Mission
from .model3d import output_map_3d, rest_state_3d
from .scene3d import ObstacleUncertainty3d, clearance_map_3d, sample_obstacles_3d
from .uncertainty import ObstacleUncertainty, measure, sample_models


CURRENT_SENSOR_STD_M_S = 0.02
"""Noise of one current measurement [m/s] (a Doppler velocity log reads to about 1 cm/s)."""


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings (ROS parameters of the same names); the world itself is the :class:`Mission`.

    Attributes:
        plant_seed: seed of the true model, its obstacles and all noise.
        physics_rate_hz: RK4 substep rate of the hybrid plant [Hz].
        state_rate_hz: rate of published states and of the feedback [Hz].
        min_uncertainty_fraction: the estimate never gets better than this
            fraction of the prior error and uncertainty [-].
    """

    plant_seed: int = field(default=1, metadata={"range": (0, 2**31 - 1)})
    physics_rate_hz: float = field(default=1000.0, metadata={"range": (100.0, 20000.0)})
    state_rate_hz: float = field(default=200.0, metadata={"range": (10.0, 2000.0)})
    min_uncertainty_fraction: float = field(default=0.1, metadata={"range": (0.0, 1.0)})

    def __post_init__(self) -> None:
        if self.physics_rate_hz < self.state_rate_hz:
            raise ValueError("physics_rate_hz must be >= state_rate_hz")
        ratio = self.physics_rate_hz / self.state_rate_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("physics_rate_hz must be a multiple of state_rate_hz")

    @property
    def state_period_s(self) -> float:
        return 1.0 / self.state_rate_hz


class Simulation:
    """Plant + sensor + perception of one mission: the true model is drawn from the mission's uncertainty."""

    def __init__(self, mission: Mission, config: SimConfig = SimConfig()):
        self.config = config
        self.mission = mission
        self.scenario = mission.scenario
        self.params = mission.model
        self.prior = mission.obstacle_uncertainty
        self.rng = np.random.default_rng(config.plant_seed)
        self.truth = sample_models(self.rng, 1, mission.eps, self.scenario.obstacle_array, self.params, self.prior,
                                   mission.environment, mission.environment_uncertainty)
        self.noise = mission.noise
        self._water = None if self.truth.environment is None else self.truth.environment.member(0)
        self.plant = HybridPlant(self.truth, self.scenario.initial_state(self.params), self.noise, self.rng,
                                 1.0 / config.physics_rate_hz)
        self.t_s = 0.0
        self.events = np.zeros(3, dtype=int)  # slack onsets, re-tensions, hull-stop substeps
        self._clearance0 = self.clearance_m()

    @property
    def true_obstacles(self) -> np.ndarray:
        return self.truth.obstacles[0]

    def true_state(self) -> np.ndarray:
        return self.plant.state

    @property
    def true_environment(self) -> Environment | None:
        """The plant's water (``None``: still)."""
        return self._water

    def heave_m(self) -> float:
        """The vessel's heave now [m] (up positive; 0 in flat water)."""
        water = self.true_environment
        return 0.0 if water is None else float(heave_map(water, self.t_s))

    def true_output(self) -> np.ndarray:
        """``y = (x, d, X)`` now, ``d`` below the mean surface (the heave included) [m]."""
        return world_outputs(self.plant.state, self.heave_m())

    def heave_rate_m_s(self) -> float:
        """The rate of the vessel's heave now [m/s] (up positive; 0 in flat water)."""
        water = self.true_environment
        return 0.0 if water is None else float(heave_map(water, self.t_s, derivative=1))

    def true_output_velocity(self) -> np.ndarray:
        """``dy/dt`` now [m/s], the heave's rate included."""
        return np.array(output_velocity(split(self.plant.state), SCALAR_OPS, self.heave_rate_m_s()), dtype=float)

    def measured_current_m_s(self) -> float:
        """The current at the UUV's depth as its current sensor reads it [m/s]: the truth plus
        Gaussian noise of ``CURRENT_SENSOR_STD_M_S`` (a Doppler log's order)."""
        return self.true_current_m_s() + CURRENT_SENSOR_STD_M_S * float(self.rng.standard_normal())

    def true_current_m_s(self) -> float:
        """The current at the UUV's depth now [m/s] (0 in still water)."""
        water = self.true_environment
        return 0.0 if water is None else float(current_map(water, self.true_output()[1]))

    def measured_state(self) -> np.ndarray:
        """The state with sensor noise on (q, q_dot), as the feedback and planner see it."""
        noise = self.noise.sensing_noise(self.rng, 1, 1, self.config.state_period_s)[0, :, 0]
        return np.array(measure(self.plant.state, noise))

    def clearance_m(self) -> float:
        """Distance of the UUV to the nearest true obstacle's surface [m] (inf without obstacles)."""
        y = self.true_output()
        return -float(penetration(y[0], y[1], self.true_obstacles, SCALAR_OPS))

    def estimate_fraction(self) -> float:
        """How much of the prior error and uncertainty remains, in [min_fraction, 1]."""
        return float(estimate_fraction(np.array([self.clearance_m()]), np.array([self._clearance0]),
                                       self.config.min_uncertainty_fraction)[0])

    def obstacle_estimate(self) -> tuple[np.ndarray, ObstacleUncertainty]:
        f = self.estimate_fraction()
        return perceived_obstacles(self.scenario.obstacle_array, self.true_obstacles, f), self.prior.scaled(f)

    def advance(self, u: np.ndarray, duration_s: float) -> PlantEvents:
        """Hold ``u`` [N] for ``duration_s``; the actuators deliver at most their bounds, whatever is asked."""
        u = np.clip(np.asarray(u, dtype=float), self.params.u_min, self.params.u_max)
        ev = self.plant.advance(u, duration_s)
        self.events += [int(ev.slack_onsets.sum()), int(ev.retensions.sum()), int(ev.end_stops.sum())]
        self.t_s = round(self.t_s + duration_s, 9)
        return ev

    def world_info(self) -> dict:
        """The simulator's truth, which no other node knows: for scoring a bag."""
        water = self.true_environment
        return {
            "plant_seed": self.config.plant_seed, "obstacles_true": self.true_obstacles.tolist(),
            "true_model": {"m": float(self.truth.m[0]), "m_bar": float(self.truth.m_bar[0]),
                           "c": float(self.truth.c[0])},
            **({"environment_true": water.as_dict()} if water is not None else {}),
        }


class Simulation3d:
    """Plant and sensor of one 3D mission (docs/model3d.md, "The simulator in 3D"), the
    :class:`Simulation` of the 3D model: one true model drawn from the mission's uncertainty (seeded
    by ``plant_seed``): masses and drag within ± ``eps``, its spheres, piles and seabed depth around
    the scene's estimate (:func:`~uuv_sim.scene3d.sample_obstacles_3d`, with the mission's obstacle
    uncertainty on every axis). The 3D hybrid plant (:class:`~uuv_sim.plant.HybridPlant3d`) carries
    process noise on six joints, and the sensor adds noise to the twelve ``(q, q_dot)`` channels. There
    is no perception model in 3D: the planner plans on the prior."""

    def __init__(self, mission: Mission, config: SimConfig = SimConfig()):
        if mission.model_kind != "3d":
            raise ValueError(f"Simulation3d simulates a 3D mission, got a {mission.model_kind} one")
        self.config, self.mission, self.scenario = config, mission, mission.scenario
        self.params = mission.params
        self.noise = mission.noise
        self.rng = np.random.default_rng(config.plant_seed)
        self.truth = sample_models(self.rng, 1, mission.eps, None, mission.model)
        prior = mission.obstacle_uncertainty
        spheres, piles, depth = sample_obstacles_3d(
            self.rng, self.scenario, ObstacleUncertainty3d(prior.position_halfwidth_m, prior.size_rel), 1)
        self.true_spheres, self.true_piles = spheres[0], piles[0]
        seabed = self.scenario.seabed
        self.true_seabed = None if seabed is None else dataclasses.replace(seabed, depth_m=float(depth[0]))
        self.plant = HybridPlant3d(self.params, self.truth.m, self.truth.m_bar, self.truth.c,
                                   rest_state_3d(self.scenario.start_y, self.params), self.noise.process_std,
                                   self.rng, 1.0 / config.physics_rate_hz)
        self.t_s = 0.0
        self.events = np.zeros(3, dtype=int)  # slack onsets, re-tensions, hull-stop substeps

    def true_state(self) -> np.ndarray:
        return self.plant.state[0]

    def true_output(self) -> np.ndarray:
        """``y = (x, y, d, X, Y)`` now [m]."""
        return output_map_3d(self.true_state())

    def measured_state(self) -> np.ndarray:
        """The state with sensor noise on ``(q, q_dot)``, as the feedback and planner see it."""
        z = self.rng.standard_normal((1, 2 * N_JOINT_3D, 1))
        noise = self.noise.sensing_from_normals(z, self.config.state_period_s)[0, :, 0]
        return np.array(measure(list(self.true_state()), list(noise)))

    def clearance_m(self) -> float:
        """Distance of the UUV to the nearest true obstacle or the seabed [m] (< 0 inside)."""
        return float(clearance_map_3d(self.true_output()[:3], self.true_spheres, self.true_piles, self.true_seabed))

    advance = Simulation.advance  # the one hold of a clipped input: the 3D plant takes a (6,) input for its one model

    def world_info(self) -> dict:
        """The simulator's truth, which no other node knows: for scoring a bag."""
        return {"plant_seed": self.config.plant_seed, "spheres_true": self.true_spheres.tolist(),
                "piles_true": self.true_piles.tolist(),
                "seabed_true": None if self.true_seabed is None else dataclasses.asdict(self.true_seabed),
                "true_model": {"m": float(self.truth.m[0]), "m_bar": float(self.truth.m_bar[0]),
                               "c": float(self.truth.c[0])}}


def obstacles_of_world(world) -> np.ndarray:
    """The true obstacles ``(n, 3)`` ``(x, d, radius)`` [m] of a :meth:`Simulation.world_info` document;
    a ``ValueError`` saying what is wrong with anything else (a forged or corrupt message)."""
    if not isinstance(world, dict) or "obstacles_true" not in world:
        raise ValueError("world: not an object with 'obstacles_true'")
    rows = world["obstacles_true"]
    if not isinstance(rows, list) or not rows or not all(
            isinstance(r, list) and len(r) == 3 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                        for v in r) for r in rows):
        raise ValueError("world: 'obstacles_true' must be a list of [x, d, radius] rows")
    obstacles = np.array(rows, dtype=float)
    if not np.all(np.isfinite(obstacles)) or np.any(obstacles[:, 2] <= 0.0):
        raise ValueError("world: obstacles must be finite with positive radii")
    return obstacles


def estimate_fraction(clearance_m: np.ndarray, clearance0_m: np.ndarray, min_fraction: float) -> np.ndarray:
    """The perception model: the share of the prior's error (and uncertainty) left in the estimate,
    ``clamp(clearance / clearance at the start, min_fraction, 1)`` per plant ``(n,)`` (1: no approach yet)."""
    clearance_m, clearance0_m = np.asarray(clearance_m, float), np.asarray(clearance0_m, float)
    valid = np.isfinite(clearance0_m) & (clearance0_m > 0.0)
    f = np.maximum(clearance_m, 0.0) / np.where(valid, clearance0_m, 1.0)
    return np.where(valid, np.clip(f, min_fraction, 1.0), 1.0)


def perceived_obstacles(prior: np.ndarray, true_obstacles: np.ndarray, fraction) -> np.ndarray:
    """The obstacle estimate: ``true + f (prior - true)``; ``true (..., K, 3)``, ``f`` per leading index."""
    f = np.asarray(fraction, dtype=float)[..., None, None] if np.ndim(fraction) else float(fraction)
    return true_obstacles + f * (np.asarray(prior, float) - true_obstacles)

