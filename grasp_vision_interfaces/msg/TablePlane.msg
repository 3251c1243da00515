# The table plane n . p = offset_m in the camera optical frame (n a unit normal pointing
# from the table towards the camera).
geometry_msgs/Vector3 normal
float64 offset_m
float64 rms_m                     # RMS distance of the inliers from the plane (m)
bool measured                     # false: the configured object_plane_depth_m (mono mode)
