# One tactile pad (a grid of taxels on a fingertip's inner face), modelled on
# tactile_msgs/TactileState's named sensor arrays.
string name                       # e.g. "bh_finger_1_pad"
string frame_id                   # the pad's frame: origin at the face's centre, z out of the
                                  # face, x along the finger towards its tip
uint16 rows
uint16 cols
float32[] pressures               # rows * cols, row-major, row 0 at -x, column 0 at -y (Pa)
geometry_msgs/Point contact       # pressure-weighted contact centroid in the pad frame (m)
float64 normal_force_n            # total force pressing on the face, along -z (N, >= 0)
geometry_msgs/Vector3 shear_n     # total tangential (friction) force on the pad, pad frame (N)
bool in_contact
