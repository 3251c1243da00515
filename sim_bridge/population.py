"""A broad population of random lying objects for benchmarks (SPEC 5 spec documents).

Eleven families, none of them the built-in set's generator (:func:`sim_bridge.library.
random_lying`): ``convex`` and ``concave`` polygons, ``cross`` (two bars of 2.5-4 cm
crossing at 55-90 degrees), ``letter`` (block letters L T U H E F C with 2.5-4 cm strokes),
``slab_bar`` (a slab with a thinner bar across it, sticking out on both sides), ``ring``
(circular or elliptical annuli), ``frame`` (rectangular frames with bands of 1.5-3 cm),
``plate_holes`` (plates with one to three round or square holes), ``blob`` (smooth random
star-shaped outlines), ``superellipse`` (exponents 1.6-5, ellipses included) and ``mesh``
(top-down silhouettes of pybullet_data's ``random_urdfs`` meshes, rescaled).

Every object is 4-12 cm across (its largest extent), 1.5-3 cm thick, friction 0.6 (the sim's
finger-object value), mass from its volume at 300-1100 kg/m^3 (clipped to 0.03-0.3 kg), pose
jittered in the camera's view. Outlines in metres in the object's frame (x, y), holes inside.

Splits: ``dev`` and ``heldout`` draw from disjoint random streams (the split's number is part
of every object's seed) and, for ``mesh``, from disjoint halves of ``random_urdfs`` ids
000-499 (dev: 000-249, heldout: 250-499). Ids 500-999 are never used here: they are kept for
checking by others. Tune on ``dev`` only.

Shapes made of bars (crosses, letters, slabs with bars, mesh silhouettes) are drawn into a
0.25 mm raster and traced back into polygons (OpenCV), so unions need no polygon clipping.
"""
from __future__ import annotations

import math
import os

import cv2
import numpy as np

from sim_bridge.objects import MAX_VERTICES, is_simple, spec_from_document

FAMILIES = ('convex', 'concave', 'cross', 'letter', 'slab_bar', 'ring', 'frame',
            'plate_holes', 'blob', 'superellipse', 'mesh')
SPLITS = ('dev', 'heldout')
SIZE_RANGE_M = (0.04, 0.12)
THICKNESS_RANGE_M = (0.015, 0.03)
STROKE_RANGE_M = (0.025, 0.04)
DENSITY_RANGE = (300.0, 1100.0)  # kg/m^3
MASS_RANGE_KG = (0.03, 0.3)
FRICTION = 0.6
RASTER_M = 0.00025  # metres per raster pixel of the traced families
MESH_IDS = {'dev': (0, 250), 'heldout': (250, 500)}
LETTERS = 'LTUHEFC'
# Families drawn at their size in metres (their strokes are 2.5-4 cm); the others are drawn
# at an arbitrary scale and scaled to a random size.
DRAWN_TO_SIZE = ('cross', 'letter', 'slab_bar')


def population(split: str, per_family: int, seed: int = 0,
               families: tuple[str, ...] = FAMILIES) -> list[dict]:
    """``per_family`` objects of each family of ``split``, family by family interleaved
    (object k of every family, then k + 1, ...), named ``<family>_<split>_<k>``."""
    if split not in SPLITS:
        raise ValueError(f'split must be one of {SPLITS}, got {split!r}')
    unknown = set(families) - set(FAMILIES)
    if unknown:
        raise ValueError(f'unknown families {sorted(unknown)}; known: {FAMILIES}')
    return [random_object(family, split, seed, k)
            for k in range(per_family) for family in families]


def random_object(family: str, split: str, seed: int, index: int) -> dict:
    """One object of ``family``: the same document for the same arguments."""
    rng = np.random.default_rng([seed, SPLITS.index(split), FAMILIES.index(family), index])
    name = f'{family}_{split}_{index}'
    for _ in range(50):  # a draw whose outline cannot be a valid spec is drawn again
        source = None
        if family == 'mesh':
            mesh_id = int(rng.integers(*MESH_IDS[split]))
            shape, source = _mesh(mesh_id), f'random_urdfs/{mesh_id:03d}'
        else:
            shape = _SHAPES[family](rng)
        if shape is None or not _valid(*shape):
            continue
        document = _document(name, family, *shape, rng)
        if source:
            document['source'] = source
        try:
            spec_from_document(document)
        except ValueError:
            continue
        return document
    raise RuntimeError(f'{name}: no valid outline in 50 draws')


def _document(name: str, family: str, outer, holes, rng: np.random.Generator) -> dict:
    size = rng.uniform(*SIZE_RANGE_M)
    outer, holes = _scaled(outer, holes, None if family in DRAWN_TO_SIZE else size)
    thickness = float(rng.uniform(*THICKNESS_RANGE_M))
    volume = (_area(outer) - sum(abs(_area(h)) for h in holes)) * thickness
    mass = float(np.clip(volume * rng.uniform(*DENSITY_RANGE), *MASS_RANGE_KG))
    return {'name': name, 'family': family,
            'outer': _listed(outer), 'holes': [_listed(h) for h in holes],
            'thickness_m': round(thickness, 4), 'mass_kg': round(mass, 4),
            'friction': FRICTION,
            'pose': [round(float(rng.uniform(-0.03, 0.03)), 4),
                     round(float(rng.uniform(-0.03, 0.03)), 4),
                     round(float(rng.uniform(-np.pi, np.pi)), 4)]}


def least_width(outer: np.ndarray) -> float:
    """The outline's least width (m): the smallest extent over directions, by the rotating
    calipers on its convex hull (what a parallel-jaw span must open to)."""
    hull = cv2.convexHull(np.asarray(outer, np.float32)).reshape(-1, 2).astype(float)
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.column_stack([-edges[:, 1], edges[:, 0]])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    extents = hull @ normals.T
    return float((extents.max(axis=0) - extents.min(axis=0)).min())


# --- families (each returns an outline and holes at an arbitrary scale, or None) ---------


def _convex(rng):
    count = int(rng.integers(3, 10))
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.6, 1.0, count)
    points = np.column_stack([np.cos(angles), rng.uniform(0.45, 1.0) * np.sin(angles)])
    points *= radii[:, None]
    hull = cv2.convexHull(points.astype(np.float32)).reshape(-1, 2).astype(float)
    return (hull, []) if len(hull) >= 3 else None


def _concave(rng):
    count = int(rng.integers(5, 13))
    angles = (np.arange(count) + rng.uniform(-0.3, 0.3, count)) * 2.0 * np.pi / count
    inner = rng.uniform(0.45, 0.8)
    radii = np.where(np.arange(count) % 2 == 0, 1.0, inner) * rng.uniform(0.85, 1.0, count)
    if count % 2 == 1:  # an odd star has two tips side by side; dent one point at random
        radii = rng.uniform(inner, 1.0, count)
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]), []


def _cross(rng):
    strokes = rng.uniform(*STROKE_RANGE_M, 2)
    size = rng.uniform(max(2.2 * strokes.max(), 0.06), SIZE_RANGE_M[1])
    lengths = rng.uniform(max(2.2 * strokes.max(), 0.06), size, 2)
    crossing = rng.uniform(np.radians(55.0), np.radians(90.0))
    shift = rng.uniform(-0.25, 0.25, 2) * lengths
    bars = [_bar(lengths[0], strokes[0], 0.0, (shift[0], 0.0)),
            _bar(lengths[1], strokes[1], crossing, (0.0, shift[1]))]
    return _traced(bars)


def _letter(rng):
    letter = LETTERS[int(rng.integers(len(LETTERS)))]
    stroke = rng.uniform(*STROKE_RANGE_M)
    height = rng.uniform(max(2.4 * stroke, 0.06), 0.12)
    width = rng.uniform(max(2.4 * stroke, 0.05), height)
    w, h, s = width, height, stroke
    pieces = {  # rectangles (x0, y0, x1, y1) of a block letter, y up
        'L': [(0, 0, s, h), (0, 0, w, s)],
        'T': [(0, h - s, w, h), (w / 2 - s / 2, 0, w / 2 + s / 2, h)],
        'U': [(0, 0, s, h), (w - s, 0, w, h), (0, 0, w, s)],
        'H': [(0, 0, s, h), (w - s, 0, w, h), (0, h / 2 - s / 2, w, h / 2 + s / 2)],
        'E': [(0, 0, s, h), (0, 0, w, s), (0, h - s, w, h),
              (0, h / 2 - s / 2, 0.8 * w, h / 2 + s / 2)],
        'F': [(0, 0, s, h), (0, h - s, w, h), (0, h / 2 - s / 2, 0.8 * w, h / 2 + s / 2)],
        'C': [(0, 0, s, h), (0, 0, w, s), (0, h - s, w, h)],
    }[letter]
    if letter in 'EH' and h < 3.4 * s:  # the gaps between three strokes close up
        return None
    return _traced([_rectangle(*p) for p in pieces])


def _slab_bar(rng):
    slab = rng.uniform(0.04, 0.09, 2)
    bar_width = rng.uniform(0.008, 0.02)
    overhang = rng.uniform(0.01, 0.025, 2)
    along = slab[0] + overhang.sum()
    offset = rng.uniform(-0.3, 0.3) * (slab[1] - bar_width)
    angle = rng.uniform(-0.35, 0.35)
    bar = _bar(along, bar_width, angle, ((overhang[1] - overhang[0]) / 2, offset))
    return _traced([_rectangle(-slab[0] / 2, -slab[1] / 2, slab[0] / 2, slab[1] / 2), bar])


def _ring(rng):
    radius = 1.0
    aspect = 1.0 if rng.uniform() < 0.5 else rng.uniform(0.65, 1.0)
    band = rng.uniform(0.2, 0.5)
    t = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
    outer = np.column_stack([radius * np.cos(t), aspect * radius * np.sin(t)])
    inner = np.column_stack([(radius - band) * np.cos(t),
                             (aspect * radius - band) * np.sin(t)])
    if aspect * radius - band < 0.15:
        return None
    return outer, [inner[::-1]]


def _frame(rng):
    size = rng.uniform(0.06, 0.12)
    outer = np.array([size, size * rng.uniform(0.65, 1.0)])
    bands = rng.uniform(0.015, 0.03, 4)  # left, right, bottom, top
    x0, y0 = -outer / 2
    x1, y1 = outer / 2
    inner = _rectangle(x0 + bands[0], y0 + bands[2], x1 - bands[1], y1 - bands[3])
    if np.ptp(inner, axis=0).min() < 0.012:
        return None
    return _rectangle(x0, y0, x1, y1), [inner[::-1]]


def _plate_holes(rng):
    size = np.array([1.0, rng.uniform(0.6, 1.0)])
    round_plate = rng.uniform() < 0.3
    if round_plate:
        t = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
        outer = np.column_stack([0.5 * np.cos(t), 0.5 * size[1] * np.sin(t)])
    else:
        outer = _rectangle(-0.5, -size[1] / 2, 0.5, size[1] / 2)
    holes: list[np.ndarray] = []
    for _ in range(int(rng.integers(1, 4)) * 8):
        if len(holes) == 3:
            break
        radius = rng.uniform(0.06, 0.17)
        centre = rng.uniform(-0.5 + radius + 0.1, 0.5 - radius - 0.1, 2) * [1.0, size[1]]
        if any(np.linalg.norm(centre - h.mean(axis=0)) < radius + _radius(h) + 0.1
               for h in holes):
            continue
        if rng.uniform() < 0.5:
            t = np.linspace(0.0, 2.0 * np.pi, 36, endpoint=False)
            hole = centre + radius * np.column_stack([np.cos(t), np.sin(t)])
        else:
            hole = centre + _rectangle(-radius, -radius, radius, radius) * 0.9
        holes.append(hole[::-1])
    if not holes:
        return None
    inside = cv2.pointPolygonTest(outer.astype(np.float32).reshape(-1, 1, 2),
                                  (0.0, 0.0), False)
    return (outer, holes) if inside > 0 else None


def _blob(rng):
    t = np.linspace(0.0, 2.0 * np.pi, 120, endpoint=False)
    radius = np.ones_like(t)
    for order in range(2, 6):
        radius += rng.uniform(0.0, 0.3 / order) * np.cos(order * t + rng.uniform(0, 2 * np.pi))
    radius *= 1.0 + rng.uniform(0.0, 0.25) * np.cos(t + rng.uniform(0, 2 * np.pi))
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)]), []


def _superellipse(rng):
    exponent = 2.0 if rng.uniform() < 0.25 else rng.uniform(1.6, 5.0)
    a, b = 1.0, rng.uniform(0.4, 1.0)
    t = np.linspace(0.0, 2.0 * np.pi, 96, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    points = np.column_stack([a * np.sign(c) * np.abs(c) ** (2 / exponent),
                              b * np.sign(s) * np.abs(s) ** (2 / exponent)])
    return points, []


def _mesh(index: int):
    vertices, faces = _read_obj(_mesh_path(index))
    triangles = vertices[faces][:, :, :2]
    return _traced(list(triangles), simplify_px=2.0)


_SHAPES = {'convex': _convex, 'concave': _concave, 'cross': _cross, 'letter': _letter,
           'slab_bar': _slab_bar, 'ring': _ring, 'frame': _frame,
           'plate_holes': _plate_holes, 'blob': _blob, 'superellipse': _superellipse,
           'mesh': _mesh}


# --- helpers ---------------------------------------------------------------------------


def _rectangle(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


def _bar(length, width, angle, centre) -> np.ndarray:
    corners = _rectangle(-length / 2, -width / 2, length / 2, width / 2)
    c, s = math.cos(angle), math.sin(angle)
    return corners @ np.array([[c, s], [-s, c]]) + centre


def _radius(polygon: np.ndarray) -> float:
    return float(np.linalg.norm(polygon - polygon.mean(axis=0), axis=1).max())


def _traced(polygons: list[np.ndarray], simplify_px: float = 0.5):
    """The union of filled ``polygons`` (metres) traced from a :data:`RASTER_M` raster: the
    largest outer outline and its holes, simplified by ``simplify_px`` raster pixels."""
    points = np.vstack(polygons)
    low, high = points.min(axis=0), points.max(axis=0)
    scale = 1.0 / RASTER_M if np.ptp(points, axis=0).max() > 0.01 else 600.0
    size = np.ceil((high - low) * scale).astype(int) + 9
    mask = np.zeros((size[1], size[0]), np.uint8)
    shifted = [np.round((p - low) * scale + 4).astype(np.int32) for p in polygons]
    for polygon in shifted:  # one at a time: fillPoly fills a set's overlaps even-odd
        cv2.fillPoly(mask, [polygon], 1)
    found, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if not found:
        return None
    outers = [k for k in range(len(found)) if hierarchy[0][k][3] < 0]
    best = max(outers, key=lambda k: cv2.contourArea(found[k]))

    def back(contour):
        simple = cv2.approxPolyDP(contour, simplify_px, True).reshape(-1, 2).astype(float)
        return (simple - 4) / scale + low

    holes = [back(found[k]) for k in range(len(found)) if hierarchy[0][k][3] == best
             and cv2.contourArea(found[k]) > (0.01 * scale) ** 2]
    return back(found[best]), holes


def _scaled(outer, holes, size: float | None):
    """Outline and holes centred on the outline's area centroid, scaled to ``size`` m across
    (None: as they are), the outline counter-clockwise and holes clockwise."""
    outer = np.asarray(outer, float)
    if _area(outer) < 0:
        outer = outer[::-1]
    holes = [h if _area(h) < 0 else h[::-1] for h in (np.asarray(h, float) for h in holes)]
    factor = 1.0 if size is None else size / np.ptp(outer, axis=0).max()
    centre = _centroid([outer, *holes])
    return (outer - centre) * factor, [(h - centre) * factor for h in holes]


def _area(polygon) -> float:
    p = np.asarray(polygon, float)
    q = np.roll(p, -1, axis=0)
    return 0.5 * float((p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]).sum())


def _centroid(rings: list[np.ndarray]) -> np.ndarray:
    """Area centroid of an outline (counter-clockwise) minus its holes (clockwise)."""
    total, moment = 0.0, np.zeros(2)
    for p in rings:
        q = np.roll(p, -1, axis=0)
        cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        total += 0.5 * cross.sum()
        moment += ((p + q) * cross[:, None]).sum(axis=0) / 6.0
    return moment / total if abs(total) > 1e-12 else rings[0].mean(axis=0)


def _valid(outer, holes) -> bool:
    if len(outer) < 3 or sum(len(h) for h in holes) + len(outer) > MAX_VERTICES:
        return False
    return is_simple(np.asarray(outer)) and all(len(h) >= 3 and is_simple(np.asarray(h))
                                                for h in holes)


def _listed(polygon) -> list[list[float]]:
    return np.round(np.asarray(polygon, float), 5).tolist()


def _mesh_path(index: int) -> str:
    import pybullet_data
    return os.path.join(pybullet_data.getDataPath(), 'random_urdfs', f'{index:03d}',
                        f'{index:03d}.obj')


def _read_obj(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of a Wavefront OBJ file (polygons fanned)."""
    vertices, faces = [], []
    with open(path, encoding='utf-8', errors='replace') as stream:
        for line in stream:
            fields = line.split()
            if not fields:
                continue
            if fields[0] == 'v':
                vertices.append([float(v) for v in fields[1:4]])
            elif fields[0] == 'f':
                ring = [int(f.split('/')[0]) - 1 for f in fields[1:]]
                faces.extend([ring[0], ring[k], ring[k + 1]] for k in range(1, len(ring) - 1))
    return np.asarray(vertices, float), np.asarray(faces, int)
