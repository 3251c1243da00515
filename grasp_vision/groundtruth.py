"""Judging detected grasps against a scene whose true object outlines are known.

Used by the tests, the benchmark and the demo summary. A reported grasp (a ``grasps`` entry
of the candidates document) is *valid* when every contact lies within ``max_distance_px`` of
the true boundary, every direction is within ``max_angle_rad`` of the true normal into the
material, every region is at least one finger width long with both ends on the boundary, and
the grasp is force-closure (true normals) for every combination of region start, contact
point and region end at ``mu``, and for the reported contacts at the reported ``mu_min``.
"""
from __future__ import annotations

import itertools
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
                starts.append(polygon)
                ends.append(np.roll(polygon, -1, axis=0))
        return cls(np.vstack(starts), np.vstack(ends))

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (N,) to the boundary and unit normal into the material (N, 2)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        edge = self.ends - self.starts
        length_sq = np.maximum((edge * edge).sum(axis=1), 1e-12)
        t = ((points[:, None] - self.starts[None]) * edge[None]).sum(axis=2) / length_sq
        closest = self.starts[None] + np.clip(t, 0, 1)[..., None] * edge[None]
        distance = np.linalg.norm(points[:, None] - closest, axis=2)
        best = np.argmin(distance, axis=1)
        tangent = edge[best] / np.sqrt(length_sq[best])[:, None]
        return distance[np.arange(len(points)), best], np.column_stack([-tangent[:, 1],
                                                                        tangent[:, 0]])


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
    distance, normal = boundary.nearest(points)
    if (distance > max_distance_px).any():
        problems.append(f'contact off the boundary by {distance.max():.2f} px')
    cosine = np.clip((directions * normal).sum(axis=1), -1.0, 1.0)
    if (np.arccos(cosine) > max_angle_rad).any():
        problems.append(f'direction off the normal by {np.degrees(np.arccos(cosine).max()):.1f}')
    end_distance, _ = boundary.nearest(np.vstack([starts, ends]))
    if (end_distance > max_distance_px).any():
        problems.append('region end off the boundary')
    if (np.linalg.norm(ends - starts, axis=1) < finger_px).any():
        problems.append('region shorter than a finger')
    candidates = np.stack([starts, points, ends], axis=1)  # (3 contacts, 3 choices, 2)
    _, true_normals = boundary.nearest(candidates.reshape(-1, 2))
    true_normals = true_normals.reshape(3, 3, 2)
    choices = np.array(list(itertools.product(range(3), repeat=3)))
    fingers = np.arange(3)
    combo_points = candidates[fingers, choices]
    combo_normals = true_normals[fingers, choices]
    if not is_force_closure(combo_points, combo_normals, mu).all():
        problems.append(f'not force-closure at mu={mu} for some region point combination')
    if not is_force_closure(points, normal, grasp['mu_min'] * 1.0001):
        problems.append(f"not force-closure at the reported mu_min={grasp['mu_min']}")
    return problems
