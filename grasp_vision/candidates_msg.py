"""The typed ``grasp_vision_interfaces/GraspCandidates`` message and
:class:`grasp_vision.candidates.Candidates`, both ways (and, through it, the JSON document of
``detect_image --json``).

The message carries the candidates' fields plus the metric points a consumer needs without the
camera model: every contour point, contact and region end back-projected onto the object's
top face (camera optical frame, metres): the plane of its measured height above the measured
``table`` (stereo), else the plane at ``object_plane_depth_m`` (mono).
:func:`message_to_candidates` checks what a hand-written or corrupted message can get wrong
(arrays whose lengths disagree, non-finite numbers, unknown kinds, grasps of objects that are
not there) and raises :class:`CandidatesError` naming the first problem, so the receiving node
refuses the message whole.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import Header

from grasp_vision.camera import PinholeCamera
from grasp_vision.candidates import (
    CandidateContact,
    CandidateContour,
    CandidateGrasp,
    CandidateObject,
    Candidates,
    CandidatesError,
)
from grasp_vision.candidates import TablePlane as TableData
from grasp_vision_interfaces.msg import (
    CandidateObject as ObjectMsg,
)
from grasp_vision_interfaces.msg import (
    Contour,
    Grasp,
    GraspCandidates,
    GraspContact,
    TablePlane,
)

__all__ = ['CandidatesError', 'candidates_to_message', 'document_to_message',
           'message_to_candidates', 'message_to_document']
NAN = float('nan')


def _points(metric: np.ndarray | None, start: int, count: int) -> list[Point]:
    if metric is None:
        return []
    return [Point(x=x, y=y, z=z) for x, y, z in metric[start:start + count].tolist()]


def _inward(obj, grasps) -> np.ndarray:
    """Half-pixel steps into the material (N, 2) for an object's contour points (from the
    contour's left normal) and its grasps' contacts and region ends (their force
    directions), in the order :func:`candidates_to_message` stacks them."""
    steps = []
    for contour in obj.contours:
        points = contour.points_px
        tangent = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
        normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
        steps.append(normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9))
    for grasp in grasps:
        for contact in grasp.contacts:
            direction = contact.direction / np.linalg.norm(contact.direction)
            steps.append(np.tile(direction, (3, 1)))
    return 0.5 * np.vstack(steps)


def candidates_to_message(candidates: Candidates, header: Header,
                          camera: PinholeCamera | None, depth_m: float) -> GraspCandidates:
    """The message of ``candidates``; metric points (none without a camera) on each object's
    top face: the plane its measured height above the measured table when the candidates
    carry both (stereo), else the plane ``depth_m`` in front of ``camera``; back-projected in
    one call per object."""
    message = GraspCandidates(header=header, schema=candidates.schema, width=candidates.width,
                              height=candidates.height, object_plane_depth_m=float(depth_m),
                              table=TablePlane(measured=False, offset_m=-float(depth_m)),
                              processing_ms=candidates.processing_ms)
    message.table.normal.z = -1.0  # the optical axis looks down onto the table
    table = candidates.table
    if table is not None:
        message.table = TablePlane(normal=Vector3(x=float(table.normal[0]),
                                                  y=float(table.normal[1]),
                                                  z=float(table.normal[2])),
                                   offset_m=table.offset_m, rms_m=table.rms_m, measured=True)
    grasps_of = {obj.id: [g for g in candidates.grasps if g.object_id == obj.id]
                 for obj in candidates.objects}
    contacts_of = {}
    for obj in candidates.objects:
        pixels = [c.points_px for c in obj.contours]
        for grasp in grasps_of[obj.id]:
            for contact in grasp.contacts:
                pixels += [contact.point_px[None], contact.region_px]
        metric = None
        if camera is not None:
            uv = np.vstack(pixels)
            if table is not None and obj.height_m is not None:
                inside = uv + _inward(obj, grasps_of[obj.id])
                metric = table.outline_points(camera.back_project(uv, 1.0),
                                              camera.back_project(inside, 1.0), obj.height_m)
            else:
                metric = camera.back_project(uv, depth_m)
        at = 0
        contours = []
        for contour in obj.contours:
            count = len(contour.points_px)
            contours.append(Contour(kind=contour.kind,
                                    points_px=contour.points_px.ravel().tolist(),
                                    points=_points(metric, at, count)))
            at += count
        for grasp in grasps_of[obj.id]:
            contacts_of[grasp.rank] = []
            for contact in grasp.contacts:
                point, ends = (_points(metric, at, 1) or [Point()],
                               _points(metric, at + 1, 2) or [Point(), Point()])
                at += 3
                contacts_of[grasp.rank].append(GraspContact(
                    point=point[0], point_px=contact.point_px.tolist(),
                    direction=contact.direction.tolist(),
                    region_px=contact.region_px.ravel().tolist(),
                    region_start=ends[0], region_end=ends[1], tolerance_m=contact.tolerance_m))
        measured = obj.height_m is not None
        message.objects.append(ObjectMsg(
            id=obj.id, area_px=obj.area_px,
            centroid_px=[] if obj.centroid_px is None else obj.centroid_px.tolist(),
            touches_border=obj.touches_border, contours=contours,
            height_m=obj.height_m if measured else NAN,
            height_sigma_m=(obj.height_sigma_m if measured and obj.height_sigma_m is not None
                            else NAN),
            height_measured=measured,
            face_depth_m=NAN if obj.face_depth_m is None else obj.face_depth_m,
            face_depth_sigma_m=NAN if obj.face_depth_m is None else obj.face_depth_sigma_m,
            face_depth_measured=obj.face_depth_m is not None))
    for grasp in candidates.grasps:
        message.grasps.append(Grasp(
            rank=grasp.rank, object_id=grasp.object_id, kind=grasp.kind,
            guarantee=grasp.guarantee, mu_min=grasp.mu_min, score=grasp.score,
            focus_px=[] if grasp.focus_px is None else grasp.focus_px.tolist(),
            contacts=contacts_of[grasp.rank]))
    return message


def document_to_message(document: dict, header: Header, camera: PinholeCamera | None,
                        depth_m: float) -> GraspCandidates:
    """The message of a candidates document (:meth:`Candidates.from_document`)."""
    return candidates_to_message(Candidates.from_document(document), header, camera, depth_m)


def _pairs(values, what: str) -> np.ndarray:
    values = np.asarray(values, float)
    if len(values) % 2:
        raise CandidatesError(f'{what} has {len(values)} numbers, not (u, v) pairs')
    return values.reshape(-1, 2)


def _optional(values) -> list | None:
    return list(values) if len(values) else None


def message_to_candidates(message: GraspCandidates) -> Candidates:
    """The candidates of a message (pixels; the metric points are checked for their count,
    not kept). Raises :class:`CandidatesError`."""
    objects = []
    for index, obj in enumerate(message.objects):
        contours = []
        for number, contour in enumerate(obj.contours):
            name = f'object {index} contour {number}'
            points = _pairs(contour.points_px, f'{name} points_px')
            if contour.points and len(contour.points) != len(points):
                raise CandidatesError(f'{name} has {len(contour.points)} metric points for '
                                      f'{len(points)} pixels')
            contours.append(CandidateContour(contour.kind, points))
        measured, faced = bool(obj.height_measured), bool(obj.face_depth_measured)
        objects.append(CandidateObject(
            int(obj.id), tuple(contours), obj.area_px, _optional(obj.centroid_px),
            bool(obj.touches_border), obj.height_m if measured else None,
            obj.height_sigma_m if measured else None,
            obj.face_depth_m if faced else None, obj.face_depth_sigma_m if faced else None))
    grasps = []
    for grasp in message.grasps:
        contacts = tuple(CandidateContact(c.point_px, c.direction,
                                          _pairs(c.region_px, f'grasp {grasp.rank} region_px'),
                                          c.tolerance_m) for c in grasp.contacts)
        grasps.append(CandidateGrasp(int(grasp.rank), int(grasp.object_id), grasp.kind,
                                     grasp.mu_min, grasp.score, contacts, grasp.guarantee,
                                     _optional(grasp.focus_px)))
    stamp = message.header.stamp
    table = None
    if message.table.measured:
        normal = message.table.normal
        table = TableData((normal.x, normal.y, normal.z), message.table.offset_m,
                          message.table.rms_m)
    return Candidates(tuple(objects), tuple(grasps), int(message.width), int(message.height),
                      (int(stamp.sec), int(stamp.nanosec)), message.header.frame_id,
                      float(message.processing_ms), {'total': float(message.processing_ms)},
                      message.schema, table).check_references()


def message_to_document(message: GraspCandidates) -> dict:
    """The candidates document of a message (pixels only, as ``detect_image --json`` prints
    it, with ``stamp`` and ``frame_id``). Raises :class:`CandidatesError`."""
    return message_to_candidates(message).to_document()
