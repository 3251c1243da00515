"""The detector core: image -> objects, contours, grasp regions and ranked robust triplets.

ROS-free. :func:`detect` runs the whole pipeline on one image and returns a
:class:`Detection`; :func:`detect_stereo` does the same on a rectified pair, with the table
plane and each object's height measured (:mod:`grasp_vision.stereo`) and the depth taken
from them. :meth:`Detection.to_document` gives the versioned JSON document of SPEC 5
(``grasp_vision/candidates/1``), the same for the CLI and the node. Pixel conventions are
those of :mod:`grasp_vision`; metric sizes use ``depth / focal length`` metres per pixel.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from grasp_vision import contours as contour_ops
from grasp_vision import regions as region_ops
from grasp_vision import segmentation as segmentation_ops
from grasp_vision import stereo as stereo_ops
from grasp_vision import triplets as triplet_ops
from grasp_vision.camera import PinholeCamera
from grasp_vision.candidates import (
    GUARANTEES,
    CandidateContact,
    CandidateContour,
    CandidateGrasp,
    CandidateObject,
    Candidates,
    TablePlane,
    stamp_text,
)
from grasp_vision.config import DetectorConfig

WINDOW_PITCH = 0.5  # spacing of the windows along a region, as a fraction of their length
# What a grasp guarantees, in rank order (every grasp of a tier ranks below every grasp of
# the tier before it; see _search_objects):
# - 'region': the finger adaptation criterion and the robust test with the full positioning
#   tolerance (position_tolerance_m per contact);
# - 'reduced': regions of the criterion only one finger long: the contacts are robust over the
#   finger's width, but the finger's body keeps on the region only within the reduced
#   tolerance (half the window beyond the finger, per contact);
# - 'point': no region of the criterion: contacts anywhere on the contour, each robust for a
#   shift of its tolerance along the contour either way (the tolerance stated per contact).
# (GUARANTEES, in that order, is grasp_vision.candidates')
FALLBACK_BELOW = 3  # an object with fewer grasps than this is searched at the next tier
POINT_TOLERANCES = (1.0, 0.5, 0.25)  # point tiers' tolerances, fractions of the configured one
POINT_WINDOWS = 48  # point-tier windows per object (at most; their spacing along the contours)
MIN_STANDING_M = 0.003  # stereo: a segment whose top is lower than this is not an object



@dataclass
class Contact:
    """One finger contact: point on the boundary, direction into the material, region ends."""

    point: np.ndarray
    direction: np.ndarray
    region: np.ndarray  # (2, 2): start and end point on the boundary
    tolerance_m: float = 0.0  # position error along the contour the contact was verified for


@dataclass
class Grasp:
    """A ranked triplet: kind (squeeze, expand, mixed), its friction need, its score and
    what it guarantees (one of :data:`GUARANTEES`)."""

    object_id: int
    kind: str
    mu_min: float
    score: float
    focus: np.ndarray
    contacts: list[Contact]
    guarantee: str = 'region'

    @property
    def tolerance_m(self) -> float:
        """The smallest position error any of its contacts was verified for (m)."""
        return min(c.tolerance_m for c in self.contacts)


@dataclass
class DetectedObject:
    """One segmented object: area (px^2) and centroid (px) of its outline minus holes."""

    object_id: int
    area_px: float
    centroid: np.ndarray
    contours: list[contour_ops.Contour]
    regions: list[region_ops.Region]
    touches_border: bool
    height: stereo_ops.Height | None = None  # its top above the table, when measured
    face: stereo_ops.Face | None = None  # the face it shows the camera, when measured
    face_depth: tuple[float, float] | None = None  # that face at the centroid: depth, sigma (m)



@dataclass
class Detection:
    """Everything found in one image; ``timing_ms`` holds per-stage processing times."""

    width: int
    height: int
    objects: list[DetectedObject] = field(default_factory=list)
    grasps: list[Grasp] = field(default_factory=list)
    timing_ms: dict[str, float] = field(default_factory=dict)
    table: stereo_ops.Plane | None = None  # the measured table plane (stereo), else None
    depth_m: float | None = None  # the object-plane depth the metric sizes used
    disparity: np.ndarray | None = None  # stereo: (H, W) px, NaN where not matched

    def to_candidates(self, stamp: tuple[int, int] | None = None, frame_id: str = ''
                      ) -> Candidates:
        """The typed candidates, grasps ranked in order, with the image's ``stamp`` (sec,
        nanosec) and ``frame_id``; pixels rounded to 0.01 px (contacts and region ends to
        0.001 px), directions to 1e-4. Raises :class:`grasp_vision.candidates.CandidatesError`
        when the detection is not consistent."""
        objects = tuple(CandidateObject(
            obj.object_id, tuple(CandidateContour(c.kind, np.round(c.points, 2))
                                 for c in obj.contours),
            round(float(obj.area_px), 1), np.round(obj.centroid, 2), bool(obj.touches_border),
            *((None, None) if obj.height is None or self.table is None else
              (round(obj.height.height_m, 6), round(obj.height.uncertainty_m, 6))),
            *((None, None) if obj.face_depth is None else
              (round(obj.face_depth[0], 6), round(obj.face_depth[1], 6))))
            for obj in self.objects)
        table = None if self.table is None else TablePlane(
            np.round(self.table.normal, 9), round(-self.table.offset, 6),
            round(self.table.rms_m, 6))
        grasps = tuple(CandidateGrasp(
            rank, grasp.object_id, grasp.kind, round(float(grasp.mu_min), 4),
            round(float(grasp.score), 4),
            tuple(CandidateContact(np.round(c.point, 3), np.round(c.direction, 4),
                                   np.round(c.region, 3), round(float(c.tolerance_m), 5))
                  for c in grasp.contacts), grasp.guarantee, np.round(grasp.focus, 2))
            for rank, grasp in enumerate(self.grasps))
        timing = {key: round(value, 3) for key, value in self.timing_ms.items()}
        return Candidates(objects, grasps, self.width, self.height, stamp, frame_id,
                          timing.get('total', 0.0), timing, table=table).check_references()

    def to_document(self, image: str | None = None) -> dict:
        """The JSON-ready candidates document of SPEC 5 (lists and floats only): that of
        :meth:`to_candidates`."""
        return self.to_candidates().to_document(image)


def document_stamp(document: dict) -> str | None:
    """A candidates document's image stamp (the ``stamp`` the node adds) as
    ``'sec.nanosec'`` with nine digits of nanoseconds, or None when it has none or it is not
    a stamp (integers, nanoseconds in [0, 1e9))."""
    stamp = document.get('stamp') if isinstance(document, dict) else None
    if not isinstance(stamp, dict):
        return None
    sec, nanosec = stamp.get('sec'), stamp.get('nanosec')
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (sec, nanosec)) \
            or not 0 <= nanosec < 1_000_000_000:
        return None
    return stamp_text(sec, nanosec)


def _centroid(contours: list[contour_ops.Contour]) -> tuple[np.ndarray, float]:
    """Area centroid and area (px^2) of an outer contour minus its holes."""
    total, moment = 0.0, np.zeros(2)
    for contour in contours:
        p, q = contour.points, np.roll(contour.points, -1, axis=0)
        cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        total += 0.5 * cross.sum()
        moment += ((p + q) * cross[:, None]).sum(axis=0) / 6.0
    if abs(total) < 1e-9:
        return contours[0].points.mean(axis=0), 0.0
    return moment / total, abs(total)


def _contacts(windows: region_ops.Windows, index: int, tolerance_m: float) -> Contact:
    """The contact of a window: its middle sample and its end samples (the ones verified)."""
    middle = windows.points.shape[1] // 2
    return Contact(point=windows.points[index, middle], direction=windows.normals[index, middle],
                   region=windows.points[index, [0, -1]], tolerance_m=tolerance_m)


def _search_objects(objects: list[DetectedObject], config: DetectorConfig,
                    min_length_px: float, finger_px: float, span_px: float,
                    metres_per_px: float) -> list[Grasp]:
    """Ranked grasps of all objects, searched tier by tier (:data:`GUARANTEES`).

    1. ``region``: windows of the full minimal region length (finger plus tolerance on both
       sides) on the criterion's regions, their contacts over the finger's width (plus a
       pixel) in their middle.
    2. ``reduced``, for objects with fewer than :data:`FALLBACK_BELOW` grasps: windows one
       finger wide (plus a pixel) on all their regions; for objects with holes but no
       expanding grasp, on the holes' regions.
    3. ``point``, for objects that still have fewer: windows anywhere on their contours off
       the image border where smoothing leaves the normals unbiased
       (:func:`grasp_vision.regions.free_runs`), the criterion set aside, whose contacts span
       the tolerance either side of the middle; tried at :data:`POINT_TOLERANCES` of
       ``position_tolerance_m``, largest first, while the object has fewer than
       :data:`FALLBACK_BELOW`.

    Below the region tier the windows are shorter than a finger, so their overlap no longer
    keeps two fingers apart: fingertips at the windows' middles must keep twice the tier's
    tolerance between them (:func:`grasp_vision.triplets.tips_apart`).

    Per object the best of each tier (:func:`grasp_vision.triplets.select`) follow the tiers
    before them, up to ``max_grasps`` in all.
    """
    contact_px = finger_px + 1.0
    found = {o.object_id: [] for o in objects}

    def add(todo, regions, window_px, contact, guarantee, tolerance_m, pitch_px=None,
            distinct_px=min_length_px):
        # Below the region tier, windows are shorter than a finger: the fingertips are kept
        # apart by twice the contacts' tolerance (each may err towards the other).
        gap_px = 0.0 if guarantee == 'region' else 2.0 * tolerance_m / metres_per_px
        for obj, grasps in zip(todo, _window_search(todo, regions, window_px, contact, config,
                                                    distinct_px, span_px, guarantee,
                                                    tolerance_m, pitch_px, finger_px, gap_px),
                               strict=True):
            room = config.max_grasps - len(found[obj.object_id])
            found[obj.object_id] += triplet_ops.select(grasps, config.max_grasps)[:room]

    add(objects, [o.regions for o in objects], min_length_px, contact_px, 'region',
        config.position_tolerance_m)
    retry = {}
    for obj in objects:
        holes = [r for r in obj.regions if obj.contours[r.contour].kind == 'hole']
        grasps = found[obj.object_id]
        if len(grasps) < FALLBACK_BELOW:
            retry[obj.object_id] = obj.regions
        elif holes and not any(g.kind == 'expand' for g in grasps):
            retry[obj.object_id] = holes
    again = [o for o in objects if o.object_id in retry and retry[o.object_id]]
    reduced_px = 1.05 * finger_px + 1.0
    if again:
        add(again, [retry[o.object_id] for o in again], reduced_px, contact_px, 'reduced',
            max(reduced_px - contact_px, 0.0) / 2 * metres_per_px)
    free: dict[int, list[np.ndarray]] = {}
    for fraction in POINT_TOLERANCES:
        todo = [o for o in objects if len(found[o.object_id]) < FALLBACK_BELOW]
        if not todo:
            break
        for obj in todo:
            if obj.object_id not in free:
                free[obj.object_id] = [region_ops.free_samples(c) for c in obj.contours]
        tolerance_px = fraction * config.position_tolerance_m / metres_per_px
        stretch = 2.0 * tolerance_px + 1.0
        regions = [[r for k, c in enumerate(o.contours)
                    for r in region_ops.free_runs(c, k, stretch, free[o.object_id][k])]
                   for o in todo]
        pitches = [max(stretch, sum(r.length for r in runs) / POINT_WINDOWS) for runs in regions]
        add(todo, regions, stretch, stretch, 'point', (stretch - 1.0) / 2 * metres_per_px,
            pitches, finger_px)
    return [grasp for obj in objects for grasp in found[obj.object_id]]


def _window_search(objects: list[DetectedObject], regions: list[list[region_ops.Region]],
                   window_px: float, contact_px: float, config: DetectorConfig,
                   min_length_px: float, span_px: float, guarantee: str, tolerance_m: float,
                   pitch_px: list[float] | None = None, finger_px: float = 0.0,
                   tip_gap_px: float = 0.0) -> list[list[Grasp]]:
    """Grasps of each object from windows of ``window_px`` with contacts over their middle
    ``contact_px`` (see :func:`grasp_vision.regions.build_windows`), every ``pitch_px``
    (one per object; default: :data:`WINDOW_PITCH` windows); with ``tip_gap_px``,
    fingertips of ``finger_px`` at the windows' middles keep that gap
    (:class:`grasp_vision.triplets.Problem`). All objects are searched together."""
    pitches = [WINDOW_PITCH * window_px] * len(objects) if pitch_px is None else pitch_px
    windows = [region_ops.build_windows(o.contours, r, window_px, contact_px, pitch)
               for o, r, pitch in zip(objects, regions, pitches, strict=True)]
    problems = [triplet_ops.Problem(w, o.centroid, max(np.sqrt(o.area_px / np.pi), 1.0),
                                    span_px, finger_px, tip_gap_px)
                for o, w in zip(objects, windows, strict=True)]
    found = triplet_ops.search_many(problems, config.friction_coefficient,
                                    config.normal_margin_rad, min_length_px, config.max_grasps)
    return [[Grasp(o.object_id, t.kind, t.mu_min, t.score, t.focus,
                   [_contacts(w, k, tolerance_m) for k in t.windows], guarantee)
             for t in triplets]
            for o, w, triplets in zip(objects, windows, found, strict=True)]


def _segment(image: np.ndarray, config: DetectorConfig) -> segmentation_ops.Segmentation:
    return segmentation_ops.segment(image, config.contrast_threshold,
                                    config.shadow_max_darkening, config.min_object_area_px,
                                    config.background_mesh_cells)


def detect(image: np.ndarray, camera: PinholeCamera, config: DetectorConfig) -> Detection:
    """Run the whole detector on one image (see the module docstring)."""
    started = time.perf_counter()
    seg = _segment(image, config)
    stages = {'segmentation': (time.perf_counter() - started) * 1e3}
    return _detect_segmented(image.shape[:2], seg, range(seg.count), camera, config,
                             config.object_plane_depth_m, started, stages)


def detect_stereo(left: np.ndarray, right: np.ndarray, rig: stereo_ops.StereoRig,
                  config: DetectorConfig, depth_range_m: tuple[float, float] = (0.3, 1.5),
                  by_height: bool = True) -> Detection:
    """The detector on a rectified pair (the left image is the reference; both the same
    size and encoding). An object is what stands above the table:

    1. :func:`grasp_vision.stereo.find_standing` finds the table over the whole view and
       the top face of everything that stands on it by height alone (an object with the
       table's own texture, a table filling a small part of the view).
    2. The left image is segmented by colour as :func:`detect` does. A colour segment
       whose overlap with a top found by height is :data:`SAME_OUTLINE_IOU` of their union
       is that object, outlined by colour (sub-pixel), as is one that lies
       :data:`ON_BODY_SHARE` on what stands there, with an area within
       :data:`SAME_AREA_RATIO` of the top's and :data:`SAME_OVERLAP_SHARE` of the smaller
       in both; otherwise the top's own outline is the object's. Other colour segments
       lying mostly on what stands there (its top, its sides) are its pieces.
    3. The colour segments left over that lie mostly on the table's plane are not objects
       (a stain, a print, a shadow). Those judged off it go to
       :func:`grasp_vision.stereo.measure`, and one whose top is lower than
       :data:`MIN_STANDING_M` is no object either; those with nothing to judge them by (no
       texture, or seen by one camera only) stay, unmeasured.

    Where no table is found, or one turned more than :data:`MAX_TABLE_TILT_RAD` from the
    view (a side view), every colour segment goes to ``measure``, which then takes each
    one's dominant face; so it does with ``by_height`` False (colour alone, for comparison:
    step 1 is left out). The metric sizes (finger, tolerance, span) use the median over the
    measured objects of the depth along the optical axis at which the ray through each
    one's centroid meets its top plane; with no object measured, the configured
    ``object_plane_depth_m`` (and no heights). ``table`` and the objects' ``height`` hold
    what was measured; an object not measured keeps ``height`` None, never a configured
    value."""
    started = time.perf_counter()
    grey_left, grey_right = _grey(left), _grey(right)
    standing = (stereo_ops.find_standing(grey_left, grey_right, rig, depth_range_m,
                                         config.min_object_area_px, MIN_STANDING_M)
                if by_height else stereo_ops.Standing(None, (), (), ()))
    measured = time.perf_counter()
    seg = _segment(left, config)
    segmented = time.perf_counter()
    height, width = left.shape[:2]
    labels = cv2.resize(seg.labels, (width, height), interpolation=cv2.INTER_NEAREST)
    if standing.table is None or standing.table.tilt_rad > MAX_TABLE_TILT_RAD:
        standing = stereo_ops.Standing(None, (), (), ())
        items, tops, faces, leftover = [], [], [], list(range(seg.count))
    else:
        items, tops, faces, leftover = _by_height(labels, seg.labels, seg.count, standing)
    geometry = stereo_ops.measure(grey_left, grey_right, rig,
                                  [labels == k + 1 for k in leftover], depth_range_m)
    table = standing.table if standing.table is not None else geometry.plane
    for index, found, face in zip(leftover, geometry.heights, geometry.faces, strict=True):
        if geometry.plane is not None and found is not None and found.height_m < MIN_STANDING_M:
            continue
        items.append(index)
        tops.append(found if geometry.plane is not None else None)
        faces.append(face)
    seg, kept = segmentation_ops.with_objects(seg, items)
    stages = {'segmentation': (segmented - measured) * 1e3,
              'stereo': (measured - started + time.perf_counter() - segmented) * 1e3}
    heights, face_of, depths = {}, {}, []
    for index, position in enumerate(kept):
        if faces[position] is not None:
            face_of[index] = faces[position]
        if tops[position] is not None and table is not None:
            heights[index] = tops[position]
            centre = np.argwhere(seg.labels == index + 1).mean(axis=0)[::-1]  # (u, v), working
            centre = (centre + 0.5) * seg.scale - 0.5
            depths.append(_top_depth(rig.camera, table, tops[position].height_m, centre))
    depth = float(np.median(depths)) if depths else config.object_plane_depth_m
    detection = _detect_segmented((height, width), seg, range(seg.count), rig.camera, config,
                                  depth, started, stages, heights, face_of)
    for obj in detection.objects:
        at = None if obj.face is None else obj.face.depth_at(rig.camera, obj.centroid)
        obj.face_depth = None if at is None else (at, obj.face.uncertainty_m)
    if depths:
        detection.table = table
    detection.disparity = (standing.disparity if standing.disparity is not None
                           else geometry.disparity)
    return detection


SAME_OUTLINE_IOU = 0.8  # a colour segment this close to a top found by height outlines it
# ... as does one lying this much on what stands there, of an area this near the top's and
# overlapping it by this share of the smaller (the top's outline rounds sharp corners and
# may spread by a pixel or two; a colour segment also holds the sides in view)
ON_BODY_SHARE = 0.9
SAME_AREA_RATIO = 0.6
SAME_OVERLAP_SHARE = 0.85
PIECE_SHARE = 0.5  # a colour segment this much on a top found by height is a piece of it
MAX_TABLE_TILT_RAD = 0.8  # a table turned further from the view is seen side-on


def _enlargement(labels: np.ndarray, working: np.ndarray) -> int | None:
    """How many times the full-size ``labels`` enlarge the segmentation's ``working`` grid
    along each axis, when a whole number of times (nearest neighbour: each working pixel
    is that many squared full-size pixels); None otherwise."""
    rows, cols = working.shape
    scale = labels.shape[0] // rows
    return scale if scale >= 1 and labels.shape == (scale * rows, scale * cols) else None


def _counts_on(labels: np.ndarray, working: np.ndarray, grid: np.ndarray, k: int,
               count: int) -> np.ndarray:
    """Full-size pixels of each label (0..count) of ``labels`` where the bool ``grid`` (of
    ``k`` x ``k`` full-size pixels a cell, :func:`grasp_vision.stereo.full_size`) holds.
    ``working``: the same labels on the segmentation's grid, which ``labels`` enlarges by
    nearest neighbour; where the two grids coincide, counted there (the same counts)."""
    if working.shape == grid.shape and _enlargement(labels, working) == k:
        return k * k * np.bincount(working[grid], minlength=count + 1)
    return np.bincount(labels[stereo_ops.full_size(grid.astype(np.uint8), k, labels.shape) > 0],
                       minlength=count + 1)


def _by_height(labels: np.ndarray, working: np.ndarray, count: int,
               standing: stereo_ops.Standing) -> tuple[list, list, list, list[int]]:
    """Steps 2 and 3 of :func:`detect_stereo`: the objects (a colour segment's index or a
    top's mask), their heights and faces, and the colour segments left to ``measure``.
    ``labels``: the colour segments (1-based) at full resolution, ``working`` the same on
    the segmentation's grid (which ``labels`` enlarges by nearest neighbour)."""
    scale = _enlargement(labels, working)
    areas = (np.bincount(labels.ravel(), minlength=count + 1) if scale is None
             else scale * scale * np.bincount(working.ravel(), minlength=count + 1))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    items, tops, faces, taken, leftover = [], [], [], set(), []
    height, width = labels.shape
    for top_mask, body, top, face, box in zip(standing.masks, standing.bodies,
                                              standing.heights, standing.faces,
                                              standing.boxes, strict=True):
        # the object's mask and body lie in its box, grown by the dilation's reach
        window = (slice(max(0, box[1] - 2), min(height, box[3] + 2)),
                  slice(max(0, box[0] - 2), min(width, box[2] + 2)))
        near, on_top = labels[window], top_mask[window]
        top_area = int(np.count_nonzero(on_top))
        overlap = np.bincount(near[on_top], minlength=count + 1)
        union = areas + top_area - overlap
        iou = overlap[1:] / np.maximum(union[1:], 1)
        # the colour segments lying mostly on the object (its top, its sides) are its pieces
        on = np.bincount(near[cv2.dilate(body[window].astype(np.uint8), kernel) > 0],
                         minlength=count + 1)
        best = int(np.argmax(iou)) if count else -1
        smaller, larger = sorted((top_area, int(areas[best + 1]))) if count else (0, 1)
        same = best >= 0 and best not in taken and (
            iou[best] >= SAME_OUTLINE_IOU
            or (overlap[best + 1] >= SAME_OVERLAP_SHARE * smaller
                and smaller >= SAME_AREA_RATIO * larger
                and on[best + 1] >= ON_BODY_SHARE * areas[best + 1]))
        items.append(best if same else top_mask)
        tops.append(top)
        faces.append(face)
        taken.update(int(k) for k in np.flatnonzero(on[1:] >= PIECE_SHARE * areas[1:]))
    on_table = _counts_on(labels, working, standing.on_table, standing.coarse, count)
    judged = _counts_on(labels, working, standing.judged, standing.coarse, count)
    for k in range(count):
        if k in taken or on_table[k + 1] >= PIECE_SHARE * areas[k + 1]:
            continue  # a piece of an object, or on the table (a stain, a print, a shadow)
        if judged[k + 1] >= PIECE_SHARE * areas[k + 1]:
            leftover.append(k)  # off the table, but no top was found: measure it alone
        else:  # nothing to judge it by (no texture, or seen by one camera only)
            items.append(k)
            tops.append(None)
            faces.append(None)
    return items, tops, faces, leftover


def _grey(image: np.ndarray) -> np.ndarray:
    """8-bit grey of an image as the stereo matcher takes it: 16-bit values by their high
    byte (the same scale for both images of a pair), colour by luminance."""
    array = np.asarray(image)
    if array.dtype == np.uint16:
        array = (array >> 8).astype(np.uint8)
    if array.ndim == 3:
        array = cv2.cvtColor(array[..., :3], cv2.COLOR_RGB2GRAY)
    return array


def _top_depth(camera: PinholeCamera, table: stereo_ops.Plane, height_m: float,
               pixel: np.ndarray) -> float:
    """Depth along the optical axis (m) where the ray through ``pixel`` meets the plane
    ``height_m`` above the table."""
    ray = camera.back_project(np.asarray(pixel, float)[None], 1.0)[0]
    return float((height_m - table.offset) / (table.normal @ ray))


def _detect_segmented(shape: tuple[int, int], seg: segmentation_ops.Segmentation,
                      indices, camera: PinholeCamera, config: DetectorConfig,
                      depth_m: float, started: float, stages: dict[str, float],
                      heights: dict | None = None, faces: dict | None = None) -> Detection:
    """Contours, regions and ranked grasps of the segments ``indices`` of ``seg``, with
    metric sizes at ``depth_m``; ``heights`` and ``faces`` (segment index: Height, Face) go
    onto the objects.
    ``stages``: the times (ms) of the stages before, from ``started``."""
    height, width = shape
    split = time.perf_counter()
    metres_per_px = camera.metres_per_pixel(depth_m)
    finger_px = config.finger_width_m / metres_per_px
    min_length_px = config.min_region_length_m / metres_per_px
    sigma_px = max(1.5, config.smoothing_fraction * finger_px)
    curvature_limit_px = config.curvature_threshold * metres_per_px
    detection = Detection(width, height, depth_m=depth_m)
    for index in indices:
        contours = contour_ops.object_contours(seg, index, sigma_px,
                                               min_hole_area_px=finger_px * finger_px)
        if not contours or contours[0].kind != 'outer':
            continue
        centroid, area = _centroid(contours)
        regions = [region for k, contour in enumerate(contours)
                   for region in region_ops.find_regions(contour, k, curvature_limit_px,
                                                         min_length_px,
                                                         int(np.ceil(2 * sigma_px)))]
        detection.objects.append(DetectedObject(len(detection.objects), area, centroid,
                                                contours, regions,
                                                bool(contours[0].on_border.any()),
                                                (heights or {}).get(index),
                                                (faces or {}).get(index)))
    searching = time.perf_counter()
    span_px = config.max_span_m / metres_per_px if config.max_span_m > 0 else np.inf
    detection.grasps = _search_objects(detection.objects, config, min_length_px, finger_px,
                                       span_px, metres_per_px)
    detection.grasps.sort(key=lambda g: (GUARANTEES.index(g.guarantee), -g.tolerance_m,
                                         -g.score))
    finished = time.perf_counter()
    detection.timing_ms = {
        'total': (finished - started) * 1e3, **stages,
        'contours_regions': (searching - split) * 1e3,
        'triplets': (finished - searching) * 1e3,
    }
    return detection
