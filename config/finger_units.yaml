# Two independent finger units (paper B's experiment used two units of the Hiroshima hand):
# each fingertip sphere sits at the end of a rod along -y, on a Cartesian x-z-y chain of
# prismatic joints from a fixed base behind the scene (+y), so the tips approach a standing
# prism along its axis and reach anywhere in the triangle's plane. Metres and newtons;
# joint positions are the tip's offsets from its home point.
name: finger_units
tip_radius_m: 0.008
rod_length_m: 0.20
rod_radius_m: 0.004
units:
  - name: fu1
    home_m: [-0.08, 0.03, 0.06]   # tip position at zero joint positions (world frame)
    joints: [fu1_x_joint, fu1_z_joint, fu1_y_joint]
  - name: fu2
    home_m: [0.08, 0.03, 0.06]
    joints: [fu2_x_joint, fu2_z_joint, fu2_y_joint]
limits:          # per joint, same order as the joints: x, z, y
  - [-0.25, 0.25]
  - [-0.055, 0.15]
  - [-0.06, 0.06]
max_effort_n: 40.0
