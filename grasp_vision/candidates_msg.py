"""The candidates document (``detect_image --json``, schema ``grasp_vision/candidates/1``)
and the typed ``grasp_vision_interfaces/GraspCandidates`` message, both ways.

The document is the JSON-ready dict of :meth:`grasp_vision.detector.Detection.to_document`
with the node's ``stamp`` and ``frame_id``; the message carries the same fields, plus the
metric points a consumer needs without the camera model: every contour point, contact and
region end back-projected onto the object plane (camera optical frame, metres, at
``object_plane_depth_m``). :func:`message_to_document` checks what a hand-written or
corrupted message can get wrong (arrays whose lengths disagree, non-finite numbers, unknown
kinds, grasps of objects that are not there) and raises :class:`CandidatesError` naming the
first problem, so the receiving node refuses the message whole.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import Header

from grasp_vision.camera import PinholeCamera
from grasp_vision.detector import SCHEMA
from grasp_vision_interfaces.msg import (
    CandidateObject,
    Contour,
    Grasp,
    GraspCandidates,
    GraspContact,
    TablePlane,
)

CONTOUR_KINDS = ('outer', 'hole')
GRASP_KINDS = ('squeeze', 'expand', 'mixed')
GUARANTEES = ('region', 'reduced', 'point')


class CandidatesError(ValueError):
    """A GraspCandidates message that does not describe a consistent set of candidates."""


def _points(pixels, camera: PinholeCamera | None, depth_m: float) -> list[Point]:
    if camera is None or len(pixels) == 0:
        return []
    return [Point(x=float(x), y=float(y), z=float(z))
            for x, y, z in camera.back_project(np.asarray(pixels, float), depth_m)]


def document_to_message(document: dict, header: Header, camera: PinholeCamera | None,
                        depth_m: float) -> GraspCandidates:
    """The message of a candidates document; metric points on the plane ``depth_m`` in front
    of ``camera`` (none without a camera)."""
    message = GraspCandidates(header=header, schema=document.get('schema', SCHEMA),
                              width=int(document['width']), height=int(document['height']),
                              object_plane_depth_m=float(depth_m),
                              table=TablePlane(measured=False, offset_m=-float(depth_m)),
                              processing_ms=float(document.get('timing_ms', {}).get('total',
                                                                                   0.0)))
    message.table.normal.z = -1.0  # the optical axis looks down onto the table
    for obj in document['objects']:
        contours = [Contour(kind=c['kind'],
                            points_px=[float(v) for point in c['points_px'] for v in point],
                            points=_points(c['points_px'], camera, depth_m))
                    for c in obj['contours']]
        message.objects.append(CandidateObject(
            id=int(obj['id']), area_px=float(obj['area_px']),
            centroid_px=[float(v) for v in obj['centroid_px']],
            touches_border=bool(obj.get('touches_border', False)), contours=contours,
            height_m=float('nan'), height_sigma_m=float('nan'), height_measured=False))
    for grasp in document['grasps']:
        contacts = []
        for contact in grasp['contacts']:
            region = np.asarray(contact['region_px'], float).reshape(2, 2)
            ends = _points(region, camera, depth_m) or [Point(), Point()]
            point = _points([contact['point_px']], camera, depth_m) or [Point()]
            contacts.append(GraspContact(
                point=point[0], point_px=[float(v) for v in contact['point_px']],
                direction=[float(v) for v in contact['direction']],
                region_px=[float(v) for v in region.ravel()], region_start=ends[0],
                region_end=ends[1], tolerance_m=float(contact['tolerance_m'])))
        message.grasps.append(Grasp(
            rank=int(grasp['rank']), object_id=int(grasp['object_id']), kind=grasp['kind'],
            guarantee=grasp.get('guarantee', 'region'), mu_min=float(grasp['mu_min']),
            score=float(grasp['score']), focus_px=[float(v) for v in grasp['focus_px']],
            contacts=contacts))
    return message


def _finite(values, what: str) -> list[float]:
    values = [float(v) for v in values]
    if not all(math.isfinite(v) for v in values):
        raise CandidatesError(f'{what} holds a non-finite number')
    return values


def _pairs(values, what: str) -> list[list[float]]:
    values = _finite(values, what)
    if len(values) % 2:
        raise CandidatesError(f'{what} has {len(values)} numbers, not (u, v) pairs')
    return [values[k:k + 2] for k in range(0, len(values), 2)]


def message_to_document(message: GraspCandidates) -> dict:
    """The candidates document of a message (pixels only, as ``detect_image --json`` prints
    it, with ``stamp`` and ``frame_id``). Raises :class:`CandidatesError`."""
    objects, ids = [], set()
    for index, obj in enumerate(message.objects):
        what = f'object {index}'
        contours = []
        for number, contour in enumerate(obj.contours):
            name = f'{what} contour {number}'
            if contour.kind not in CONTOUR_KINDS:
                raise CandidatesError(f'{name}: kind {contour.kind!r} is not one of '
                                      f'{CONTOUR_KINDS}')
            points = _pairs(contour.points_px, f'{name} points_px')
            if len(points) < 3:
                raise CandidatesError(f'{name} has {len(points)} points, fewer than 3')
            if contour.points and len(contour.points) != len(points):
                raise CandidatesError(f'{name} has {len(contour.points)} metric points for '
                                      f'{len(points)} pixels')
            contours.append({'kind': contour.kind, 'points_px': points})
        if not contours or contours[0]['kind'] != 'outer':
            raise CandidatesError(f'{what} does not start with its outer contour')
        ids.add(obj.id)
        objects.append({'id': int(obj.id), 'area_px': _finite([obj.area_px], what)[0],
                        'centroid_px': _finite(obj.centroid_px, f'{what} centroid_px'),
                        'touches_border': bool(obj.touches_border), 'contours': contours})
    if len(ids) != len(objects):
        raise CandidatesError('two objects share an id')
    grasps = []
    for index, grasp in enumerate(message.grasps):
        what = f'grasp {index}'
        if grasp.object_id not in ids:
            raise CandidatesError(f'{what} names object {grasp.object_id}, which is not there')
        if grasp.kind not in GRASP_KINDS or grasp.guarantee not in GUARANTEES:
            raise CandidatesError(f'{what}: kind {grasp.kind!r} or guarantee '
                                  f'{grasp.guarantee!r} unknown')
        contacts = []
        for number, contact in enumerate(grasp.contacts):
            name = f'{what} contact {number}'
            tolerance = _finite([contact.tolerance_m], name)[0]
            if tolerance < 0.0:
                raise CandidatesError(f'{name}: negative tolerance_m')
            contacts.append({'point_px': _finite(contact.point_px, name),
                             'direction': _finite(contact.direction, name),
                             'region_px': _pairs(contact.region_px, name),
                             'tolerance_m': tolerance})
        grasps.append({'rank': int(grasp.rank), 'object_id': int(grasp.object_id),
                       'kind': grasp.kind, 'guarantee': grasp.guarantee,
                       'mu_min': _finite([grasp.mu_min], what)[0],
                       'score': _finite([grasp.score], what)[0],
                       'focus_px': _finite(grasp.focus_px, f'{what} focus_px'),
                       'contacts': contacts})
    return {'schema': message.schema, 'image': None, 'width': int(message.width),
            'height': int(message.height), 'objects': objects, 'grasps': grasps,
            'timing_ms': {'total': float(message.processing_ms)},
            'stamp': {'sec': int(message.header.stamp.sec),
                      'nanosec': int(message.header.stamp.nanosec)},
            'frame_id': message.header.frame_id}
