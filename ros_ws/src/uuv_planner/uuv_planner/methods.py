"""The method registry: every method's name, label, feedback gains and controller, defined once.

Every script, the launcher, the planner node, the campaign and the figures
look methods up here; a name that is not here is refused with the list of
valid ones. A new method is one file under ``baselines/`` and one entry below.
The planner a mission calls for (:func:`make_online_planner`) is built here too,
from the mission and the planner node's :class:`~uuv_planner.online.OnlineConfig`.

* ``gains``: the PD gains of the method's feedback, for the methods that plan
  (the planner's closed-loop samples and the feedback node both use exactly
  these; all zero is open loop); ``None`` for state-feedback controllers.
* ``publishes_plan``: online, the method runs as planner node + feedback node;
  otherwise it runs in the method node (``/uuv/state`` -> ``/uuv/command``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from uuv_feedback.law import FeedbackGains
from uuv_sim.mission import Mission, TerminalConfig

from .baselines.astar_cbf import AStarCbfConfig, AStarPidCbf
from .baselines.base import Controller
from .baselines.mppi import Mppi, MppiConfig
from .baselines.ra_saa import RaSaa, RaSaaOnline
from .certify import CertifyConfig
from .online import OnlineConfig
from .planner import Planner
from .saa import SaaConfig


@dataclass(frozen=True)
class Method:
    """One method of the comparison.

    Attributes:
        name: the key used on the command line, in parameters and in cell files.
        label: how figures and tables name it.
        make: ``make(eps) -> Controller``, a fresh controller for the campaign
            (batched over plants) and the method node.
        gains: PD gains of its feedback if it plans, else ``None``.
        publishes_plan: online it is a planner publishing plans (else a controller node).
        in_campaign: part of the default comparison (the paper's four).
        models_water: told of a current or waves, it plans in them (RA-SAA(+FB)); the others
            fly in them unaware (A*+PID+CBF and MPPI model still water; ``ra-saa-fb-blind``
            is the ablation).
    """

    name: str
    label: str
    make: Callable[[float], Controller]
    gains: FeedbackGains | None = None
    publishes_plan: bool = False
    in_campaign: bool = True
    models_water: bool = True


REGISTRY: dict[str, Method] = {}
DEFAULT = "ra-saa-fb"  # the paper's method: the default mission's, and the campaign's reference


def register(method: Method) -> Method:
    REGISTRY[method.name] = method
    return method


register(Method("ra-saa-fb", "RA-SAA+FB", lambda eps: RaSaa(REGISTRY["ra-saa-fb"].gains, eps, name="ra-saa-fb"),
                FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2),
                publishes_plan=True))
register(Method("ra-saa", "RA-SAA", lambda eps: RaSaa(REGISTRY["ra-saa"].gains, eps, name="ra-saa"), FeedbackGains.open_loop(),
                publishes_plan=True))
register(Method("astar-pid-cbf", "A*+PID+CBF", lambda eps: AStarPidCbf(AStarCbfConfig.authors()),
                models_water=False))
register(Method("mppi", "MPPI (64×100)", lambda eps: Mppi(MppiConfig(samples=64, horizon=100)), models_water=False))
register(Method("mppi-authors", "MPPI (authors, 20×200)", lambda eps: Mppi(MppiConfig.authors()), in_campaign=False,
                models_water=False))
register(Method("astar-pid-cbf-tuned", "A*+PID+CBF (min-jerk, slack)", lambda eps: AStarPidCbf(AStarCbfConfig.tuned()),
                in_campaign=False, models_water=False))
register(Method("ra-saa-fb-blind", "RA-SAA+FB blind to the water",
                lambda eps: RaSaa(REGISTRY["ra-saa-fb"].gains, eps, name="ra-saa-fb-blind", models_water=False),
                REGISTRY["ra-saa-fb"].gains, publishes_plan=True, in_campaign=False, models_water=False))
register(Method("ra-saa-fb-ground-sqp", "RA-SAA+FB, arrival over the ground, SQP",
                lambda eps: RaSaa(REGISTRY["ra-saa-fb"].gains, eps, name="ra-saa-fb-ground-sqp", config=SaaConfig(
                    gains=REGISTRY["ra-saa-fb"].gains, solver="sqp", terminal=TerminalConfig(water_speed="ground"))),
                REGISTRY["ra-saa-fb"].gains, in_campaign=False))  # the water campaign's candidate (docs/environment.md)
register(Method("ra-saa-fb-online", "RA-SAA+FB online (1 Hz)",
                lambda eps: RaSaaOnline(REGISTRY["ra-saa-fb"].gains, eps, name="ra-saa-fb-online"),
                REGISTRY["ra-saa-fb"].gains, in_campaign=False))
register(Method("ra-saa-fb-certified", "RA-SAA+FB online, certified",
                lambda eps: RaSaaOnline(REGISTRY["ra-saa-fb"].gains, eps, name="ra-saa-fb-certified",
                                        certify=CertifyConfig()),  # rounds alone: reproducible cells
                REGISTRY["ra-saa-fb"].gains, in_campaign=False))


def get(name: str) -> Method:
    """The method called ``name``; a ``ValueError`` naming the valid ones otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown method {name!r}; choose from {', '.join(REGISTRY)}") from None


def names(campaign_only: bool = False, planning_only: bool = False) -> tuple[str, ...]:
    return tuple(m.name for m in REGISTRY.values()
                 if (m.in_campaign or not campaign_only) and (m.publishes_plan or not planning_only))


def label(name: str) -> str:
    return REGISTRY[name].label if name in REGISTRY else name


def make_controller(name: str, eps: float) -> Controller:
    """A fresh controller for method ``name``."""
    return get(name).make(eps)


# -- the planner a mission calls for ------------------------------------------------------------------
def saa_config(cfg: OnlineConfig, mission: Mission) -> SaaConfig:
    """The SAA problem of ``mission``: its gains, its CVaR level, its terminal settings, its obstacles."""
    if not get(mission.method).publishes_plan:
        raise ValueError(f"method {mission.method!r} does not plan; planning methods: "
                         f"{', '.join(names(planning_only=True))}")
    return SaaConfig(n_samples=cfg.n_samples, n_knots=cfg.n_knots, gains=mission.gains, compile=cfg.compile,
                     alpha=mission.alpha,
                     n_obstacles=len(mission.scenario.obstacles), terminal=mission.terminal, solver=cfg.solver,
                     warm_solver=None if cfg.warm_solver == "same" else cfg.warm_solver,
                     lazy_rows=("final_depth_m",) if cfg.lazy_final_depth else ())


def make_online_planner(cfg: OnlineConfig, mission: Mission) -> Planner:
    """The mission's planner; in water it samples currents and waves around the mission's estimate
    (a method that plans for still water, ``models_water = False``, stays blind to them)."""
    models_water = get(mission.method).models_water
    return Planner(mission.scenario, saa_config(cfg, mission), mission.eps, np.random.default_rng(cfg.rng_seed),
                   params=mission.model, noise=mission.noise, obstacle_uncertainty=mission.obstacle_uncertainty,
                   environment=mission.environment if models_water else None,
                   environment_uncertainty=mission.environment_uncertainty, cold_start=cfg.cold_start,
                   common_random_numbers=cfg.common_random_numbers, fixed_knots=cfg.fixed_knots)


def retarget(planner: Planner, mission: Mission) -> None:
    """A later leg of the same mission: its target and arrival time; nothing is rebuilt for it
    (a longer horizon than any before takes the problem of the next step bucket)."""
    if dataclasses.replace(mission.scenario, start_y=planner.scenario.start_y, target_y=planner.scenario.target_y,
                           t_f_s=planner.scenario.t_f_s, seed=planner.scenario.seed) != planner.scenario:
        raise ValueError("a new leg may change the target and arrival time only, not the obstacle prior")
    planner.retarget(mission.scenario)
