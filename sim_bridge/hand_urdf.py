"""The Barrett BH8-282-type hand as a URDF for the simulator (SPEC 3.3): the model of
:mod:`grasp_executor.hands` (frames and joint signs there) with simple collision geometry,
capsule links and a cylinder palm.
"""
from __future__ import annotations

import math

from grasp_executor.hands import BarrettModel, load_barrett


def _capsule_link(name: str, length: float, radius: float, mass: float) -> str:
    core = max(length - 2 * radius, 1e-3)
    inertia = mass * (3 * radius ** 2 + length ** 2) / 12
    return f"""  <link name="{name}">
    <inertial><origin xyz="0 0 {length / 2}"/><mass value="{mass}"/>
      <inertia ixx="{inertia}" iyy="{inertia}" izz="{mass * radius ** 2 / 2}" ixy="0" ixz="0"
               iyz="0"/></inertial>
    <collision><origin xyz="0 0 {length / 2}"/>
      <geometry><capsule radius="{radius}" length="{core}"/></geometry></collision>
    <visual><origin xyz="0 0 {length / 2}"/>
      <geometry><capsule radius="{radius}" length="{core}"/></geometry></visual>
  </link>
"""


def barrett_urdf(model: BarrettModel, link_mass: float = 0.05, palm_mass: float = 1.0) -> str:
    """URDF text of the hand (see the module docstring for frames and joint signs)."""
    r, h = model.palm_radius, model.palm_height
    palm_inertia = palm_mass * (3 * r ** 2 + h ** 2) / 12
    parts = [f"""<?xml version="1.0"?>
<robot name="barrett_bh8_282">
  <link name="bh_palm">
    <inertial><origin xyz="0 0 {-h / 2}"/><mass value="{palm_mass}"/>
      <inertia ixx="{palm_inertia}" iyy="{palm_inertia}" izz="{palm_mass * r ** 2 / 2}"
               ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 {-h / 2}"/>
      <geometry><cylinder radius="{r}" length="{h}"/></geometry></collision>
    <visual><origin xyz="0 0 {-h / 2}"/>
      <geometry><cylinder radius="{r}" length="{h}"/></geometry></visual>
  </link>
"""]
    headings = [0.0, 0.0, math.pi]  # closing direction of each finger at zero spread
    radius = model.link_width / 2
    for finger, ((bx, by), heading) in enumerate(zip(model.finger_bases, headings,
                                                     strict=True)):
        number = finger + 1
        knuckle, proximal, distal = (f'bh_finger_{number}{k}_link' for k in (1, 2, 3))
        parts.append(f"""  <link name="{knuckle}">
    <inertial><mass value="{link_mass}"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
""")
        if finger < 2:
            axis = '0 0 -1' if finger == 0 else '0 0 1'  # F1 and F2 spread mirrored
            low, high = model.spread_limits
            effort = model.max_effort['spread']
            parts.append(f"""  <joint name="{model.spread_joints[finger]}" type="revolute">
    <parent link="bh_palm"/><child link="{knuckle}"/>
    <origin xyz="{bx} {by} 0" rpy="0 0 {heading}"/><axis xyz="{axis}"/>
    <limit lower="{low}" upper="{high}" effort="{effort}" velocity="2.0"/>
  </joint>
""")
        else:
            parts.append(f"""  <joint name="bh_f3_base_joint" type="fixed">
    <parent link="bh_palm"/><child link="{knuckle}"/>
    <origin xyz="{bx} {by} 0" rpy="0 0 {heading}"/>
  </joint>
""")
        parts.append(_capsule_link(proximal, model.proximal, radius, link_mass))
        parts.append(_capsule_link(distal, model.distal, radius, link_mass))
        for joint, parent, child, origin, limits, effort in (
                (model.proximal_joints[finger], knuckle, proximal, f'{-model.knuckle} 0 0',
                 model.proximal_limits, model.max_effort['proximal']),
                (model.distal_joints[finger], proximal, distal, f'0 0 {model.proximal}',
                 model.distal_limits, model.max_effort['distal'])):
            parts.append(f"""  <joint name="{joint}" type="revolute">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{origin}"/><axis xyz="0 1 0"/>
    <limit lower="{limits[0]}" upper="{limits[1]}" effort="{effort}" velocity="2.0"/>
  </joint>
""")
    parts.append('</robot>\n')
    return ''.join(parts)


def main() -> None:
    """``python -m sim_bridge.hand_urdf HAND.yaml``: print the hand's URDF (how urdf/ is made)."""
    import sys
    if len(sys.argv) != 2:
        sys.exit('usage: python -m sim_bridge.hand_urdf HAND.yaml > HAND.urdf')
    sys.stdout.write(barrett_urdf(load_barrett(sys.argv[1])))


if __name__ == '__main__':
    main()
