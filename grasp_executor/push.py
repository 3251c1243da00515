"""Pushes that make room (#12), ROS-free: when no grasp of any object is reachable because
its fingers would land on neighbours, one fingertip pushes one object away from them first.

Conventions as :mod:`grasp_executor.direct`: the world frame (metres, radians) with the
table at z = 0, objects' outlines on their tops (top view, outer ring first, then holes).

*The push.* F3, the fixed finger, points straight down (proximal angle 0, its limit, so a
push on it presses the joint against its stop), F1 and F2 curl to :data:`CURL_RAD` (their
tips hang 1 cm below the palm, 11 cm above the table), and the palm faces down with its +x
axis along the push, behind the pushing tip. The tip comes down
:data:`STANDOFF_M` short of a point of the object's outline, its centre at
:func:`push_height`, moves along the push direction by the standoff and the push's length,
backs off :data:`BACK_OFF_M` and rises.

*Which push.* A point pusher moves a part sliding on a table without turning it when its
force passes through the part's centre of friction (for a uniform plate, its centroid) and
lies inside the friction cone at the contact (Mason, *Mechanics of Robotic Manipulation*,
ch. 10). So each candidate push of an object goes from a point of its outline straight
towards its centroid, where that line lies inside the friction cone (within atan mu, at
most :data:`CONE_RAD`, of the inward normal), and is predicted as a translation by its
length (:data:`LENGTHS_M`). It is kept when:

- the tip's way down and along the push keeps clear of every other object by the tip radius
  and :data:`direct.NEIGHBOUR_CLEARANCE_M`, and starts clear of the object itself;
- the object's sweep never comes nearer a neighbour than :data:`SWEEP_GAP_M` (or than it
  already was), and its outline stays in the camera's view;

then ranked by the gap it leaves to its nearest neighbour (capped at
:data:`ENOUGH_GAP_M`), shorter pushes first among equals. The best
:data:`PLANNED_PER_OBJECT` of each object go to the planner itself: the candidates with the
object moved as predicted (:func:`moved_candidates`) must give a reachable grasp of it
(:func:`grasp_executor.direct.plan_direct`). The first push that does is the plan.
"""
from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, replace

import numpy as np

from grasp_executor import direct
from grasp_executor.capture import Phase
from grasp_executor.configuration import tip_offsets
from grasp_executor.geometry import directions_to_plane, pixels_to_plane, world_to_pixels
from grasp_executor.hands import BarrettModel
from grasp_executor.outline import edge_distances, outline_gap, signed_area
from grasp_vision.candidates import CandidateContact, CandidateContour, Candidates

STANDOFF_M = 0.015  # the pushing tip comes down this far from the object's outline
LENGTHS_M = (0.03, 0.05, 0.07)  # how far a push moves the object
CONE_RAD = 0.3  # a push's line lies at most this far from the inward normal (atan 0.31)
SWEEP_GAP_M = 0.01  # the pushed object keeps this far from every neighbour on its way
ENOUGH_GAP_M = 0.05  # gaps beyond this to the nearest neighbour rank alike
SAMPLE_M = 0.003  # candidate contacts along the outline
SWEEP_STEP_M = 0.005  # the sweep and the tip's way are checked in steps of this
BACK_OFF_M = 0.01  # after the push, the tip backs off this far before it rises
CURL_RAD = 1.3  # F1 and F2 while F3 pushes
PUSHER = 2  # F3
PLANNED_PER_OBJECT = 3
VIEW_MARGIN_PX = 10.0  # a pushed object's outline stays this far inside the image


@dataclass(frozen=True)
class Push:
    """One planned push: the object, the contact and direction (world x, y), how far, the
    gaps to its nearest neighbour before and (predicted) after, and the phases to play."""

    object_id: int
    contact: np.ndarray  # (2,)
    direction: np.ndarray  # (2,) unit
    length_m: float
    gap_before_m: float
    gap_after_m: float
    phases: list[Phase]

    def describe(self) -> str:
        return (f'object {self.object_id} pushed {self.length_m * 100:.0f} cm along '
                f'({self.direction[0]:+.2f}, {self.direction[1]:+.2f}): its nearest '
                f'neighbour {self.gap_before_m * 100:.1f} cm away before, '
                f'{self.gap_after_m * 100:.1f} cm predicted after')


def material_distance(points: np.ndarray, rings: list[np.ndarray]) -> np.ndarray:
    """Distance (M,) of points (M, 2) from an object's material (outer ring less holes),
    0 inside it."""
    points = np.asarray(points, float).reshape(-1, 2)
    inside = direct.in_material(points, rings)
    distance = np.min([edge_distances(points, ring) for ring in rings], axis=0)
    return np.where(inside, 0.0, distance)


def nearest_gap(outlines: dict[int, list[np.ndarray]], object_id: int) -> float:
    """The gap (m) between an object's outer outline and its nearest neighbour's (inf with
    none)."""
    outer = np.asarray(outlines[object_id][0], float)
    return min((outline_gap(outer, np.asarray(r[0], float)) for i, r in outlines.items()
                if i != object_id and r), default=math.inf)


def push_height(model: BarrettModel, top_m: float) -> float:
    """The pushing tip centre's height (m): mid-thickness, at least 2 mm above the lowest a
    fingertip goes (:func:`grasp_executor.direct.tip_floor`)."""
    return max(top_m / 2.0, direct.tip_floor(model) + 0.002)


def candidate_pushes(outlines: dict[int, list[np.ndarray]], object_id: int,
                     centroid: np.ndarray, tip_radius: float, in_view=None,
                     cone_rad: float = CONE_RAD
                     ) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
    """The object's pushes that pass the checks of the module docstring, best first: each
    (gap after, length, contact (2,), direction (2,)); ``in_view(points)``, when given,
    says whether a moved outline's points (N, 2) stay in the camera's view; ``cone_rad``
    the friction cone's half-angle."""
    rings = outlines[object_id]
    outer = np.asarray(rings[0], float)
    others = [np.asarray(r[0], float) for i, r in outlines.items() if i != object_id and r]
    other_rings = [r for i, r in outlines.items() if i != object_id and r]
    before = nearest_gap(outlines, object_id)
    clear = tip_radius + direct.NEIGHBOUR_CLEARANCE_M
    found = []
    for contact, inward in _outline_samples(outer):
        toward = centroid - contact
        distance = float(np.hypot(*toward))
        if distance < 1e-6:
            continue
        direction = toward / distance
        if float(direction @ inward) < math.cos(cone_rad):
            continue
        start = contact - (tip_radius + STANDOFF_M) * direction
        if material_distance(start[None], rings)[0] < tip_radius + 0.003:
            continue  # the tip would come down on the object itself
        for length in LENGTHS_M:
            way = start + np.arange(0.0, STANDOFF_M + length + 1e-9, SWEEP_STEP_M)[:, None] \
                * direction
            if any(material_distance(way, other).min() < clear for other in other_rings):
                break  # longer pushes only go farther along the same way
            after = _sweep(outer, direction, length, others)
            if after is None:
                break
            if in_view is not None and not in_view(outer + length * direction):
                break
            found.append((min(after, ENOUGH_GAP_M), length, contact, direction))
    found.sort(key=lambda f: (-f[0], f[1]))
    return [f for f in found if f[0] > min(before, ENOUGH_GAP_M) + 1e-4]


def _outline_samples(outer: np.ndarray):
    """Points every :data:`SAMPLE_M` of arc length along a closed outline, each with its
    inward normal there (from the chord :data:`SAMPLE_M` either side, so that a contour's
    pixel steps do not turn it)."""
    orientation = 1.0 if signed_area(outer) > 0 else -1.0  # counter-clockwise: inside left
    closed = np.vstack([outer, outer[:1]])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    total = float(arc[-1])
    if total < 3 * SAMPLE_M:
        return

    def at(length):
        length = np.mod(length, total)
        return np.column_stack([np.interp(length, arc, closed[:, 0]),
                                np.interp(length, arc, closed[:, 1])])
    lengths = np.arange(SAMPLE_M / 2, total, SAMPLE_M)
    points = at(lengths)
    tangents = at(lengths + SAMPLE_M) - at(lengths - SAMPLE_M)
    norms = np.maximum(np.hypot(tangents[:, 0], tangents[:, 1]), 1e-12)
    tangents /= norms[:, None]
    inward = orientation * np.column_stack([-tangents[:, 1], tangents[:, 0]])
    yield from zip(points, inward, strict=True)


def _sweep(outer: np.ndarray, direction: np.ndarray, length: float,
           others: list[np.ndarray]) -> float | None:
    """The least gap to the nearest neighbour at the end of a push, or None when the sweep
    comes nearer one than :data:`SWEEP_GAP_M` (or than it started)."""
    steps = np.append(np.arange(SWEEP_STEP_M, length, SWEEP_STEP_M), length)
    end = math.inf
    for other in others:
        start = outline_gap(outer, other)
        floor = min(start, SWEEP_GAP_M) - 1e-4
        for t in steps:
            gap = outline_gap(outer + t * direction, other)
            if gap < floor:
                return None
        end = min(end, gap)
    return end


def push_phases(model: BarrettModel, contact: np.ndarray, direction: np.ndarray,
                length: float, top_m: float, approach_m: float) -> list[Phase]:
    """The phases of one push (module docstring); palm targets (x, y, z, yaw, 0, 0)."""
    yaw = math.atan2(direction[1], direction[0])
    angles = [CURL_RAD, CURL_RAD, 0.0]
    offset = tip_offsets(model, angles, 0.0, yaw)[PUSHER]
    tip_z = push_height(model, top_m)
    start = contact - (model.link_width / 2 + STANDOFF_M) * direction
    joints = {**{name: 0.0 for name in model.spread_joints},
              **dict(zip(model.proximal_joints, angles, strict=True))}

    low = tip_z - float(offset[2])  # the palm's height with the pushing tip at tip_z

    def palm(tip_xy, palm_z):
        return (float(tip_xy[0] - offset[0]), float(tip_xy[1] - offset[1]), float(palm_z),
                yaw, 0.0, 0.0)
    end = start + (STANDOFF_M + length) * direction
    back = end - BACK_OFF_M * direction
    return [Phase('approach', {'palm': palm(start, approach_m), 'joints': joints}),
            Phase('descend', {'palm': palm(start, low), 'joints': joints}),
            Phase('push', {'palm': palm(end, low), 'joints': {}},
                  {'length_m': round(length, 4)}),
            Phase('release', {'palm': palm(back, low), 'joints': {}}),
            Phase('retreat', {'palm': palm(back, approach_m), 'joints': {}})]


def moved_candidates(candidates: Candidates, object_id: int, shift: np.ndarray, k,
                     position, rotation, top_m: float) -> Candidates:
    """The candidates with object ``object_id`` (its contours, centroid and grasps) moved by
    ``shift`` (world x, y, m) on its top plane ``top_m``, as the camera would see it."""
    k = np.asarray(k, float).reshape(3, 3)

    def on_plane(pixels):
        return pixels_to_plane(np.asarray(pixels, float).reshape(-1, 2), k, position,
                               rotation, top_m)

    def moved(pixels):
        world = on_plane(pixels)
        world[:, :2] += shift
        return world_to_pixels(world, k, position, rotation)

    def moved_direction(pixel, direction):
        way = directions_to_plane(np.asarray(pixel, float)[None],
                                  np.asarray(direction, float)[None], k, position,
                                  rotation, top_m)[0]
        here = on_plane(pixel)[0]
        here[:2] += shift
        ahead = here + np.array([*(1e-3 * way), 0.0])
        step = np.diff(world_to_pixels(np.stack([here, ahead]), k, position, rotation),
                       axis=0)[0]
        return step / max(float(np.hypot(*step)), 1e-12)

    objects = []
    for obj in candidates.objects:
        if obj.id == object_id:
            obj = replace(obj, contours=tuple(CandidateContour(c.kind, moved(c.points_px))
                                              for c in obj.contours),
                          centroid_px=None if obj.centroid_px is None
                          else moved(obj.centroid_px)[0])
        objects.append(obj)
    grasps = []
    for grasp in candidates.grasps:
        if grasp.object_id == object_id:
            grasp = replace(grasp, contacts=tuple(
                CandidateContact(moved(c.point_px)[0], moved_direction(c.point_px, c.direction),
                                 moved(c.region_px), c.tolerance_m) for c in grasp.contacts),
                focus_px=None if grasp.focus_px is None else moved(grasp.focus_px)[0])
        grasps.append(grasp)
    return replace(candidates, objects=tuple(objects), grasps=tuple(grasps))


def plan_push(candidates: Candidates, k, camera_position, camera_rotation,
              model: BarrettModel, mu: float, object_height_m: float,
              approach_height_m: float = 0.3, pickable: Collection[int] | None = None,
              stop=None) -> Push | None:
    """The push that makes a grasp reachable (module docstring), or None: of the objects of
    ``pickable`` (all when None), on candidates planned as
    :func:`grasp_executor.direct.plan_direct` plans them (same arguments)."""
    k = np.asarray(k, float).reshape(3, 3)
    position = np.asarray(camera_position, float)
    rotation = np.asarray(camera_rotation, float)
    outlines = direct.objects_on_plane(candidates, k, position, rotation, object_height_m)
    centroids = direct.centroids_on_plane(candidates, k, position, rotation, object_height_m)
    radius = model.link_width / 2
    ranked = []
    for object_id in sorted(outlines):
        if pickable is not None and object_id not in pickable or object_id not in centroids:
            continue
        if not any(g.object_id == object_id for g in candidates.grasps) or len(outlines) < 2:
            continue
        top = direct.object_top(candidates, object_id, object_height_m)
        in_view = _view_check(candidates, k, position, rotation, top)
        for gap, length, contact, direction in candidate_pushes(
                outlines, object_id, centroids[object_id], radius, in_view,
                min(CONE_RAD, math.atan(mu)))[:PLANNED_PER_OBJECT]:
            ranked.append((gap, length, object_id, contact, direction, top))
    ranked.sort(key=lambda r: (-r[0], r[1]))
    for gap, length, object_id, contact, direction, top in ranked:
        moved = moved_candidates(candidates, object_id, length * direction, k, position,
                                 rotation, top)
        if direct.plan_direct(moved, k, position, rotation, model, mu, object_height_m,
                              approach_height_m, stop=stop, pickable={object_id}) is None:
            continue
        return Push(object_id, contact, direction, length, nearest_gap(outlines, object_id),
                    gap,
                    push_phases(model, contact, direction, length, top, approach_height_m))
    return None


def _view_check(candidates: Candidates, k, position, rotation, top_m: float):
    """``in_view(points)`` for world points on the plane ``top_m``: inside the image by
    :data:`VIEW_MARGIN_PX`; None when the candidates do not say the image's size."""
    if not candidates.width or not candidates.height:
        return None

    def in_view(points):
        world = np.column_stack([points, np.full(len(points), top_m)])
        try:
            u, v = world_to_pixels(world, k, position, rotation).T
        except ValueError:
            return False
        return bool((u >= VIEW_MARGIN_PX).all() and (u <= candidates.width - VIEW_MARGIN_PX)
                    .all() and (v >= VIEW_MARGIN_PX).all()
                    and (v <= candidates.height - VIEW_MARGIN_PX).all())
    return in_view
