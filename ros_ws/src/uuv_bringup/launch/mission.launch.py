"""``ros2 launch uuv_bringup mission.launch.py``: the default mission's graph, for full ROS 2 installs.

The same executables and the same params file as ``scripts/mission.py
--processes`` (``uuv_bringup.mission_nodes.PROCESS_NODES`` and
``config/mission.yaml``; ``tests/test_methods.py`` checks that they agree).
Here, without ``ros2 launch``, use ``scripts/mission.py``.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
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


def generate_launch_description():
    params = os.path.join(get_package_share_directory("uuv_bringup"), *PARAMS_FILE)
    return LaunchDescription([
        Node(package=package, executable=executable, name=name, namespace=NAMESPACE, parameters=[params],
             output="screen")
        for package, executable, name in NODES
    ])
