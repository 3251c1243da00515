"""Built-in object specs of the bridge (SPEC 5 format), sized for the default cameras."""
from __future__ import annotations

import numpy as np

from sim_bridge.objects import ObjectSpec, UrdfSpec, load_scene, load_spec, spec_from_document


def _circle(radius: float, count: int, centre=(0.0, 0.0)) -> list[list[float]]:
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    return [[centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)] for a in angles]


BUILT_IN = {
    'box': {'name': 'box', 'outer': [[-0.06, -0.04], [0.06, -0.04], [0.06, 0.04], [-0.06, 0.04]],
            'thickness_m': 0.02, 'mass_kg': 0.1, 'friction': 0.6},
    'ring': {'name': 'ring', 'outer': _circle(0.09, 64), 'holes': [_circle(0.055, 48)],
             'thickness_m': 0.02, 'mass_kg': 0.1, 'friction': 0.6},
    'plate': {'name': 'plate', 'outer': [[-0.09, -0.06], [0.09, -0.06], [0.09, 0.06],
                                         [-0.09, 0.06]],
              'holes': [_circle(0.03, 40, (0.035, 0.0))], 'thickness_m': 0.015,
              'mass_kg': 0.12, 'friction': 0.6},
    'l_shape': {'name': 'l_shape', 'outer': [[-0.05, -0.05], [0.07, -0.05], [0.07, -0.01],
                                             [-0.01, -0.01], [-0.01, 0.07], [-0.05, 0.07]],
                'thickness_m': 0.01, 'mass_kg': 0.06, 'friction': 0.6},
    'prism': {'name': 'prism', 'outer': [[-0.04, 0.0], [0.04, 0.0], [0.0, 0.09]],
              'thickness_m': 0.04, 'mass_kg': 0.1, 'friction': 0.3, 'standing': True},
    'wedge': {'name': 'wedge', 'outer': [[-0.0177, 0.0], [0.0177, 0.0], [0.0, 0.08]],
              'thickness_m': 0.04, 'mass_kg': 0.1, 'friction': 0.3, 'standing': True},
    'equilateral': {'name': 'equilateral', 'outer': [[-0.04, 0.0], [0.04, 0.0],
                                                     [0.0, 0.04 * 3 ** 0.5]],
                    'thickness_m': 0.04, 'mass_kg': 0.1, 'friction': 0.3, 'standing': True},
}


def resolve(name_or_path: str) -> ObjectSpec | UrdfSpec:
    """A built-in object by name, or an object-spec JSON file by path."""
    if name_or_path in BUILT_IN:
        return spec_from_document(BUILT_IN[name_or_path])
    return load_spec(name_or_path)


def resolve_scene(name_or_path: str) -> tuple[ObjectSpec | UrdfSpec, ...]:
    """The objects of a built-in name, an object-spec file or a scene file
    (:func:`sim_bridge.objects.load_scene`)."""
    if name_or_path in BUILT_IN:
        return (resolve(name_or_path),)
    return load_scene(name_or_path)


def random_lying(rng: np.random.Generator, index: int) -> dict:
    """A random lying object spec document (SPEC 5) sized for the Barrett hand: kind by
    ``index`` (rectangle, convex polygon, ellipse, L, T, ring, plate with an off-centre hole,
    square frame), dimensions, thickness (1.2-3 cm), mass and pose from ``rng``. Sizes reach
    up to about the hand's span: rings up to 13 cm across (the three fingers' tripod
    encloses a circle of at most about 12.6 cm), frames up to 13 cm; polygon corners are
    spread all round (jittered even angles) rather than clustered into slivers."""
    kind = ('rect', 'poly', 'ellipse', 'l', 't', 'ring', 'plate', 'frame')[index % 8]
    holes: list = []
    if kind == 'rect':
        w, h = rng.uniform(0.08, 0.13), rng.uniform(0.06, 0.1)
        outer = _box(w, h)
    elif kind == 'poly':
        count = int(rng.integers(5, 9))
        angles = (np.arange(count) + rng.uniform(-0.35, 0.35, count)) * 2.0 * np.pi / count
        radii = rng.uniform(0.045, 0.07, count)
        outer = _convex_hull(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    elif kind == 'ellipse':
        a, b = rng.uniform(0.045, 0.065), rng.uniform(0.035, 0.055)
        t = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
        outer = np.column_stack([a * np.cos(t), b * np.sin(t)]).tolist()
    elif kind == 'l':
        s, w = rng.uniform(0.09, 0.13), rng.uniform(0.04, 0.055)
        outer = (np.array([[0, 0], [s, 0], [s, w], [w, w], [w, s], [0, s]]) - s / 3).tolist()
    elif kind == 't':
        s, w = rng.uniform(0.1, 0.13), rng.uniform(0.04, 0.05)
        outer = (np.array([[-s / 2, 0], [s / 2, 0], [s / 2, w], [w / 2, w], [w / 2, s],
                           [-w / 2, s], [-w / 2, w], [-s / 2, w]]) - [0, s / 3]).tolist()
    elif kind == 'ring':
        radius = rng.uniform(0.045, 0.065)
        outer = _circle(radius, 48)
        holes = [_circle(radius - rng.uniform(0.015, 0.025), 40)]
    elif kind == 'plate':
        outer = _box(rng.uniform(0.1, 0.13), rng.uniform(0.07, 0.1))
        holes = [_circle(rng.uniform(0.012, 0.02), 32,
                         (rng.uniform(-0.015, 0.015), rng.uniform(-0.01, 0.01)))]
    else:
        w, band = rng.uniform(0.09, 0.13), rng.uniform(0.02, 0.03)
        outer, holes = _box(w, w), [_box(w - 2 * band, w - 2 * band)]
    return {'name': f'{kind}{index}', 'outer': outer, 'holes': holes,
            'thickness_m': float(rng.uniform(0.012, 0.03)),
            'mass_kg': float(rng.uniform(0.05, 0.25)), 'friction': 0.6,
            'pose': [float(rng.uniform(-0.03, 0.03)), float(rng.uniform(-0.03, 0.03)),
                     float(rng.uniform(-np.pi, np.pi))]}


def random_standing_prism(rng: np.random.Generator, index: int, mu: float = 0.3,
                          top_range_deg: tuple[float, float] | None = None,
                          depth_range_m: tuple[float, float] = (0.03, 0.05)) -> dict:
    """A random upright triangle prism spec document (SPEC 5): top angle psi within
    ``top_range_deg`` (default: from 2 deg above 2 atan(mu), where paper B's capture is
    needed, to 85 deg), height 5-9 cm, apex shifted sideways by up to 40 % of the half base,
    depth (``thickness_m``, along the side camera's view) within ``depth_range_m``, mass
    0.05-0.3 kg, friction ``mu``."""
    low, high = np.radians(top_range_deg or (np.degrees(2.0 * np.arctan(mu)) + 2.0, 85.0))
    while True:
        top = rng.uniform(low, high)
        height = rng.uniform(0.05, 0.09)
        half = height * np.tan(top / 2.0)
        apex = rng.uniform(-0.4, 0.4) * half
        psi = np.arctan((half - apex) / height) + np.arctan((half + apex) / height)
        if low <= psi <= high:
            break
    return {'name': f'prism{index}', 'outer': [[-half, 0.0], [half, 0.0], [apex, height]],
            'thickness_m': float(rng.uniform(*depth_range_m)),
            'mass_kg': float(rng.uniform(0.05, 0.3)), 'friction': mu, 'standing': True}


def _box(width: float, height: float) -> list[list[float]]:
    return [[-width / 2, -height / 2], [width / 2, -height / 2], [width / 2, height / 2],
            [-width / 2, height / 2]]


def _convex_hull(points: np.ndarray) -> list[list[float]]:
    from scipy.spatial import ConvexHull
    return points[ConvexHull(points).vertices].tolist()
