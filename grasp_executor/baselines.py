"""Baseline grasp choices for the success benchmark (issue 5), ROS-free.

Both use the planner's hand model, phases and executor, and the object's outer contour from
the candidates (world x, y on the top plane, metres), but none of the detector's
regions or force-closure test:

- ``centroid``: the Barrett's three fingers at 120 degrees (spread pi/3) around the
  silhouette's area centroid, palm yaw 0; each finger's contact is where its closing line
  first enters the outline.
- ``antipodal``: the outline-point pair whose inward normals are most nearly opposite and
  along the line joining them (within the hand's span), pinched by F3 on one point against
  F1 and F2 side by side on the other, through the planner's configuration search.
"""
from __future__ import annotations

import math

import numpy as np

from grasp_executor import direct
from grasp_executor.configuration import Configuration, closing_lines, find_configuration
from grasp_executor.hands import BarrettModel
from grasp_executor.outline import area_centroid, signed_area
from grasp_vision.candidates import Candidates

SOURCES = ('detector', 'centroid', 'antipodal')

TRIPOD_SPREAD = math.pi / 3
SAMPLE_SPACING_M = 0.004  # outline resampling for the antipodal search
PAIR_OFFSET_M = 0.025  # F1 and F2 straddle their contact by this much each side
MAX_SPAN_M = 0.11


def _ray_entry(start: np.ndarray, direction: np.ndarray, outline: np.ndarray) -> float | None:
    """Distance along the ray to its first crossing of the outline, or None."""
    a, b = outline, np.roll(outline, -1, axis=0)
    edge = b - a
    denominator = direction[0] * edge[:, 1] - direction[1] * edge[:, 0]
    offset = a - start
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (offset[:, 0] * edge[:, 1] - offset[:, 1] * edge[:, 0]) / denominator
        u = (offset[:, 0] * direction[1] - offset[:, 1] * direction[0]) / denominator
    hits = t[(np.abs(denominator) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)]
    return float(hits.min()) if hits.size else None


def centroid_tripod(model: BarrettModel, outline: np.ndarray) -> Configuration | None:
    """Baseline (a): the tripod centred on the outline's centroid; None when a finger's line
    misses the outline."""
    starts, directions = closing_lines(model, (0.0, 0.0, 0.0), TRIPOD_SPREAD)
    # where the three closing lines meet (least squares), palm at the origin
    normals = np.column_stack([-directions[:, 1], directions[:, 0]])
    meet = np.linalg.lstsq(normals, (normals * starts).sum(axis=1), rcond=None)[0]
    centre = area_centroid(outline)
    palm = (float(centre[0] - meet[0]), float(centre[1] - meet[1]), 0.0)
    starts, directions = closing_lines(model, palm, TRIPOD_SPREAD)
    reach = [_ray_entry(s, d, outline) for s, d in zip(starts, directions, strict=True)]
    if any(r is None for r in reach):
        return None
    points = starts + np.array(reach)[:, None] * directions
    return Configuration(palm, TRIPOD_SPREAD, (0, 1, 2), tuple(float(r) for r in reach), 0.0,
                         (1, 1, 1), points)


def antipodal_pair(outline: np.ndarray, max_span: float = MAX_SPAN_M
                   ) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The best antipodal pair of an outline (counter-clockwise, N, 2): points (2, 2),
    inward normals (2, 2) of the pair, and the worst angle (rad) between a normal and the
    line joining the points, or None when no pair is within ``max_span``."""
    points, normals = _resampled(outline)
    join = points[None, :] - points[:, None]
    distance = np.linalg.norm(join, axis=-1)
    with np.errstate(invalid='ignore', divide='ignore'):
        unit = join / distance[..., None]
    first = np.arccos(np.clip((normals[:, None] * unit).sum(-1), -1.0, 1.0))
    second = np.arccos(np.clip((normals[None, :] * -unit).sum(-1), -1.0, 1.0))
    worst = np.where((distance > 0.01) & (distance <= max_span), np.maximum(first, second),
                     np.inf)
    i, j = np.unravel_index(int(np.argmin(worst)), worst.shape)
    if not np.isfinite(worst[i, j]):
        return None
    return points[[i, j]], normals[[i, j]], float(worst[i, j])


def antipodal_pinch(model: BarrettModel, outline: np.ndarray, mu: float
                    ) -> Configuration | None:
    """Baseline (b): F3 on one point of the best antipodal pair, F1 and F2 straddling the
    other; None when the hand cannot reach it."""
    pair = antipodal_pair(outline)
    if pair is None:
        return None
    (a, b), (na, nb), _ = pair
    tangent = np.array([-nb[1], nb[0]])
    points = np.array([a, b - PAIR_OFFSET_M * tangent, b + PAIR_OFFSET_M * tangent])
    return find_configuration(model, points, np.array([na, nb, nb]), mu)


def _resampled(outline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points every :data:`SAMPLE_SPACING_M` along a closed outline and their inward
    normals (the outline made counter-clockwise)."""
    outline = np.asarray(outline, float)
    if signed_area(outline) < 0:
        outline = outline[::-1]
    closed = np.vstack([outline, outline[:1]])
    steps = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    samples = np.arange(0.0, arc[-1], SAMPLE_SPACING_M)
    points = np.column_stack([np.interp(samples, arc, closed[:, k]) for k in (0, 1)])
    segment = np.clip(np.searchsorted(arc, samples, side='right') - 1, 0, len(steps) - 1)
    edges = closed[segment + 1] - closed[segment]
    edges /= np.maximum(np.linalg.norm(edges, axis=1, keepdims=True), 1e-12)
    return points, np.column_stack([-edges[:, 1], edges[:, 0]])


def plan_baseline(source: str, candidates: Candidates, k: np.ndarray, camera_position: np.ndarray,
                  camera_rotation: np.ndarray, model: BarrettModel, mu: float,
                  object_height_m: float, approach_height_m: float = 0.3,
                  lift_m: float = 0.10, object_id: int | None = None
                  ) -> direct.DirectPlan | None:
    """A direct-capture plan (rank -1) of the largest object (or of ``object_id``) by
    baseline ``source`` (``centroid`` or ``antipodal``), or None when it gives no
    configuration. Baselines do not look at the other objects, and their touch keeps the
    line model (:class:`grasp_executor.tactile.PoseEstimate`): matched to the outline they
    lifted fewer (docs/design.md)."""
    outlines = direct.objects_on_plane(candidates, k, camera_position, camera_rotation,
                                        object_height_m)
    target = candidates.largest() if object_id is None else candidates.object(object_id)
    if target is None or target.id not in outlines:  # none, or its contour does not project
        return None
    outline = outlines[target.id][0]
    found = (centroid_tripod(model, outline) if source == 'centroid'
             else antipodal_pinch(model, outline, mu))
    if found is None:
        return None
    top = direct.object_top(candidates, target.id, object_height_m)
    return direct.DirectPlan(-1, found.points, found, direct.capture_phases(
        model, found, top, approach_height_m, lift_m), source, object_id=target.id)
