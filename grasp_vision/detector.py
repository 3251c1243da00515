"""The detector core: image -> objects, contours, grasp regions and ranked robust triplets.

ROS-free. :func:`detect` runs the whole pipeline on one image and returns a
:class:`Detection`; :meth:`Detection.to_document` gives the versioned JSON document of
SPEC 5 (``grasp_vision/candidates/1``), the same for the CLI and the node. Pixel conventions
are those of :mod:`grasp_vision`; metric sizes use ``depth / focal length`` metres per pixel.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from grasp_vision import contours as contour_ops
from grasp_vision import regions as region_ops
from grasp_vision import segmentation as segmentation_ops
from grasp_vision import triplets as triplet_ops
from grasp_vision.camera import PinholeCamera
from grasp_vision.config import DetectorConfig

SCHEMA = 'grasp_vision/candidates/1'


@dataclass
class Contact:
    """One finger contact: point on the boundary, direction into the material, region ends."""

    point: np.ndarray
    direction: np.ndarray
    region: np.ndarray  # (2, 2): start and end point on the boundary


@dataclass
class Grasp:
    object_id: int
    kind: str
    mu_min: float
    score: float
    focus: np.ndarray
    contacts: list[Contact]


@dataclass
class DetectedObject:
    object_id: int
    area_px: float
    centroid: np.ndarray
    contours: list[contour_ops.Contour]
    regions: list[region_ops.Region]
    touches_border: bool


@dataclass
class Detection:
    """Everything found in one image; ``timing_ms`` holds per-stage processing times."""

    width: int
    height: int
    objects: list[DetectedObject] = field(default_factory=list)
    grasps: list[Grasp] = field(default_factory=list)
    timing_ms: dict[str, float] = field(default_factory=dict)

    def to_document(self, image: str | None = None) -> dict:
        """The JSON-ready candidates document of SPEC 5 (lists and floats only)."""
        return {
            'schema': SCHEMA,
            'image': image,
            'width': self.width,
            'height': self.height,
            'objects': [_object_document(obj) for obj in self.objects],
            'grasps': [_grasp_document(rank, grasp) for rank, grasp in enumerate(self.grasps)],
            'timing_ms': {key: round(value, 3) for key, value in self.timing_ms.items()},
        }


def _round(values: np.ndarray, digits: int = 2) -> list:
    return np.round(np.asarray(values, dtype=float), digits).tolist()


def _object_document(obj: DetectedObject) -> dict:
    return {
        'id': obj.object_id,
        'area_px': round(obj.area_px, 1),
        'centroid_px': _round(obj.centroid),
        'touches_border': obj.touches_border,
        'contours': [{'kind': c.kind, 'points_px': _round(c.points)}
                     for c in obj.contours],
    }


def _grasp_document(rank: int, grasp: Grasp) -> dict:
    return {
        'rank': rank,
        'object_id': grasp.object_id,
        'kind': grasp.kind,
        'mu_min': round(grasp.mu_min, 4),
        'score': round(grasp.score, 4),
        'focus_px': _round(grasp.focus),
        'contacts': [{'point_px': _round(c.point, 3), 'direction': _round(c.direction, 4),
                      'region_px': _round(c.region, 3)} for c in grasp.contacts],
    }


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


def _contacts(windows: region_ops.Windows, contours: list[contour_ops.Contour],
              index: int) -> Contact:
    contour = contours[windows.contour[index]]
    count = len(contour.points)
    start = windows.start[index]
    middle = (start + windows.length[index] // 2) % count
    end = (start + windows.length[index] - 1) % count
    return Contact(point=contour.points[middle], direction=contour.normals[middle],
                   region=np.stack([contour.points[start], contour.points[end]]))


def _object_grasps(obj: DetectedObject, config: DetectorConfig, min_length_px: float,
                   finger_px: float) -> list[Grasp]:
    """Ranked grasps of one object, searched with two window lengths.

    Windows of the full minimal region length (finger plus tolerance on both sides) first.
    If that gives no grasp, windows of one finger width (plus a pixel) are tried on all
    regions; if it gives grasps but no expanding one on an object with holes, on the holes'
    regions only. The best of both searches are kept.
    """
    radius = max(np.sqrt(obj.area_px / np.pi), 1.0)
    hole_regions = [r for r in obj.regions if obj.contours[r.contour].kind == 'hole']
    grasps = _window_search(obj, obj.regions, min_length_px, config, min_length_px, radius)
    if not grasps:
        retry = obj.regions
    elif hole_regions and not any(g.kind == 'expand' for g in grasps):
        retry = hole_regions
    else:
        return grasps
    grasps += _window_search(obj, retry, 1.05 * finger_px + 1.0, config, min_length_px, radius)
    return triplet_ops.select(grasps, config.max_grasps)


def _window_search(obj: DetectedObject, regions: list[region_ops.Region], window_px: float,
                   config: DetectorConfig, min_length_px: float, radius: float) -> list[Grasp]:
    windows = region_ops.build_windows(obj.contours, regions, window_px)
    found = triplet_ops.search(windows, config.friction_coefficient, config.normal_margin_rad,
                               obj.centroid, radius, min_length_px, config.max_grasps)
    return [Grasp(obj.object_id, t.kind, t.mu_min, t.score, t.focus,
                  [_contacts(windows, obj.contours, w) for w in t.windows]) for t in found]


def detect(image: np.ndarray, camera: PinholeCamera, config: DetectorConfig) -> Detection:
    """Run the whole detector on one image (see the module docstring)."""
    started = time.perf_counter()
    height, width = image.shape[:2]
    metres_per_px = camera.metres_per_pixel(config.object_plane_depth_m)
    finger_px = config.finger_width_m / metres_per_px
    min_length_px = config.min_region_length_m / metres_per_px
    sigma_px = max(1.5, config.smoothing_fraction * finger_px)
    curvature_limit_px = config.curvature_threshold * metres_per_px
    seg = segmentation_ops.segment(image, config.contrast_threshold,
                                   config.shadow_max_darkening, config.min_object_area_px)
    detection = Detection(width, height)
    segmented = time.perf_counter()
    search_s = 0.0
    for index in range(seg.count):
        contours = contour_ops.object_contours(seg, index, sigma_px,
                                               min_hole_area_px=finger_px * finger_px)
        if not contours or contours[0].kind != 'outer':
            continue
        centroid, area = _centroid(contours)
        regions = [region for k, contour in enumerate(contours)
                   for region in region_ops.find_regions(contour, k, curvature_limit_px,
                                                         min_length_px)]
        obj = DetectedObject(len(detection.objects), area, centroid, contours, regions,
                             bool(contours[0].on_border.any()))
        detection.objects.append(obj)
        searching = time.perf_counter()
        detection.grasps.extend(_object_grasps(obj, config, min_length_px, finger_px))
        search_s += time.perf_counter() - searching
    detection.grasps.sort(key=lambda g: -g.score)
    finished = time.perf_counter()
    detection.timing_ms = {
        'total': (finished - started) * 1e3,
        'segmentation': (segmented - started) * 1e3,
        'triplets': search_s * 1e3,
        'contours_regions': (finished - segmented - search_s) * 1e3,
    }
    return detection
