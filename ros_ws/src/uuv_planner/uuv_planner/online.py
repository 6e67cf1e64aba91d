"""What the planner node runs, ROS-free: settings and the planner behind the ``method`` parameter."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uuv_sim.scenario import Scenario

from . import methods
from .planner import Planner
from .saa import SaaConfig


@dataclass(frozen=True)
class OnlineConfig:
    """Planner settings (ROS parameters of the same names).

    Attributes:
        seed: scenario seed (SPEC §2 generator), the same as the simulator's.
        eps: relative model uncertainty the planner samples with.
        method: a planning method of the registry (ra-saa-fb, ra-saa).
        n_samples: sampled models per solve.
        n_knots: knots of the feedforward over the remaining horizon.
        rng_seed: seed of the planner's samples (reproducible replans).
        compile: use the compiled NLP (codegen cache).
        realtime: the graph runs on the wall clock (solves can be late).
    """

    seed: int = field(default=17, metadata={"range": (0, 2**31 - 1)})
    eps: float = field(default=0.2, metadata={"range": (0.0, 0.99)})
    method: str = "ra-saa-fb"
    n_samples: int = field(default=10, metadata={"range": (1, 500)})
    n_knots: int = field(default=25, metadata={"range": (1, 400)})
    rng_seed: int = field(default=1, metadata={"range": (0, 2**31 - 1)})
    compile: bool = True
    realtime: bool = False

    def __post_init__(self) -> None:
        if not methods.get(self.method).publishes_plan:
            raise ValueError(f"method {self.method!r} does not plan; planning methods: "
                             f"{', '.join(methods.names(planning_only=True))}")


def make_online_planner(cfg: OnlineConfig, scenario: Scenario) -> Planner:
    saa = SaaConfig(n_samples=cfg.n_samples, n_knots=cfg.n_knots, gains=methods.get(cfg.method).gains,
                    compile=cfg.compile, n_obstacles=len(scenario.obstacles))
    return Planner(scenario, saa, cfg.eps, np.random.default_rng(cfg.rng_seed))
