"""The hands' models for planning: the Barrett BH8-282-type hand (SPEC 3.3) and the two finger
units (SPEC 3.4), read from their YAML files (``config/barrett_bh8_282.yaml``,
``config/finger_units.yaml``), every value checked against the ranges below.

ROS-free and PyBullet-free; the simulator builds its bodies from the same models
(:mod:`sim_bridge.hand_urdf`, :mod:`sim_bridge.finger_units`).

Barrett palm frame: origin at the centre of the palm surface, z out of the palm towards the
object, F3 on +x, F1 on (-x, +y) and F2 on (-x, -y) (positions from the YAML). Closing
directions in the palm plane: F3 along -x, F1 along (cos s, -sin s) and F2 along
(cos s, sin s) for the spread s (bh_j11_joint = bh_j21_joint = s): s = 0 puts F1 and F2 side
by side against F3, s = pi/3 spaces the three closing lines 120 degrees apart through one
point on the x axis, s = pi/2 opposes F1 and F2. Finger flexion q = 0 points a finger
straight out of the palm; positive q flexes it towards its closing direction; the distal
joint follows ``distal_coupling * q``.

Finger units: each fingertip sphere sits at the end of a rod along -y, carried by three
prismatic joints (x, z, y) from a fixed base. Joint positions are the tip's offsets from its
home point (world frame, metres); efforts are forces (N) and limit how hard a tip pushes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.spatial.transform import Rotation

from grasp_vision.config import config_path
from grasp_vision.textfiles import load_yaml

HAND_FILES = {'barrett': 'barrett_bh8_282.yaml', 'finger_units': 'finger_units.yaml'}
# What a hand file may hold: sizes and offsets (m), joint limits (rad or m), efforts (N m or N).
SIZE_RANGE_M = (0.001, 1.0)
OFFSET_RANGE_M = (-1.0, 1.0)
LIMIT_RANGE = (-2.0 * math.pi, 2.0 * math.pi)
EFFORT_RANGE = (0.001, 10_000.0)
COUPLING_RANGE = (0.0, 2.0)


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

    def effort_limit(self, joint: str) -> float:
        """The largest effort (N m) of a joint of this hand."""
        if joint in self.spread_joints:
            return float(self.max_effort['spread'])
        if joint in self.distal_joints:
            return float(self.max_effort['distal'])
        if joint in self.proximal_joints:
            return float(self.max_effort['proximal'])
        raise ValueError(f'{joint!r} is not a joint of this hand')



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


@dataclass(frozen=True)
class FingerUnitsModel:
    tip_radius: float
    rod_length: float
    rod_radius: float
    homes: tuple[tuple[float, float, float], ...]
    joints: tuple[tuple[str, str, str], ...]
    limits: tuple[tuple[float, float], ...]  # x, z, y
    max_effort: float

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(name for unit in self.joints for name in unit)


def load_finger_units(path: str) -> FingerUnitsModel:
    """Read the finger-unit YAML; raises ValueError on a missing or bad entry."""
    document = load_yaml(path)
    try:
        units, limits = document['units'], document['limits']
        if not isinstance(units, list) or len(units) != 2:
            raise ValueError(f'units must be a list of two units, got {units!r}')
        if not isinstance(limits, list) or len(limits) != 3:
            raise ValueError(f'limits must be three [lower, upper] pairs, got {limits!r}')
        model = FingerUnitsModel(
            tip_radius=model_number(document['tip_radius_m'], 'tip_radius_m', SIZE_RANGE_M),
            rod_length=model_number(document['rod_length_m'], 'rod_length_m', SIZE_RANGE_M),
            rod_radius=model_number(document['rod_radius_m'], 'rod_radius_m', SIZE_RANGE_M),
            homes=tuple(model_vector(unit['home_m'], 3, 'home_m', OFFSET_RANGE_M)
                        for unit in units),
            joints=tuple(model_joint_names([(unit['joints'], 3, 'joints') for unit in units])),
            limits=tuple(model_limits(pair, 'limits', OFFSET_RANGE_M) for pair in limits),
            max_effort=model_number(document['max_effort_n'], 'max_effort_n', EFFORT_RANGE))
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f'{path}: not a finger-unit description ({error})') from error
    return model
