# Barrett BH8-282-type three-finger hand, shared by the planner and the simulator.
# Kinematics from the BH8-series manual's D-H table: palm radius Aw = 25 mm, knuckle link
# A1 = 50 mm, proximal link A2 = 70 mm, distal link A3 = 50 mm, palm height Dw = 84 mm;
# F3 is fixed on one side of the palm, F1 and F2 spread symmetrically on the other.
# Lengths in metres, angles in radians. Distal joints follow proximal * distal_coupling.
name: barrett_bh8_282
palm:
  radius_m: 0.045        # palm disc radius (collision)
  height_m: 0.084        # wrist to palm surface
  # Spread axes (F1, F2) and F3's base on the palm surface, palm frame (x to F3). F3 sits so
  # that at spread pi/3 the three knuckles are equidistant from the point where the three
  # closing lines meet (the symmetric tripod).
  finger_bases_m: [[-0.025, 0.025], [-0.025, -0.025], [0.0183, 0.0]]
links:
  knuckle_m: 0.050       # A1
  proximal_m: 0.070      # A2
  distal_m: 0.050        # A3
  width_m: 0.020         # finger link width (collision boxes)
joints:
  spread: [bh_j11_joint, bh_j21_joint]
  proximal: [bh_j12_joint, bh_j22_joint, bh_j32_joint]
  distal: [bh_j13_joint, bh_j23_joint, bh_j33_joint]
limits:
  spread: [0.0, 3.1416]
  proximal: [0.0, 2.4435]
  distal: [0.0, 0.8378]
distal_coupling: 0.333   # distal angle per proximal angle (TorqueSwitch before contact)
max_effort:
  spread: 2.0            # N m
  proximal: 2.5
  distal: 1.0
