# What run_trials configures per scene before each trial: the set-up a robot integrator
# would give the nodes for that camera (names and ranges as in the nodes' own YAML files).
# overhead: camera 0.6 m above the table, objects about 2 cm thick, rubber-tipped fingers
# on the objects assumed at friction 0.6 (the sim's finger-object friction). side: camera
# 0.6 m in front of the objects' plane, the upright prisms' friction assumed 0.3 (paper B's
# set-up; the sim's is 0.3).
# The sim's pose jitter at each reset: lying objects anywhere in yaw, upright prisms facing
# the side camera (their silhouette is their cross-section, SPEC 3.4).
overhead:
  detector: {friction_coefficient: 0.6, object_plane_depth_m: 0.58}
  planner: {friction_coefficient: 0.6}
  sim_bridge: {pose_jitter_m: 0.01, pose_jitter_rad: 0.3}
side:
  detector: {friction_coefficient: 0.3, object_plane_depth_m: 0.6}
  planner: {friction_coefficient: 0.3}
  sim_bridge: {pose_jitter_m: 0.01, pose_jitter_rad: 0.0}
# Sim settings given at start-up (the side scene's renders are the costliest part).
sim_bridge: {real_time_factor: 2.5, camera_rate_hz: 2.0}
