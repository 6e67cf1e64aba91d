"""The paper's Monte Carlo: locations x sampled plants x eps x methods, resumable, local or on Dask.

A *cell* is (method, eps, location). Every method of a (eps, location) sees
the same sampled plants (parameters and true obstacles) and the same process
and sensing noise: all are drawn from generators seeded by
``(seed, location, eps)``, one stream per purpose. Plants are the hybrid
simulator (RK4 at ``physics_dt_s``), controlled at ``dt_s`` with a
zero-order hold; all plants of a cell run as one numpy batch.

Each finished cell is one JSON file (written atomically by the parent) under
``out/cells/<run>/``, where ``<run>`` names every campaign setting that is not
a cell coordinate (models, seed, steps), so a killed campaign continues where
it stopped and never redoes a cell, and a resumed campaign with other
settings never reuses one. Each file also carries its full key
(:meth:`CampaignConfig.cell_key`: those settings, the cell's coordinates,
the method's gains and the format version), checked on load together with
the shape and finiteness of its metrics; a cell that fails (truncated, empty,
edited, another key) is reported and recomputed. ``scheduler=None`` uses a local process pool;
``scheduler="tcp://..."`` (or a ``dask.distributed.Client``) runs the same
cells on a Dask cluster, with the same numbers.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import logging
import math
import multiprocessing
import os
import resource
import shutil
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uuv_msgs_py.processes import die_with_parent
from uuv_sim.environment import Environment, environment_of
from uuv_sim.plant import HybridPlant, run_plant
from uuv_sim.metrics import run_metrics, signed_clearance
from uuv_sim.model import NUMPY_OPS, ModelParams, heave_map, join, output, output_map
from uuv_sim.scenario import Scenario, generate, load_scenarios
from uuv_sim.simulation import SimConfig, estimate_fraction, perceived_obstacles
from uuv_sim.threads import one_blas_thread
from uuv_sim.uncertainty import PAPER_ALPHA, NoiseConfig, check_alpha, check_eps, measure, sample_models

from .. import methods as methods_registry
from .results import METRICS, PER_PLANT, write_results
from .stats import summary_rows

CELL_FORMAT = 3  # bump when run_cell's numbers change for the same key
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CampaignConfig:
    """Campaign settings.

    Attributes:
        locations: scenario seeds are 0 .. locations - 1 (the generator (docs/design.md §2)).
        models: sampled plants per location (N_model).
        eps: the uncertainty levels.
        methods: method names (``uuv_planner.methods``).
        seed: the campaign's seed (plants and noise).
        dt_s: control step [s]; physics_dt_s: plant RK4 step [s].
        scenarios: a scenario file (:func:`uuv_sim.scenario.load_scenarios`; location k is its
            k-th entry, 0-based); empty: the generator (docs/design.md §2) (location k is seed k).
        dwell_s: run this long past ``t_f`` (RA-SAA(+FB) keep station, the baselines run on);
            the metrics are still taken at ``t_f``, as in the paper, and the dwell's error and
            drift are added [s].
        current_m_s, waves_m: the water of every plant: the mean surface current [m/s]
            and wave amplitude [m] of :func:`environment_of`, around which each plant's own current,
            shear, wave amplitude, frequency and phase are drawn; 0 and 0: still water, the paper's.
        compute_delay_s: the online methods' simulated compute time per replan, in simulated
            seconds so that a cell is reproducible on any machine (``RaSaaOnline``); 0: plans
            apply at once [s].
        alpha: the CVaR level of the methods that solve the SAA problem (``set_alpha``: RA-SAA(+FB)
            offline and online); the paper's 0.02 by default. A sweep is one campaign per level
            (another level is another run name, so no cell of one is taken for the other's) [-].
        profile: the setup of the comparison (:data:`uuv_planner.methods.PROFILES`): the plants'
            noise and every method's settings; ``project`` by default, ``authors`` the authors'
            code's (another profile is another run name).
    """

    locations: int = 2
    models: int = 3
    eps: tuple = (0.2,)
    methods: tuple = field(default_factory=lambda: methods_registry.names(campaign_only=True))
    seed: int = 0
    dt_s: float = 0.05
    physics_dt_s: float = 0.01
    scenarios: str = ""
    dwell_s: float = 0.0
    current_m_s: float = 0.0
    waves_m: float = 0.0
    compute_delay_s: float = 0.0
    alpha: float = PAPER_ALPHA
    profile: str = methods_registry.DEFAULT_PROFILE

    def __post_init__(self) -> None:
        check_alpha(self.alpha)
        methods_registry.profile(self.profile)  # an unknown name is refused with the valid ones
        if not (isinstance(self.dwell_s, (int, float)) and 0.0 <= self.dwell_s <= 600.0):
            raise ValueError(f"dwell_s must be in [0, 600] s, got {self.dwell_s!r}")
        for name, top in (("current_m_s", 1.0), ("waves_m", 1.0), ("compute_delay_s", 60.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= top:
                raise ValueError(f"{name} must be in [0, {top:g}], got {value!r}")
        if self.scenarios:
            available = len(scenarios_of(self.scenarios))
            if isinstance(self.locations, int) and self.locations > available:
                raise ValueError(f"locations ({self.locations}) exceeds the {available} scenarios of {self.scenarios}")
        for name in ("locations", "models"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {self.seed!r}")
        if not self.eps or len(set(self.eps)) != len(self.eps):
            raise ValueError(f"eps must be one or more distinct levels, got {self.eps!r}")
        for e in self.eps:
            check_eps(e)
        if not self.methods or len(set(self.methods)) != len(self.methods):
            raise ValueError(f"methods must be one or more distinct names, got {self.methods!r}")
        for m in self.methods:
            methods_registry.get(m)  # an unknown name is refused with the valid ones
        for name in ("dt_s", "physics_dt_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0.0 < value <= 1.0):
                raise ValueError(f"{name} must be in (0, 1] s, got {value!r}")
        ratio = self.dt_s / self.physics_dt_s
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"dt_s ({self.dt_s}) must be a whole multiple of physics_dt_s ({self.physics_dt_s})")

    def cells(self):
        return [(m, e, loc) for e in self.eps for loc in range(self.locations) for m in self.methods]

    @property
    def scenario_source(self) -> str:
        """Where the locations come from: ``generator``, or the file's name and content hash."""
        if not self.scenarios:
            return "generator"
        return f"{Path(self.scenarios).stem}-{hashlib.sha256(Path(self.scenarios).read_bytes()).hexdigest()[:12]}"

    @property
    def run_name(self) -> str:
        """The folder of this campaign's cells: every setting that is not a cell coordinate."""
        source = "" if not self.scenarios else f"{self.scenario_source}-"
        dwell = "" if not self.dwell_s else f"-dwell{self.dwell_s:g}"
        water = "" if self.environment is None else f"-current{self.current_m_s:g}-waves{self.waves_m:g}"
        delay = "" if not self.compute_delay_s else f"-delay{self.compute_delay_s:g}"
        alpha = "" if self.alpha == PAPER_ALPHA else f"-alpha{self.alpha:g}"
        profile = "" if self.profile == methods_registry.DEFAULT_PROFILE else f"-{self.profile}"
        return (f"{source}models{self.models}-seed{self.seed}-dt{self.dt_s:g}-physdt{self.physics_dt_s:g}{dwell}"
                f"{water}{delay}{alpha}{profile}-v{CELL_FORMAT}")

    @property
    def environment(self):
        """The cells' mean water (:func:`environment_of`), ``None`` for still water."""
        return environment_of(self.current_m_s, self.waves_m)

    def cell_key(self, method: str, eps: float, location: int) -> dict:
        """Everything that determines a cell's numbers (stored in the cell, checked on load)."""
        gains = methods_registry.gains(method, self.profile)
        return json.loads(json.dumps({"format": CELL_FORMAT, "scenarios": self.scenario_source,
                                      "method": method, "eps": float(eps), "location": int(location),
                                      **({"dwell_s": self.dwell_s} if self.dwell_s else {}),
                                      **({"current_m_s": self.current_m_s, "waves_m": self.waves_m}
                                         if self.environment is not None else {}),
                                      **({"compute_delay_s": self.compute_delay_s} if self.compute_delay_s else {}),
                                      # the paper's level is left out, so the cells made before it was a setting stay valid
                                      **({"alpha": self.alpha} if self.alpha != PAPER_ALPHA else {}),
                                      **({"profile": self.profile}
                                         if self.profile != methods_registry.DEFAULT_PROFILE else {}),
                "models": self.models, "seed": self.seed, "dt_s": self.dt_s, "physics_dt_s": self.physics_dt_s,
                "gains": _gains_key(gains)}))  # as it reads back


def _gains_key(gains) -> dict | None:
    """The gains as a cell key: a law without integral is keyed by its PD gains alone, as before the
    integral existed (its settings change nothing there, so those cells stay valid)."""
    if gains is None:
        return None
    key = dataclasses.asdict(gains)
    if not gains.has_integral:
        key = {"kp": key["kp"], "kd": key["kd"]}
    return key


@functools.lru_cache(maxsize=4)
def scenarios_of(path: str):
    """The scenarios of a file, read once per process."""
    return load_scenarios(path)


def scenario_at(location: int, scenarios: str = "") -> Scenario:
    """Location ``location``: the generator's seed, or the file's entry."""
    return scenarios_of(scenarios)[location] if scenarios else generate(location)


def cell_plants(plant_rng: np.random.Generator, models: int, eps: float, scenario: Scenario,
                params: ModelParams = ModelParams(), environment: Environment | None = None):
    """The sampled true plants of a cell (parameters, obstacles and, in ``environment``, each one's
    water), from its plant stream: the water is drawn last, so a plant's mass and obstacles are the
    same in every water."""
    return sample_models(plant_rng, models, eps, scenario.obstacle_array, params, environment=environment)


def true_obstacles_of_cell(seed: int, location: int, eps: float, models: int, scenarios: str = "") -> np.ndarray:
    # the obstacles are drawn before any water, so still water's draw gives every water's obstacles
    """Every plant's true obstacles in the cell, ``(models * K, 3)``: what the figures draw."""
    plant_rng = _streams(seed, location, eps)[0]
    return cell_plants(plant_rng, models, eps, scenario_at(location, scenarios)).obstacles.reshape(-1, 3)


def _streams(seed: int, location: int, eps: float):
    key = [seed, location, int(round(eps * 1e6))]
    return tuple(np.random.default_rng(key + [k]) for k in range(4))  # plants, process, sensing, controller


def run_cell(method: str, eps: float, location: int, models: int, seed: int = 0, dt_s: float = 0.05,
             physics_dt_s: float = 0.01, keep_paths: bool = False, scenarios: str = "", dwell_s: float = 0.0,
             current_m_s: float = 0.0, waves_m: float = 0.0, compute_delay_s: float = 0.0,
             alpha: float = PAPER_ALPHA, profile: str = methods_registry.DEFAULT_PROFILE) -> dict:
    """Run one method on the sampled plants of one (eps, location); returns per-plant metrics.

    In a current or waves (:func:`environment_of`) every method flies the same plants in the same
    water; a method that models water (``set_environment``: RA-SAA(+FB)) is told the mean water and
    its uncertainty, not each plant's draw, as it is told ``eps`` and not the masses.
    ``keep_paths``: the cell also holds ``paths_y``, each plant's output path ``y = (x, d, X)`` [m, to the mm],
    ``(models, steps + 1, 3)``, for the trajectory figure. ``profile``: the plants' noise and the
    method's settings (:data:`uuv_planner.methods.PROFILES`)."""
    t0 = time.perf_counter()
    params = ModelParams()
    scenario = scenario_at(location, scenarios)
    environment = environment_of(current_m_s, waves_m)
    plant_rng, process_rng, sensing_rng, ctrl_rng = _streams(seed, location, eps)
    plants = cell_plants(plant_rng, models, eps, scenario, params, environment)
    setup = methods_registry.profile(profile)
    controller = methods_registry.make_controller(method, eps, profile)
    if environment is not None and hasattr(controller, "set_environment"):
        controller.set_environment(environment)
    if alpha != PAPER_ALPHA and hasattr(controller, "set_alpha"):  # a method that solves no SAA has no alpha
        controller.set_alpha(alpha)
    if compute_delay_s:
        if not hasattr(controller, "set_compute_delay"):
            raise ValueError(f"method {method!r} does not replan online: a compute delay means nothing to it")
        controller.set_compute_delay(compute_delay_s)
    controller.reset(scenario, models, ctrl_rng)
    steps = scenario.steps(dt_s) + int(round(dwell_s / dt_s))
    states = fly(controller, scenario, plants, setup.noise, process_rng, sensing_rng, steps, dt_s, physics_dt_s,
                 params)
    times = dt_s * np.arange(steps + 1)
    heave = None if plants.environment is None else heave_map(plants.environment, times)  # (T, n): the true position
    rows = [run_metrics(times, states[j], scenario.target_y, plants.obstacles[j], scenario.t_f_s,
                        None if heave is None else heave[:, j]).as_dict()
            for j in range(models)]
    out = {
        "method": method, "eps": eps, "location": location, "models": models, "seed": seed,
        **{m: [float(r[m]) for r in rows] for m in METRICS},
        "min_clearance_m": [float(r["min_clearance_m"]) for r in rows],
        **({"current_m_s": current_m_s, "waves_m": waves_m} if environment is not None else {}),
        **({"final_error_end_m": [float(r["final_error_end_m"]) for r in rows],
            "dwell_drift_max_m": [float(r["dwell_drift_max_m"]) for r in rows]} if dwell_s else {}),
        "offline_time_s": float(controller.offline_time_s), "online_time_s": float(controller.online_time_s),
        "cell_time_s": time.perf_counter() - t0,
        "worker_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "code": code_identity(),
    }
    result = getattr(controller, "result", None)
    if result is not None:  # a method that solves: did its solve (after the preplan retry) end feasible?
        out["plan_status"] = result.status
        out["plan_retry"] = result.retry
    certified = getattr(controller, "certifications", None)
    if certified:  # an online certified method: what its replans' certifications said
        bounds = [c["bound"] for c in certified]
        out["certification"] = {"replans": len(certified),
                                "certified": sum(c["status"] == "certified" for c in certified),
                                "bound_mean": float(np.mean(bounds)), "bound_max": float(np.max(bounds)),
                                "margin_mean_m": float(np.mean([c["margin_m"] for c in certified]))}
    if compute_delay_s:  # what the delay did to the replans
        out["replans"] = {"total": int(controller.replans), "feasible": int(controller.replans_feasible),
                          "accepted": int(controller.replans_accepted), "late": int(controller.replans_late)}
    if keep_paths:
        out["paths_y"] = np.round(output_map(states), 3).tolist()
    return out


def fly(controller, scenario: Scenario, plants, noise: NoiseConfig, process_rng: np.random.Generator,
        sensing_rng: np.random.Generator, steps: int, dt_s: float = 0.05, physics_dt_s: float = 0.01,
        params: ModelParams = ModelParams()) -> np.ndarray:
    """Fly a reset ``controller`` on the true ``plants`` (a :class:`ModelBatch`) from the scenario's start for
    ``steps`` steps of ``dt_s``: the hybrid plant at ``physics_dt_s`` with process noise from ``process_rng``,
    the controller seeing each state through sensing noise from ``sensing_rng`` and, if it perceives
    obstacles, the simulator's estimate of each plant's. Returns the true states ``(n, steps + 1, 12)``."""
    n = plants.n
    x0 = scenario.initial_state(params)
    plant = HybridPlant(plants, x0, noise, process_rng, physics_dt_s)
    sensing = noise.sensing_noise(sensing_rng, steps, n, dt_s)  # (steps, 8, n)
    trim = params.gravity_trim()
    observe = getattr(controller, "observe_obstacles", None)
    prior, true_obstacles = scenario.obstacle_array, plants.obstacles  # (K, 3), (n, K, 3)
    min_fraction = SimConfig().min_uncertainty_fraction

    def clearance(x):  # each plant's distance to its true obstacle [m], (n,); x state-major (12, n)
        return -signed_clearance(np.stack(output(list(x), NUMPY_OPS), axis=-1), true_obstacles)

    clearance0 = clearance(x0[:, None].repeat(n, axis=1))
    tracked = getattr(controller, "tracked_positions", None)

    def reference(t_s: float, x: np.ndarray):  # relative sensing noise: the error to what the feedback tracks
        if not noise.sensing_relative:
            return None
        q_ref = None if tracked is None else tracked(t_s)
        if q_ref is None:  # nothing tracked (MPPI, the dwell): the error is not scaled, the state seen exactly
            return list(x[:8])
        q_ref = np.asarray(q_ref, float).reshape(-1, 4)
        return [q_ref[:, j] for j in range(4)] + list(x[4:8])

    def policy(k: int, x: np.ndarray) -> np.ndarray:  # state-major (12, n) -> (4, n)
        if observe is not None:  # the simulator's perception model, per plant, on the true state
            fraction = estimate_fraction(clearance(x), clearance0, min_fraction)
            observe(perceived_obstacles(prior, true_obstacles, fraction), fraction)
        measured = join(measure(list(x), list(sensing[k]), reference(k * dt_s, x)))  # (n, 12), as controllers take it
        u = np.array(controller.command(k, k * dt_s, measured), dtype=float)
        u[~np.all(np.isfinite(u), axis=1)] = trim  # a controller that fails for a plant leaves it at trim
        return u.T

    return run_plant(plant, policy, steps, dt_s)[0]


@functools.lru_cache(maxsize=1)
def code_identity() -> str:
    """The code a cell is computed by: ``sha256:`` and 12 hex digits of the Python sources of the
    packages a cell runs (uuv_msgs_py, uuv_sim, uuv_feedback, uuv_planner), path by path.

    A cell is reused when its settings match (:meth:`CampaignConfig.cell_key`), whatever code made
    it, so a resumed campaign can mix code versions; each cell records this, and the summary lists
    the ones it was aggregated from. It is provenance, not a key: a cell of other code is still
    loaded (``tools/recompute_cells.py`` says whether this code reproduces it)."""
    import importlib

    digest = hashlib.sha256()
    for name in ("uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner"):
        root = Path(importlib.import_module(name).__file__).parent
        for path in sorted(root.rglob("*.py")):
            digest.update(f"{name}/{path.relative_to(root).as_posix()}".encode())
            digest.update(path.read_bytes())
    return f"sha256:{digest.hexdigest()[:12]}"


def cell_file(out: str | Path, config: CampaignConfig, method: str, eps: float, location: int) -> Path:
    return Path(out) / "cells" / config.run_name / method / f"eps{eps:g}" / f"loc{location:04d}.json"


#: the range of each per-plant value a cell may hold: what a plant can do (|u| <= 6000 N on four
#: axes for at most a 120 s leg and its dwell bounds the energies far below these)
PER_PLANT_RANGES = {"final_error_m": (0.0, 1e6), "min_clearance_m": (-1e6, 1e6), "energy_ns": (0.0, 1e9),
                    "energy_n2s": (0.0, 1e15)}


def check_cell(payload, key: dict) -> str | None:
    """Why ``payload`` is not a valid cell for ``key`` (``None`` if it is)."""
    if not isinstance(payload, dict):
        return f"not a JSON object ({type(payload).__name__})"
    for name, want in key.items():
        got = payload.get(name)
        if got != want or type(got) is not type(want):  # models 2.0 is not the campaign's 2
            return f"{name} is {got!r}, this campaign's is {want!r}"
    for name in PER_PLANT:
        values = payload.get(name)
        if not isinstance(values, list) or len(values) != key["models"]:
            return f"{name} is not a list of {key['models']} values"
        flag = name == "collision"  # a flag per plant: a bool is one
        if not all(isinstance(v, (int, float)) and (flag or not isinstance(v, bool)) and math.isfinite(v)
                   for v in values):
            return f"{name} has a value that is not a finite number"
        low, high = PER_PLANT_RANGES.get(name, (-math.inf, math.inf))
        if not all(low <= v <= high for v in values):
            return f"{name} has a value outside [{low:g}, {high:g}]"
    if "paths_y" in payload:
        try:
            paths = np.asarray(payload["paths_y"], dtype=float)
        except (TypeError, ValueError):
            return "paths_y is not an array of numbers"
        if paths.ndim != 3 or paths.shape[0] != key["models"] or paths.shape[2] != 3 or not np.all(np.isfinite(paths)):
            return f"paths_y is not {key['models']} finite paths of (x, d, X)"
    if not all(v in (0, 1) for v in payload["collision"]):
        return "collision has a value other than 0 or 1"
    for name in ("offline_time_s", "online_time_s"):
        if not isinstance(payload.get(name), (int, float)) or not math.isfinite(payload[name]):
            return f"{name} is not a finite number"
    return None


def load_cell(path: Path, key: dict) -> tuple[dict | None, str | None]:
    """``(cell, None)`` for a valid cell file, ``(None, reason)`` for a missing or invalid one."""
    try:
        payload = json.loads(Path(path).read_text())
    except FileNotFoundError:
        return None, "missing"
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return None, f"unreadable ({exc})"
    reason = check_cell(payload, key)
    return (None, reason) if reason else (payload, None)


def _write_atomic(path: Path, payload: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload))
    os.replace(tmp, path)


def _worker_init() -> None:
    """A local worker ends with the campaign, leaves Ctrl-C to it (which ends the workers itself), and
    runs one BLAS thread: two workers already fill the two cores (:mod:`uuv_sim.threads`)."""
    die_with_parent()
    one_blas_thread()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_cell_args(args):
    return run_cell(*args)


def _cell_args(config: CampaignConfig, method: str, eps: float, location: int, keep_paths: bool = False) -> tuple:
    """:func:`run_cell`'s arguments for one cell of ``config``."""
    return (method, eps, location, config.models, config.seed, config.dt_s, config.physics_dt_s, keep_paths,
            config.scenarios, config.dwell_s, config.current_m_s, config.waves_m, config.compute_delay_s, config.alpha,
            config.profile)


#: what a cell stores that the machine decides, not the code: left out when cells are compared
MACHINE_FIELDS = frozenset({"offline_time_s", "online_time_s", "cell_time_s", "worker_peak_rss_mb"})
#: which code computed a cell (:func:`code_identity`): what a recomputation compares against, not a result
PROVENANCE_FIELDS = frozenset({"code"})


def recompute_cell(config: CampaignConfig, out: str | Path, method: str, eps: float, location: int
                   ) -> tuple[dict, dict, list[str]]:
    """Run a stored cell again with this code: ``(stored, fresh, fields that differ)``.

    Every field but the machine's (:data:`MACHINE_FIELDS`) and the code's identity
    (:data:`PROVENANCE_FIELDS`) is compared exactly, so an empty list means this code reproduces
    the cell bit for bit and may carry its run on. A ``ValueError`` if the cell is missing or invalid."""
    stored, reason = load_cell(cell_file(out, config, method, eps, location), config.cell_key(method, eps, location))
    if reason is not None:
        raise ValueError(f"cell {(method, eps, location)}: {reason}")
    keep_paths = "paths_y" in stored
    fresh = json.loads(json.dumps({**run_cell(*_cell_args(config, method, eps, location, keep_paths)),
                                   **config.cell_key(method, eps, location)}))  # as it would be stored
    ignored = MACHINE_FIELDS | PROVENANCE_FIELDS
    differ = sorted(k for k in set(stored) | set(fresh) if k not in ignored and stored.get(k) != fresh.get(k))
    return stored, fresh, differ


def _todo(config: CampaignConfig, out: Path) -> list:
    """The cells to (re)compute; an invalid cell file is reported, and replaced once recomputed."""
    todo = []
    for cell in config.cells():
        path = cell_file(out, config, *cell)
        if path.is_dir() and not path.is_symlink():  # nothing else may stand where the cell's file is written
            log.warning("campaign: cell %s is a folder (%s): removed, recomputing", cell, path)
            shutil.rmtree(path)
        _, reason = load_cell(path, config.cell_key(*cell))
        if reason is not None:
            if reason != "missing":
                log.warning("campaign: recomputing cell %s (%s)", cell, reason)
            todo.append(cell)
    return todo


def run_campaign(config: CampaignConfig, out: str | Path, workers: int = 2, scheduler=None,
                 progress: bool = True, max_cells: int | None = None,
                 keep_paths_at: tuple[float, int] | None = None) -> dict:
    """Run every missing or invalid cell (at most ``max_cells`` this call), then aggregate. Returns the summary.

    The cells computed at ``keep_paths_at = (eps, location)`` keep their plants' paths (``run_cell``'s
    ``keep_paths``), so the trajectory figure need not fly them again (:func:`cell_with_paths`).

    Local worker processes are ended when this process ends, however it ends
    (``kill -9`` too: :func:`uuv_msgs_py.processes.die_with_parent`).
    """
    out = Path(out)
    todo = _todo(config, out)
    if max_cells is not None:
        todo = todo[:max_cells]
    args = [_cell_args(config, m, e, loc, (e, loc) == keep_paths_at) for m, e, loc in todo]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(config.cells()), initial=len(config.cells()) - len(todo), desc="cells", unit="cell")

    def done(result):
        m, e, loc = result["method"], result["eps"], result["location"]
        _write_atomic(cell_file(out, config, m, e, loc), {**result, **config.cell_key(m, e, loc)})
        if bar is not None:
            bar.update(1)

    try:
        if args:
            if scheduler is not None:
                from dask.distributed import Client, as_completed as dask_completed

                client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
                futures = client.map(_run_cell_args, args, pure=False)
                for future in dask_completed(futures):
                    done(future.result())
                if not isinstance(scheduler, Client):
                    client.close()
            elif workers <= 1:
                for a in args:
                    done(_run_cell_args(a))
            else:
                pool = multiprocessing.Pool(workers, initializer=_worker_init)
                try:
                    for result in pool.imap_unordered(_run_cell_args, args):
                        done(result)
                    pool.close()
                except BaseException:  # Ctrl-C, a failing cell: the workers end now, finished cells are kept
                    pool.terminate()
                    raise
                finally:
                    pool.join()
    finally:
        if bar is not None:
            bar.close()
    complete = not _todo(config, out)
    return aggregate(config, out) if complete else {"complete": False}


def cell_with_paths(config: CampaignConfig, out: str | Path, method: str, eps: float, location: int) -> dict:
    """The cell of ``out`` with its plants' paths (``paths_y``) when it kept them, else that cell flown again
    with them (a cell computed without ``keep_paths_at``, or by an older run)."""
    cell, _reason = load_cell(cell_file(out, config, method, eps, location), config.cell_key(method, eps, location))
    if cell is not None and "paths_y" in cell:
        return cell
    return run_cell(*_cell_args(config, method, eps, location, keep_paths=True))


def load_cells(config: CampaignConfig, out: Path) -> dict:
    """Every cell of ``config`` from ``out``; a ``ValueError`` naming the first missing or invalid one."""
    cells = {}
    for cell in config.cells():
        path = cell_file(out, config, *cell)
        cells[cell], reason = load_cell(path, config.cell_key(*cell))
        if reason is not None:
            raise ValueError(f"cell {cell} ({path}): {reason}")
    return cells


def aggregate(config: CampaignConfig, out: str | Path) -> dict:
    """Mean over models per location; mean and std over locations; t-tests against RA-SAA+FB."""
    out = Path(out)
    cells = load_cells(config, out)
    per_location = {}  # (method, eps, metric) -> array over locations
    for (m, e, loc), cell in cells.items():
        for metric in METRICS:
            per_location.setdefault((m, e, metric), np.zeros(config.locations))[loc] = float(np.mean(cell[metric]))
    rows = summary_rows(per_location, config.methods, config.eps, METRICS)
    for row in rows:
        m, e = row["method"], row["eps"]
        for key in ("offline_time_s", "online_time_s"):
            row[f"{key}_mean"] = float(np.mean([cells[(m, e, loc)][key] for loc in range(config.locations)]))
        statuses = [cells[(m, e, loc)].get("plan_status") for loc in range(config.locations)]
        # the share of locations whose solve ended infeasible (None: the method solves no problem)
        row["infeasible_rate"] = (float(np.mean([s != "feasible" for s in statuses]))
                                  if all(s is not None for s in statuses) else None)
        retries = [cells[(m, e, loc)].get("plan_retry", "") for loc in range(config.locations)]
        row["preplan_retries"] = sum(r != "" for r in retries)
        for key in ("final_error_end_m", "dwell_drift_max_m"):  # with a dwell: mean over locations
            if config.dwell_s:
                row[f"{key}_mean"] = float(np.mean([np.mean(cells[(m, e, loc)][key])
                                                    for loc in range(config.locations)]))
    # which code computed the cells: more than one means a resumed run mixed code versions
    codes = sorted({cell.get("code", "unrecorded") for cell in cells.values()})
    if len(codes) > 1:
        log.warning("campaign: the cells of %s come from %d code versions (%s); tools/recompute_cells.py says "
                    "whether this code reproduces them", out, len(codes), ", ".join(codes))
    summary = {"complete": True, "config": {**config.__dict__, "eps": list(config.eps),
                                            "methods": list(config.methods)}, "code": codes, "rows": rows}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    import csv

    with open(out / "summary.csv", "w", newline="") as fh:
        keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("method", "eps"), k))
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    write_results(out / "results.csv", cells)
    return summary
