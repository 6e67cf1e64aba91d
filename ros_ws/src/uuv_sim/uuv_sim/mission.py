"""The mission: what every node of the graph builds from, described once.

A :class:`Mission` is the scenario (start, target, arrival time, obstacle
prior), the model and its uncertainty, the method and its feedback gains,
and the terminal settings. The node that owns it (``uuv_mission_node``)
publishes it latched on ``/uuv/mission``; the simulator, the planner, the
feedback and the method node build everything from it, so there is one copy
of the scenario and one of the gains in a running graph.

Its dictionary form (:meth:`Mission.to_dict`, :func:`mission_from_dict`) is
both the wire format (JSON in a ``std_msgs/String``) and the format of the
mission YAML files a user writes; unknown keys are refused, missing ones
take the defaults of docs/design.md. Which gains a method flies with is the registry's
business (``uuv_planner.methods``), so this layer takes them as given.

A mission goes on in *legs*: a new goal accepted on a running graph is a
new leg from where the vehicle is. ``scenario.t_f_s`` is the arrival time on
the simulation clock (the first leg starts at 0, so it is also its horizon).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

from uuv_msgs_py.layout import N_JOINT, N_JOINT_3D

from .environment import Environment, EnvironmentUncertainty
from .model import ModelParams
from .model3d import ModelParams3d
from .scenario import Scenario, clearance_m, generate
from .scene3d import Scene3d, Seabed, clearance_3d, horizon_3d_s
from .uncertainty import PAPER_ALPHA, NoiseConfig, ObstacleUncertainty, check_alpha


TERMINAL_FORMS = ("authors", "paper-squared")
# the frame of the terminal speed in water (TerminalConfig.water_speed)
WATER_SPEEDS = ("ground", "vessel")


#: bounds of a mission's dictionary form: it travels whole in every /uuv/mission message
MAX_OBSTACLES = 64
MAX_NAME_CHARS = 200
#: the longest leg [s]: the planner's horizon is the leg (10 km away was 20 002 s, and froze lockstep);
#: a longer transit is several goals
MAX_LEG_S = 120.0
#: the longest dwell a simulator keeps station after a leg's t_f [s] (``SimNodeConfig.dwell_s``'s range)
MAX_DWELL_S = 600.0
#: the models a mission may fly (``Mission.model_kind``): the paper's planar one and uuv_sim.model3d's
MODEL_KINDS = ("planar", "3d")


@dataclass(frozen=True)
class TerminalConfig:
    """What "arrived" means to the planner (docs/design.md §3), in one of two forms.

    * ``authors`` (the default; the authors' code, ``planning.m``): the mean
      distance ``mean_i |y_i(t_f) - y_d| <= delta_m``, the mean terminal speed
      ``mean_i |dy_i/dt(t_f)| <= delta_v_m_s``, and *every* sample ends below
      ``min_final_depth_m``; ``y = (x, d, X)``.
    * ``paper-squared`` (the paper's printed equation): the mean squared error
      ``mean_i |y_i(t_f) - y_d|² <= delta_m2``, and the nominal ends below
      ``min_final_depth_m``.

    Attributes:
        form: ``authors`` or ``paper-squared``.
        delta_m: ``authors``: bound on the mean terminal distance over the samples [m].
        delta_v_m_s: ``authors``: bound on the mean terminal speed over the samples [m/s].
        delta_m2: ``paper-squared``: bound on the mean squared terminal error [m²].
        min_final_depth_m: the UUV ends below this depth [m].
        seabed_depth_m: the sea floor: a CVaR constraint for the planner, and
            no goal may lie below it [m].
        water_speed: in water, the velocity the speed bound reads (a planner with currents and
            waves; still water reads ``dy/dt``): ``vessel`` (the default), relative to its vessel,
            ``(dx/dt - dX/dt, dd/dt)``; ``ground``, the UUV's over the ground, ``(dx/dt, dd/dt)``
            without the heave: the UUV holding still at its target while the vessel above surges
            with the wave. A tethered UUV cannot follow a surge of +-0.3 m/s at the wave's period;
            with ``ground`` and the SQP far fewer first solves in 0.2 m waves end infeasible
            (docs/environment.md, "Arrival in waves").
    """

    form: str = "authors"
    delta_m: float = 0.3
    delta_v_m_s: float = 0.3
    delta_m2: float = 0.3
    min_final_depth_m: float = 0.01
    seabed_depth_m: float = 20.0
    water_speed: str = "vessel"

    def __post_init__(self) -> None:
        if self.form not in TERMINAL_FORMS:
            raise ValueError(f"terminal.form must be one of {', '.join(TERMINAL_FORMS)}, got {self.form!r}")
        if self.water_speed not in WATER_SPEEDS:
            raise ValueError(f"terminal.water_speed must be one of {', '.join(WATER_SPEEDS)}, "
                             f"got {self.water_speed!r}")
        for name in ("delta_m", "delta_v_m_s", "delta_m2"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"terminal.{name} must be positive, got {value}")
        if not (math.isfinite(self.min_final_depth_m) and self.min_final_depth_m >= 0.0):
            raise ValueError(f"terminal.min_final_depth_m must be >= 0, got {self.min_final_depth_m}")
        if not (math.isfinite(self.seabed_depth_m) and self.seabed_depth_m > self.min_final_depth_m):
            raise ValueError(f"terminal.seabed_depth_m must be deeper than min_final_depth_m, got {self.seabed_depth_m}")


MISSION_TERMINAL = TerminalConfig(delta_m=0.2)
"""A mission's arrival: the authors' form with the mean distance bound tightened from 0.3 m to
0.2 m. The UUV keeps station at the target after ``t_f``, so whatever of the bound the plan
uses is distance it travels in the dwell: at 0.3 m the energy-optimal plans end 0.07–0.14 m from
the target in ``(x, d)`` (default mission, plant seeds 1–5). The campaign and ``plan.py`` keep the
authors' 0.3 m: they reproduce the paper."""


@dataclass(frozen=True)
class FeedbackGains:
    """Diagonal PID gains of the feedback the method flies with (paper Table 2, plus an integral).

    The law that uses them is :class:`uuv_feedback.law.FeedbackLaw`; the
    gains live here, with the mission that names them. With ``ki = 0`` (the
    default) the law is the paper's saturated PD.

    Attributes:
        kp: proportional gains per joint ``(theta, r, l, X)`` [N/rad for theta, N/m for r, l, X]; the 3D
            model's six joints add ``(phi, Y)`` (:meth:`in_3d`).
        kd: derivative gains per joint [N·s/rad, N·s/m].
        ki: integral gains per joint [N/(rad·s), N/(m·s)]: the integral force
            ``F_I`` grows at ``ki * e`` and takes up a steady offset the PD
            leaves (a true plant heavier or lighter than the expected model).
        integral_error_clip: the joint error is clipped to this before it is
            integrated, so a transient is the PD's to take out [rad or m].
        integral_limit_fraction: ``|F_I|`` stays within this fraction of each
            actuator's bound (no wind-up) [-].
    """

    kp: tuple[float, float, float, float] = (800.0, 800.0, 800.0, 800.0)
    kd: tuple[float, float, float, float] = (80.0, 80.0, 80.0, 80.0)
    ki: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    integral_error_clip: float = 0.1
    integral_limit_fraction: float = 0.25

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "ki"):
            gains = getattr(self, name)
            if (not isinstance(gains, (tuple, list)) or len(gains) not in (N_JOINT, N_JOINT_3D)
                    or len(gains) != len(self.kp)
                    or not all(isinstance(g, numbers.Real) and not isinstance(g, bool)
                               and math.isfinite(g) and g >= 0.0 for g in gains)):
                raise ValueError(f"FeedbackGains.{name} must be {N_JOINT} (or, in 3D, {N_JOINT_3D}) finite gains "
                                 f">= 0, as many as kp, got {gains}")
            object.__setattr__(self, name, tuple(float(g) for g in gains))
        clip, limit = self.integral_error_clip, self.integral_limit_fraction
        if not (isinstance(clip, numbers.Real) and math.isfinite(clip) and clip > 0.0):
            raise ValueError(f"FeedbackGains.integral_error_clip must be positive [rad or m], got {clip!r}")
        if not (isinstance(limit, numbers.Real) and 0.0 <= limit <= 1.0):
            raise ValueError(f"FeedbackGains.integral_limit_fraction must be in [0, 1], got {limit!r}")
        object.__setattr__(self, "integral_error_clip", float(clip))
        object.__setattr__(self, "integral_limit_fraction", float(limit))

    @property
    def joints(self) -> int:
        """4 for the planar model's joints, 6 for the 3D model's."""
        return len(self.kp)

    def in_3d(self) -> FeedbackGains:
        """The gains on the 3D model's six joints: the out-of-plane swing ``phi`` takes the swing's
        ``theta`` gains (its integral too), the vessel's sway ``Y`` its surge's ``X`` (no integral, where
        ``X`` has none). 3D gains are returned as they are."""
        if self.joints == N_JOINT_3D:
            return self
        lift = (lambda g: (*g, g[0], g[3]))
        return dataclasses.replace(self, kp=lift(self.kp), kd=lift(self.kd), ki=lift(self.ki))

    @staticmethod
    def open_loop() -> FeedbackGains:
        """``K = 0``: the plan is applied as it is (RA-SAA)."""
        return FeedbackGains((0.0,) * N_JOINT, (0.0,) * N_JOINT)

    @property
    def is_open_loop(self) -> bool:
        return not any(self.kp) and not any(self.kd) and not self.has_integral

    @property
    def has_integral(self) -> bool:
        """The law carries an integral state (some ``ki > 0`` with room to act)."""
        return any(self.ki) and self.integral_limit_fraction > 0.0


@dataclass(frozen=True)
class Mission:
    """One mission leg, validated (a ``ValueError`` says what is wrong).

    Attributes:
        scenario: start, target, arrival time ``t_f_s`` [s, sim clock] and obstacle prior: a
            :class:`~uuv_sim.scenario.Scenario`, or in 3D a :class:`~uuv_sim.scene3d.Scene3d`.
        method: a method name of the registry (``uuv_planner.methods``).
        gains: the PD gains of its feedback (zero: open loop).
        eps: relative uncertainty of the model parameters [-].
        alpha: the CVaR level of the collision constraint a planner solves for this mission: the
            mean of its worst ``alpha`` share of samples must clear the obstacles (the paper's 0.02) [-].
        model: nominal physical parameters.
        noise: process and sensing noise.
        obstacle_uncertainty: how wrong the obstacle prior may be.
        environment: the estimated current and wave (:class:`~uuv_sim.environment.Environment`);
            the simulator draws the plant's true water around it, a planner that models water
            samples around it. ``None``: still water, the paper's.
        environment_uncertainty: how the true water may differ from ``environment``.
        terminal: arrival settings and the seabed (default :data:`MISSION_TERMINAL`; a file's
            ``terminal`` keys change it key by key).
        leg: 0 for the mission as started, +1 for each goal accepted since.
        start_s: when the leg starts from ``scenario.start_y`` [s, sim clock].
        name: a label for logs and figures.
        model_kind: ``planar`` (the paper's model, the default) or ``3d`` (:mod:`uuv_sim.model3d`: the
            scenario is a ``Scene3d``, ``model`` the parameters it shares with the planar model, its
            out-of-plane axes at their planar counterparts' values; still water only). Left out of the
            dictionary form when planar, so a planar mission's wire form is as it was.
    """

    scenario: Scenario
    method: str
    gains: FeedbackGains = field(default_factory=FeedbackGains)
    eps: float = 0.2
    alpha: float = PAPER_ALPHA
    model: ModelParams = field(default_factory=ModelParams)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    obstacle_uncertainty: ObstacleUncertainty = field(default_factory=ObstacleUncertainty)
    environment: Environment | None = None
    environment_uncertainty: EnvironmentUncertainty = field(default_factory=EnvironmentUncertainty)
    terminal: TerminalConfig = MISSION_TERMINAL
    leg: int = 0
    start_s: float = 0.0
    name: str = ""
    model_kind: str = "planar"

    @property
    def params(self) -> ModelParams | ModelParams3d:
        """The model's parameters as its kind reads them (``ModelParams3d`` around ``model`` in 3D)."""
        return ModelParams3d(planar=self.model) if self.model_kind == "3d" else self.model

    def __post_init__(self) -> None:
        if self.model_kind not in MODEL_KINDS:
            raise ValueError(f"model_kind must be one of {', '.join(MODEL_KINDS)}, got {self.model_kind!r}")
        three_d = self.model_kind == "3d"
        kind = Scene3d if three_d else Scenario
        if not isinstance(self.scenario, kind):
            raise ValueError(f"a {self.model_kind} mission's scenario is a {kind.__name__}, got "
                             f"{type(self.scenario).__name__}")
        if not isinstance(self.method, str) or not self.method:
            raise ValueError(f"method must be a method name, got {self.method!r}")
        if not (isinstance(self.eps, (int, float)) and 0.0 <= self.eps < 1.0):
            raise ValueError(f"eps must be in [0, 1), got {self.eps}")
        check_alpha(self.alpha)
        joints = (N_JOINT, N_JOINT_3D) if three_d else (N_JOINT,)
        if not isinstance(self.gains, FeedbackGains) or self.gains.joints not in joints:
            raise ValueError(f"gains: a {self.model_kind} mission's model has "
                             f"{' or '.join(str(j) for j in joints)} gains per term, got {self.gains!r}")
        if self.noise.sensing_relative:  # the sensor cannot know the error the feedback will form
            raise ValueError("noise.sensing_relative scales the feedback's tracking error: a campaign setting "
                             "(the authors' profile); a mission's simulator adds its sensing noise to the state")
        if self.environment is not None and not isinstance(self.environment, Environment):
            raise ValueError(f"environment must be an Environment or None, got {self.environment!r}")
        if three_d and self.environment is not None:
            raise ValueError("the 3D model flies still water only: environment must be null")
        if not isinstance(self.name, str) or len(self.name) > MAX_NAME_CHARS:
            raise ValueError(f"name must be a string of at most {MAX_NAME_CHARS} characters, got "
                             f"{type(self.name).__name__} of {len(str(self.name))}")
        if not isinstance(self.leg, int) or isinstance(self.leg, bool) or not 0 <= self.leg < 2**31:
            raise ValueError(f"leg must be an integer in [0, 2^31), got {self.leg!r}")
        if not (isinstance(self.start_s, (int, float)) and 0.0 <= self.start_s < self.scenario.t_f_s):
            raise ValueError(f"start_s must be in [0, t_f_s = {self.scenario.t_f_s}), got {self.start_s}")
        if self.scenario.t_f_s - self.start_s > MAX_LEG_S:
            raise ValueError(f"a leg of {self.scenario.t_f_s - self.start_s:g} s, at most {MAX_LEG_S:g} s: the "
                             "planner's horizon is the leg; reach a far target through nearer goals")
        if three_d:
            self._check_goal_3d()
            return
        reason = goal_problem(self.scenario.target_y, self.scenario.obstacles, self.terminal, self.model)
        if reason:
            raise ValueError(f"target {reason}")
        reason = leg_problem(self.scenario.start_y, self.scenario.target_y, self.scenario.t_f_s - self.start_s,
                             self.model)
        if reason:
            raise ValueError(reason)
        for ob in self.scenario.obstacles:
            if clearance_m(self.scenario.start_y[:2], ob) <= 0.0:
                raise ValueError(f"start {tuple(self.scenario.start_y[:2])} is inside the obstacle {ob}")

    def _check_goal_3d(self) -> None:
        """A 3D mission's goal and leg (the scene itself refuses a start inside an obstacle)."""
        scene = self.scenario
        if len(scene.spheres) + len(scene.piles) > MAX_OBSTACLES:
            raise ValueError(f"scenario: {len(scene.spheres) + len(scene.piles)} obstacles, at most {MAX_OBSTACLES}")
        reason = goal_problem_3d(scene.target_y, scene, self.terminal, self.model)
        if reason:
            raise ValueError(f"target {reason}")
        reason = leg_problem_3d(scene.start_y, scene.target_y, scene.t_f_s - self.start_s, self.model)
        if reason:
            raise ValueError(reason)

    def to_dict(self) -> dict:
        """The wire and file form (plain lists and numbers; :func:`mission_from_dict` inverts it)."""
        form = _plain(dataclasses.asdict(self))
        if self.model_kind == "planar":
            del form["model_kind"]
        return form

    def with_goal(self, start_y, target_y, t_now_s: float, t_f_s: float | None = None) -> Mission:
        """The next leg: from ``start_y`` at ``t_now_s`` to ``target_y``, arriving at ``t_f_s``.

        Without ``t_f_s`` the leg takes the docs/design.md §2 horizon for its distance.
        """
        from .scenario import horizon_s

        target = tuple(float(v) for v in target_y)
        start = tuple(float(v) for v in start_y)
        three_d = self.model_kind == "3d"
        if t_f_s is not None:
            arrive = float(t_f_s)
        else:
            arrive = t_now_s + (horizon_3d_s(start, target) if three_d else horizon_s(start_y, target))
        if not arrive > t_now_s:
            raise ValueError(f"arrival time {arrive} s is not after now ({t_now_s} s)")
        if three_d:
            scenario = dataclasses.replace(self.scenario, start_y=start, target_y=target, t_f_s=arrive)
        else:
            scenario = Scenario(start, target, arrive, self.scenario.obstacles)
        return dataclasses.replace(self, scenario=scenario, leg=self.leg + 1, start_s=float(t_now_s))


def state_window_s(mission: Mission) -> tuple[float, float]:
    """The stamps a state of ``mission``'s graph can carry [s, sim clock]: from 0 to the last leg's
    ``t_f`` and the longest dwell. Every node that takes state refuses the others
    (:meth:`uuv_msgs_py.types.StampGuard.limit_to`)."""
    return 0.0, mission.scenario.t_f_s + MAX_DWELL_S


def goal_problem(target_y, obstacles, terminal: TerminalConfig = TerminalConfig(),
                 params: ModelParams = ModelParams()) -> str:
    """Why ``target_y`` cannot be a goal ('' if it can): not finite, above the surface,
    below the seabed, farther from its vessel than the tether reaches (``params.max_tether_m``)
    or inside an obstacle of the prior."""
    target, reason = _reachable(target_y, "x, d, X", 1, lambda t: math.hypot(t[0] - t[2], t[1]), terminal, params)
    if reason:
        return reason
    for ob in obstacles:
        if clearance_m(target[:2], ob) <= 0.0:
            return f"{target[:2]} is inside the obstacle {tuple(ob)}"
    return ""


def _reachable(target_y, names: str, depth_index: int, tether_m, terminal: TerminalConfig,
               params: ModelParams) -> tuple[tuple, str]:
    """``(target, '')``, or ``(None, why)`` when ``target_y`` (the numbers ``names``) is not finite, at or
    above the surface, at or below the terminal's seabed, or ``tether_m(target)`` beyond the tether."""
    n = len(names.split(", "))
    try:
        target = tuple(float(v) for v in target_y)
    except (TypeError, ValueError):
        return None, f"must be {n} numbers ({names}), got {target_y!r}"
    if len(target) != n or not all(math.isfinite(v) for v in target):
        return None, f"must be {n} finite numbers ({names}), got {target}"
    depth = target[depth_index]
    if depth <= 0.0:
        return None, f"depth {depth} m is at or above the surface"
    if depth >= terminal.seabed_depth_m:
        return None, f"depth {depth} m is at or below the seabed ({terminal.seabed_depth_m} m)"
    tether = tether_m(target)
    if tether > params.max_tether_m:
        return None, (f"{target} is {tether:.2f} m from its vessel, farther than the tether reaches "
                      f"(max_tether_m {params.max_tether_m:g} m)")
    return target, ""


def leg_problem(start_y, target_y, duration_s: float, params: ModelParams = ModelParams()) -> str:
    """Why no vehicle of ``params`` can go from ``start_y`` to ``target_y`` in ``duration_s`` ('' if
    it may): the vessel at its top speed, the UUV at the vessel's and its own relative top speed
    (:meth:`~uuv_sim.model.ModelParams.top_speeds_m_s`, a lower bound on the time, so a goal this
    refuses is out of reach at the actuators' limits)."""
    vessel, relative = params.top_speeds_m_s()
    (x0, d0, X0), (xd, dd, Xd) = start_y, target_y
    needed = max(abs(Xd - X0) / vessel, math.hypot(xd - x0, dd - d0) / (vessel + relative))
    if needed > duration_s:
        return (f"the goal {tuple(target_y)} is out of reach in a leg of {duration_s:g} s: at the actuators' "
                f"limits it needs at least {needed:.1f} s (vessel {vessel:.2f} m/s, UUV {relative:.2f} m/s "
                f"relative to it)")
    return ""


def goal_problem_3d(target_y, scene: Scene3d, terminal: TerminalConfig = TerminalConfig(),
                    params: ModelParams = ModelParams()) -> str:
    """:func:`goal_problem` of a 3D target ``(x, y, d, X, Y)`` in ``scene`` ('' if it can be a goal): not
    finite, at or above the surface, below the flat seabed of ``terminal``, farther from its vessel
    than the tether reaches, or inside an obstacle or the scene's seabed."""
    target, reason = _reachable(target_y, "x, y, d, X, Y", 2,
                                lambda t: math.sqrt((t[0] - t[3]) ** 2 + (t[1] - t[4]) ** 2 + t[2] * t[2]),
                                terminal, params)
    if reason:
        return reason
    if clearance_3d(target[:3], scene) <= 0.0:
        return f"{target[:3]} is inside an obstacle or the seabed"
    return ""


def leg_problem_3d(start_y, target_y, duration_s: float, params: ModelParams = ModelParams()) -> str:
    """:func:`leg_problem` of a 3D leg: the same bound on horizontal distances."""
    vessel, relative = params.top_speeds_m_s()
    (x0, y0, d0, X0, Y0), (xd, yd, dd, Xd, Yd) = start_y, target_y
    needed = max(math.hypot(Xd - X0, Yd - Y0) / vessel,
                 math.sqrt((xd - x0) ** 2 + (yd - y0) ** 2 + (dd - d0) ** 2) / (vessel + relative))
    if needed > duration_s:
        return (f"the goal {tuple(target_y)} is out of reach in a leg of {duration_s:g} s: at the actuators' "
                f"limits it needs at least {needed:.1f} s")
    return ""


def seeded_mission(seed: int, method: str, gains: FeedbackGains, eps: float = 0.2, **overrides) -> Mission:
    """The mission of the generator (docs/design.md §2)'s scenario ``seed``."""
    return Mission(generate(seed), method, gains, eps, name=f"seed {seed}", **overrides)


# -- dictionary form ---------------------------------------------------------------------------
_NESTED = {"model": ModelParams, "noise": NoiseConfig, "obstacle_uncertainty": ObstacleUncertainty,
           "terminal": TerminalConfig, "environment": Environment, "environment_uncertainty": EnvironmentUncertainty}
_BASES = {"terminal": MISSION_TERMINAL}  # a file's keys change these key by key, not the classes' defaults
_SCENARIO_KEYS = ("start_y", "target_y", "t_f_s", "obstacles", "seed")
_SCENE_3D_KEYS = ("start_y", "target_y", "t_f_s", "spheres", "piles", "seabed", "seed")


def mission_from_dict(data, default_gains=None) -> Mission:
    """A :class:`Mission` from its dictionary form; a ``ValueError`` names any bad or unknown key.

    ``scenario`` is either ``{seed: N}`` (the generator's scenario N) or
    ``{start_y, target_y, obstacles[, t_f_s]}`` (without ``t_f_s``: the
    docs/design.md §2 horizon). With ``model_kind: 3d`` it is ``{start_y, target_y, spheres, piles,
    seabed[, t_f_s]}`` (docs/model3d.md, "Missions in 3D"). ``gains`` may be left out when
    ``default_gains(method)`` is given (the registry's :class:`FeedbackGains` of the method).
    """
    if not isinstance(data, dict):
        raise ValueError(f"a mission is a mapping of keys, got {type(data).__name__}")
    allowed = {f.name for f in dataclasses.fields(Mission)}
    _refuse_unknown("mission", data, allowed)
    for required in ("scenario", "method"):
        if required not in data:
            raise ValueError(f"mission: '{required}' is required")
    method = data["method"]
    if "gains" in data:
        gains = _build(FeedbackGains, data["gains"], "gains")
    elif default_gains is not None:
        gains = default_gains(method)
    else:
        raise ValueError("mission: 'gains' is required (no method registry to take them from)")
    if isinstance(data.get("terminal"), str):  # ``terminal: paper-squared``: the form, with its defaults
        data = {**data, "terminal": {"form": data["terminal"]}}
    kwargs = {name: _build(cls, data[name], name, _BASES.get(name)) for name, cls in _NESTED.items()
              if data.get(name) is not None}  # environment: null is still water
    for key in ("eps", "alpha", "leg", "start_s", "name", "model_kind"):
        if key in data:
            kwargs[key] = data[key]
    kind = data.get("model_kind", "planar")
    if not isinstance(kind, str) or kind not in MODEL_KINDS:
        raise ValueError(f"model_kind must be one of {', '.join(MODEL_KINDS)}, got {kind!r}")
    scene = _scene_3d(data["scenario"]) if kind == "3d" else _scenario(data["scenario"])
    return Mission(scene, method, gains, **kwargs)


def for_graph(mission: Mission) -> Mission:
    """``mission`` if the running graph flies it: its nodes fly planar missions, and a 3D one is refused
    with the reason (it flies in the campaign's closed loop, ``scripts/evaluate.py --model 3d``)."""
    if mission.model_kind != "planar":
        raise ValueError("a 3D mission (model_kind 3d): the graph's nodes fly planar missions; 3D flies in the "
                         "campaign's closed loop (scripts/evaluate.py --model 3d, docs/model3d.md)")
    return mission


def mission_for_graph(data) -> Mission:
    """:func:`mission_from_dict` for a node of the running graph (:func:`for_graph`)."""
    return for_graph(mission_from_dict(data))


def _scene_3d(data) -> Scene3d:
    if not isinstance(data, dict):
        raise ValueError(f"scenario is a mapping, got {type(data).__name__}")
    _refuse_unknown("scenario", data, set(_SCENE_3D_KEYS))
    for required in ("start_y", "target_y"):
        if required not in data:
            raise ValueError(f"scenario: '{required}' is required")
    start, target = (_numbers(data[k], f"scenario.{k}", 5) for k in ("start_y", "target_y"))
    rows = {}
    for key, width, what in (("spheres", 4, "[x, y, d, radius]"), ("piles", 3, "[x, y, radius]")):
        value = data.get(key, [])
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"scenario.{key} is a list of {what}, got {str(value)[:80]!r}")
        if len(value) > MAX_OBSTACLES:
            raise ValueError(f"scenario.{key}: {len(value)} obstacles, at most {MAX_OBSTACLES}")
        rows[key] = tuple(_numbers(row, f"scenario.{key}[]", width) for row in value)
    seabed = Seabed()
    if "seabed" in data:
        seabed = None if data["seabed"] is None else _build(Seabed, data["seabed"], "scenario.seabed")
    t_f = (_numbers([data["t_f_s"]], "scenario.t_f_s", 1)[0] if "t_f_s" in data else horizon_3d_s(start, target))
    seed = data.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise ValueError(f"scenario.seed must be an integer, got {seed!r}")
    return Scene3d(start, target, t_f, rows["spheres"], rows["piles"], seabed, seed)


def _scenario(data) -> Scenario:
    if not isinstance(data, dict):
        raise ValueError(f"scenario is a mapping, got {type(data).__name__}")
    _refuse_unknown("scenario", data, set(_SCENARIO_KEYS))
    if set(data) <= {"seed"} and "seed" in data:
        seed = data["seed"]
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise ValueError(f"scenario.seed must be an integer, got {seed!r}")
        return generate(seed)
    for required in ("start_y", "target_y"):
        if required not in data:
            raise ValueError(f"scenario: '{required}' is required (or give only 'seed')")
    start, target = (_numbers(data[k], f"scenario.{k}", 3) for k in ("start_y", "target_y"))
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, (list, tuple)):
        raise ValueError(f"scenario.obstacles is a list of [x, d, radius], got {str(obstacles)[:80]!r}")
    if len(obstacles) > MAX_OBSTACLES:
        raise ValueError(f"scenario.obstacles: {len(obstacles)} obstacles, at most {MAX_OBSTACLES}")
    obstacles = tuple(_numbers(ob, "scenario.obstacles[]", 3) for ob in obstacles)
    if "t_f_s" in data:
        t_f = _numbers([data["t_f_s"]], "scenario.t_f_s", 1)[0]
    else:
        from .scenario import horizon_s

        t_f = horizon_s(start, target)
    seed = data.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise ValueError(f"scenario.seed must be an integer, got {seed!r}")
    return Scenario(start, target, t_f, obstacles, seed)


def _numbers(value, where: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise ValueError(f"{where} must be {n} numbers, got {value!r}")
    out = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{where} must be finite, got {out}")
    return out


def _build(cls, data, where: str, base=None):
    if not isinstance(data, dict):
        raise ValueError(f"{where} is a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _refuse_unknown(where, data, set(fields))
    kwargs = {}
    for key, value in data.items():
        if isinstance(value, list):
            value = tuple(value)
        if isinstance(fields[key].default, str):  # a named option (terminal.form)
            if not isinstance(value, str):
                raise ValueError(f"{where}.{key} must be a name, got {value!r}")
        elif isinstance(fields[key].default, bool):  # a switch (environment_uncertainty.phase_known)
            if not isinstance(value, bool):
                raise ValueError(f"{where}.{key} must be true or false, got {value!r}")
        elif isinstance(value, bool) or not (isinstance(value, (int, float, tuple))):
            raise ValueError(f"{where}.{key} must be a number or a list of numbers, got {value!r}")
        kwargs[key] = value
    try:
        return cls(**kwargs) if base is None else dataclasses.replace(base, **kwargs)
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _refuse_unknown(where: str, data: dict, allowed: set) -> None:
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; valid: {', '.join(sorted(allowed))}")


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
