"""``ros2 launch uuv_bringup mission.launch.py``: the default mission's graph, for full ROS 2 installs.

The same executables and the same params file as ``scripts/mission.py
--processes`` (``uuv_bringup.mission_nodes.PROCESS_NODES`` and
``config/mission.yaml``; ``tests/test_methods.py`` checks that they agree).
Here, without ``ros2 launch``, use ``scripts/mission.py``.

Arguments (``ros2 launch uuv_bringup mission.launch.py seed:=5 bag:=/tmp/run5``):

- ``seed``, ``method``: the seeded mission (the mission node's parameters);
- ``mission_file``: a mission YAML instead (empty: the seeded mission);
- ``bag``: the bag folder, which must not exist (default: ``out/bag-<date>-<time>`` in the working
  folder, new on every launch);
- ``namespace``: the graph's namespace (default ``uuv``); off the default, ``/clock``, ``/tf``,
  ``/tf_static`` and ``/diagnostics`` are remapped into it, as ``scripts/mission.py --namespace`` does.

The launch ends when the simulator exits (the mission is over, or it failed): every other node is
shut down then.
"""
import os
import time

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable, node name): the recorder first, the simulator last (it starts the clock)
NODES = (
    ("uuv_msgs_py", "uuv_recorder", "uuv_recorder"),
    ("uuv_bringup", "uuv_mission_node", "uuv_mission"),
    ("uuv_planner", "uuv_planner_node", "uuv_planner"),
    ("uuv_feedback", "uuv_feedback_node", "uuv_feedback"),
    ("uuv_sim", "uuv_sim_node", "uuv_sim"),
)
PARAMS_FILE = ("config", "mission.yaml")
NAMESPACE = "uuv"  # the graph's topics are /uuv/state, ...; /clock stays /clock
GLOBAL_TOPICS = ("/clock", "/tf", "/tf_static", "/diagnostics")  # uuv_msgs_py.topics.GLOBAL_TOPICS
#: (name, default, description) of each launch argument
ARGUMENTS = (
    ("seed", "17", "scenario seed of the seeded mission"),
    ("method", "ra-saa-fb", "a method of the registry (uuv_planner.methods)"),
    ("mission_file", "", "a mission YAML; empty: the seeded mission"),
    ("bag", "", "bag folder, which must not exist; empty: out/bag-<date>-<time>"),
    ("namespace", "uuv", "the graph's namespace"),
)


def _nodes(context):
    params = os.path.join(get_package_share_directory("uuv_bringup"), *PARAMS_FILE)
    namespace = LaunchConfiguration("namespace").perform(context).strip("/") or NAMESPACE
    bag = LaunchConfiguration("bag").perform(context) or os.path.join("out", time.strftime("bag-%Y%m%d-%H%M%S"))
    overrides = {
        "uuv_mission": {"seed": int(LaunchConfiguration("seed").perform(context)),
                        "method": LaunchConfiguration("method").perform(context),
                        "mission_file": LaunchConfiguration("mission_file").perform(context)},
        "uuv_recorder": {"bag": bag},
    }
    remappings = [] if namespace == NAMESPACE else [(t, f"/{namespace}{t}") for t in GLOBAL_TOPICS]
    nodes = [Node(package=package, executable=executable, name=name, namespace=namespace,
                  parameters=[params, overrides.get(name, {})], remappings=remappings, output="screen")
             for package, executable, name in NODES]
    sim = nodes[-1]
    return nodes + [RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=[EmitEvent(event=Shutdown(
        reason="the simulator exited"))]))]


def generate_launch_description():
    return LaunchDescription([DeclareLaunchArgument(name, default_value=default, description=text)
                              for name, default, text in ARGUMENTS] + [OpaqueFunction(function=_nodes)])
