"""Hand models shared with the planner: the Barrett BH8-282-type hand as a URDF (SPEC 3.3).

ROS-free and PyBullet-free. The hand's YAML (``config/barrett_bh8_282.yaml``) gives the palm,
link lengths, joint names, limits and the distal coupling; :func:`barrett_urdf` turns it into
a URDF with simple collision geometry (capsule links, cylinder palm).

Palm frame: origin at the centre of the palm surface, z out of the palm towards the object,
F3 on +x, F1 on (-x, +y) and F2 on (-x, -y) (positions from the YAML). Closing directions
in the palm plane: F3 along -x, F1 along (cos s, -sin s) and F2 along (cos s, sin s) for the
spread s (bh_j11_joint = bh_j21_joint = s): s = 0 puts F1 and F2 side by side against F3,
s = pi/3 spaces the three closing lines 120 degrees apart through one point on the x axis,
s = pi/2 opposes F1 and F2.
Finger flexion q = 0 points a finger straight out of the palm; positive q flexes it towards its
closing direction; the distal joint follows ``distal_coupling * q``.
"""
from __future__ import annotations

import math
import os
import pathlib
from dataclasses import dataclass

from scipy.spatial.transform import Rotation

from grasp_vision.textfiles import load_yaml

HAND_FILES = {'barrett': 'barrett_bh8_282.yaml', 'finger_units': 'finger_units.yaml'}
# What a hand file may hold: sizes and offsets (m), joint limits (rad or m), efforts (N m or N).
SIZE_RANGE_M = (0.001, 1.0)
OFFSET_RANGE_M = (-1.0, 1.0)
LIMIT_RANGE = (-2.0 * math.pi, 2.0 * math.pi)
EFFORT_RANGE = (0.001, 10_000.0)
COUPLING_RANGE = (0.0, 2.0)


def config_path(*parts: str) -> str:
    """Path of a file under the package's config folder: the installed package's
    share/grasp_vision/config, else the source tree's config/."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('grasp_vision'), 'config', *parts)
    except (ImportError, LookupError, OSError):
        return str(pathlib.Path(__file__).resolve().parents[1].joinpath('config', *parts))


def default_hand_config(hand: str) -> str:
    """Path of a hand's YAML (``barrett`` or ``finger_units``) in the package config."""
    return config_path(HAND_FILES[hand])


@dataclass(frozen=True)
class BarrettModel:
    """Barrett-type hand dimensions (m), joint names, limits (rad) and efforts (N m)."""

    palm_radius: float
    palm_height: float
    finger_bases: tuple[tuple[float, float], ...]
    knuckle: float
    proximal: float
    distal: float
    link_width: float
    spread_joints: tuple[str, str]
    proximal_joints: tuple[str, str, str]
    distal_joints: tuple[str, str, str]
    spread_limits: tuple[float, float]
    proximal_limits: tuple[float, float]
    distal_limits: tuple[float, float]
    distal_coupling: float
    max_effort: dict

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.spread_joints + self.proximal_joints + self.distal_joints



def tilt_rotation(tilt) -> Rotation:
    """The palm's tilt: a rotation about a world-horizontal axis, given as the rotation
    vector's world x and y components (rad), applied after the palm's yaw."""
    return Rotation.from_rotvec([float(tilt[0]), float(tilt[1]), 0.0])


def palm_quaternion(palm) -> tuple[float, float, float, float]:
    """Orientation (x, y, z, w) of a palm facing down for a palm target (x, y, z, yaw[,
    tilt x, tilt y]): turned by ``yaw`` about world z, then tilted (:func:`tilt_rotation`)."""
    tilt = palm[4:6] if len(palm) >= 6 else (0.0, 0.0)
    rotation = tilt_rotation(tilt) * Rotation.from_euler('xyz', [math.pi, 0.0, palm[3]])
    return tuple(float(v) for v in rotation.as_quat())


def model_number(value, what: str, span: tuple[float, float]) -> float:
    """A hand file's number, checked: finite and within ``span`` (bools are not numbers)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not span[0] <= value <= span[1]:
        raise ValueError(f'{what} must be a number in [{span[0]:g}, {span[1]:g}], '
                         f'got {value!r}')
    return float(value)


def model_vector(values, count: int, what: str, span: tuple[float, float]) -> tuple:
    """``count`` numbers of a hand file, each within ``span``."""
    if not isinstance(values, (list, tuple)) or len(values) != count:
        raise ValueError(f'{what} must be a list of {count} numbers, got {values!r}')
    return tuple(model_number(v, what, span) for v in values)


def model_limits(values, what: str, span: tuple[float, float] = LIMIT_RANGE
                 ) -> tuple[float, float]:
    """A joint's [lower, upper] limits, lower below upper."""
    low, high = model_vector(values, 2, what, span)
    if low >= high:
        raise ValueError(f'{what}: lower limit {low:g} is not below the upper {high:g}')
    return low, high


def model_joint_names(groups: list[tuple[object, int, str]]) -> list[tuple[str, ...]]:
    """Joint-name lists (names, count, what) of a hand file: non-empty strings, all distinct
    (PyBullet crashed on a URDF naming a joint twice)."""
    result = []
    for names, count, what in groups:
        if not isinstance(names, (list, tuple)) or len(names) != count or not all(
                isinstance(name, str) and name for name in names):
            raise ValueError(f'{what} must be {count} non-empty joint names, got {names!r}')
        result.append(tuple(names))
    every = [name for names in result for name in names]
    if len(set(every)) != len(every):
        raise ValueError(f'a joint name is used twice in {every}')
    return result


def load_barrett(path: str) -> BarrettModel:
    """Read a Barrett-type hand YAML; raises ValueError on a missing or bad entry (each value
    is checked against the ranges above)."""
    document = load_yaml(path)
    try:
        palm, links, joints, limits, effort = (document[key] for key in (
            'palm', 'links', 'joints', 'limits', 'max_effort'))
        spread, proximal, distal = model_joint_names([
            (joints['spread'], 2, 'joints spread'), (joints['proximal'], 3, 'joints proximal'),
            (joints['distal'], 3, 'joints distal')])
        bases = palm['finger_bases_m']
        if not isinstance(bases, list) or len(bases) != 3:
            raise ValueError(f'palm finger_bases_m must be 3 points, got {bases!r}')
        model = BarrettModel(
            palm_radius=model_number(palm['radius_m'], 'palm radius_m', SIZE_RANGE_M),
            palm_height=model_number(palm['height_m'], 'palm height_m', SIZE_RANGE_M),
            finger_bases=tuple(model_vector(b, 2, 'palm finger_bases_m', OFFSET_RANGE_M)
                               for b in bases),
            knuckle=model_number(links['knuckle_m'], 'links knuckle_m', SIZE_RANGE_M),
            proximal=model_number(links['proximal_m'], 'links proximal_m', SIZE_RANGE_M),
            distal=model_number(links['distal_m'], 'links distal_m', SIZE_RANGE_M),
            link_width=model_number(links['width_m'], 'links width_m', SIZE_RANGE_M),
            spread_joints=spread, proximal_joints=proximal, distal_joints=distal,
            spread_limits=model_limits(limits['spread'], 'limits spread'),
            proximal_limits=model_limits(limits['proximal'], 'limits proximal'),
            distal_limits=model_limits(limits['distal'], 'limits distal'),
            distal_coupling=model_number(document['distal_coupling'], 'distal_coupling',
                                         COUPLING_RANGE),
            max_effort={key: model_number(effort[key], f'max_effort {key}', EFFORT_RANGE)
                        for key in ('spread', 'proximal', 'distal')})
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f'{path}: not a Barrett hand description ({error})') from error
    return model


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
    """``python -m sim_bridge.hands HAND.yaml``: print the hand's URDF (how urdf/ is made)."""
    import sys
    if len(sys.argv) != 2:
        sys.exit('usage: python -m sim_bridge.hands HAND.yaml > HAND.urdf')
    sys.stdout.write(barrett_urdf(load_barrett(sys.argv[1])))


if __name__ == '__main__':
    main()
