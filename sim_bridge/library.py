"""Built-in object specs of the bridge (SPEC 5 format), sized for the default cameras."""
from __future__ import annotations

import numpy as np

from sim_bridge.objects import ObjectSpec, UrdfSpec, load_spec, spec_from_document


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
    'equilateral': {'name': 'equilateral', 'outer': [[-0.04, 0.0], [0.04, 0.0],
                                                     [0.0, 0.04 * 3 ** 0.5]],
                    'thickness_m': 0.04, 'mass_kg': 0.1, 'friction': 0.3, 'standing': True},
}


def resolve(name_or_path: str) -> ObjectSpec | UrdfSpec:
    """A built-in object by name, or an object-spec JSON file by path."""
    if name_or_path in BUILT_IN:
        return spec_from_document(BUILT_IN[name_or_path])
    return load_spec(name_or_path)
