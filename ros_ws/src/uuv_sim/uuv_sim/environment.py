"""Currents and waves: the water the UUV–USV system moves through.

One plant's environment is an :class:`Environment`; ``n`` sampled ones are an
:class:`EnvironmentBatch` (``(n,)`` arrays, the planner's per-sample
parameters); :class:`EnvironmentUncertainty` says how they are drawn around
an estimate. The equations that use them are :mod:`uuv_sim.model`'s
(derived in docs/environment.md; ``heave_map`` and ``current_map`` evaluate
the heave and the current of these types).

Current: horizontal, ``v_c(d) = v_0 + s d`` at depth ``d`` below the mean
surface [m/s]. Waves: one regular wave heaves the vessel's pivot,
``z_p(t) = A sin(omega t + phi)`` (up positive) [m], and pushes the vessel
with the surge force ``F_w(t) = k_w A sin(omega t + phi)`` [N].

The defaults are a sheltered harbour's (docs/environment.md, "Values for a
sheltered harbour"): a current of up to 0.2 m/s at the surface, a wave of
``A = 0.1 m`` at ``omega = 2 rad/s`` (3.1 s), ``k_w = 4 000 N/m``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

ENVIRONMENT_FIELDS = ("current_surface_m_s", "current_shear_per_s", "wave_amplitude_m", "wave_frequency_rad_s",
                      "wave_phase_rad", "wave_surge_n_per_m")
"""The order of an environment's entries in the planner's per-sample parameter block."""


@dataclass(frozen=True)
class Environment:
    """One plant's water: a current profile and one regular wave.

    Attributes:
        current_surface_m_s: ``v_0``, the current at the mean surface, along +x [m/s].
        current_shear_per_s: ``s``, the current's change per metre of depth [1/s].
        wave_amplitude_m: ``A``, the heave amplitude of the vessel's pivot [m] (0: flat water).
        wave_frequency_rad_s: ``omega`` [rad/s].
        wave_phase_rad: ``phi`` at mission time 0 [rad].
        wave_surge_n_per_m: ``k_w``, the vessel's surge force per metre of amplitude [N/m].
    """

    current_surface_m_s: float = 0.0
    current_shear_per_s: float = 0.0
    wave_amplitude_m: float = 0.0
    wave_frequency_rad_s: float = 2.0
    wave_phase_rad: float = 0.0
    wave_surge_n_per_m: float = 4000.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"Environment.{f.name} must be a finite number, got {value!r}")
        if abs(self.current_surface_m_s) > 3.0 or abs(self.current_shear_per_s) > 0.2:
            raise ValueError("a current beyond 3 m/s or a shear beyond 0.2 1/s is no harbour's")
        if not 0.0 <= self.wave_amplitude_m <= 2.0:
            raise ValueError(f"wave_amplitude_m must be in [0, 2] m, got {self.wave_amplitude_m}")
        if not 0.1 <= self.wave_frequency_rad_s <= 20.0:
            raise ValueError(f"wave_frequency_rad_s must be in [0.1, 20] rad/s, got {self.wave_frequency_rad_s}")
        if not 0.0 <= self.wave_surge_n_per_m <= 1e5:
            raise ValueError("wave_surge_n_per_m must be in [0, 1e5] N/m")

    @staticmethod
    def still() -> "Environment":
        """Still water and a flat surface: the paper's, and the default."""
        return Environment()

    @property
    def is_still(self) -> bool:
        return self.current_surface_m_s == 0.0 and self.current_shear_per_s == 0.0 and self.wave_amplitude_m == 0.0

    def as_dict(self) -> dict:
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @staticmethod
    def from_dict(data) -> "Environment":
        """An environment from a mapping of (some of) its fields; a ``ValueError`` for anything else."""
        if not isinstance(data, dict):
            raise ValueError(f"environment must be a mapping, got {type(data).__name__}")
        unknown = set(data) - set(ENVIRONMENT_FIELDS)
        if unknown:
            raise ValueError(f"environment: unknown fields {sorted(unknown)}")
        return Environment(**data)

    def batch(self, n: int = 1) -> "EnvironmentBatch":
        return EnvironmentBatch(*(np.full(int(n), float(getattr(self, name))) for name in ENVIRONMENT_FIELDS))


@dataclass(frozen=True)
class EnvironmentBatch:
    """``n`` environments, one per sampled model: each field an ``(n,)`` array (units of :class:`Environment`)."""

    current_surface_m_s: np.ndarray
    current_shear_per_s: np.ndarray
    wave_amplitude_m: np.ndarray
    wave_frequency_rad_s: np.ndarray
    wave_phase_rad: np.ndarray
    wave_surge_n_per_m: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.current_surface_m_s)[0] if np.ndim(self.current_surface_m_s) == 1 else -1
        for name in ENVIRONMENT_FIELDS:
            a = getattr(self, name)
            if np.ndim(a) != 1 or a.shape[0] != n:
                raise ValueError(f"EnvironmentBatch.{name} must have shape (n,), got {np.shape(a)}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"EnvironmentBatch.{name} contains NaN or inf")
        if np.any(self.wave_amplitude_m < 0.0) or np.any(self.wave_frequency_rad_s < 0.0):
            raise ValueError("wave amplitudes and frequencies must be >= 0")

    @property
    def n(self) -> int:
        return int(self.current_surface_m_s.shape[0])

    def stack(self) -> np.ndarray:
        """``(6, n)``, rows in :data:`ENVIRONMENT_FIELDS` order."""
        return np.stack([getattr(self, name) for name in ENVIRONMENT_FIELDS])

    def subset(self, index) -> "EnvironmentBatch":
        index = np.atleast_1d(np.arange(self.n)[index])
        return EnvironmentBatch(*(getattr(self, name)[index] for name in ENVIRONMENT_FIELDS))

    def member(self, i: int) -> Environment:
        return Environment(**{name: float(getattr(self, name)[i]) for name in ENVIRONMENT_FIELDS})



@dataclass(frozen=True)
class EnvironmentUncertainty:
    """How the true environment may differ from its estimate (drawn per sampled model, seeded).

    Attributes:
        current_halfwidth_m_s: ``v_0`` uniform within ± this of the estimate [m/s].
        shear_halfwidth_per_s: ``s`` uniform within ± this of the estimate [1/s].
        amplitude_rel: ``A`` uniform within ± this fraction of the estimate [-].
        frequency_rel: ``omega`` uniform within ± this fraction of the estimate [-].
        phase_known: the phase is the estimate's; else uniform on [0, 2 pi) (the default:
            no one knows where in its cycle the next wave is).
    """

    current_halfwidth_m_s: float = 0.05
    shear_halfwidth_per_s: float = 0.0025
    amplitude_rel: float = 0.25
    frequency_rel: float = 0.2
    phase_known: bool = False

    def __post_init__(self) -> None:
        for name in ("current_halfwidth_m_s", "shear_halfwidth_per_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"EnvironmentUncertainty.{name} must be finite and >= 0")
        for name in ("amplitude_rel", "frequency_rel"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"EnvironmentUncertainty.{name} must be in [0, 1)")

    @staticmethod
    def none() -> "EnvironmentUncertainty":
        """The estimate is the truth (phase included)."""
        return EnvironmentUncertainty(0.0, 0.0, 0.0, 0.0, True)


def sample_environments(rng: np.random.Generator, n: int, estimate: Environment,
                        uncertainty: EnvironmentUncertainty = EnvironmentUncertainty()) -> EnvironmentBatch:
    """``n`` environments drawn around ``estimate`` (five uniform draws per sample, in one call).

    Still water with no wave stays still water: the current's and the
    amplitude's draws are relative to a zero estimate only for the current,
    so ``estimate.wave_amplitude_m = 0`` draws no waves.
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n must be a positive integer, got {n}")
    return environments_from_uniforms(rng.uniform(-1.0, 1.0, size=(5, n)), estimate, uncertainty)


def environments_from_uniforms(u: np.ndarray, estimate: Environment,
                               uncertainty: EnvironmentUncertainty = EnvironmentUncertainty()) -> EnvironmentBatch:
    """The environments that uniforms on [-1, 1] ``u`` ``(5, n)`` stand for around ``estimate``: the
    one map from draws to currents and waves (rows: current, shear, amplitude, frequency, phase)."""
    n = int(u.shape[1])
    e, q = estimate, uncertainty
    phase = np.full(n, e.wave_phase_rad) if q.phase_known else math.pi * (1.0 + u[4])
    return EnvironmentBatch(
        e.current_surface_m_s + q.current_halfwidth_m_s * u[0],
        e.current_shear_per_s + q.shear_halfwidth_per_s * u[1],
        e.wave_amplitude_m * (1.0 + q.amplitude_rel * u[2]),
        e.wave_frequency_rad_s * (1.0 + q.frequency_rel * u[3]),
        phase,
        np.full(n, e.wave_surge_n_per_m),
    )


def environment_of(current_m_s: float, waves_m: float) -> Environment | None:
    """A campaign's mean water: a surface current ``current_m_s`` [m/s] without mean shear and one
    wave of amplitude ``waves_m`` [m] at the :class:`~uuv_sim.environment.Environment` defaults (2
    rad/s, 4 000 N/m); each plant draws its own around it (``EnvironmentUncertainty()``: current
    ±0.05 m/s, shear ±0.0025 1/s, amplitude and frequency ±25 and ±20 %, any phase). ``None`` for 0, 0."""
    if not current_m_s and not waves_m:
        return None
    return Environment(current_surface_m_s=float(current_m_s), wave_amplitude_m=float(waves_m))
