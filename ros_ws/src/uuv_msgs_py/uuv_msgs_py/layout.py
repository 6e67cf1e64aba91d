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

# -- the 3D model (uuv_sim.model3d, docs/model3d.md) ----------------------------------------------------
JOINT_NAMES_3D = ("theta", "r", "l", "X", "phi", "Y")
"""The planar joints, then the swing out of the plane and the vessel's sway position."""
STATE_NAMES_3D = (*JOINT_NAMES_3D, *(f"{j}_dot" for j in JOINT_NAMES_3D), *(f"f_{j}" for j in JOINT_NAMES_3D))
INPUT_NAMES_3D = (*INPUT_NAMES, "u_phi", "u_Y")
OUTPUT_NAMES_3D = ("x", "y", "d", "X", "Y")
N_STATE_3D = len(STATE_NAMES_3D)
N_JOINT_3D = len(JOINT_NAMES_3D)
N_INPUT_3D = len(INPUT_NAMES_3D)
#: where each planar state entry sits in the 3D state (the planar model is the 3D one with the rest at 0)
PLANAR_IN_3D = tuple(STATE_NAMES_3D.index(name) for name in STATE_NAMES)
