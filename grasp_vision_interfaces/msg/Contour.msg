# One closed contour of a detected object (the last point joins the first).
string kind                       # "outer" or "hole"
# u0, v0, u1, v1, ... in pixels (u right, v down). Outer contours run with positive
# shoelace area in (u, v), holes with negative, so the left normal points into the material.
float64[] points_px
# The same points on the object plane, in the camera optical frame (m); empty when the
# detector had no valid camera model.
geometry_msgs/Point[] points
