"""What the planner node runs, ROS-free: its settings and the planner a mission calls for."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from uuv_sim.mission import Mission

from . import methods
from .certify import CertifyConfig
from .planner import COLD_STARTS, Planner

UNCERTIFIED_POLICIES = ("keep-certified", "fly-flagged")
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
        certify: certify every feasible plan before it is flown
            (:meth:`Planner.certify`): validated on fresh samples, tightened
            by an obstacle margin until its collision bound meets ``risk_target``.
        risk_target: the P(collision) a plan must be certified to [1].
        certify_samples: fresh closed-loop samples per validation round.
        certify_budget_s: wall time for a certification's rounds; in
            lockstep it is not applied (the rounds alone end it), so a
            replay certifies the same on any machine [wall s].
        uncertified_policy: what an uncertified plan does. ``keep-certified``
            (the default): it is not published while the last certified plan
            still covers the tick; that plan stays in force, and the status says
            so. With no certified plan in force, or with ``fly-flagged``, it is
            published, and its status is ``warn`` with its bound.
        cold_start: where a solve with no plan behind it starts: ``trim`` (the default, the
            campaign's) or ``preplan`` (the deterministic N = 1 plan, solved first: fewer iterations
            in a blocked scene such as the harbour mission's, more in an open one).
    """

    n_samples: int = field(default=10, metadata={"range": (1, 500)})
    n_knots: int = field(default=25, metadata={"range": (1, 400)})
    rng_seed: int = field(default=1, metadata={"range": (0, 2**31 - 1)})
    compile: bool = True
    realtime: bool = False
    certify: bool = False
    risk_target: float = field(default=CertifyConfig.risk_target, metadata={"range": (1e-4, 0.5)})
    certify_samples: int = field(default=CertifyConfig.validation_samples, metadata={"range": (100, 100000)})
    certify_budget_s: float = field(default=0.8, metadata={"range": (0.01, 600.0)})
    uncertified_policy: str = field(default="keep-certified", metadata={"choices": UNCERTIFIED_POLICIES})
    cold_start: str = field(default="trim", metadata={"choices": COLD_STARTS})

    def __post_init__(self) -> None:
        if self.uncertified_policy not in UNCERTIFIED_POLICIES:
            raise ValueError(f"uncertified_policy must be one of {UNCERTIFIED_POLICIES}, got {self.uncertified_policy!r}")
        if self.cold_start not in COLD_STARTS:
            raise ValueError(f"cold_start must be one of {COLD_STARTS}, got {self.cold_start!r}")
        if self.certify:
            self.certify_config()  # refuses settings that could never certify

    def certify_config(self) -> CertifyConfig:
        """The certification the node runs (its budget only on the wall clock)."""
        return CertifyConfig(validation_samples=self.certify_samples, risk_target=self.risk_target,
                             budget_s=self.certify_budget_s if self.realtime else 1e9)


def saa_config(cfg: OnlineConfig, mission: Mission) -> SaaConfig:
    """The SAA problem of ``mission``: its gains, its terminal settings, its obstacles."""
    if not methods.get(mission.method).publishes_plan:
        raise ValueError(f"method {mission.method!r} does not plan; planning methods: "
                         f"{', '.join(methods.names(planning_only=True))}")
    return SaaConfig(n_samples=cfg.n_samples, n_knots=cfg.n_knots, gains=mission.gains, compile=cfg.compile,
                     n_obstacles=len(mission.scenario.obstacles), terminal=mission.terminal)


def make_online_planner(cfg: OnlineConfig, mission: Mission) -> Planner:
    """The mission's planner; in water it samples currents and waves around the mission's estimate
    (a method that plans for still water, ``models_water = False``, stays blind to them)."""
    models_water = methods.get(mission.method).models_water
    return Planner(mission.scenario, saa_config(cfg, mission), mission.eps, np.random.default_rng(cfg.rng_seed),
                   params=mission.model, noise=mission.noise, obstacle_uncertainty=mission.obstacle_uncertainty,
                   environment=mission.environment if models_water else None,
                   environment_uncertainty=mission.environment_uncertainty, cold_start=cfg.cold_start)


def retarget(planner: Planner, mission: Mission) -> None:
    """A later leg of the same mission: its target and arrival time; nothing is rebuilt for it
    (a longer horizon than any before takes the problem of the next step bucket)."""
    if dataclasses.replace(mission.scenario, start_y=planner.scenario.start_y, target_y=planner.scenario.target_y,
                           t_f_s=planner.scenario.t_f_s, seed=planner.scenario.seed) != planner.scenario:
        raise ValueError("a new leg may change the target and arrival time only, not the obstacle prior")
    planner.retarget(mission.scenario)
