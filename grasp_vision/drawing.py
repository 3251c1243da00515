"""Annotated debug image of a detection (what the node publishes on ``debug_image``).

Colours are given as RGB and the input image is assumed RGB (grey is expanded). Drawn:
object contours (outer green, holes cyan), grasp regions by the finger adaptation criterion
(yellow), and the best grasp of each object: its three regions (magenta), contact points
with force directions (white arrows) and, when it lies in the image, the focus of the forces
(red), labelled with the object, the grasp's number within that object (from 1), kind,
guarantee and mu_min; a legend of the colours at the top left.
"""
from __future__ import annotations

import cv2
import numpy as np

from grasp_vision.candidates import Candidates
from grasp_vision.detector import Detection

_OUTER, _HOLE, _REGION = (40, 220, 40), (40, 200, 230), (250, 220, 0)
_GRASP, _CONTACT, _FOCUS = (230, 0, 230), (255, 255, 255), (255, 40, 40)
_SHIFT = 4


def _fixed(points: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(points) * (1 << _SHIFT)).astype(np.int32).reshape(-1, 1, 2)


def _to_rgb8(image: np.ndarray) -> np.ndarray:
    canvas = np.asarray(image)
    if canvas.dtype == np.uint16:
        canvas = (canvas >> 8).astype(np.uint8)
    if canvas.ndim == 2 or canvas.shape[2] == 1:
        canvas = cv2.cvtColor(canvas.reshape(canvas.shape[:2]), cv2.COLOR_GRAY2RGB)
    return np.ascontiguousarray(canvas[..., :3]).copy()


def annotate(image: np.ndarray, detection: Detection, chosen: int | None = None) -> np.ndarray:
    """An RGB uint8 copy of ``image`` with the detection drawn on it: contours, regions and
    each object's best triplet, or only the triplet of rank ``chosen`` when given."""
    canvas = _to_rgb8(image)
    for obj in detection.objects:
        for contour in obj.contours:
            colour = _OUTER if contour.kind == 'outer' else _HOLE
            cv2.polylines(canvas, [_fixed(contour.points)], True, colour, 1, cv2.LINE_AA,
                          _SHIFT)
        for region in obj.regions:
            contour = obj.contours[region.contour]
            index = (region.start + np.arange(region.length)) % len(contour.points)
            cv2.polylines(canvas, [_fixed(contour.points[index])], False, _REGION, 2,
                          cv2.LINE_AA, _SHIFT)
    drawn = set()
    numbers = _numbers([grasp.object_id for grasp in detection.grasps])
    for rank, grasp in enumerate(detection.grasps):
        if grasp.object_id in drawn or chosen not in (None, rank):
            continue
        drawn.add(grasp.object_id)
        _draw_grasp(canvas, [(c.point, c.direction, c.region) for c in grasp.contacts],
                    grasp.focus, _label(grasp.object_id, numbers[rank], grasp.kind,
                                        grasp.guarantee, grasp.mu_min))
    _legend(canvas)
    return canvas


def _numbers(object_ids: list[int]) -> list[int]:
    """Each grasp's number among its object's grasps, in rank order, from 1."""
    seen: dict[int, int] = {}
    numbers = []
    for object_id in object_ids:
        seen[object_id] = seen.get(object_id, 0) + 1
        numbers.append(seen[object_id])
    return numbers


def _label(object_id, number: int, kind: str, guarantee: str, mu_min: float) -> str:
    return f'object {object_id} grasp {number}: {kind} ({guarantee}) mu_min {mu_min:.2f}'


def _text(canvas: np.ndarray, text: str, anchor: tuple[int, int], colour=_CONTACT) -> None:
    for thickness, shade in ((3, (0, 0, 0)), (1, colour)):
        cv2.putText(canvas, text, anchor, cv2.FONT_HERSHEY_SIMPLEX, 0.42, shade, thickness,
                    cv2.LINE_AA)


def _legend(canvas: np.ndarray) -> None:
    """The colours' meaning, top left."""
    rows = (('outer contour', _OUTER), ('hole contour', _HOLE), ('grasp region', _REGION),
            ('grasp shown: its regions', _GRASP), ('contact, finger force', _CONTACT),
            ('focus of the forces', _FOCUS))
    for k, (text, colour) in enumerate(rows):
        y = 14 + 15 * k
        cv2.line(canvas, (6, y - 4), (24, y - 4), colour, 3, cv2.LINE_AA)
        _text(canvas, text, (30, y))


def annotate_candidates(image: np.ndarray, candidates: Candidates, chosen: int | None,
                        caption: str = '') -> np.ndarray:
    """An RGB uint8 copy of ``image`` with published candidates drawn on it: the objects'
    contours, every grasp's regions (yellow) and the grasp of rank ``chosen`` (as
    :func:`annotate` draws a grasp), the legend, and ``caption`` along the bottom."""
    canvas = _to_rgb8(image)
    for obj in candidates.objects:
        for contour in obj.contours:
            colour = _OUTER if contour.kind == 'outer' else _HOLE
            cv2.polylines(canvas, [_fixed(contour.points_px)], True, colour, 1, cv2.LINE_AA,
                          _SHIFT)
    numbers = _numbers([grasp.object_id for grasp in candidates.grasps])
    for grasp, number in zip(candidates.grasps, numbers, strict=True):
        contacts = [(c.point_px, c.direction, c.region_px) for c in grasp.contacts]
        if grasp.rank == chosen:
            _draw_grasp(canvas, contacts, grasp.focus_px, _label(
                grasp.object_id, number, grasp.kind, grasp.guarantee, grasp.mu_min))
        else:
            for _, _, region in contacts:
                cv2.line(canvas, *(tuple(int(v) for v in _fixed(p).ravel()) for p in region),
                         _REGION, 2, cv2.LINE_AA, _SHIFT)
    _legend(canvas)
    if caption:
        _text(canvas, caption[:110], (6, canvas.shape[0] - 8))
    return canvas


def _draw_grasp(canvas: np.ndarray, contacts, focus: np.ndarray, label: str) -> None:
    """One triplet: regions, contact points with force directions, focus and label;
    ``contacts`` are (point, direction, region ends (2, 2)) in px."""
    for point, direction, region in contacts:
        cv2.line(canvas, *(tuple(int(c) for c in _fixed(p).ravel()) for p in region),
                 _GRASP, 3, cv2.LINE_AA, _SHIFT)
        tip = point + 25.0 * direction
        cv2.arrowedLine(canvas, tuple(int(c) for c in point), tuple(int(c) for c in tip),
                        _CONTACT, 2, cv2.LINE_AA, tipLength=0.3)
        cv2.circle(canvas, tuple(int(c) for c in point), 4, _CONTACT, -1, cv2.LINE_AA)
    u, v = focus
    if 0 <= u < canvas.shape[1] and 0 <= v < canvas.shape[0]:
        cv2.drawMarker(canvas, (int(u), int(v)), _FOCUS, cv2.MARKER_CROSS, 12, 2)
    anchor = tuple(int(c) for c in np.min([c[0] for c in contacts], axis=0) + [0, -10])
    _text(canvas, label, anchor)
