"""State and input layout: the order used everywhere — arrays, messages, bags (docs/design.md §1).

This module is the single definition; ``uuv_sim.model`` re-exports it.
It imports nothing from ROS.
"""
STATE_NAMES = (
    "theta", "r", "l", "X",
    "theta_dot", "r_dot", "l_dot", "X_dot",
    "f_theta", "f_r", "f_l", "f_X",
)
JOINT_NAMES = ("theta", "r", "l", "X")
"""Joint names of JointState / JointTrajectory messages: position = q, velocity = q_dot, effort = f or u."""
INPUT_NAMES = ("u_theta", "u_r", "u_l", "u_X")
OUTPUT_NAMES = ("x", "d", "X")
N_STATE = len(STATE_NAMES)
N_JOINT = len(JOINT_NAMES)
N_INPUT = len(INPUT_NAMES)
N_OUTPUT = len(OUTPUT_NAMES)
