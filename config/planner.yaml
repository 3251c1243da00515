# Default parameters of the planner node (ros2 run grasp_vision planner --ros-args
#   --params-file config/planner.yaml). Units: metres, seconds, radians, kilograms.
/**:
  ros__parameters:
    # Assumed finger-object friction coefficient: the Barrett closing directions' friction cones, and direct pinch (psi <= 2 atan mu) vs capture. Range [0.01, 2.0].
    friction_coefficient: 0.4
    # Barrett: how far each finger is driven past the angle where it stopped on the object (rad), times its force weight; it bounds how far a finger runs on if the object gives way (the effort caps set the force). Range [0.0, 0.5].
    squeeze_rad: 0.15
    # Assumed object mass (kg): sizes the finger units' push and squeeze forces. Range [0.001, 5.0].
    object_mass_kg: 0.1
    # Barrett: palm height above the table for the approach (m). Range [0.1, 1.0].
    approach_height_m: 0.3
    # Barrett: how far the palm lifts the object (m). Range [0.0, 0.5].
    lift_height_m: 0.1
    # Height above the table of the plane in which a lying object's contours are seen (m). Range [0.0, 0.2].
    object_top_height_m: 0.02
    # Assumed depth of a standing object along the side camera's axis (m). Range [0.005, 0.1].
    standing_depth_m: 0.04
    # Wall time a phase may take beyond its planned duration before it fails (s). Range [0.5, 600.0].
    phase_timeout_s: 10.0
    # Wall time without a new joint_states after which the robot counts as stopped and the phase fails (s). Range [0.2, 600.0].
    joint_states_timeout_s: 3.0
    # Newest grasp candidates older than this (robot time, s) are stale. Range [0.0, 60.0].
    candidates_max_age_s: 1.0
    # Lying objects: detector (the published triplets), or a benchmark baseline without them: centroid (three fingers at 120 degrees round the silhouette's centroid) or antipodal (the outline's best antipodal pinch).
    grasp_source: detector
    # Barrett: correct position errors by the tactile pads on the topic tactile (guarded descent, a re-grasp from the touches when a finger misses, squeeze on slip); false, or no fresh readings: by the joint efforts alone.
    tactile_correction: true
    # Tactile readings older than this (robot time, s) count as none. Range [0.005, 5.0].
    tactile_max_age_s: 0.1
