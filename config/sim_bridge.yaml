# Default parameters of the sim_bridge node (ros2 run grasp_vision sim_bridge --ros-args
#   --params-file config/sim_bridge.yaml). Units: metres, seconds, radians.
/**:
  ros__parameters:
    # Built-in object name or path of an object spec JSON file; applied by ~/reset.
    object: box
    # Camera set-up: overhead (looking down, Barrett hand) or side (looking along +y, finger units).
    scene: overhead
    # Camera frames per second of simulated time. Range [0.5, 60.0].
    camera_rate_hz: 5.0
    # Tactile messages per second of simulated time (pads sampled every physics step; a message is the mean since the last); applied by ~/reset. Range [1.0, 240.0].
    tactile_rate_hz: 120.0
    # Simulated seconds per wall-clock second. Range [0.1, 100.0].
    real_time_factor: 1.0
    # Seed of the pose jitter applied at each reset.
    seed: 0
    # Uniform jitter of the object position (m) and yaw (rad) at reset. Ranges [0.0, 0.1], [0.0, 3.2].
    pose_jitter_m: 0.0
    pose_jitter_rad: 0.0
