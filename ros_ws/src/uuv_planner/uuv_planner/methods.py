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
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from uuv_feedback.law import FeedbackGains
from uuv_sim.mission import Mission, TerminalConfig
from uuv_sim.uncertainty import NoiseConfig

from .baselines.astar_cbf import AStarCbfConfig, AStarPidCbf, AStarPidCbf3d
from .baselines.base import Controller
from .baselines.mppi import Mppi, Mppi3d, MppiConfig
from .baselines.ra_saa import RaSaa, RaSaa3d, RaSaaOnline
from .certify import CertifyConfig
from .online import OnlineConfig
from .planner import Planner
from .saa import SaaConfig


@dataclass(frozen=True)
class Profile:
    """A named setup of the whole comparison: the campaign plants' noise and every method's settings.

    ``project`` (the default) is this project's: independent sensing noise on all eight measured
    channels plus process noise (the paper's text), RA-SAA+FB's feedback with an integral, the
    log-sum-exp ``sup_t``, 25 knots over any horizon, a solve from the gravity trim retried from the
    obstacle-aware deterministic plan when infeasible, and the tuned 64 × 100 MPPI. ``authors`` is the
    authors' MATLAB code's setup, item by item (docs/reproduction.md, "Two profiles"): where their
    code and the paper's text differ (process noise), it follows the code.

    Attributes:
        name: the key (``--profile``, a cell's run name).
        noise: the plants' process and sensing noise; RA-SAA(+FB)'s samples draw the same.
        integral_feedback: RA-SAA+FB's feedback keeps its integral (``ki``); off, the paper's PD.
        time_sup: ``SaaConfig.time_sup`` of the SAA methods.
        cold_start, retry_from_preplan: where an SAA solve starts and whether an infeasible one
            is retried (:class:`~uuv_planner.planner.Planner`).
        knot_period_s: one knot per this many seconds (``None``: ``SaaConfig.n_knots``) [s].
        mppi: the ``mppi`` method's settings.
        labels: how this profile's tables name a method whose label differs from the registry's.
    """

    name: str
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    integral_feedback: bool = True
    time_sup: str = "smooth"
    cold_start: str = "trim"
    retry_from_preplan: bool = True
    knot_period_s: float | None = None
    mppi: MppiConfig = field(default_factory=lambda: MppiConfig(samples=64, horizon=100))
    labels: tuple[tuple[str, str], ...] = ()

    def gains(self, gains: FeedbackGains | None) -> FeedbackGains | None:
        """A method's feedback gains in this profile (the PD part alone without ``integral_feedback``)."""
        if gains is None or self.integral_feedback or not gains.has_integral:
            return gains
        return FeedbackGains(gains.kp, gains.kd)

    def ra_saa(self, method: "Method", eps: float, cls=None, **kwargs) -> RaSaa:
        """An RA-SAA(+FB) controller of ``method`` in this profile (``cls``: ``RaSaa`` or a subclass)."""
        gains = self.gains(method.gains)
        config = kwargs.pop("config", None) or SaaConfig(gains=gains)
        config = dataclasses.replace(config, gains=gains, time_sup=self.time_sup)
        return (cls or RaSaa)(gains, eps, config=config, name=method.name, noise=self.noise,
                              cold_start=self.cold_start, retry_from_preplan=self.retry_from_preplan,
                              knot_period_s=self.knot_period_s, **kwargs)

    def ra_saa_3d(self, method: "Method", eps: float) -> RaSaa3d:
        """The 3D RA-SAA(+FB) controller of ``method`` in this profile: its gains (lifted to six joints by
        the law), noise and ``sup_t``; the problem's other settings are ``SaaConfig``'s defaults."""
        gains = self.gains(method.gains)
        return RaSaa3d(gains, eps, config=SaaConfig(gains=gains, time_sup=self.time_sup), name=method.name,
                       noise=self.noise)


PROFILES: dict[str, Profile] = {p.name: p for p in (
    Profile("project"),
    Profile("authors", noise=NoiseConfig.authors(), integral_feedback=False, time_sup="exact",
            cold_start="open-water-preplan", retry_from_preplan=False, knot_period_s=0.4,
            mppi=MppiConfig.authors(), labels=(("mppi", "MPPI (authors, 20×200)"),)),
)}
DEFAULT_PROFILE = "project"


def profile(name: str) -> Profile:
    """The profile called ``name``; a ``ValueError`` naming the valid ones otherwise."""
    try:
        return PROFILES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown profile {name!r}; choose from {', '.join(PROFILES)}") from None


@dataclass(frozen=True)
class Method:
    """One method of the comparison.

    Attributes:
        name: the key used on the command line, in parameters and in cell files.
        label: how figures and tables name it.
        make: ``make(eps, profile) -> Controller``, a fresh controller for the campaign
            (batched over plants) and the method node, in a :class:`Profile`.
        gains: PD gains of its feedback if it plans, else ``None`` (the ``project`` profile's;
            :meth:`Profile.gains` gives another profile's).
        publishes_plan: online it is a planner publishing plans (else a controller node).
        in_campaign: part of the default comparison (the paper's four).
        models_water: told of a current or waves, it plans in them (RA-SAA(+FB)); the others
            fly in them unaware (A*+PID+CBF and MPPI model still water; ``ra-saa-fb-blind``
            is the ablation).
        make_3d: ``make_3d(eps, profile) -> Controller`` on the 3D model (:mod:`uuv_sim.model3d`,
            ``reset(scene, n, rng)`` with a :class:`~uuv_sim.scene3d.Scene3d`); ``None``: planar only.
    """

    name: str
    label: str
    make: Callable[[float, Profile], Controller]
    gains: FeedbackGains | None = None
    publishes_plan: bool = False
    in_campaign: bool = True
    models_water: bool = True
    make_3d: Callable[[float, Profile], Controller] | None = None

    @property
    def models(self) -> tuple[str, ...]:
        """The model kinds it flies (:data:`MODEL_KINDS`)."""
        return MODEL_KINDS if self.make_3d is not None else MODEL_KINDS[:1]


MODEL_KINDS = ("planar", "3d")  # the paper's model, and uuv_sim.model3d
REGISTRY: dict[str, Method] = {}
DEFAULT = "ra-saa-fb"  # the paper's method: the default mission's, and the campaign's reference


def register(method: Method) -> Method:
    REGISTRY[method.name] = method
    return method


_FB_GAINS = FeedbackGains(ki=(400.0, 400.0, 400.0, 0.0), integral_error_clip=0.2)


def _planning(name: str, label: str, gains: FeedbackGains, cls=None, flies_3d: bool = False, **options) -> Method:
    """A method that solves the SAA problem (RA-SAA(+FB) and its variants); ``options``: the
    :class:`Method` fields, and ``config``, ``models_water``, ``certify`` of its controller;
    ``flies_3d``: it also flies the 3D model (:meth:`Profile.ra_saa_3d`)."""
    fields = {k: options.pop(k) for k in ("publishes_plan", "in_campaign") if k in options}
    if flies_3d:
        fields["make_3d"] = lambda eps, prof: prof.ra_saa_3d(REGISTRY[name], eps)
    if "models_water" in options:
        fields["models_water"] = options["models_water"]
    return register(Method(name, label, lambda eps, prof: prof.ra_saa(REGISTRY[name], eps, cls, **options),
                           gains, **fields))


_planning("ra-saa-fb", "RA-SAA+FB", _FB_GAINS, publishes_plan=True, flies_3d=True)
_planning("ra-saa", "RA-SAA", FeedbackGains.open_loop(), publishes_plan=True, flies_3d=True)
register(Method("astar-pid-cbf", "A*+PID+CBF", lambda eps, prof: AStarPidCbf(AStarCbfConfig.authors()),
                models_water=False, make_3d=lambda eps, prof: AStarPidCbf3d(AStarCbfConfig.authors())))
register(Method("mppi", "MPPI (64×100)", lambda eps, prof: Mppi(prof.mppi), models_water=False,
                make_3d=lambda eps, prof: Mppi3d(prof.mppi)))
register(Method("mppi-authors", "MPPI (authors, 20×200)", lambda eps, prof: Mppi(MppiConfig.authors()),
                in_campaign=False, models_water=False, make_3d=lambda eps, prof: Mppi3d(MppiConfig.authors())))
register(Method("astar-pid-cbf-tuned", "A*+PID+CBF (min-jerk, slack)",
                lambda eps, prof: AStarPidCbf(AStarCbfConfig.tuned()), in_campaign=False, models_water=False))
_planning("ra-saa-fb-blind", "RA-SAA+FB blind to the water", _FB_GAINS, publishes_plan=True, in_campaign=False,
          models_water=False)
_planning("ra-saa-fb-ground-sqp", "RA-SAA+FB, arrival over the ground, SQP", _FB_GAINS, in_campaign=False,
          config=SaaConfig(solver="sqp", terminal=TerminalConfig(water_speed="ground")))  # the water campaign's candidate (docs/environment.md)
_planning("ra-saa-fb-online", "RA-SAA+FB online (1 Hz)", _FB_GAINS, RaSaaOnline, in_campaign=False)
_planning("ra-saa-fb-certified", "RA-SAA+FB online, certified", _FB_GAINS, RaSaaOnline, in_campaign=False,
          certify=CertifyConfig())  # rounds alone: reproducible cells


def get(name: str) -> Method:
    """The method called ``name``; a ``ValueError`` naming the valid ones otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown method {name!r}; choose from {', '.join(REGISTRY)}") from None


def names(campaign_only: bool = False, planning_only: bool = False) -> tuple[str, ...]:
    return tuple(m.name for m in REGISTRY.values()
                 if (m.in_campaign or not campaign_only) and (m.publishes_plan or not planning_only))


def label(name: str, profile_name: str = DEFAULT_PROFILE) -> str:
    """How tables and figures name method ``name`` (in the profile called ``profile_name``)."""
    own = dict(PROFILES[profile_name].labels) if profile_name in PROFILES else {}
    return own.get(name) or (REGISTRY[name].label if name in REGISTRY else name)


def make_controller(name: str, eps: float, profile_name: str = DEFAULT_PROFILE, model: str = "planar") -> Controller:
    """A fresh controller for method ``name`` in the profile called ``profile_name``, on the ``model``
    kind (:data:`MODEL_KINDS`); a ``ValueError`` names the methods that fly it otherwise."""
    method = get(name)
    if model not in MODEL_KINDS:
        raise ValueError(f"unknown model kind {model!r}; choose from {', '.join(MODEL_KINDS)}")
    if model not in method.models:
        flying = ", ".join(m.name for m in REGISTRY.values() if model in m.models)
        raise ValueError(f"{name} flies the {' and '.join(method.models)} model only; in {model}: {flying}")
    return (method.make if model == "planar" else method.make_3d)(eps, profile(profile_name))


def gains(name: str, profile_name: str = DEFAULT_PROFILE) -> FeedbackGains | None:
    """Method ``name``'s feedback gains in the profile called ``profile_name``."""
    return profile(profile_name).gains(get(name).gains)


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
