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
