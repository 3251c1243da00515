"""Judging detected grasps against a scene whose true object outlines are known.

Used by the tests, the benchmark and the demo summary. A reported grasp (a ``grasps`` entry
of the candidates document) is *valid* when every contact lies within ``max_distance_px`` of
the true boundary, every direction is within ``max_angle_rad`` of the true normal into the
material (for a contact at a corner: of the corner's normal cone, see
:meth:`Boundary.cone_normals`), every region has both ends on the boundary and is at least
one finger width long (for a ``region`` or ``reduced`` guarantee; a ``point`` contact's
region is the stretch of its stated tolerance either side), and the grasp is force-closure
(true normals) for every combination of region start, contact point and region end at
``mu``, and for the reported contacts at the reported ``mu_min``.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass

import numpy as np

from grasp_vision.contours import signed_area
from grasp_vision.force_closure import is_force_closure
from grasp_vision.synthetic import Shape


@dataclass(frozen=True)
class Boundary:
    """All edges of a scene's outlines, oriented so that the left normal enters material."""

    starts: np.ndarray  # (E, 2)
    ends: np.ndarray  # (E, 2)

    @classmethod
    def of(cls, shapes: list[Shape]) -> Boundary:
        starts, ends = [], []
        for shape in shapes:
            for polygon, outer in [(shape.outer, True)] + [(h, False) for h in shape.holes]:
                if (signed_area(polygon) > 0) != outer:
                    polygon = polygon[::-1]
                following = np.roll(polygon, -1, axis=0)
                real = np.linalg.norm(following - polygon, axis=1) > 1e-9  # no repeated points
                starts.append(polygon[real])
                ends.append(following[real])
        return cls(np.vstack(starts), np.vstack(ends))

    def _distances(self, points: np.ndarray) -> np.ndarray:
        """Distance (N, E) of every point to every edge."""
        edge = self.ends - self.starts
        length_sq = np.maximum((edge * edge).sum(axis=1), 1e-12)
        t = ((points[:, None] - self.starts[None]) * edge[None]).sum(axis=2) / length_sq
        closest = self.starts[None] + np.clip(t, 0, 1)[..., None] * edge[None]
        return np.linalg.norm(points[:, None] - closest, axis=2)

    def _normals(self) -> np.ndarray:
        """Unit normal into the material of every edge (E, 2)."""
        edge = self.ends - self.starts
        tangent = edge / np.maximum(np.linalg.norm(edge, axis=1, keepdims=True), 1e-6)
        return np.column_stack([-tangent[:, 1], tangent[:, 0]])

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (N,) to the boundary and unit normal into the material (N, 2)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        distance = self._distances(points)
        best = np.argmin(distance, axis=1)
        return distance[np.arange(len(points)), best], self._normals()[best]

    def cone_normals(self, points: np.ndarray, directions: np.ndarray, radius: float
                     ) -> np.ndarray:
        """The true normal (N, 2) at each point nearest to its direction: the boundary's
        normals within ``radius`` of the point (at least the nearest edge's) make its normal
        cone, and at a corner every direction between two of them is a normal (a finger
        there may push along any, the corner being blunt at the finger's scale)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        distance = self._distances(points)
        near = distance <= np.maximum(distance.min(axis=1, keepdims=True), radius)
        normals = self._normals()
        directions = np.asarray(directions, dtype=float).reshape(-1, 2)
        directions = directions / np.maximum(np.linalg.norm(directions, axis=1,
                                                            keepdims=True), 1e-12)
        chosen = np.empty_like(directions)
        for k, direction in enumerate(directions):
            cone = normals[near[k]]
            angles = np.arccos(np.clip(cone @ direction, -1.0, 1.0))
            spans = np.arccos(np.clip(cone @ cone.T, -1.0, 1.0))
            between = np.abs(angles[:, None] + angles[None] - spans) < 1e-3
            inside = between[~np.eye(len(cone), dtype=bool)].any()
            chosen[k] = direction if inside else cone[np.argmin(angles)]
        return chosen


def grasp_problems(grasp: dict, boundary: Boundary, mu: float, finger_px: float,
                   max_distance_px: float = 2.5, max_angle_rad: float = np.radians(12.0)
                   ) -> list[str]:
    """Why a reported grasp is not valid (empty when it is)."""
    problems = []
    contacts = grasp['contacts']
    points = np.array([c['point_px'] for c in contacts], dtype=float)
    directions = np.array([c['direction'] for c in contacts], dtype=float)
    starts = np.array([c['region_px'][0] for c in contacts], dtype=float)
    ends = np.array([c['region_px'][1] for c in contacts], dtype=float)
    distance, _ = boundary.nearest(points)
    if (distance > max_distance_px).any():
        problems.append(f'contact off the boundary by {distance.max():.2f} px')
    normal = boundary.cone_normals(points, directions, max_distance_px)
    error = np.arccos(np.clip((normal * directions).sum(axis=1)
                              / np.linalg.norm(directions, axis=1), -1.0, 1.0))
    if (error > max_angle_rad).any():
        problems.append(f'direction off the normal by {np.degrees(error.max()):.1f}')
    end_distance, _ = boundary.nearest(np.vstack([starts, ends]))
    if (end_distance > max_distance_px).any():
        problems.append('region end off the boundary')
    if grasp.get('guarantee', 'region') != 'point' \
            and (np.linalg.norm(ends - starts, axis=1) < finger_px).any():
        problems.append('region shorter than a finger')
    candidates = np.stack([starts, points, ends], axis=1)  # (3 contacts, 3 choices, 2)
    _, end_normals = boundary.nearest(np.vstack([starts, ends]))
    true_normals = np.stack([end_normals[:3], normal, end_normals[3:]], axis=1)
    choices = np.array(list(itertools.product(range(3), repeat=3)))
    fingers = np.arange(3)
    combo_points = candidates[fingers, choices]
    combo_normals = true_normals[fingers, choices]
    if not is_force_closure(combo_points, combo_normals, mu).all():
        problems.append(f'not force-closure at mu={mu} for some region point combination')
    if not is_force_closure(points, normal, grasp['mu_min'] * 1.0001):
        problems.append(f"not force-closure at the reported mu_min={grasp['mu_min']}")
    return problems


@dataclass(frozen=True)
class ObjectTally:
    """How the grasps of one document fare against several true outlines (counts)."""

    on_any_outline: int  # every contact within the distance of some outline
    on_one_outline: int  # every contact within the distance of one and the same outline
    valid: int  # of those, valid against that outline (:func:`grasp_problems`)
    objects_held: int  # outlines with at least one valid grasp


def tally_objects(document: dict, shapes: list[Shape], mu: float, finger_px: float,
                  max_distance_px: float = 2.0) -> ObjectTally:
    """Judge each grasp of a candidates document against the outline of the one shape all
    its contacts lie on (a grasp across two objects is on neither)."""
    boundaries = [Boundary.of([shape]) for shape in shapes]
    everything = Boundary.of(shapes)
    on_any = on_one = valid = 0
    held = set()
    for grasp in document['grasps']:
        points = np.array([c['point_px'] for c in grasp['contacts']], dtype=float)
        if (everything.nearest(points)[0] > max_distance_px).any():
            continue
        on_any += 1
        for index, boundary in enumerate(boundaries):
            if (boundary.nearest(points)[0] <= max_distance_px).all():
                on_one += 1
                if not grasp_problems(grasp, boundary, mu, finger_px,
                                      max_distance_px=max_distance_px):
                    valid += 1
                    held.add(index)
                break
    return ObjectTally(on_any, on_one, valid, len(held))


def load_outlines(path: str) -> list[Shape]:
    """True outlines from a JSON file with ``outlines_px``: one (N, 2) polygon per object."""
    with open(path, encoding='utf-8') as stream:
        outlines = json.load(stream)['outlines_px']
    return [Shape(f'outline_{k}', np.array(points, dtype=float))
            for k, points in enumerate(outlines)]
