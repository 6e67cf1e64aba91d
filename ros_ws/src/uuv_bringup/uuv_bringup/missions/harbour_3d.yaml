# A litter item out of the vessel's vertical plane: the UUV starts high on the right, the item lies deeper
# on the left and 1.5 m to the side, past a buoy's sinker beside the straight line, near a pier's pile,
# over a seabed that shelves towards the pier. The 3D model (docs/model3d.md, "Missions in 3D").
# Fly it in the campaign's closed loop:  python scripts/evaluate.py --model 3d ... (the graph's nodes fly
# planar missions; scripts/mission.py refuses this file and says so).
# Keys (see uuv_sim.mission): model_kind: 3d, and a scenario of
#   start_y, target_y: (x, y, depth, vessel X, vessel Y) [m]; t_f_s [s];
#   spheres: [x, y, depth, radius] [m]; piles: [x, y, radius] [m] (vertical, surface to seabed);
#   seabed: {depth_m, slope_x, slope_y} (depth = depth_m + slope_x x + slope_y y) or null for deep water.
name: harbour in 3D
model_kind: 3d
method: ra-saa-fb
eps: 0.2
scenario:
  start_y: [2.0, 0.0, 1.5, 2.0, 0.0]
  target_y: [-2.0, 1.5, 4.0, -2.0, 1.5]
  t_f_s: 12.0
  spheres:            # the prior estimate
    - [0.0, 1.4, 2.9, 0.5]
  piles:
    - [-3.5, -1.5, 0.4]
  seabed: {depth_m: 8.0, slope_x: 0.05, slope_y: 0.0}
