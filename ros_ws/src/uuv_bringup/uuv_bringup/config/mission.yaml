# Parameters of the default mission (seed 17, RA-SAA+FB, lockstep), for ros2 launch and --params-file.
# Generated from uuv_bringup.mission_nodes.node_parameters(MissionOptions(bag='out/bag')); a test keeps them equal.
uuv_feedback:
  ros__parameters:
    activation_latency_s: 0.3
    expect_first_tick_s: 0.0
    kd:
    - 80.0
    - 80.0
    - 80.0
    - 80.0
    kp:
    - 800.0
    - 800.0
    - 800.0
    - 800.0
    lockstep: true
    use_sim_time: false
uuv_planner:
  ros__parameters:
    compile: true
    eps: 0.2
    method: ra-saa-fb
    n_samples: 10
    period_s: 1.0
    realtime: false
    rng_seed: 1
    seed: 17
    use_sim_time: false
uuv_recorder:
  ros__parameters:
    bag: out/bag
    use_sim_time: true
uuv_sim:
  ros__parameters:
    command_timeout_s: 10.0
    eps: 0.2
    lockstep: true
    min_state_subscribers: 3
    physics_rate_hz: 1000.0
    plant_seed: 1
    seed: 17
    state_rate_hz: 200.0
    stop_margin_s: 1.0
