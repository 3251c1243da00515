# One segmented object.
int32 id                          # referred to by Grasp.object_id
float64 area_px                   # area of the outer contour less its holes (px^2)
float64[2] centroid_px            # area centroid (u, v)
bool touches_border               # the blob reaches the image border (its outline is cut)
Contour[] contours                # the outer contour first, then the holes
# Height of the object's top face above the table (m), its standard deviation (m), and
# whether it was measured (stereo) or is the configured value (mono mode).
float64 height_m
float64 height_sigma_m
bool height_measured
# Stereo: depth along the optical axis (m) of the face the object shows the camera (its top
# seen from above, its front seen side-on) where the ray through centroid_px meets it, its
# standard deviation (m), and whether it was measured (false: both NaN).
float64 face_depth_m
float64 face_depth_sigma_m
bool face_depth_measured
