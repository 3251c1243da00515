"""Direct capture of a lying object by the Barrett-type hand (SPEC 3.3), ROS-free.

From the typed candidates (:class:`grasp_vision.candidates.Candidates`) and the camera (K
and its pose in the world), each ranked triplet's contacts go to the object's top plane, then
to a finger configuration (:mod:`grasp_executor.configuration`); the best reachable one
(detector score, reachability margin, and how evenly the contacts can share the weight in the
lift: :func:`plan_direct`) gives the plan. Phases, in world coordinates (metres, radians), palm
facing down and tilted by the configuration's ``tilt`` (fingertips level at contact):

1. ``approach``: palm above the grasp centre at ``approach_height_m``, spread set, fingers open;
2. ``descend``: palm lowered so the fingertips reach the contacts at mid-thickness;
3. ``close``: each proximal joint driven past its contact angle (the effort limit squeezes):
   flexing towards its contact, or, for a finger that pushes by extending (inside a hole),
   opening from its preshape;
4. ``lift``: palm raised by ``lift_m``; 5. ``hold``.

The fingertip is the sphere (radius r, half the link width) that ends the distal link; its
centre is at reach ``A2 sin q + (A3 - r) sin((1 + c) q)`` along the closing line and drop
``A2 cos q + (A3 - r) cos((1 + c) q)`` below the palm. A finger's contact angle puts the
front (back, when extending) of the sphere on its contact; fingers descend preshaped
``PRESHAPE_CLEARANCE_M`` short of their contacts and close with the palm following so the
tip centres stay, on average, at the object's mid-thickness, or as low as the table allows
for thin objects (the close phase's ``tip_height_m``).
"""
from __future__ import annotations

import math
from collections import Counter
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from grasp_executor import executor, hand_search
from grasp_executor.capture import Phase
from grasp_executor.configuration import (
    Configuration,
    closing_lines,
    search_configuration,
    tip_centre,
    tip_offsets,
)
from grasp_executor.geometry import directions_to_plane, pixels_to_plane, weight_shares
from grasp_executor.hands import BarrettModel
from grasp_executor.outline import point_in_polygon, segments_cross
from grasp_executor.tactile import barrett_pad_names
from grasp_vision.candidates import CandidateGrasp, CandidateObject, Candidates

SQUEEZE_RAD = 0.5  # planned closing limit past the expected contact angle
REGION_FRACTION = 0.6  # part of each robust region the planner may move a contact in
MARGIN_WEIGHT = 2.0  # reachability margin (rad or reach fraction) against detector score
# The squeeze caps each finger's effort at its maximum times its force_weights share to this
# power. Efforts in proportion to the shares (1) balance the closing forces but left the
# lightest finger (0.2-0.5 of the maximum) too weak for the shake; every finger at its
# maximum (0) pushed thin objects out of the grip as the lift took them off the table. On
# 528 dev objects of bench/population_bench.py (seeds 14-17): see docs/design.md.
SQUEEZE_BALANCE = 0.5
PRESHAPE_CLEARANCE_M = 0.012  # fingers descend this far from their contacts along the lines
TABLE_CLEARANCE_M = 0.001  # lowest fingertip point above the table
TIP_GAP_M = 0.005  # least gap between two fingertips at their contacts
# A fingertip keeps this clear of every other object on the table (top view), on its way
# down at its preshape and along its line to its contact; the check also covers the
# distal link this far behind the preshaped tip (the part of the finger low enough to reach
# a lying neighbour's top).
NEIGHBOUR_CLEARANCE_M = 0.005
NEIGHBOUR_LINK_M = 0.01
# Beside a neighbour a finger may descend closer to its contact than PRESHAPE_CLEARANCE_M:
# the largest of these that keeps its way clear (:func:`preshape_clearances`).
TIGHT_CLEARANCES_M = (0.012, 0.008, 0.004)
# A failed pick sends its object to the back of the order (:func:`pickable_objects`):
# objects whose centroid lies this near a failed pick's are picked when no other is left.
FAILED_NEAR_M = 0.02
# The fingertip centres at contact lie within this height of each other, the hand tilted
# where a level palm would spread them more: the object's true thickness is unknown
# (``object_height_m`` is the integrator's guess), and tips level at the lowest height the
# table allows sit on the side faces of any object from 1.4 cm up. At 3 mm the highest tip
# centre of a pinch on a 1.6 cm disc sat 0.7 mm under its top edge and rolled over it in the
# lift; the smaller tilts that 1 mm asks for cost little of the cones (configuration._Fit).
LEVEL_TIP_SPREAD_M = 0.001
LOAD_WEIGHT = 1.0  # value lost per unit of the largest weight share beyond 1
# Value lost per radian of palm tilt by a triplet below the region tier. A tilted palm
# closes its fingers on planes that lean off the vertical, so they push the faces at
# unequal heights and partly up or down; on a light, thin object that is a tipping moment
# its weight cannot resist (a point triplet tilted 0.23 rad rolled a 30 g concave polygon
# 0.7 rad in the squeeze, where one of the same object's at 0.12 rad held). Point-tier
# triplets of one object are many and alike, and the most level of the reachable ones
# holds more often; region-tier ones are left to their robustness (docs/design.md).
PALM_TILT_WEIGHT = 2.0
# Triplets are compared this many at a time in rank order; later ones are tried only when
# none of the earlier batches is reachable (the ten best-scored squeezes of an 11-13 cm ring
# or frame span 11.5-12 cm, beyond the hand; lower ranks hold reachable ones).
PLAN_BATCH = 10
# The hand search (up to about a second per object) is tried on this many of the largest
# objects when no triplet is reachable.
HAND_SEARCH_OBJECTS = 3


@dataclass(frozen=True)
class DirectPlan:
    rank: int  # rank of the executed triplet among the candidates, -1 for none
    contacts: np.ndarray  # (3, 2) world contacts on the top plane
    configuration: Configuration
    phases: list[Phase]
    # Where the contacts came from: 'detector' (the triplet of ``rank``), 'hand search'
    # (:mod:`grasp_executor.hand_search`) or a baseline's name.
    source: str = 'detector'
    tolerance_m: float | None = None  # per-contact position error a hand-search grasp takes
    mu_min: float | None = None  # its friction need
    object_id: int | None = None  # the grasped object's CandidateObject.id


def measured_geometry(candidates: Candidates, position: np.ndarray, rotation: np.ndarray
                      ) -> tuple[float, float | None]:
    """The world height of the measured table (m; 0 without one) and the measured height of
    the largest object's top above it (None when not measured), for a camera at
    ``position`` with optical axes ``rotation`` (columns) in the world."""
    table = candidates.table
    if table is None:
        return 0.0, None
    foot = table.offset_m * table.normal  # the table point nearest the camera (camera frame)
    table_z = float((rotation @ foot + position)[2])
    largest = candidates.largest()
    return table_z, None if largest is None else largest.height_m


def raised(phases: list[Phase], dz: float) -> list[Phase]:
    """The phases with every palm target, the close phase's ``tip_height_m`` and its touch
    geometry's object top ``dz`` (m) higher: a plan made for a table at z = 0 carried to a
    table top at z = ``dz``."""
    if dz == 0.0:
        return phases
    moved = []
    for phase in phases:
        targets, conditions = dict(phase.targets), dict(phase.conditions)
        if 'palm' in targets:
            palm = list(targets['palm'])
            palm[2] += dz
            targets['palm'] = tuple(palm)
        if 'tip_height_m' in conditions:
            conditions['tip_height_m'] += dz
        if 'top_m' in targets.get('touch', {}):
            targets['touch'] = {**targets['touch'], 'top_m': targets['touch']['top_m'] + dz}
        moved.append(Phase(phase.name, targets, conditions))
    return moved


def barrett_touch(model: BarrettModel, read, mu: float,
                  report=lambda kind, text: None) -> executor.Touch:
    """The Barrett hand's tactile pads for :func:`grasp_executor.executor.execute`, read by
    ``read()`` (newest readings by pad name, or None)."""
    def tips(palm, positions):
        angles = [positions.get(name, 0.0) for name in model.proximal_joints]
        spread = positions.get(model.spread_joints[0], 0.0)
        return tip_offsets(model, angles, spread, palm[3], tuple(palm[4:6]) or (0.0, 0.0)
                           ) + np.asarray(palm[:3], float)
    return executor.Touch(read, barrett_pad_names(model.proximal_joints),
                          lambda angle: tip_centre(model, angle)[0], model.proximal_limits,
                          mu, report, tips, model.link_width / 2)


def tip_floor(model: BarrettModel) -> float:
    """Lowest fingertip-centre height (m): a tip radius plus :data:`TABLE_CLEARANCE_M`."""
    return model.link_width / 2 + TABLE_CLEARANCE_M


def palm_height(model: BarrettModel, angles: dict[str, float], tip_height: float,
                found: Configuration) -> float:
    """Palm height (m) that puts the mean of the three fingertip centres at ``tip_height``
    for proximal ``angles``, raised where needed so the lowest tip keeps
    :data:`TABLE_CLEARANCE_M` above the table; the palm posed (yaw, spread, tilt) as in
    ``found``."""
    proximal = [angles.get(name, 0.0) for name in model.proximal_joints]
    drops = -tip_offsets(model, proximal, found.spread, found.palm[2], found.tilt)[:, 2]
    return max(tip_height + float(np.mean(drops)), tip_floor(model) + float(drops.max()))


def tilted_palm(model: BarrettModel, found: Configuration, angles: list[float]
                ) -> tuple[float, float]:
    """Palm position (x, y) of the tilted hand whose fingertips at proximal ``angles`` lie,
    on average, where the level hand's would (the configuration's palm)."""
    yaw = found.palm[2]
    shift = (tip_offsets(model, angles, found.spread, yaw)
             - tip_offsets(model, angles, found.spread, yaw, found.tilt))[:, :2].mean(axis=0)
    return float(found.palm[0] + shift[0]), float(found.palm[1] + shift[1])


def contact_angle(model: BarrettModel, reach: float, sense: int = 1) -> float:
    """Proximal angle (rad) at which the fingertip's front (``sense`` +1, flexing) or back
    (-1, extending) touches a contact ``reach`` (m) along the closing line, the tip's centre
    level with the contact; clipped to [0, 0.6 times the joint's upper limit]."""
    target = reach - sense * model.link_width / 2
    high = model.proximal_limits[1] * 0.6
    if target <= 0:
        return 0.0
    if target >= tip_centre(model, high)[0]:
        return high
    return brentq(lambda q: tip_centre(model, q)[0] - target, 0.0, high)


def plan_direct(candidates: Candidates, k: np.ndarray, camera_position: np.ndarray,
                camera_rotation: np.ndarray, model: BarrettModel, mu: float,
                object_height_m: float, approach_height_m: float = 0.3,
                lift_m: float = 0.10, rejected: Counter | None = None,
                hand_search: bool = True, stop=None, pickable: Collection[int] | None = None
                ) -> DirectPlan | None:
    """The best reachable triplet of ``candidates`` as a direct-capture plan, or None.

    Contacts are seen on the object's top face, the plane ``object_height_m`` above the
    table, or its measured ``height_m`` where the candidates carry one (:func:`object_top`;
    its neighbours' outlines likewise at their own). Each triplet's contacts may move
    within the middle :data:`REGION_FRACTION` of their robust regions. Among the reachable
    triplets of the first batch that has any (:func:`_batches`: :data:`PLAN_BATCH` ranks of
    one guarantee), the one with the best detector score plus :data:`MARGIN_WEIGHT` times
    its reachability margin, less :data:`LOAD_WEIGHT` times its largest weight share
    (:func:`weight_shares`) beyond 1 and, below the region tier, :data:`PALM_TILT_WEIGHT`
    times the palm's tilt (rad), is planned. The fingertip centres at contact lie within
    :data:`LEVEL_TIP_SPREAD_M` of one height, the hand tilted where needed.
    ``rejected``, when given, counts why each triplet tried and not reachable was rejected
    (:func:`describe_rejections`).

    When no triplet is reachable, the hand's own search (:mod:`grasp_executor.hand_search`)
    looks for a robust point-contact grasp on each object's contours, the largest object
    first: the plan's ``source`` is then 'hand search' and ``tolerance_m`` what it tolerates.
    ``hand_search`` False leaves that out (a goal that names one triplet). ``stop``, a
    callable asked before every configuration solve, ends the planning with
    :class:`grasp_executor.configuration.SearchStoppedError` once it answers True.

    Several objects: the fingers keep clear of every object but the one grasped
    (:func:`finger_collision`'s neighbours), and the pick goes to the most valuable reachable
    triplet of any object, in the order above -- the most robust guarantee first, then the
    best value --, or, with ``pickable``, of the objects of those ids only.
    """
    outlines = objects_on_plane(candidates, k, camera_position, camera_rotation,
                                 object_height_m)
    centroids = centroids_on_plane(candidates, k, camera_position, camera_rotation,
                                   object_height_m)

    def top_of(object_id):
        return object_top(candidates, object_id, object_height_m)
    grasps = [g for g in candidates.grasps if pickable is None or g.object_id in pickable]
    best = None
    for batch in _batches(grasps):  # in rank order, as published
        best = _best_reachable(model, mu, batch, k, camera_position, camera_rotation,
                               top_of, outlines, centroids, rejected, stop)
        if best is not None:
            break
    if best is None:
        return _hand_plan(candidates, model, mu, outlines, centroids, top_of,
                          approach_height_m, lift_m, stop, pickable) if hand_search else None
    rank, found = best
    grasped = next(g.object_id for g in grasps if g.rank == rank)
    clearances = preshape_clearances(model, found, _neighbours(outlines, grasped))
    return DirectPlan(rank, found.points, found,
                      capture_phases(model, found, top_of(grasped), approach_height_m, lift_m,
                                     clearances, outlines.get(grasped)), object_id=grasped)


def object_top(candidates: Candidates, object_id: int | None, default: float) -> float:
    """The height (m) above the table of the top face of object ``object_id``: its
    measured ``height_m`` where the candidates carry one (stereo), else ``default``."""
    return _top(None if object_id is None else candidates.object(object_id), default)


def _top(obj: CandidateObject | None, default: float) -> float:
    """:func:`object_top` of an object (or of none: ``default``)."""
    return default if obj is None or obj.height_m is None else obj.height_m


def _hand_plan(candidates, model, mu, outlines, centroids, top_of, approach, lift, stop,
               pickable=None) -> DirectPlan | None:
    """The hand search's plan for the largest of the :data:`HAND_SEARCH_OBJECTS` largest
    objects (by ``area_px``; of the ``pickable`` ones) it finds a grasp of, or None;
    ``top_of``: an object's top height by its id."""
    areas = {obj.id: obj.area_px for obj in candidates.objects}
    ids = sorted((i for i in outlines if outlines[i] and (pickable is None or i in pickable)),
                 key=lambda i: -areas.get(i, 0.0))
    for object_id in ids[:HAND_SEARCH_OBJECTS]:
        rings, others = outlines[object_id], _neighbours(outlines, object_id)
        grasp = hand_search.search_hand_grasp(
            model, rings, mu, centroids.get(object_id),
            veto=lambda c, rings=rings, others=others: finger_collision(model, c, rings,
                                                                       others),
            max_tip_spread=LEVEL_TIP_SPREAD_M, stop=stop)
        if grasp is not None:
            found = grasp.configuration
            clearances = preshape_clearances(model, found, others)
            return DirectPlan(-1, found.points, found,
                              capture_phases(model, found, top_of(object_id), approach, lift,
                                             clearances, rings),
                              'hand search', grasp.tolerance_m, grasp.mu_min, object_id)
    return None


def _neighbours(outlines: dict[int, list[np.ndarray]], object_id: int
                ) -> tuple[list[np.ndarray], ...]:
    """The contours of every object but ``object_id``."""
    return tuple(rings for other, rings in outlines.items() if other != object_id)


def _batches(grasps: list[CandidateGrasp]) -> list[list[CandidateGrasp]]:
    """Consecutive runs of grasps with one guarantee (the detector ranks them tier by tier),
    cut into batches of :data:`PLAN_BATCH`: a grasp of a weaker guarantee is planned only when
    none of a stronger one is reachable."""
    batches: list[list] = []
    tiers: list = []
    for grasp in grasps:
        tier = grasp.guarantee
        if batches and len(batches[-1]) < PLAN_BATCH and tiers[-1] == tier:
            batches[-1].append(grasp)
        else:
            batches.append([grasp])
            tiers.append(tier)
    return batches


def _best_reachable(model, mu, grasps, k, camera_position, camera_rotation, top_of,
                    outlines, centroids, rejected: Counter | None, stop=None
                    ) -> tuple[int, Configuration] | None:
    """The rank and configuration of the most valuable reachable one of ``grasps``, each
    on its object's top (``top_of`` its object id); each rejected one's reason counted in
    ``rejected``."""
    best, best_value = None, -math.inf
    rejected = Counter() if rejected is None else rejected
    for grasp in grasps:
        try:  # a grasp that does not project (a contact above the horizon) is left out
            points, normals, segments = _grasp_on_plane(grasp, k, camera_position,
                                                        camera_rotation,
                                                        top_of(grasp.object_id))
        except ValueError:
            rejected['off plane'] += 1
            continue
        rank, score = grasp.rank, grasp.score
        rings = outlines.get(grasp.object_id, [])
        others = _neighbours(outlines, grasp.object_id)
        centroid = centroids.get(grasp.object_id)
        found, why = search_configuration(
            model, points, normals, mu, segments=segments,
            veto=lambda c, rings=rings, others=others: finger_collision(model, c, rings,
                                                                       others),
            max_tip_spread=LEVEL_TIP_SPREAD_M, stop=stop)
        if found is None:
            rejected[why] += 1
            continue
        value = score + MARGIN_WEIGHT * found.margin
        if grasp.guarantee != 'region':
            value -= PALM_TILT_WEIGHT * found.tilt_rad
        if centroid is not None:
            largest = float(np.abs(weight_shares(found.points, centroid)).max())
            value -= LOAD_WEIGHT * max(largest - 1.0, 0.0)
        if value > best_value:
            best, best_value = (rank, found), value
    return best


def objects_on_plane(candidates: Candidates, k, position, rotation, height
                      ) -> dict[int, list[np.ndarray]]:
    """Each object's contours (outer and holes) on its top, the plane ``height`` or its
    measured height (:func:`object_top`), by object id; objects whose contours do not
    project are left out (not checked for collisions)."""
    outlines = {}
    for obj in candidates.objects:
        top = _top(obj, height)
        try:
            outlines[obj.id] = [pixels_to_plane(c.points_px, k, position, rotation,
                                                top)[:, :2] for c in obj.contours]
        except ValueError:
            continue
    return outlines


def pickable_objects(centroids: dict[int, np.ndarray], failed: list[np.ndarray]
                     ) -> list[int] | None:
    """The ids of the objects a pick may go to after picks of the objects at ``failed``
    (their centroids, world x, y) failed: of ``centroids`` (:func:`centroids_on_plane`),
    those farther than :data:`FAILED_NEAR_M` from every one; None (any object) when nothing
    failed or no other object is left."""
    if not failed:
        return None
    fresh = [i for i, c in centroids.items()
             if all(float(np.hypot(*(c - np.asarray(f)))) > FAILED_NEAR_M for f in failed)]
    return fresh or None


def centroids_on_plane(candidates: Candidates, k, position, rotation, height
                       ) -> dict[int, np.ndarray]:
    """Each object's area centroid (2,) on its top (as :func:`objects_on_plane`), by object
    id (the centre of mass's top view for a uniform plate); objects without a usable
    centroid are left out."""
    centroids = {}
    for obj in candidates.objects:
        if obj.centroid_px is None:
            continue
        try:
            centroids[obj.id] = pixels_to_plane(obj.centroid_px[None], k, position, rotation,
                                                _top(obj, height))[0, :2]
        except ValueError:
            continue
    return centroids


def describe_rejections(rejected: Counter) -> str:
    """``rejected``'s counts in words, the most frequent first: '7 out of reach, 2 fingers
    crossing'."""
    words = {'reach': 'out of reach', 'friction cone': 'outside the friction cone',
             'fingertip heights': 'fingertips not level within the tilt limit',
             'off plane': 'not on the top plane in front of the camera'}
    return ', '.join(f'{n} {words.get(why, why)}' for why, n in rejected.most_common())


def finger_collision(model: BarrettModel, found: Configuration, rings: list[np.ndarray],
                     neighbours: tuple[list[np.ndarray], ...] = ()) -> str | None:
    """Why the fingers of ``found`` collide, or None when they keep clear: 'fingers
    crossing' when two of them (seen from above: joint-to-tip segments, tips discs of the
    tip radius) cross or their tips come closer than :data:`TIP_GAP_M` at their contacts,
    'collision with the object' when a fingertip would descend into the object's material or
    cross it on its way along its line to its contact, 'collision with a neighbour' when a
    fingertip comes within :data:`NEIGHBOUR_CLEARANCE_M` of the material of one of
    ``neighbours`` (the other objects' contours, each a list like ``rings``) on that way, or
    the distal link :data:`NEIGHBOUR_LINK_M` behind its preshaped tip does."""
    starts, directions = closing_lines(model, found.palm, found.spread)
    radius = model.link_width / 2
    tips = np.array([found.points[c] - found.senses[c] * radius * directions[f]
                     for c, f in enumerate(found.fingers)])
    joints = starts[list(found.fingers)]
    for i, j in ((0, 1), (0, 2), (1, 2)):  # fingers crossing each other or tips touching
        if np.linalg.norm(tips[i] - tips[j]) < 2 * radius + TIP_GAP_M or segments_cross(
                joints[i:i + 1], tips[i:i + 1], joints[j:j + 1], tips[j:j + 1])[0]:
            return 'fingers crossing'
    ring = radius * 0.9 * np.array([[math.cos(a), math.sin(a)]
                                    for a in np.linspace(0.0, 2 * math.pi, 8, endpoint=False)])
    for contact, finger in enumerate(found.fingers):
        sense, point = found.senses[contact], found.points[contact]
        back = np.linspace(PRESHAPE_CLEARANCE_M + radius, 1.1 * radius, 6)
        centres = point - sense * back[:, None] * directions[finger]
        samples = (centres[:, None] + ring[None]).reshape(-1, 2)
        if in_material(np.vstack([centres, samples]), rings).any():
            return 'collision with the object'
    if neighbours and preshape_clearances(model, found, neighbours) is None:
        return 'collision with a neighbour'
    return None


def preshape_clearances(model: BarrettModel, found: Configuration,
                        neighbours: tuple[list[np.ndarray], ...] = ()
                        ) -> tuple[float, ...] | None:
    """Each contact's preshape clearance (m): the largest of :data:`TIGHT_CLEARANCES_M`
    with which its fingertip's way down and to the contact (:func:`finger_collision`) keeps
    clear of ``neighbours``; None when one has none."""
    _, directions = closing_lines(model, found.palm, found.spread)
    radius = model.link_width / 2
    wide = radius + NEIGHBOUR_CLEARANCE_M
    circle = wide * np.array([[math.cos(a), math.sin(a)]
                              for a in np.linspace(0.0, 2 * math.pi, 12, endpoint=False)])
    chosen = []
    for contact, finger in enumerate(found.fingers):
        sense, point = found.senses[contact], found.points[contact]
        for clearance in TIGHT_CLEARANCES_M:
            back = np.append(np.arange(radius, clearance + radius + NEIGHBOUR_LINK_M, wide / 2),
                             clearance + radius + NEIGHBOUR_LINK_M)
            centres = point - sense * back[:, None] * directions[finger]
            samples = np.vstack([centres, (centres[:, None] + circle[None]).reshape(-1, 2)])
            if not any(in_material(samples, rings).any() for rings in neighbours if rings):
                chosen.append(clearance)
                break
        else:
            return None
    return tuple(chosen)


def in_material(points: np.ndarray, rings: list[np.ndarray]) -> np.ndarray:
    """Even-odd rule over all of an object's contours: inside the outer, outside the holes."""
    crossings = sum((point_in_polygon(points, ring).astype(int) for ring in rings),
                    np.zeros(len(points), int))
    return crossings % 2 == 1


def _grasp_on_plane(grasp: CandidateGrasp, k, position, rotation, height):
    """Contact points (3, 2), force directions (3, 2) and usable segments (3, 2, 2) of a
    grasp on the plane ``height`` (world x, y)."""
    pixels = np.array([c.point_px for c in grasp.contacts])
    image_directions = np.array([c.direction for c in grasp.contacts])
    points = pixels_to_plane(pixels, k, position, rotation, height)[:, :2]
    normals = directions_to_plane(pixels, image_directions, k, position, rotation, height)
    ends = _region_ends(grasp, k, position, rotation, height)
    segments = points[:, None] + REGION_FRACTION * (ends - points[:, None])
    return points, normals, segments


def _region_ends(grasp: CandidateGrasp, k, position, rotation, height) -> np.ndarray:
    """The ends (3, 2, 2: per contact, the two ends, world x, y) of a grasp's regions on
    the plane ``height``."""
    ends = np.array([c.region_px for c in grasp.contacts], float).reshape(6, 2)
    return pixels_to_plane(ends, k, position, rotation, height)[:, :2].reshape(3, 2, 2)


def grasp_regions(candidates: Candidates, rank: int, found: Configuration, k, position,
                  rotation, height) -> np.ndarray:
    """The robust regions (3, 2, 2: per finger F1, F2, F3, the two ends, world x, y) of the
    grasp of ``rank`` on its object's top (the plane ``height`` or the measured one,
    :func:`object_top`) as the configuration ``found`` assigns its contacts to the
    fingers."""
    grasp = next(g for g in candidates.grasps if g.rank == rank)
    regions = np.zeros((3, 2, 2))
    regions[list(found.fingers)] = _region_ends(
        grasp, k, position, rotation, object_top(candidates, grasp.object_id, height))
    return regions


def force_weights(model: BarrettModel, found: Configuration) -> dict[str, float]:
    """Relative squeeze of each proximal joint (max 1) that balances the three closing forces:
    the least-norm weights w with sum(w_i d_i) = 0 and sum(w) = 1 (two parallel fingers
    against one give 0.5, 0.5, 1)."""
    _, directions = closing_lines(model, found.palm, found.spread)
    system = np.vstack([directions.T, np.ones(3)])
    solution = np.linalg.lstsq(system, np.array([0.0, 0.0, 1.0]), rcond=None)[0]
    weights = np.clip(solution / np.abs(solution).max(), 0.2, 1.0)
    return dict(zip(model.proximal_joints, (float(w) for w in weights), strict=True))


def squeeze_efforts(model: BarrettModel, weights: dict[str, float]) -> dict[str, float]:
    """Effort cap (N m) of each proximal joint in the squeeze, from its :func:`force_weights`
    share w: the joint's maximum effort times w ** :data:`SQUEEZE_BALANCE`."""
    return {name: model.effort_limit(name) * weights[name] ** SQUEEZE_BALANCE
            for name in model.proximal_joints}


def capture_phases(model: BarrettModel, found: Configuration, height: float, approach: float,
                   lift: float, clearances: tuple[float, ...] | None = None,
                   rings: list[np.ndarray] | None = None) -> list[Phase]:
    """The phases of the module docstring for a configuration; palm targets are (x, y, z, yaw,
    tilt x, tilt y) in the world frame. ``clearances``: each contact's preshape clearance
    (:func:`preshape_clearances`; default :data:`PRESHAPE_CLEARANCE_M`). ``rings``, the
    grasped object's contours on its top (world x, y), go with the close phase's touch
    geometry (with its top's height): touch is then matched to the outline
    (:class:`grasp_executor.tactile.ShapeEstimate`)."""
    yaw, (tilt_x, tilt_y) = found.palm[2], found.tilt
    angles, preshape, closed = [0.0] * 3, [0.0] * 3, [0.0] * 3
    low, high = model.proximal_limits
    for contact, finger in enumerate(found.fingers):
        sense, reach = found.senses[contact], found.reach[contact]
        angles[finger] = contact_angle(model, reach, sense)
        # Preshape just short of the contact (flexing) or beyond it inside a hole (extending).
        clearance = PRESHAPE_CLEARANCE_M if clearances is None else clearances[contact]
        preshape[finger] = contact_angle(model, reach - sense * clearance, sense)
        closed[finger] = float(np.clip(angles[finger] + sense * SQUEEZE_RAD, low, high))
    x, y = tilted_palm(model, found, angles)
    tip_z = max(height / 2, tip_floor(model))
    palm_z = palm_height(model, dict(zip(model.proximal_joints, angles, strict=True)), tip_z,
                         found)
    low_z = palm_height(model, dict(zip(model.proximal_joints, preshape, strict=True)), tip_z,
                        found)
    spread = {name: found.spread for name in model.spread_joints}
    opened = dict(zip(model.proximal_joints, preshape, strict=True))
    limits = dict(zip(model.proximal_joints, closed, strict=True))
    senses = {model.proximal_joints[finger]: found.senses[contact]
              for contact, finger in enumerate(found.fingers)}

    def palm(z):
        return (x, y, z, yaw, tilt_x, tilt_y)

    weights = force_weights(model, found)
    starts, lines = closing_lines(model, found.palm, found.spread)
    flexing = [(contact, finger) for contact, finger in enumerate(found.fingers)
               if found.senses[contact] > 0]
    touch = {'centre': [x, y],  # what a touch tells (grasp_executor.tactile.PoseEstimate)
             'directions': {model.proximal_joints[f]: lines[f].tolist() for _, f in flexing},
             'contacts': {model.proximal_joints[f]: (starts[f] + found.reach[c] * lines[f]
                                                     ).tolist() for c, f in flexing},
             'angles': {model.proximal_joints[f]: angles[f] for _, f in flexing},
             'preshape': dict(opened), 'top_m': height}
    if rings:
        touch['rings'] = [np.asarray(ring, float).tolist() for ring in rings]

    return [
        Phase('approach', {'palm': palm(approach), 'joints': {**spread, **opened}}),
        Phase('descend', {'palm': palm(low_z), 'joints': {**spread, **opened}},
              {'contact_angles': angles}),
        Phase('close', {'palm': palm(palm_z), 'joints': {**spread, **limits}, 'touch': touch},
              {'force_weights': weights, 'squeeze_efforts': squeeze_efforts(model, weights),
               'senses': senses, 'tip_height_m': tip_z}),
        Phase('lift', {'palm': palm(palm_z + lift), 'joints': {**spread, **limits}}),
        Phase('hold', {'palm': palm(palm_z + lift), 'joints': {**spread, **limits}}),
    ]
