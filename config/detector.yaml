# Default parameters of the grasp_vision detector node (ros2 run grasp_vision detector
#   --ros-args --params-file config/detector.yaml). detect_image --params-file reads the
# same file. Units: metres, radians, 1/m for curvature, pixels where stated.
/**:
  ros__parameters:
    # Conservative lower bound on the finger-object Coulomb friction coefficient; only triplets with mu_min <= this value are published. Range [0.01, 2.0].
    friction_coefficient: 0.4
    # Width of a fingertip along the contour (m). Range [0.001, 0.2].
    finger_width_m: 0.02
    # Finger positioning error to tolerate on each side of a contact (m). Range [0.0, 0.05].
    position_tolerance_m: 0.004
    # Finger adaptation criterion: largest contour curvature magnitude inside a grasp region (1/m). Range [0.1, 10000.0].
    curvature_threshold: 40.0
    # Distance from the camera to the object plane along the optical axis (m); 0.58 suits the simulator's overhead camera (0.6 m above the table, 2 cm objects). Range [0.01, 20.0].
    object_plane_depth_m: 0.58
    # Largest number of grasp triplets published per object, best first (the search keeps at most 21: 7 per kind). Range [1, 200].
    max_grasps: 20
    # Largest distance between the middles of two contact regions of one triplet: the hand's span (m); 0 for no limit. Range [0.0, 10.0].
    # 0.12 suits the default Barrett BH8-282 (two fingers against one reach contacts about 11 cm apart).
    max_span_m: 0.12
    # Smallest segmented blob (px^2) treated as an object. Range [16, 100000000].
    min_object_area_px: 400
    # Angular safety margin subtracted from every friction cone half-angle for the error of the estimated contour normals (rad). Range [0.0, 0.5].
    normal_margin_rad: 0.035
    # Gaussian smoothing scale along the contour for curvature and normals, as a fraction of the finger width. Range [0.05, 2.0].
    smoothing_fraction: 0.25
    # Segmentation threshold: colour distance from the table model in log-ratio units, after discounting shadow-like darkening. Range [0.02, 5.0].
    contrast_threshold: 0.2
    # Largest uniform darkening of the table (fraction of its brightness) that is treated as shadow, not object. Range [0.0, 0.95].
    shadow_max_darkening: 0.3
    # Locally adaptive table brightness for photographs under uneven light: cells of the correction's mesh along the image's longer side (0: the quadratic table model alone; 8-16 suit photographs where objects cover less than half of any neighbourhood a third of the frame across). Range [0, 64].
    background_mesh_cells: 0
