"""Grasp candidates as typed data: what the detector publishes and the planner plans on.

ROS-free. One :class:`Candidates` holds the objects of one image (:class:`CandidateObject`,
their contours :class:`CandidateContour`) and the ranked triplets (:class:`CandidateGrasp`
of three :class:`CandidateContact`). Conventions, stated once:

- pixels as in :mod:`grasp_vision`: (u, v) with u to the right and v down, the origin at the
  centre of the top-left pixel; arrays of points are (N, 2) floats;
- a contact's ``direction`` is the unit force direction in the image, into the material;
  ``region_px`` (2, 2) the ends of the stretch of boundary the contact may take;
  ``tolerance_m`` the position error along the contour (m) it was verified for;
- an object's contours list the outer one first, then its holes; ``height_m`` is its top's
  height above the table when measured (stereo), else None;
- ``table``, when measured (stereo), is the plane ``normal . p = offset_m`` in the camera
  optical frame (m), ``normal`` a unit vector from the table towards the camera (so
  ``offset_m`` is minus the camera's height above it); None in mono mode;
- grasps are in rank order (rank 0 first); ``stamp`` is the image's (sec, nanosec).

Every class checks its own fields when built (kinds, shapes, finite numbers, a tolerance not
negative) and raises :class:`CandidatesError` naming the first problem;
:meth:`Candidates.from_document` and the message conversion of
:mod:`grasp_vision.candidates_msg` also check that ids are unique and every grasp's object is
there (:meth:`Candidates.check_references`). :meth:`Candidates.to_document` gives the JSON
document of ``detect_image --json`` (schema ``grasp_vision/candidates/1``) and
:meth:`Candidates.from_document` reads one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

SCHEMA = 'grasp_vision/candidates/1'
CONTOUR_KINDS = ('outer', 'hole')
GRASP_KINDS = ('squeeze', 'expand', 'mixed')
GUARANTEES = ('region', 'reduced', 'point')  # strongest first (grasp_vision.detector)


class CandidatesError(ValueError):
    """Candidates that are not consistent: the first problem, in words."""


def _array(values, shape: tuple, what: str) -> np.ndarray:
    """``values`` as a read-only float array of ``shape`` (-1: any length), all finite."""
    try:
        array = np.array(values, dtype=float)
    except (TypeError, ValueError, OverflowError) as error:
        raise CandidatesError(f'{what} is not an array of numbers') from error
    if array.ndim != len(shape) or any(n != -1 and n != m
                                       for n, m in zip(shape, array.shape, strict=True)):
        raise CandidatesError(f'{what} has shape {array.shape}, not {shape}')
    if not np.isfinite(array).all():
        raise CandidatesError(f'{what} holds a non-finite number')
    array.setflags(write=False)
    return array


def _number(value, what: str) -> float:
    if isinstance(value, bool):
        raise CandidatesError(f'{what} is not a number')
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError) as error:
        raise CandidatesError(f'{what} is not a number') from error
    if not math.isfinite(number):
        raise CandidatesError(f'{what} holds a non-finite number')
    return number


def _integer(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise CandidatesError(f'{what} is not an integer')
    return int(value)


def _choice(value, choices: tuple[str, ...], what: str) -> str:
    if value not in choices:
        raise CandidatesError(f'{what}: {value!r} is unknown, not one of {choices}')
    return value


def stamp_text(sec: int, nanosec: int) -> str:
    """An image stamp as the candidates carry it in text: ``'sec.nanosec'``, nine digits of
    nanoseconds."""
    return f'{sec}.{nanosec:09d}'


@dataclass(frozen=True)
class TablePlane:
    """The measured table plane (module docstring), with the RMS of its fit (m)."""

    normal: np.ndarray
    offset_m: float
    rms_m: float = 0.0

    def __post_init__(self) -> None:
        normal = _array(self.normal, (3,), 'table normal')
        if abs(float(np.linalg.norm(normal)) - 1.0) > 1e-6:
            raise CandidatesError('the table normal is not a unit vector')
        object.__setattr__(self, 'normal', normal)
        object.__setattr__(self, 'offset_m', _number(self.offset_m, 'table offset_m'))
        object.__setattr__(self, 'rms_m', _number(self.rms_m, 'table rms_m'))

    def top_points(self, rays: np.ndarray, height_m: float) -> np.ndarray:
        """Where rays (N, 3) from the camera meet the plane ``height_m`` above the table."""
        rays = np.asarray(rays, dtype=float).reshape(-1, 3)
        return rays * ((self.offset_m + height_m) / (rays @ self.normal))[:, None]

    def outline_points(self, rays: np.ndarray, inward_rays: np.ndarray, height_m: float
                       ) -> np.ndarray:
        """The top-face outline points (N, 3) of an upright prism ``height_m`` tall standing
        on the table, from the rays (N, 3) through its silhouette's contour points and the
        rays through points just inside the silhouette (``inward_rays``).

        Seen off its axis, a prism's silhouette follows its top edge where the wall faces
        away from the camera and its bottom edge where the wall faces it. Of the two
        points where a contour ray meets the top plane and the table, the one on the wall is
        the inner one (the other lies beyond the wall, outside the footprint); it is taken
        and moved along the normal onto the top plane. Straight above, both coincide."""
        top = self.top_points(rays, height_m)
        bottom = self.top_points(rays, 0.0)
        inward = self.top_points(inward_rays, height_m) - top
        shift = bottom - top
        on_bottom = np.einsum('ij,ij->i', shift, inward) > 0.0
        lifted = bottom + height_m * self.normal
        return np.where(on_bottom[:, None], lifted, top)


@dataclass(frozen=True)
class CandidateContour:
    """One closed contour of an object: 'outer' or 'hole', points (N >= 3, 2) in pixels."""

    kind: str
    points_px: np.ndarray

    def __post_init__(self) -> None:
        _choice(self.kind, CONTOUR_KINDS, 'contour kind')
        points = _array(self.points_px, (-1, 2), 'contour points_px')
        if len(points) < 3:
            raise CandidatesError(f'a contour has {len(points)} points, fewer than 3')
        object.__setattr__(self, 'points_px', points)


@dataclass(frozen=True)
class CandidateObject:
    """One segmented object: its contours (outer first), area (px^2), area centroid (px)."""

    id: int
    contours: tuple[CandidateContour, ...]
    area_px: float = 0.0
    centroid_px: np.ndarray | None = None
    touches_border: bool = False
    height_m: float | None = None  # top above the table (m) when measured, else None
    height_sigma_m: float | None = None
    # Stereo: depth along the optical axis (m) of the face it shows the camera (its top seen
    # from above, its front seen side-on) where the centroid's ray meets it, and its standard
    # deviation; None when not measured.
    face_depth_m: float | None = None
    face_depth_sigma_m: float | None = None

    def __post_init__(self) -> None:
        what = f'object {self.id}'
        object.__setattr__(self, 'id', _integer(self.id, 'an object id'))
        object.__setattr__(self, 'contours', tuple(self.contours))
        if not self.contours or self.contours[0].kind != 'outer' or any(
                c.kind != 'hole' for c in self.contours[1:]):
            raise CandidatesError(f'{what} does not list its outer contour first, then holes')
        object.__setattr__(self, 'area_px', _number(self.area_px, f'{what} area_px'))
        if self.centroid_px is not None:
            object.__setattr__(self, 'centroid_px',
                               _array(self.centroid_px, (2,), f'{what} centroid_px'))
        for name in ('height_m', 'height_sigma_m', 'face_depth_m', 'face_depth_sigma_m'):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _number(getattr(self, name), f'{what} {name}'))
        if self.face_depth_m is not None and not (
                self.face_depth_m > 0.0 and self.face_depth_sigma_m is not None
                and self.face_depth_sigma_m >= 0.0):
            raise CandidatesError(f'{what} face_depth_m must be positive, with a '
                                  'face_depth_sigma_m of at least 0')

    @property
    def outer(self) -> np.ndarray:
        """The outer contour's points (N, 2), pixels."""
        return self.contours[0].points_px


@dataclass(frozen=True)
class CandidateContact:
    """One finger contact (module docstring: directions, regions, tolerance)."""

    point_px: np.ndarray
    direction: np.ndarray
    region_px: np.ndarray
    tolerance_m: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'point_px', _array(self.point_px, (2,), 'contact point_px'))
        direction = _array(self.direction, (2,), 'contact direction')
        if not np.hypot(*direction) > 0.0:
            raise CandidatesError('a contact direction is zero')
        object.__setattr__(self, 'direction', direction)
        object.__setattr__(self, 'region_px',
                           _array(self.region_px, (2, 2), 'contact region_px'))
        tolerance = _number(self.tolerance_m, 'contact tolerance_m')
        if tolerance < 0.0:
            raise CandidatesError('a contact has a negative tolerance_m')
        object.__setattr__(self, 'tolerance_m', tolerance)


@dataclass(frozen=True)
class CandidateGrasp:
    """A ranked triplet: kind, what it guarantees, its friction need ``mu_min`` and score."""

    rank: int
    object_id: int
    kind: str
    mu_min: float
    score: float
    contacts: tuple[CandidateContact, CandidateContact, CandidateContact]
    guarantee: str = 'region'
    focus_px: np.ndarray | None = None  # where the triplet's forces meet (px), if anywhere

    def __post_init__(self) -> None:
        what = f'grasp {self.rank}'
        object.__setattr__(self, 'rank', _integer(self.rank, 'a grasp rank'))
        object.__setattr__(self, 'object_id', _integer(self.object_id, f'{what} object_id'))
        _choice(self.kind, GRASP_KINDS, f'{what} kind')
        _choice(self.guarantee, GUARANTEES, f'{what} guarantee')
        object.__setattr__(self, 'mu_min', _number(self.mu_min, f'{what} mu_min'))
        object.__setattr__(self, 'score', _number(self.score, f'{what} score'))
        object.__setattr__(self, 'contacts', tuple(self.contacts))
        if len(self.contacts) != 3:
            raise CandidatesError(f'{what} has {len(self.contacts)} contacts, not 3')
        if self.focus_px is not None:
            object.__setattr__(self, 'focus_px', _array(self.focus_px, (2,), f'{what} focus_px'))

    @property
    def tolerance_m(self) -> float:
        """The smallest position error any of its contacts was verified for (m)."""
        return min(c.tolerance_m for c in self.contacts)


@dataclass(frozen=True)
class Candidates:
    """The objects and ranked grasps of one image (module docstring for conventions)."""

    objects: tuple[CandidateObject, ...] = ()
    grasps: tuple[CandidateGrasp, ...] = ()
    width: int = 0
    height: int = 0
    stamp: tuple[int, int] | None = None  # the image's (sec, nanosec)
    frame_id: str = ''
    processing_ms: float = 0.0
    timing_ms: dict[str, float] = field(default_factory=dict)  # per stage ('total' too)
    schema: str = SCHEMA
    table: TablePlane | None = None  # measured (stereo), else None

    def __post_init__(self) -> None:
        object.__setattr__(self, 'objects', tuple(self.objects))
        object.__setattr__(self, 'grasps', tuple(self.grasps))
        if self.stamp is not None:
            sec, nanosec = self.stamp
            if not 0 <= nanosec < 1_000_000_000:
                raise CandidatesError(f'stamp nanosec {nanosec} is not in [0, 1e9)')
            object.__setattr__(self, 'stamp', (int(sec), int(nanosec)))

    def check_references(self) -> Candidates:
        """Itself, once object ids are unique and every grasp's object is there."""
        ids = [obj.id for obj in self.objects]
        if len(set(ids)) != len(ids):
            raise CandidatesError('two objects share an id')
        for grasp in self.grasps:
            if grasp.object_id not in ids:
                raise CandidatesError(f'grasp {grasp.rank} names object {grasp.object_id}, '
                                      'which is not there')
        return self

    @property
    def stamp_s(self) -> float:
        """The image stamp in seconds, -inf when there is none."""
        return -math.inf if self.stamp is None else self.stamp[0] + self.stamp[1] * 1e-9

    @property
    def stamp_text(self) -> str | None:
        """The image stamp as ``'sec.nanosec'`` (nine digits of nanoseconds), or None."""
        return None if self.stamp is None else stamp_text(*self.stamp)

    def object(self, object_id: int) -> CandidateObject | None:
        return next((obj for obj in self.objects if obj.id == object_id), None)

    def largest(self) -> CandidateObject | None:
        """The object of the largest area, or None when there is none."""
        return max(self.objects, key=lambda obj: obj.area_px, default=None)

    def nearest(self, pixel) -> CandidateObject | None:
        """The object whose outer contour is nearest ``pixel`` (u, v): 0 inside it,
        else the distance to its nearest edge; None when there is no object."""
        point = np.asarray(pixel, float)
        return min(self.objects, key=lambda obj: _outline_distance(obj.outer, point),
                   default=None)

    def only_rank(self, rank: int) -> Candidates:
        """The same candidates with only the grasp(s) of ``rank``."""
        return replace(self, grasps=tuple(g for g in self.grasps if g.rank == rank))

    # --- the JSON document ---------------------------------------------------------------

    @classmethod
    def from_document(cls, document: dict) -> Candidates:
        """The candidates of a JSON document (``detect_image --json``, or what a node
        received); raises :class:`CandidatesError` naming the first problem."""
        if not isinstance(document, dict):
            raise CandidatesError('a candidates document is a JSON object')
        try:
            objects = tuple(object_from_document(obj) for obj in document.get('objects', []))
            grasps = tuple(grasp_from_document(grasp) for grasp in document.get('grasps', []))
            stamp = document.get('stamp')
            stamp = None if stamp is None else (_integer(stamp['sec'], 'stamp sec'),
                                                _integer(stamp['nanosec'], 'stamp nanosec'))
            timing = {str(k): _number(v, f'timing_ms {k}')
                      for k, v in dict(document.get('timing_ms') or {}).items()}
            table = document.get('table')
            table = None if table is None else TablePlane(table['normal'], table['offset_m'],
                                                          table.get('rms_m', 0.0))
            return cls(objects, grasps, _integer(document.get('width', 0), 'width'),
                       _integer(document.get('height', 0), 'height'), stamp,
                       str(document.get('frame_id', '')), timing.get('total', 0.0), timing,
                       str(document.get('schema', SCHEMA)), table).check_references()
        except CandidatesError:
            raise
        except (KeyError, TypeError, AttributeError, ValueError) as error:
            raise CandidatesError(f'a candidates document lacks or garbles {error}') from error

    def to_document(self, image: str | None = None) -> dict:
        """The JSON-ready document (lists and floats only), ``stamp`` and ``frame_id``
        included when there is a stamp."""
        document = {
            'schema': self.schema, 'image': image, 'width': self.width, 'height': self.height,
            'objects': [{'id': obj.id, 'area_px': obj.area_px,
                         'centroid_px': _list(obj.centroid_px),
                         'touches_border': obj.touches_border,
                         'contours': [{'kind': c.kind, 'points_px': c.points_px.tolist()}
                                      for c in obj.contours],
                         **({} if obj.height_m is None else {
                             'height_m': obj.height_m, 'height_sigma_m': obj.height_sigma_m}),
                         **({} if obj.face_depth_m is None else {
                             'face_depth_m': obj.face_depth_m,
                             'face_depth_sigma_m': obj.face_depth_sigma_m})}
                        for obj in self.objects],
            'grasps': [{'rank': g.rank, 'object_id': g.object_id, 'kind': g.kind,
                        'guarantee': g.guarantee, 'mu_min': g.mu_min, 'score': g.score,
                        'focus_px': _list(g.focus_px),
                        'contacts': [{'point_px': c.point_px.tolist(),
                                      'direction': c.direction.tolist(),
                                      'region_px': c.region_px.tolist(),
                                      'tolerance_m': c.tolerance_m} for c in g.contacts]}
                       for g in self.grasps],
            'timing_ms': dict(self.timing_ms),
        }
        if self.table is not None:
            document['table'] = {'normal': self.table.normal.tolist(),
                                 'offset_m': self.table.offset_m, 'rms_m': self.table.rms_m}
        if self.stamp is not None:
            document['stamp'] = {'sec': self.stamp[0], 'nanosec': self.stamp[1]}
            document['frame_id'] = self.frame_id
        return document


def _outline_distance(outline: np.ndarray, point: np.ndarray) -> float:
    """Distance (px) of ``point`` from a closed polygon, 0 inside it (even-odd rule)."""
    start, end = outline, np.roll(outline, -1, axis=0)
    edge = end - start
    length = np.maximum((edge * edge).sum(axis=1), 1e-12)
    along = np.clip(((point - start) * edge).sum(axis=1) / length, 0.0, 1.0)
    nearest = float(np.min(np.linalg.norm(start + along[:, None] * edge - point, axis=1)))
    crosses = (start[:, 1] > point[1]) != (end[:, 1] > point[1])
    with np.errstate(divide='ignore', invalid='ignore'):
        at = start[:, 0] + (point[1] - start[:, 1]) * edge[:, 0] / edge[:, 1]
    inside = int(np.count_nonzero(crosses & (point[0] < at))) % 2 == 1
    return 0.0 if inside else nearest


def _list(values: np.ndarray | None) -> list | None:
    return None if values is None else values.tolist()


def object_from_document(obj: dict) -> CandidateObject:
    """One object of a document (``id``, ``contours``; ``area_px``, ``centroid_px``,
    ``touches_border``, ``height_m``, ``face_depth_m`` optional). Raises
    :class:`CandidatesError` or, for a missing or garbled key, KeyError, TypeError or
    AttributeError."""
    contours = tuple(CandidateContour(c['kind'], c['points_px']) for c in obj['contours'])
    height, face = obj.get('height_m'), obj.get('face_depth_m')
    return CandidateObject(obj['id'], contours, obj.get('area_px', 0.0), obj.get('centroid_px'),
                           bool(obj.get('touches_border', False)), height,
                           obj.get('height_sigma_m') if height is not None else None,
                           face, obj.get('face_depth_sigma_m') if face is not None else None)


def grasp_from_document(grasp: dict) -> CandidateGrasp:
    """One grasp of a document (``guarantee``, ``focus_px`` and each contact's
    ``tolerance_m`` optional); raises as :func:`object_from_document`."""
    contacts = tuple(CandidateContact(c['point_px'], c['direction'], c['region_px'],
                                      c.get('tolerance_m', 0.0)) for c in grasp['contacts'])
    return CandidateGrasp(grasp['rank'], grasp['object_id'], grasp['kind'], grasp['mu_min'],
                          grasp['score'], contacts, grasp.get('guarantee', 'region'),
                          grasp.get('focus_px'))
