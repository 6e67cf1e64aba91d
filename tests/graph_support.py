"""What the graph tests share: a mission run in this process (their ROS domain: ``conftest.isolated_domain``)."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLANT_SEED = 3  # the true plant of the mission tests (final errors over plant seeds: docs/graph.md, "Station keeping")


def run_mission(bag, **kw):
    """The lockstep graph in this process on scenario 17 and the suite's plant, unless ``kw`` says otherwise."""
    from uuv_bringup.mission_nodes import MissionOptions, run_in_process

    return run_in_process(MissionOptions(bag=bag, seed=kw.pop("seed", 17), plant_seed=kw.pop("plant_seed", PLANT_SEED),
                                         **kw))
