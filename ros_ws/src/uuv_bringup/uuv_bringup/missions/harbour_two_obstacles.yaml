# A litter item past two obstacles: the UUV starts high on the right, the item
# lies low on the left, behind a mooring block and under a hull wreck.
# Run it:  python scripts/mission.py --mission ros_ws/src/uuv_bringup/uuv_bringup/missions/harbour_two_obstacles.yaml \
#              --bag out/harbour --plot out/harbour.png [--cold-start preplan]
# The scene is blocked: the first solve from the gravity trim takes ~150 iterations; from the deterministic
# N = 1 plan (--cold-start preplan) ~30 after the preplan's ~40, to a plan of the same energy.
# Keys (every one optional but scenario and method; see uuv_sim.mission):
#   scenario: {seed: N} or {start_y, target_y, obstacles[, t_f_s]}, y = (x, depth, vessel x) [m]
#   method, eps, gains {kp, kd, ki, integral_error_clip, integral_limit_fraction} (default: the method's
#   registry gains), model, noise, obstacle_uncertainty,
#   terminal {form, delta_m, delta_v_m_s, delta_m2, min_final_depth_m, seabed_depth_m} or terminal: paper-squared
name: harbour, two obstacles
method: ra-saa-fb
eps: 0.2
scenario:
  start_y: [2.0, 1.5, 2.0]
  target_y: [-2.0, 4.5, -2.0]
  t_f_s: 12.0
  obstacles:          # [x, depth, radius] [m], the prior estimate
    - [0.2, 3.4, 0.6]
    - [-1.6, 1.6, 0.5]
obstacle_uncertainty:
  position_halfwidth_m: 0.3
  size_rel: 0.1
terminal:
  seabed_depth_m: 8.0
