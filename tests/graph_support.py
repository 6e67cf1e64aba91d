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


class node_in_own_context:
    """``with node_in_own_context(NodeClass, **kwargs) as node``: one node in a ROS context of its own,
    destroyed and the context shut down on the way out, however the block ends."""

    def __init__(self, node_class, **kwargs):
        self.node_class, self.kwargs = node_class, kwargs

    def __enter__(self):
        import rclpy
        from rclpy.context import Context

        self.context = Context()
        rclpy.init(context=self.context, args=["--ros-args"])
        try:
            self.node = self.node_class(context=self.context, **self.kwargs)
        except BaseException:
            rclpy.try_shutdown(context=self.context)
            raise
        return self.node

    def __exit__(self, *_exc):
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        return False
