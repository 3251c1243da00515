"""Outline geometry in the plane: areas, edges, crossings, inside tests, mass properties.

ROS-free and PyBullet-free. A polygon is an (N, 2) array of vertices, closed implicitly
(the last vertex joins the first); its signed area is positive when it runs
counter-clockwise. Holes run clockwise, so the shoelace sums over the outer contour and its
holes give the area of the polygon with holes. The planner reasons with these functions
(fingers against outlines) and the simulator builds its bodies with them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grasp_vision.force_closure import cross2


@dataclass(frozen=True)
class MassProperties:
    """Area (m^2), centroid (2,) in the polygon plane and inertia (3, 3) about the centroid.

    Inertia axes: x, y in the polygon plane, z along the extrusion (kg m^2).
    """

    area: float
    centroid: np.ndarray
    inertia: np.ndarray = field(repr=False)


def signed_area(polygon: np.ndarray) -> float:
    """Shoelace area of a closed polygon (N, 2): positive when counter-clockwise."""
    return 0.5 * float(_shoelace(polygon)[4].sum())


def polygon_edges(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (N, 2) of a closed polygon's edges."""
    return polygon, np.roll(polygon, -1, axis=0)


def segments_cross(a0, a1, b0, b1) -> np.ndarray:
    """Proper or touching intersections between every segment of set a and of set b (Na, Nb)."""
    da, db = (a1 - a0)[:, None], (b1 - b0)[None]
    offset = b0[None] - a0[:, None]
    denominator = cross2(da, db)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = cross2(offset, db) / denominator
        u = cross2(offset, da) / denominator
    eps = 1e-12
    within = (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    return (np.abs(denominator) > eps) & within


def is_simple(polygon: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed polygon touch or cross."""
    count = len(polygon)
    if count < 3 or abs(signed_area(polygon)) < 1e-12:
        return False
    start, end = polygon_edges(polygon)
    hits = segments_cross(start, end, start, end)
    index = np.arange(count)
    adjacent = ((index[:, None] - index[None]) % count <= 1) | ((index[None] - index[:, None])
                                                               % count <= 1)
    return not (hits & ~adjacent).any()


def ray_crossings(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Whether the ray from each point (M, 2) towards +x crosses each segment (S, 2): (M, S)."""
    px, py = points[:, None, 0], points[:, None, 1]
    (x0, y0), (x1, y1) = start.T[:, None], end.T[:, None]
    crosses = (y0 > py) != (y1 > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    return crosses & (px < x)


def point_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule test of points (M, 2) against a closed polygon (N, 2)."""
    return ray_crossings(points, *polygon_edges(polygon)).sum(axis=1) % 2 == 1


def _shoelace(ring: np.ndarray):
    """x, y, the next vertex's x, y, and the shoelace terms x_i y_(i+1) - x_(i+1) y_i."""
    x, y = ring[:, 0], ring[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    return x, y, xn, yn, x * yn - xn * y


def area_centroid(polygon: np.ndarray) -> np.ndarray:
    """Area centroid (2,) of a simple polygon (N, 2), either orientation; the vertex mean
    when it has no area."""
    x, y, xn, yn, cross = _shoelace(polygon)
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return polygon.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def mass_properties(outer: np.ndarray, holes: tuple[np.ndarray, ...], mass_kg: float,
                    thickness_m: float) -> MassProperties:
    """Area, centroid and inertia of the polygon ``outer`` (counter-clockwise) with ``holes``
    (clockwise), extruded by ``thickness_m``, at uniform density."""
    area, first, second = 0.0, np.zeros(2), np.zeros(3)  # second: (Ixx_y2, Iyy_x2, Ixy)
    for ring in (outer, *holes):
        x, y, xn, yn, cross = _shoelace(ring)
        area += cross.sum() / 2.0
        first += [((x + xn) * cross).sum() / 6.0, ((y + yn) * cross).sum() / 6.0]
        second += [((y * y + y * yn + yn * yn) * cross).sum() / 12.0,
                   ((x * x + x * xn + xn * xn) * cross).sum() / 12.0,
                   ((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross).sum() / 24.0]
    centroid = first / area
    density = mass_kg / area  # per unit area
    y2 = second[0] - area * centroid[1] ** 2
    x2 = second[1] - area * centroid[0] ** 2
    xy = second[2] - area * centroid[0] * centroid[1]
    thickness_term = mass_kg * thickness_m ** 2 / 12.0
    inertia = np.array([[density * y2 + thickness_term, -density * xy, 0.0],
                        [-density * xy, density * x2 + thickness_term, 0.0],
                        [0.0, 0.0, density * (x2 + y2)]])
    return MassProperties(area, centroid, inertia)


def outline_gap(a: np.ndarray, b: np.ndarray) -> float:
    """The least distance (m) between two closed polygons' areas: 0 when they overlap (an
    edge crosses, or one lies inside the other), else the least vertex-to-edge distance."""
    if segments_cross(a, np.roll(a, -1, axis=0), b, np.roll(b, -1, axis=0)).any():
        return 0.0
    if point_in_polygon(a[:1], b)[0] or point_in_polygon(b[:1], a)[0]:
        return 0.0
    return min(point_to_edges(a, b), point_to_edges(b, a))


def point_to_edges(points: np.ndarray, polygon: np.ndarray) -> float:
    """The least distance (m) from any of the points (M, 2) to the polygon's edges."""
    return float(edge_distances(points, polygon).min())


def edge_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Each point's (M, 2) distance to the nearest edge of a closed polygon (N, 2): (M,)."""
    start, edge = polygon, np.roll(polygon, -1, axis=0) - polygon
    length = np.maximum((edge * edge).sum(axis=1), 1e-18)
    offsets = points[:, None] - start[None]
    along = np.clip((offsets * edge[None]).sum(axis=2) / length[None], 0.0, 1.0)
    nearest = start[None] + along[..., None] * edge[None]
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)
