"""Bring-up: the launcher (``mission_nodes``), its installed params YAML and the ROS 2 launch file."""
