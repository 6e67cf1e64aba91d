"""Missions as a user gives them: a seed of the generator (docs/design.md §2), or a YAML file.

The file format is :func:`uuv_sim.mission.mission_from_dict`'s (unknown keys
are refused). Left out, ``gains`` are the registry's gains of the method
(``uuv_planner.methods``): RA-SAA+FB the paper's PD gains and an integral, RA-SAA none.
Examples: ``uuv_bringup/missions/*.yaml``.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from uuv_planner import methods
from uuv_sim.environment import environment_of

from uuv_sim.mission import FeedbackGains, Mission, mission_from_dict, seeded_mission
from uuv_sim.uncertainty import PAPER_ALPHA


def registry_gains(method: str) -> FeedbackGains:
    """The feedback gains of ``method`` in the registry (zero for a method without feedback)."""
    return methods.get(method).gains or FeedbackGains.open_loop()


def checked(mission: Mission) -> Mission:
    """``mission`` if its method is in the registry (a ``ValueError`` naming the valid ones otherwise)."""
    methods.get(mission.method)
    return mission


def from_dict(data) -> Mission:
    return checked(mission_from_dict(data, default_gains=registry_gains))


def seeded(seed: int, method: str = methods.DEFAULT, eps: float = 0.2, current_m_s: float = 0.0,
           waves_m: float = 0.0, alpha: float = PAPER_ALPHA) -> Mission:
    """The generator's scenario ``seed``, flown by ``method`` with its registry gains; in a surface
    current ``current_m_s`` [m/s] and waves of amplitude ``waves_m`` [m] (the campaign's water,
    :func:`uuv_sim.environment.environment_of`), still water by default; planned at the CVaR level
    ``alpha``."""
    return checked(seeded_mission(seed, method, registry_gains(method), eps,
                                  environment=environment_of(current_m_s, waves_m), alpha=alpha))


MAX_FILE_BYTES = 1 << 20  # a mission file is a few hundred bytes; a megabyte is not a mission


def _yaml_loader():
    """PyYAML's SafeLoader reading floats as YAML 1.2 does: ``1e308`` and ``2e-1`` are numbers
    (YAML 1.1 wants a dot, ``1.0e+308``, and reads them as strings otherwise)."""
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(
        r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?|[0-9][0-9_]*[eE][-+]?[0-9]+"
        r"|\.(?:inf|Inf|INF)|[-+]\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"), list("-+0123456789."))
    return Loader


_Loader = _yaml_loader()


def load(path: str | Path) -> Mission:
    """The mission in the YAML file ``path``; a ``ValueError`` naming the file and what is wrong."""
    import yaml

    path = Path(path)
    try:
        if path.exists() and not path.is_file():
            raise ValueError(f"mission file {path}: not a regular file")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ValueError(f"mission file {path}: {path.stat().st_size} bytes, at most {MAX_FILE_BYTES}")
        data = yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 - a SafeLoader, with YAML 1.2's floats
    except OSError as exc:
        raise ValueError(f"mission file {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"mission file {path}: not YAML ({str(exc)[:300]})") from None
    except RecursionError:
        raise ValueError(f"mission file {path}: nested too deeply to be a mission") from None
    try:
        mission = from_dict(data)
    except (ValueError, TypeError, OverflowError) as exc:  # every key's check says which key; a stray type too
        raise ValueError(f"mission file {path}: {exc}") from None
    except RecursionError:
        raise ValueError(f"mission file {path}: nested too deeply to be a mission") from None
    return mission if mission.name else dataclasses.replace(mission, name=path.stem)


def examples() -> list[Path]:
    """The example mission files installed with the package."""
    from importlib.resources import files

    return sorted(Path(str(files("uuv_bringup") / "missions")).glob("*.yaml"))
