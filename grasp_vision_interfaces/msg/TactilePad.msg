# One tactile pad (a grid of taxels on a fingertip's inner face), modelled on
# tactile_msgs/TactileState's named sensor arrays.
string name                       # e.g. "bh_finger_1_pad"
string frame_id                   # the pad's frame: origin at its centre, z out of the face
uint16 rows
uint16 cols
float32[] pressures               # rows * cols, row-major (Pa)
geometry_msgs/Point contact       # pressure-weighted contact centroid in the pad frame (m)
float64 normal_force_n            # total force along the pad's z (N)
geometry_msgs/Vector3 shear_n     # total tangential force in the pad frame (N)
bool in_contact
