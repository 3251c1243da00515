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

import math
import os
from dataclasses import dataclass

import mapbox_earcut
import numpy as np

from grasp_executor.outline import (
    MassProperties,
    is_simple,
    mass_properties,
    point_in_polygon,
    polygon_edges,
    ray_crossings,
    segments_cross,
    signed_area,
)
from grasp_vision.force_closure import cross2
from grasp_vision.textfiles import load_json

# What the simulated table, hands and solver handle; specs beyond are refused.
SIZE_RANGE_M = (0.005, 1.0)  # the outline's largest extent
THICKNESS_RANGE_M = (0.001, 0.5)
MASS_RANGE_KG = (0.001, 50.0)
FRICTION_RANGE = (0.01, 5.0)
SCALE_RANGE = (0.01, 100.0)  # of a URDF object
MAX_VERTICES = 1000  # of all outlines together: the tests for crossings are quadratic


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

    def mass_properties(self) -> MassProperties:
        """Area, centroid and inertia at uniform density (:func:`grasp_executor.outline.
        mass_properties`)."""
        return mass_properties(self.outer, self.holes, self.mass_kg, self.thickness_m)


@dataclass(frozen=True)
class UrdfSpec:
    """An object given as a URDF file (SPEC 5: ``{"name", "urdf", "scale"}``)."""

    name: str
    urdf: str
    scale: float = 1.0
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _first_overlapped(hole: np.ndarray, earlier: list[np.ndarray]) -> int | None:
    """Index of the first of the ``earlier`` holes that ``hole`` crosses, touches, lies in
    or holds; None when it is clear of them all (all tested at once)."""
    if not earlier:
        return None
    sizes = np.array([len(other) for other in earlier])
    owners = np.repeat(np.arange(len(earlier)), sizes)
    start = np.vstack(earlier)
    ends = np.cumsum(sizes)
    following = np.arange(1, len(start) + 1)
    following[ends - 1] = ends - sizes  # each ring closes on its first vertex
    end = start[following]
    touched = segments_cross(*polygon_edges(hole), start, end).any(axis=0)
    around = ray_crossings(hole[:1], start, end)[0]
    overlapped = ((np.bincount(owners, touched, len(earlier)) > 0)
                  | (np.bincount(owners, around, len(earlier)) % 2 == 1)
                  | point_in_polygon(np.array([other[0] for other in earlier]), hole))
    found = np.flatnonzero(overlapped)
    return int(found[0]) if len(found) else None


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
    given_holes = document.get('holes') or []
    if not isinstance(given_holes, list):
        raise ValueError(f'{name}: holes must be a list of outlines')
    count = sum(len(ring) for ring in (document['outer'], *given_holes)
                if isinstance(ring, (list, tuple)))
    if count > MAX_VERTICES:
        raise ValueError(f'{name}: the outlines have {count} vertices, more than {MAX_VERTICES}')
    outer = _ring(document['outer'], f'{name}: outer')
    size = float(np.ptp(outer, axis=0).max())
    if not SIZE_RANGE_M[0] <= size <= SIZE_RANGE_M[1]:
        raise ValueError(f'{name}: the outline is {size:.4g} m across, outside '
                         f'[{SIZE_RANGE_M[0]}, {SIZE_RANGE_M[1]}] m')
    if signed_area(outer) < 0:
        outer = outer[::-1]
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
        if segments_cross(*polygon_edges(hole), *polygon_edges(outer)).any():
            raise ValueError(f'{name}: hole {index} touches the outer outline')
        other_index = _first_overlapped(hole, holes)
        if other_index is not None:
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
    return spec_from_document(load_json(path), os.path.dirname(os.path.abspath(path)))


def load_scene(path: str) -> tuple[ObjectSpec | UrdfSpec, ...]:
    """The objects of a JSON file: a scene (``{"name", "objects": [spec, ...]}``, lying
    objects each at its pose: :mod:`sim_bridge.scenes`) or one object spec."""
    document = load_json(path)
    base = os.path.dirname(os.path.abspath(path))
    if not isinstance(document, dict) or 'objects' not in document:
        return (spec_from_document(document, base),)
    listed = document['objects']
    if not isinstance(listed, list) or not listed:
        raise ValueError(f'{path}: a scene lists its objects (a non-empty list)')
    specs = tuple(spec_from_document(d, base) for d in listed)
    if any(getattr(spec, 'standing', False) for spec in specs) and len(specs) > 1:
        raise ValueError(f'{path}: a scene of several objects holds lying ones only')
    return specs


def triangulate(outer: np.ndarray, holes: tuple[np.ndarray, ...] = ()) -> np.ndarray:
    """Triangles (T, 3) indexing the stacked vertices of outer and holes (earcut)."""
    vertices = np.vstack([outer, *holes])
    rings = np.cumsum([len(outer)] + [len(h) for h in holes]).astype(np.uint32)
    return mapbox_earcut.triangulate_float64(vertices, rings).reshape(-1, 3)


def _is_convex(polygon: np.ndarray) -> bool:
    edges = np.roll(polygon, -1, axis=0) - polygon
    return bool((cross2(edges, np.roll(edges, -1, axis=0)) >= -1e-12).all())


def convex_pieces(outer: np.ndarray, holes: tuple[np.ndarray, ...] = ()) -> list[np.ndarray]:
    """Convex polygons (counter-clockwise, each (K, 2)) whose union is the polygon with holes.

    Hertel-Mehlhorn: start from the earcut triangles (without the zero-area ones that
    collinear vertices give) and remove shared edges while the merged polygon stays convex.
    Each piece in turn absorbs its first later neighbour (in the triangles' order) whose
    union with it is convex, until none is. A neighbour refused once needs no second look,
    nor do the pieces before: a union is convex when its angles at the shared edge's ends
    are, and a piece only grows there.
    """
    vertices = np.vstack([outer, *holes])
    least = 1e-9 * abs(signed_area(outer))  # earcut's slivers of collinear vertices: dropped
    pieces = dict(enumerate(p if signed_area(vertices[p]) > 0 else p[::-1]
                            for p in (list(triangle) for triangle in triangulate(outer, holes))
                            if abs(signed_area(vertices[p])) > least))
    owner = {edge: key for key, piece in pieces.items() for edge in _edges(piece)}
    for key in list(pieces):
        if key not in pieces:
            continue
        refused: set[int] = set()
        while True:
            neighbours = {owner.get((v, u), key) for u, v in _edges(pieces[key])}
            for other in sorted(k for k in neighbours - refused if k > key):
                union = _merge(pieces[key], pieces[other])
                if union is not None and _is_convex(vertices[union]):
                    owner.update(dict.fromkeys(_edges(pieces.pop(other)), key))
                    pieces[key] = union
                    break
                refused.add(other)
            else:
                break
    return [vertices[p] for p in pieces.values()]


def _edges(piece: list[int]) -> list[tuple[int, int]]:
    """The directed edges (u, v) of a piece's vertex cycle."""
    return list(zip(piece, piece[1:] + piece[:1], strict=True))


def _merge(a: list[int], b: list[int]) -> list[int] | None:
    """The polygon a + b joined along one shared edge (both counter-clockwise), or None."""
    starts = {edge: m for m, edge in reversed(list(enumerate(_edges(b))))}
    for k, (u, v) in enumerate(_edges(a)):
        m = starts.get((v, u))
        if m is not None:
            rest = [b[(m + 2 + s) % len(b)] for s in range(len(b) - 2)]
            return a[:k + 1] + rest + a[k + 1:]
    return None
