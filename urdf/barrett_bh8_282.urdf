<?xml version="1.0"?>
<robot name="barrett_bh8_282">
  <link name="bh_palm">
    <inertial><origin xyz="0 0 -0.042"/><mass value="1.0"/>
      <inertia ixx="0.00109425" iyy="0.00109425" izz="0.0010125"
               ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.042"/>
      <geometry><cylinder radius="0.045" length="0.084"/></geometry></collision>
    <visual><origin xyz="0 0 -0.042"/>
      <geometry><cylinder radius="0.045" length="0.084"/></geometry></visual>
  </link>
  <link name="bh_finger_11_link">
    <inertial><mass value="0.05"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="bh_j11_joint" type="revolute">
    <parent link="bh_palm"/><child link="bh_finger_11_link"/>
    <origin xyz="-0.025 0.025 0" rpy="0 0 0.0"/><axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="3.1416" effort="2.0" velocity="2.0"/>
  </joint>
  <link name="bh_finger_12_link">
    <inertial><origin xyz="0 0 0.035"/><mass value="0.05"/>
      <inertia ixx="2.166666666666667e-05" iyy="2.166666666666667e-05" izz="2.5e-06" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.035"/>
      <geometry><capsule radius="0.01" length="0.05"/></geometry></collision>
    <visual><origin xyz="0 0 0.035"/>
      <geometry><capsule radius="0.01" length="0.05"/></geometry></visual>
  </link>
  <link name="bh_finger_13_link">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.05"/>
      <inertia ixx="1.1666666666666668e-05" iyy="1.1666666666666668e-05" izz="2.5e-06" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.025"/>
      <geometry><capsule radius="0.01" length="0.030000000000000002"/></geometry></collision>
    <visual><origin xyz="0 0 0.025"/>
      <geometry><capsule radius="0.01" length="0.030000000000000002"/></geometry></visual>
  </link>
  <joint name="bh_j12_joint" type="revolute">
    <parent link="bh_finger_11_link"/><child link="bh_finger_12_link"/>
    <origin xyz="-0.05 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.4435" effort="2.5" velocity="2.0"/>
  </joint>
  <joint name="bh_j13_joint" type="revolute">
    <parent link="bh_finger_12_link"/><child link="bh_finger_13_link"/>
    <origin xyz="0 0 0.07"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.8378" effort="1.0" velocity="2.0"/>
  </joint>
  <link name="bh_finger_21_link">
    <inertial><mass value="0.05"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="bh_j21_joint" type="revolute">
    <parent link="bh_palm"/><child link="bh_finger_21_link"/>
    <origin xyz="-0.025 -0.025 0" rpy="0 0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="0.0" upper="3.1416" effort="2.0" velocity="2.0"/>
  </joint>
  <link name="bh_finger_22_link">
    <inertial><origin xyz="0 0 0.035"/><mass value="0.05"/>
      <inertia ixx="2.166666666666667e-05" iyy="2.166666666666667e-05" izz="2.5e-06" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.035"/>
      <geometry><capsule radius="0.01" length="0.05"/></geometry></collision>
    <visual><origin xyz="0 0 0.035"/>
      <geometry><capsule radius="0.01" length="0.05"/></geometry></visual>
  </link>
  <link name="bh_finger_23_link">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.05"/>
      <inertia ixx="1.1666666666666668e-05" iyy="1.1666666666666668e-05" izz="2.5e-06" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.025"/>
      <geometry><capsule radius="0.01" length="0.030000000000000002"/></geometry></collision>
    <visual><origin xyz="0 0 0.025"/>
      <geometry><capsule radius="0.01" length="0.030000000000000002"/></geometry></visual>
  </link>
  <joint name="bh_j22_joint" type="revolute">
    <parent link="bh_finger_21_link"/><child link="bh_finger_22_link"/>
    <origin xyz="-0.05 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.4435" effort="2.5" velocity="2.0"/>
  </joint>
  <joint name="bh_j23_joint" type="revolute">
    <parent link="bh_finger_22_link"/><child link="bh_finger_23_link"/>
    <origin xyz="0 0 0.07"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.8378" effort="1.0" velocity="2.0"/>
  </joint>
  <link name="bh_finger_31_link">
    <inertial><mass value="0.05"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="bh_f3_base_joint" type="fixed">
    <parent link="bh_palm"/><child link="bh_finger_31_link"/>
    <origin xyz="0.0183 0.0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="bh_finger_32_link">
    <inertial><origin xyz="0 0 0.035"/><mass value="0.05"/>
      <inertia ixx="2.166666666666667e-05" iyy="2.166666666666667e-05" izz="2.5e-06" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.035"/>
      <geometry><capsule radius="0.01" length="0.05"/></geometry></collision>
    <visual><origin xyz="0 0 0.035"/>
      <geometry><capsule radius="0.01" length="0.05"/></geometry></visual>
  </link>
  <link name="bh_finger_33_link">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.05"/>
      <inertia ixx="1.1666666666666668e-05" iyy="1.1666666666666668e-05" izz="2.5e-06" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.025"/>
      <geometry><capsule radius="0.01" length="0.030000000000000002"/></geometry></collision>
    <visual><origin xyz="0 0 0.025"/>
      <geometry><capsule radius="0.01" length="0.030000000000000002"/></geometry></visual>
  </link>
  <joint name="bh_j32_joint" type="revolute">
    <parent link="bh_finger_31_link"/><child link="bh_finger_32_link"/>
    <origin xyz="-0.05 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.4435" effort="2.5" velocity="2.0"/>
  </joint>
  <joint name="bh_j33_joint" type="revolute">
    <parent link="bh_finger_32_link"/><child link="bh_finger_33_link"/>
    <origin xyz="0 0 0.07"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.8378" effort="1.0" velocity="2.0"/>
  </joint>
</robot>
