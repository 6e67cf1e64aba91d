# The default mission (scenario 17, RA-SAA+FB) in a harbour's water: a 0.2 m/s surface
# current and waves of 0.2 m amplitude (0.4 m high, 3.1 s), each drawn around these for the plant
# and for every sample of the planner (environment_uncertainty, uuv_sim.environment).
# Run it:  python scripts/mission.py --mission ros_ws/src/uuv_bringup/uuv_bringup/missions/seed17_current_waves.yaml \
#              --bag out/water --plot out/water.png
# Arrival is loosened to what a wave of unknown phase allows: the vessel it hangs from surges by
# about 0.2 m, and no plan can cancel that (README, "Currents and waves").
name: seed 17, current 0.2 m/s, waves 0.2 m
method: ra-saa-fb
eps: 0.2
scenario:
  seed: 17
environment:
  current_surface_m_s: 0.2
  wave_amplitude_m: 0.2
  wave_frequency_rad_s: 2.0
environment_uncertainty:
  current_halfwidth_m_s: 0.05
  amplitude_rel: 0.25
  frequency_rel: 0.2
terminal:
  delta_m: 0.4
  delta_v_m_s: 0.4
