"""What the planner node runs, ROS-free: its settings and the planner a mission calls for."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from uuv_sim.mission import Mission

from . import methods
from .planner import Planner
from .saa import SaaConfig


@dataclass(frozen=True)
class OnlineConfig:
    """Planner settings (ROS parameters of the same names); what to plan for is the mission.

    Attributes:
        n_samples: sampled models per solve.
        n_knots: knots of the feedforward over the remaining horizon.
        rng_seed: seed of the planner's samples (reproducible replans).
        compile: use the compiled NLP (codegen cache).
        realtime: the graph runs on the wall clock (solves can be late).
    """

    n_samples: int = field(default=10, metadata={"range": (1, 500)})
    n_knots: int = field(default=25, metadata={"range": (1, 400)})
    rng_seed: int = field(default=1, metadata={"range": (0, 2**31 - 1)})
    compile: bool = True
    realtime: bool = False


def saa_config(cfg: OnlineConfig, mission: Mission) -> SaaConfig:
    """The SAA problem of ``mission``: its gains, its terminal settings, its obstacles."""
    if not methods.get(mission.method).publishes_plan:
        raise ValueError(f"method {mission.method!r} does not plan; planning methods: "
                         f"{', '.join(methods.names(planning_only=True))}")
    return SaaConfig(n_samples=cfg.n_samples, n_knots=cfg.n_knots, gains=mission.gains, compile=cfg.compile,
                     n_obstacles=len(mission.scenario.obstacles), terminal=mission.terminal)


def make_online_planner(cfg: OnlineConfig, mission: Mission) -> Planner:
    return Planner(mission.scenario, saa_config(cfg, mission), mission.eps, np.random.default_rng(cfg.rng_seed),
                   params=mission.model, noise=mission.noise, obstacle_uncertainty=mission.obstacle_uncertainty)


def retarget(planner: Planner, mission: Mission) -> None:
    """A later leg of the same mission: its target and arrival time; nothing is rebuilt for it
    (a longer horizon than any before takes the problem of the next step bucket)."""
    if dataclasses.replace(mission.scenario, start_y=planner.scenario.start_y, target_y=planner.scenario.target_y,
                           t_f_s=planner.scenario.t_f_s, seed=planner.scenario.seed) != planner.scenario:
        raise ValueError("a new leg may change the target and arrival time only, not the obstacle prior")
    planner.retarget(mission.scenario)
