"""Hand-driven search for a robust point-contact grasp of an outline (SPEC 3.3), ROS-free.

The detector's triplets are chosen from the image alone; on small features (strokes of
2.5-4 cm, short faces, narrow sticks) none of them may suit the Barrett's geometry (two
fingers side by side against one, fingertips 2 cm wide). This search starts from the hand:

1. the object's contours on the top plane (metres; the outer one and its holes) are
   resampled every :data:`SPACING_M`, each sample with its normal into the material
   (averaged over :data:`NORMAL_REACH_M` either side);
2. F3 is put on every sample of the outer contour, closing along the sample's normal
   turned by each of :data:`F3_TURNS`, its fingertip at each of :data:`F3_REACH` of the
   finger's length; with every spread of :data:`SPREADS`, that fixes the palm, and F1 and
   F2 touch where their closing lines first enter the material beyond their least reach;
3. a pose is kept when every closing direction lies inside its contact's friction cone
   (half-angle ``atan(mu) - normal_margin_rad``) and the fingertips at the contacts keep
   :data:`direct.TIP_GAP_M` apart;
4. the contacts are then tested like the detector's regions (:func:`grasp_vision.triplets.
   worst_combination_angle`): every choice of each contact at -t, 0 and +t along its
   contour must be force-closure, for the largest t of :data:`TOLERANCES_M` at which some
   pose passes (t = 0: the point contacts themselves, with the friction margin only);
5. the best of them by friction need and weight share go through the planner's
   configuration search and collision veto (:func:`grasp_executor.configuration.
   search_configuration`, :func:`grasp_executor.direct.finger_collision`).

Conventions: world x, y on the object's top plane (m), angles in radians, normals unit
vectors into the material. What a grasp found here guarantees is its ``tolerance_m``: the
position error along the contour each contact tolerates with the grasp staying
force-closure at ``mu_min`` (the guarantee of the detector's ``point`` tier).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grasp_executor.configuration import (
    MAX_REACH,
    MIN_REACH,
    Configuration,
    closing_lines,
    configuration_near,
)
from grasp_executor.geometry import weight_shares
from grasp_executor.hands import BarrettModel
from grasp_executor.outline import signed_area
from grasp_vision.force_closure import cross2
from grasp_vision.triplets import ALL_CHOICES, worst_combination_angle

SPACING_M = 0.002  # contour resampling
NORMAL_REACH_M = 0.003  # normals averaged over this much contour either side
F3_TURNS = (-0.2, 0.0, 0.2)  # F3's closing direction turned from its contact normal (rad)
F3_REACH = (0.25, 0.4, 0.55, 0.7)  # F3's fingertip reach, fractions of the finger length
SPREADS = tuple(np.linspace(0.0, 1.5, 7))
TOLERANCES_M = (0.004, 0.002, 0.001, 0.0)
NORMAL_MARGIN_RAD = 0.035  # as the detector's normal_margin_rad default
SHORTLIST = 12  # robust poses that go through the configuration search, best first
F3_EVERY = 2  # F3 is put on every this many samples of the outer contour
ROBUST_POOL = 600  # poses tested for robustness, those with the most friction margin first
CLOSURE_ITERATIONS = 6  # bisection steps of the robust closure angle (limit / 64)
MIN_SEPARATION_M = 0.025  # fingertip centres at least this far apart (2 radii + a gap)


@dataclass(frozen=True)
class HandGrasp:
    """A grasp found from the hand: its configuration, friction need, the position error
    each contact tolerates (m) and the contacts' force directions (3, 2)."""

    configuration: Configuration
    mu_min: float
    tolerance_m: float
    normals: np.ndarray


@dataclass(frozen=True)
class _Outline:
    """Resampled contours: points (N, 2), inward normals (N, 2), the contour of each sample
    and its index within it, and each contour's sample count."""

    points: np.ndarray
    normals: np.ndarray
    ring: np.ndarray
    index: np.ndarray
    sizes: np.ndarray

    def shifted(self, sample: np.ndarray, steps: int) -> np.ndarray:
        """Sample indices ``steps`` along their own contours (wrapping)."""
        ring = self.ring[sample]
        offsets = np.concatenate([[0], np.cumsum(self.sizes)[:-1]])[ring]
        return offsets + (self.index[sample] + steps) % self.sizes[ring]


def resample(rings: list[np.ndarray], spacing: float = SPACING_M) -> _Outline:
    """Contours (outer first, then holes; any orientation) resampled every ``spacing``,
    with normals into the material (the outer made counter-clockwise, holes clockwise, so
    the left normal points into the material)."""
    points, normals, owner, index = [], [], [], []
    reach = max(int(round(NORMAL_REACH_M / spacing)), 1)
    for number, ring in enumerate(rings):
        ring = np.asarray(ring, float)
        if len(ring) < 3:
            continue
        if (signed_area(ring) < 0) == (number == 0):
            ring = ring[::-1]
        closed = np.vstack([ring, ring[:1]])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0),
                                                               axis=1))])
        count = int(arc[-1] // spacing)
        if count < 8:
            continue
        at = np.arange(count) * (arc[-1] / count)
        samples = np.column_stack([np.interp(at, arc, closed[:, k]) for k in (0, 1)])
        tangent = np.roll(samples, -reach, axis=0) - np.roll(samples, reach, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
        points.append(samples)
        normals.append(np.column_stack([-tangent[:, 1], tangent[:, 0]]))
        owner.append(np.full(count, len(points) - 1))
        index.append(np.arange(count))
    if not points:
        empty = np.zeros((0, 2))
        return _Outline(empty, empty, np.zeros(0, int), np.zeros(0, int), np.zeros(0, int))
    return _Outline(np.vstack(points), np.vstack(normals), np.concatenate(owner),
                    np.concatenate(index), np.array([len(p) for p in points]))


def first_entries(starts: np.ndarray, directions: np.ndarray, outline: _Outline,
                  least: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For rays (P, 2) from ``starts`` along ``directions``, the distance to the first
    contour edge they cross into the material beyond ``least`` (P,) and that edge's first
    sample (inf and -1 where none)."""
    following = outline.shifted(np.arange(len(outline.points)), 1)
    a, b = outline.points, outline.points[following]
    edge = b - a
    offset = a[None] - starts[:, None]  # (P, E, 2)
    denominator = cross2(directions[:, None], edge[None])
    with np.errstate(divide='ignore', invalid='ignore'):
        t = cross2(offset, edge[None]) / denominator
        u = cross2(offset, directions[:, None]) / denominator
    entering = (outline.normals[None] * directions[:, None]).sum(axis=-1) > 0.0
    valid = (np.abs(denominator) > 1e-12) & (u >= 0) & (u < 1) & entering \
        & (t > least[:, None])
    t = np.where(valid, t, np.inf)
    edge_index = np.argmin(t, axis=1)
    distance = t[np.arange(len(t)), edge_index]
    return distance, np.where(np.isfinite(distance), edge_index, -1)


def search_hand_grasp(model: BarrettModel, rings: list[np.ndarray], mu: float,
                      centroid: np.ndarray | None = None, veto=None,
                      max_tip_spread: float = np.inf,
                      normal_margin: float = NORMAL_MARGIN_RAD,
                      stop=None) -> HandGrasp | None:
    """The best robust point-contact grasp of the object ``rings`` (module docstring) that
    the hand reaches, or None. ``centroid`` (2,) ranks grasps by how evenly the contacts
    share the weight; ``veto``, ``max_tip_spread`` and ``stop`` go to the configuration
    search (:class:`grasp_executor.configuration.SearchStoppedError`)."""
    outline = resample(rings)
    outer = np.flatnonzero(outline.ring == 0)[::F3_EVERY]
    limit = math.atan(mu) - normal_margin
    if len(outer) == 0 or limit <= 0:
        return None
    length = model.proximal + model.distal
    radius = model.link_width / 2
    poses = _poses(model, outline, outer, length, radius)
    if poses is None:
        return None
    palms, spreads, samples, directions = poses
    cosine = (directions * outline.normals[samples]).sum(axis=-1)
    cone = np.arccos(np.clip(cosine, -1.0, 1.0)).max(axis=1)
    usable = cone < limit
    tips = outline.points[samples] - radius * directions
    for i, j in ((0, 1), (0, 2), (1, 2)):
        usable &= np.linalg.norm(tips[:, i] - tips[:, j], axis=1) >= MIN_SEPARATION_M
    palms, spreads, samples, cone = palms[usable], spreads[usable], samples[usable], cone[usable]
    samples, first = np.unique(samples, axis=0, return_index=True)  # one pose per triplet
    palms, spreads, cone = palms[first], spreads[first], cone[first]
    if len(samples) == 0:
        return None
    pool = np.argsort(cone)[:ROBUST_POOL]
    palms, spreads, samples = palms[pool], spreads[pool], samples[pool]
    for tolerance in TOLERANCES_M:
        steps = int(round(tolerance / SPACING_M))
        around = np.stack([outline.shifted(samples.ravel(), s).reshape(samples.shape)
                           for s in (-steps, 0, steps)], axis=-1)  # (P, 3, 3)
        worst = worst_combination_angle(outline.points[around], outline.normals[around],
                                        ALL_CHOICES, limit, CLOSURE_ITERATIONS)
        robust = np.flatnonzero(worst < limit)
        if len(robust) == 0:
            continue
        found = _configured(model, outline, (palms, spreads, samples), around, worst, robust,
                            mu, centroid, veto, max_tip_spread, normal_margin, stop)
        if found is not None:
            configuration, worst_angle, normals = found
            return HandGrasp(configuration, float(math.tan(worst_angle + normal_margin)),
                             tolerance, normals)
    return None


def _poses(model, outline, outer, length, radius):
    """Palm poses (P, 3), spreads (P,), the contour sample of each finger's contact (P, 3)
    and the fingers' closing directions (P, 3, 2) of the F3-first enumeration."""
    palms, spreads, samples, directions = [], [], [], []
    least = MIN_REACH * length + radius
    for spread in SPREADS:
        starts0, directions0 = closing_lines(model, (0.0, 0.0, 0.0), float(spread))
        for turn in F3_TURNS:
            angle = np.arctan2(outline.normals[outer, 1], outline.normals[outer, 0]) + turn
            # F3 closes along palm -x: yaw so that its direction is the turned normal.
            yaw = angle - math.atan2(directions0[2, 1], directions0[2, 0])
            c, s = np.cos(yaw), np.sin(yaw)
            rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (K,2,2)
            starts = np.einsum('kij,fj->kfi', rotation, starts0)
            lines = np.einsum('kij,fj->kfi', rotation, directions0)
            for fraction in F3_REACH:
                reach = fraction * length + radius
                palm = outline.points[outer] - starts[:, 2] - reach * lines[:, 2]
                begin = palm[:, None] + starts[:, :2]
                flat = begin.reshape(-1, 2)
                distance, edge = first_entries(flat, lines[:, :2].reshape(-1, 2), outline,
                                               np.full(len(flat), least))
                tip = (distance - radius) / length
                hit = (edge >= 0) & (tip < MAX_REACH)
                hit = hit.reshape(-1, 2).all(axis=1)
                if not hit.any():
                    continue
                edge = edge.reshape(-1, 2)
                palms.append(np.column_stack([palm[hit], yaw[hit]]))
                spreads.append(np.full(int(hit.sum()), float(spread)))
                samples.append(np.column_stack([edge[hit], outer[hit]]))
                directions.append(lines[hit])
    if not palms:
        return None
    return (np.vstack(palms), np.concatenate(spreads), np.vstack(samples),
            np.vstack(directions))


def _configured(model, outline, poses, around, worst, robust, mu, centroid, veto,
                max_tip_spread, normal_margin, stop):
    """The first of the robust poses, best first, that the configuration search from the
    pose confirms: (configuration, worst closure angle, contact normals) or None."""
    palms, spreads, samples = poses
    value = -worst[robust]
    if centroid is not None:
        shares = np.array([np.abs(weight_shares(outline.points[samples[i]], centroid)).max()
                           for i in robust])
        value -= np.maximum(shares - 1.0, 0.0)
    order = robust[np.argsort(-value)]
    tried: list[np.ndarray] = []
    for i in order:
        points = outline.points[samples[i]]
        if any(np.abs(points - other).max() < 2 * SPACING_M for other in tried):
            continue
        tried.append(points)
        if len(tried) > SHORTLIST:
            break
        ends = outline.points[around[i][:, [0, 2]]]  # (3, 2, 2): the -t and +t samples
        segments = points[:, None] + 0.5 * (ends - points[:, None])
        found, _ = configuration_near(model, points, outline.normals[samples[i]], mu,
                                      tuple(palms[i]), float(spreads[i]),
                                      margin_rad=normal_margin, segments=segments, veto=veto,
                                      max_tip_spread=max_tip_spread, stop=stop)
        if found is not None:
            return found, float(worst[i]), outline.normals[samples[i]]
    return None
