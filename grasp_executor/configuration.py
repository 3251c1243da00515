"""Finger configuration of a Barrett-type hand for a contact triplet (SPEC 3.3), ROS-free.

Seen from above with the palm parallel to the table and facing down, every finger closes
along a line in the table plane: it starts at the finger's proximal joint and runs along its
closing direction (palm-frame conventions in :mod:`sim_bridge.hands`; the palm faces down, so
palm y is world -y). A triplet of contacts (points and force directions into the material, in
table coordinates, metres) is reachable by a palm pose (x, y, yaw) and spread s when

- each contact lies on its finger's closing line (perpendicular distance below
  :data:`LINE_TOLERANCE_M`),
- each finger's closing direction is within the contact's friction cone (angle to the force
  direction below atan(mu) - margin),
- each contact is within the finger's reach along its line: between :data:`MIN_REACH` and
  :data:`MAX_REACH` of the extended finger length, ahead of the joint,
- the spread is within its limits.

Every assignment of F3 to one of the contacts (and F1/F2 to the other two, both orders) is
solved by least squares from three starting spreads (palm over the contacts' centroid, F3
closing against its contact's force); the best reachable one is kept, scored by
its smallest friction and reach margins.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from grasp_vision.force_closure import cross2
from sim_bridge.hands import BarrettModel

LINE_TOLERANCE_M = 0.002
MIN_REACH = 0.15
MAX_REACH = 0.9


@dataclass(frozen=True)
class Configuration:
    """A reachable hand configuration: palm (x, y, yaw), spread, finger of each contact."""

    palm: tuple[float, float, float]
    spread: float
    fingers: tuple[int, int, int]  # finger index (0 = F1, 1 = F2, 2 = F3) of each contact
    reach: tuple[float, float, float]  # distance of each contact along its closing line (m)
    margin: float  # smallest of the friction-angle and reach margins (rad, or m / length)


def closing_lines(model: BarrettModel, palm: tuple[float, float, float], spread: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Start points (3, 2) and unit directions (3, 2) of F1, F2, F3 in table coordinates."""
    x, y, yaw = palm
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s], [s, c]])
    directions = np.array([[math.cos(spread), -math.sin(spread)],
                           [math.cos(spread), math.sin(spread)], [-1.0, 0.0]])
    bases = np.array(model.finger_bases, float)
    joints = bases - model.knuckle * directions
    flip = np.array([1.0, -1.0])  # palm facing down: palm y is table -y
    starts = (joints * flip) @ rotation.T + [x, y]
    return starts, (directions * flip) @ rotation.T


def _residuals(unknowns, model, points, fingers):
    starts, directions = closing_lines(model, tuple(unknowns[:3]), unknowns[3])
    offsets = points - starts[list(fingers)]
    return cross2(directions[list(fingers)], offsets)


def _evaluate(model, unknowns, points, normals, fingers, limit):
    starts, directions = closing_lines(model, tuple(unknowns[:3]), unknowns[3])
    starts, directions = starts[list(fingers)], directions[list(fingers)]
    offsets = points - starts
    distance = np.abs(cross2(directions, offsets))
    reach = (offsets * directions).sum(axis=1)
    length = model.proximal + model.distal
    angle = np.arccos(np.clip((directions * normals).sum(axis=1), -1.0, 1.0))
    low, high = model.spread_limits
    ok = (distance.max() < LINE_TOLERANCE_M and (angle < limit).all()
          and (reach > MIN_REACH * length).all() and (reach < MAX_REACH * length).all()
          and low <= unknowns[3] <= high)
    margin = min(float((limit - angle).min()),
                 float(np.minimum(reach / length - MIN_REACH, MAX_REACH - reach / length).min()))
    return ok, reach, margin


def find_configuration(model: BarrettModel, points: np.ndarray, normals: np.ndarray,
                       mu: float, margin_rad: float = 0.035) -> Configuration | None:
    """The best reachable configuration for contacts (3, 2) with force directions (3, 2)."""
    points = np.asarray(points, float)
    normals = np.asarray(normals, float)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    limit = math.atan(mu) - margin_rad
    centre = points.mean(axis=0)
    bounds = ([-np.inf, -np.inf, -np.inf, model.spread_limits[0]],
              [np.inf, np.inf, np.inf, model.spread_limits[1]])
    best = None
    for f3 in range(3):
        others = [k for k in range(3) if k != f3]
        for order in (others, others[::-1]):
            fingers = [0, 0, 0]
            fingers[order[0]], fingers[order[1]], fingers[f3] = 0, 1, 2
            # Start with F3's closing direction along its contact's force direction.
            yaw0 = math.atan2(-normals[f3][1], -normals[f3][0])
            for spread in (0.2, 0.8, 1.4):
                guess = np.array([centre[0], centre[1], yaw0, spread])
                solution = least_squares(_residuals, guess, args=(model, points, fingers),
                                         bounds=bounds)
                ok, reach, margin = _evaluate(model, solution.x, points, normals, fingers, limit)
                if ok and (best is None or margin > best.margin):
                    best = Configuration(tuple(float(v) for v in solution.x[:3]),
                                         float(solution.x[3]), tuple(fingers),
                                         tuple(float(r) for r in reach), margin)
    return best
