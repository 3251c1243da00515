"""Direct capture of a lying object by the Barrett-type hand (SPEC 3.3), ROS-free.

From a candidates document (SPEC 5) and the camera (K and its pose in the world), each
ranked triplet's contacts go to the object's top plane, then to a finger configuration
(:mod:`grasp_executor.configuration`); the first reachable triplet gives the plan. Phases, in
world coordinates (metres, radians), palm facing down:

1. ``approach``: palm above the grasp centre at ``approach_height_m``, spread set, fingers open;
2. ``descend``: palm lowered so the fingertips reach the contacts at mid-thickness;
3. ``close``: each proximal joint driven past its contact angle (the effort limit squeezes);
4. ``lift``: palm raised by ``lift_m``; 5. ``hold``.

The contact angle of a finger solves ``A2 sin q + A3 sin(q + c q) = reach - r`` (reach along
its closing line, r the fingertip radius); the palm height puts the fingertips, on average,
at the object's mid-thickness.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from grasp_executor.capture import Phase
from grasp_executor.configuration import Configuration, closing_lines, find_configuration
from grasp_executor.geometry import directions_to_plane, pixels_to_plane
from sim_bridge.hands import BarrettModel

SQUEEZE_RAD = 0.5  # planned closing limit past the expected contact angle


@dataclass(frozen=True)
class DirectPlan:
    rank: int  # rank of the executed triplet in the candidates document
    contacts: np.ndarray  # (3, 2) world contacts on the top plane
    configuration: Configuration
    phases: list[Phase]


def _reach(model: BarrettModel, angle: float) -> float:
    return model.proximal * math.sin(angle) + model.distal * math.sin(
        angle * (1 + model.distal_coupling))


def _drop(model: BarrettModel, angle: float) -> float:
    return model.proximal * math.cos(angle) + model.distal * math.cos(
        angle * (1 + model.distal_coupling))


def contact_angle(model: BarrettModel, reach: float) -> float:
    """Proximal angle (rad) at which the fingertip surface reaches ``reach`` (m)."""
    target = reach - model.link_width / 2
    high = model.proximal_limits[1] * 0.6
    if target <= 0:
        return 0.0
    if target >= _reach(model, high):
        return high
    return brentq(lambda q: _reach(model, q) - target, 0.0, high)


def plan_direct(document: dict, k: np.ndarray, camera_position: np.ndarray,
                camera_rotation: np.ndarray, model: BarrettModel, mu: float,
                object_height_m: float, approach_height_m: float = 0.3,
                lift_m: float = 0.10) -> DirectPlan | None:
    """The first reachable triplet of ``document`` as a direct-capture plan, or None."""
    for grasp in document.get('grasps', []):
        pixels = np.array([c['point_px'] for c in grasp['contacts']], float)
        image_directions = np.array([c['direction'] for c in grasp['contacts']], float)
        try:
            points = pixels_to_plane(pixels, k, camera_position, camera_rotation,
                                     object_height_m)[:, :2]
            normals = directions_to_plane(pixels, image_directions, k, camera_position,
                                          camera_rotation, object_height_m)
        except ValueError:
            continue
        found = find_configuration(model, points, normals, mu)
        if found is None:
            continue
        return DirectPlan(grasp['rank'], points, found,
                          _phases(model, found, object_height_m, approach_height_m, lift_m))
    return None


def force_weights(model: BarrettModel, found: Configuration) -> dict[str, float]:
    """Relative squeeze of each proximal joint (max 1) that balances the three closing forces:
    the least-norm weights w with sum(w_i d_i) = 0 and sum(w) = 1 (two parallel fingers
    against one give 0.5, 0.5, 1)."""
    _, directions = closing_lines(model, found.palm, found.spread)
    system = np.vstack([directions.T, np.ones(3)])
    solution = np.linalg.lstsq(system, np.array([0.0, 0.0, 1.0]), rcond=None)[0]
    weights = np.clip(solution / np.abs(solution).max(), 0.2, 1.0)
    return dict(zip(model.proximal_joints, (float(w) for w in weights), strict=True))


def _phases(model: BarrettModel, found: Configuration, height: float, approach: float,
            lift: float) -> list[Phase]:
    x, y, yaw = found.palm
    angles = [0.0, 0.0, 0.0]
    for contact, finger in enumerate(found.fingers):
        angles[finger] = contact_angle(model, found.reach[contact])
    palm_z = height / 2 + float(np.mean([_drop(model, a) for a in angles]))
    spread = {name: found.spread for name in model.spread_joints}
    opened = {name: 0.0 for name in model.proximal_joints}
    closed = {name: min(a + SQUEEZE_RAD, model.proximal_limits[1])
              for name, a in zip(model.proximal_joints, angles, strict=True)}
    return [
        Phase('approach', {'palm': (x, y, approach, yaw), 'joints': {**spread, **opened}}),
        Phase('descend', {'palm': (x, y, palm_z, yaw), 'joints': {**spread, **opened}},
              {'contact_angles': angles}),
        Phase('close', {'palm': (x, y, palm_z, yaw), 'joints': {**spread, **closed}},
              {'force_weights': force_weights(model, found)}),
        Phase('lift', {'palm': (x, y, palm_z + lift, yaw), 'joints': {**spread, **closed}}),
        Phase('hold', {'palm': (x, y, palm_z + lift, yaw), 'joints': {**spread, **closed}}),
    ]
