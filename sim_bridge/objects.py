"""Object specs (SPEC 5) and their geometry: validation, convex pieces, mass properties.

ROS-free and PyBullet-free. An extruded object is a simple polygon ``outer`` with polygonal
``holes``, in metres in the object's own plane, extruded by ``thickness_m``. Lying objects
(``standing: false``) have that plane on the table; standing ones stand in a vertical plane on
their lowest edge. For a dynamic rigid body the outline is split into convex pieces:
earcut triangles merged across their shared edges while the union stays convex
(Hertel-Mehlhorn), each piece extruded into a convex prism. Mass properties follow from the
polygon with holes (uniform density).

Orientation conventions: ``outer`` is stored counter-clockwise (positive shoelace area) and
holes clockwise, whatever the file gave.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import mapbox_earcut
import numpy as np

# What the simulated table, hands and solver handle; specs beyond are refused.
SIZE_RANGE_M = (0.005, 1.0)  # the outline's largest extent
THICKNESS_RANGE_M = (0.001, 0.5)
MASS_RANGE_KG = (0.001, 50.0)
FRICTION_RANGE = (0.01, 5.0)
SCALE_RANGE = (0.01, 100.0)  # of a URDF object


@dataclass(frozen=True)
class ObjectSpec:
    """One object of the object-spec JSON format (SPEC 5), validated."""

    name: str
    outer: np.ndarray  # (N, 2) m, counter-clockwise
    holes: tuple[np.ndarray, ...] = ()
    thickness_m: float = 0.02
    mass_kg: float = 0.1
    friction: float = 0.6
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y (m), yaw (rad)
    standing: bool = False


@dataclass(frozen=True)
class UrdfSpec:
    """An object given as a URDF file (SPEC 5: ``{"name", "urdf", "scale"}``)."""

    name: str
    urdf: str
    scale: float = 1.0
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MassProperties:
    """Area (m^2), centroid (2,) in the polygon plane and inertia (3, 3) about the centroid.

    Inertia axes: x, y in the polygon plane, z along the extrusion (kg m^2).
    """

    area: float
    centroid: np.ndarray
    inertia: np.ndarray = field(repr=False)


def signed_area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _segments(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return polygon, np.roll(polygon, -1, axis=0)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segments_cross(a0, a1, b0, b1) -> np.ndarray:
    """Proper or touching intersections between every segment of set a and of set b (Na, Nb)."""
    da, db = (a1 - a0)[:, None], (b1 - b0)[None]
    offset = b0[None] - a0[:, None]
    denominator = _cross(da, db)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = _cross(offset, db) / denominator
        u = _cross(offset, da) / denominator
    eps = 1e-12
    within = (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    return (np.abs(denominator) > eps) & within


def is_simple(polygon: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed polygon touch or cross."""
    count = len(polygon)
    if count < 3 or abs(signed_area(polygon)) < 1e-12:
        return False
    start, end = _segments(polygon)
    hits = segments_cross(start, end, start, end)
    index = np.arange(count)
    adjacent = ((index[:, None] - index[None]) % count <= 1) | ((index[None] - index[:, None])
                                                               % count <= 1)
    return not (hits & ~adjacent).any()


def point_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule test of points (M, 2) against a closed polygon (N, 2)."""
    start, end = _segments(polygon)
    px, py = points[:, None, 0], points[:, None, 1]
    (x0, y0), (x1, y1) = start.T[:, None], end.T[:, None]
    crosses = (y0 > py) != (y1 > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    return (crosses & (px < x)).sum(axis=1) % 2 == 1


def _ring(points, what: str) -> np.ndarray:
    message = f'{what} must be a list of at least 3 finite [x, y] points'
    if not isinstance(points, (list, tuple)) or not all(
            isinstance(point, (list, tuple)) and all(_is_number(v) for v in point)
            for point in points):
        raise ValueError(message)
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2 or len(array) < 3 or not np.isfinite(array).all():
        raise ValueError(message)
    if np.allclose(array[0], array[-1]):
        array = array[:-1]
    if not is_simple(array):
        raise ValueError(f'{what} is not a simple polygon (it crosses itself or has no area)')
    return array


def _is_number(value) -> bool:
    """A finite int or float (not a bool)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _in_range(document: dict, key: str, default: float, span: tuple[float, float]) -> float:
    value = document.get(key, default)
    if not _is_number(value) or not span[0] <= value <= span[1]:
        raise ValueError(f'{key} must be a number in [{span[0]}, {span[1]}], got {value!r}')
    return float(value)


def _pose(document: dict, name: str) -> tuple[float, float, float]:
    pose = document.get('pose', [0.0, 0.0, 0.0])
    if not isinstance(pose, (list, tuple)) or len(pose) != 3 or not all(
            _is_number(v) for v in pose):
        raise ValueError(f'{name}: pose must be [x, y, yaw]')
    return tuple(float(v) for v in pose)


def spec_from_document(document: dict, base_dir: str = '.') -> ObjectSpec | UrdfSpec:
    """Validate an object-spec mapping (SPEC 5) into an :class:`ObjectSpec` or a
    :class:`UrdfSpec` (a relative ``urdf`` path is taken from ``base_dir``)."""
    if not isinstance(document, dict):
        raise ValueError('an object spec must be a JSON object')
    name = document.get('name', 'object')
    if not isinstance(name, str):
        raise ValueError(f'name must be a string, got {name!r}')
    if 'urdf' in document:
        path = os.path.join(base_dir, str(document['urdf']))
        if not os.path.isfile(path):
            raise ValueError(f'{name}: URDF file {path!r} not found')
        return UrdfSpec(name, path, _in_range(document, 'scale', 1.0, SCALE_RANGE),
                        _pose(document, name))
    if 'outer' not in document:
        raise ValueError(f'{name}: the spec has no "outer" outline')
    outer = _ring(document['outer'], f'{name}: outer')
    size = float(np.ptp(outer, axis=0).max())
    if not SIZE_RANGE_M[0] <= size <= SIZE_RANGE_M[1]:
        raise ValueError(f'{name}: the outline is {size:.4g} m across, outside '
                         f'[{SIZE_RANGE_M[0]}, {SIZE_RANGE_M[1]}] m')
    if signed_area(outer) < 0:
        outer = outer[::-1]
    given_holes = document.get('holes') or []
    if not isinstance(given_holes, list):
        raise ValueError(f'{name}: holes must be a list of outlines')
    standing = document.get('standing', False)
    if not isinstance(standing, bool):
        raise ValueError(f'{name}: standing must be true or false, got {standing!r}')
    holes = []
    for index, points in enumerate(given_holes):
        hole = _ring(points, f'{name}: hole {index}')
        if signed_area(hole) > 0:
            hole = hole[::-1]
        if not point_in_polygon(hole, outer).all():
            raise ValueError(f'{name}: hole {index} is not inside the outer outline')
        if segments_cross(*_segments(hole), *_segments(outer)).any():
            raise ValueError(f'{name}: hole {index} touches the outer outline')
        for other_index, other in enumerate(holes):
            nested = point_in_polygon(hole[:1], other)[0] or point_in_polygon(other[:1], hole)[0]
            if nested or segments_cross(*_segments(hole), *_segments(other)).any():
                raise ValueError(f'{name}: holes {other_index} and {index} overlap')
        holes.append(hole)
    pose = _pose(document, name)
    return ObjectSpec(name=name, outer=outer, holes=tuple(holes),
                      thickness_m=_in_range(document, 'thickness_m', 0.02, THICKNESS_RANGE_M),
                      mass_kg=_in_range(document, 'mass_kg', 0.1, MASS_RANGE_KG),
                      friction=_in_range(document, 'friction', 0.6, FRICTION_RANGE),
                      pose=pose,
                      standing=standing)


def load_spec(path: str) -> ObjectSpec | UrdfSpec:
    """Read and validate an object-spec JSON file."""
    with open(path, encoding='utf-8') as stream:
        try:
            document = json.load(stream)
        except json.JSONDecodeError as error:
            raise ValueError(f'{path}: not JSON ({error})') from error
    return spec_from_document(document, os.path.dirname(os.path.abspath(path)))


def triangulate(outer: np.ndarray, holes: tuple[np.ndarray, ...] = ()) -> np.ndarray:
    """Triangles (T, 3) indexing the stacked vertices of outer and holes (earcut)."""
    vertices = np.vstack([outer, *holes])
    rings = np.cumsum([len(outer)] + [len(h) for h in holes]).astype(np.uint32)
    return mapbox_earcut.triangulate_float64(vertices, rings).reshape(-1, 3)


def _is_convex(polygon: np.ndarray) -> bool:
    edges = np.roll(polygon, -1, axis=0) - polygon
    return bool((_cross(edges, np.roll(edges, -1, axis=0)) >= -1e-12).all())


def convex_pieces(outer: np.ndarray, holes: tuple[np.ndarray, ...] = ()) -> list[np.ndarray]:
    """Convex polygons (counter-clockwise, each (K, 2)) whose union is the polygon with holes.

    Hertel-Mehlhorn: start from the earcut triangles (without the zero-area ones that
    collinear vertices give) and remove shared edges while the merged polygon stays convex.
    """
    vertices = np.vstack([outer, *holes])
    pieces = [list(triangle) for triangle in triangulate(outer, holes)]
    least = 1e-9 * abs(signed_area(outer))  # earcut's slivers of collinear vertices: dropped
    pieces = [p if signed_area(vertices[p]) > 0 else p[::-1] for p in pieces
              if abs(signed_area(vertices[p])) > least]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                union = _merge(pieces[i], pieces[j])
                if union is not None and _is_convex(vertices[union]):
                    pieces[i] = union
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [vertices[p] for p in pieces]


def _merge(a: list[int], b: list[int]) -> list[int] | None:
    """The polygon a + b joined along one shared edge (both counter-clockwise), or None."""
    for k in range(len(a)):
        u, v = a[k], a[(k + 1) % len(a)]
        for m in range(len(b)):
            if b[m] == v and b[(m + 1) % len(b)] == u:
                rest = [b[(m + 2 + s) % len(b)] for s in range(len(b) - 2)]
                return a[:k + 1] + rest + a[k + 1:]
    return None


def mass_properties(spec: ObjectSpec) -> MassProperties:
    """Area, centroid and inertia of the extruded polygon with holes at uniform density."""
    area, first, second = 0.0, np.zeros(2), np.zeros(3)  # second: (Ixx_y2, Iyy_x2, Ixy)
    for ring in (spec.outer, *spec.holes):
        x, y = ring[:, 0], ring[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        area += cross.sum() / 2.0
        first += [((x + xn) * cross).sum() / 6.0, ((y + yn) * cross).sum() / 6.0]
        second += [((y * y + y * yn + yn * yn) * cross).sum() / 12.0,
                   ((x * x + x * xn + xn * xn) * cross).sum() / 12.0,
                   ((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross).sum() / 24.0]
    centroid = first / area
    density = spec.mass_kg / area  # per unit area
    y2 = second[0] - area * centroid[1] ** 2
    x2 = second[1] - area * centroid[0] ** 2
    xy = second[2] - area * centroid[0] * centroid[1]
    thickness_term = spec.mass_kg * spec.thickness_m ** 2 / 12.0
    inertia = np.array([[density * y2 + thickness_term, -density * xy, 0.0],
                        [-density * xy, density * x2 + thickness_term, 0.0],
                        [0.0, 0.0, density * (x2 + y2)]])
    return MassProperties(area, centroid, inertia)
