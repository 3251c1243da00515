# One finger's contact of a grasp.
geometry_msgs/Point point         # on the object plane, camera optical frame (m)
float64[2] point_px               # the same point (u, v), on the contour inside its region
float64[2] direction              # unit vector in the image plane: the finger's force
float64[4] region_px              # the grasp region's end points u0, v0, u1, v1 (pixels)
geometry_msgs/Point region_start  # the region's end points on the object plane (m)
geometry_msgs/Point region_end
# Position error along the contour (m) for which every choice of this contact was verified
# force-closure with the other two (the region's own tolerance for "region" grasps).
float64 tolerance_m
