"""Scenes of several lying objects on the table (issue 12), PyBullet- and ROS-free.

A scene is a JSON document ``{"name": ..., "objects": [object spec, ...]}`` (SPEC 5's lying
specs, each at its own pose): ``sim_bridge``'s ``object`` parameter takes its file as it
takes one spec's. :func:`layout` places spec documents so: the first near the table's
origin, each later one beside an object already placed, in a random direction, turned at
random, with a gap -- the least distance between the two outlines, seen from above -- drawn
from ``gap_range`` and at least its low end from every other object, all outlines inside
``area`` (half-extents about the origin: the overhead camera's view and the hand's reach).
Gaps drawn over 1-5 cm leave some objects close to each other and some apart.

World outlines are the spec's outer contour about its area centroid, turned by the pose's
yaw and moved to its (x, y), as :meth:`sim_bridge.world.SimWorld.add_object` spawns it.
"""
from __future__ import annotations

import math

import numpy as np

from grasp_executor.outline import mass_properties, outline_gap

GAP_RANGE_M = (0.01, 0.05)
AREA_M = (0.2, 0.15)  # x, y half-extents (m) where outlines may lie
PLACEMENT_TRIES = 400


def world_outline(document: dict, pose=None) -> np.ndarray:
    """A lying spec document's outer contour (N, 2) in the world at ``pose`` (x, y, yaw;
    default: the document's own)."""
    outer = np.asarray(document['outer'], float)
    holes = tuple(np.asarray(h, float) for h in document.get('holes', []))
    centroid = mass_properties(outer, holes, 1.0, 1.0).centroid
    x, y, yaw = document.get('pose', (0.0, 0.0, 0.0)) if pose is None else pose
    c, s = math.cos(yaw), math.sin(yaw)
    return (outer - centroid) @ np.array([[c, s], [-s, c]]) + [x, y]


def layout(documents: list[dict], rng: np.random.Generator,
           gap_range: tuple[float, float] = GAP_RANGE_M,
           area: tuple[float, float] = AREA_M) -> list[dict]:
    """The documents at new poses (module docstring); raises ValueError when one does not
    fit within :data:`PLACEMENT_TRIES` tries."""
    low, high = gap_range
    placed: list[dict] = []
    outlines: list[np.ndarray] = []
    for document in documents:
        for _ in range(PLACEMENT_TRIES):
            yaw = float(rng.uniform(-math.pi, math.pi))
            if not placed:
                pose = (float(rng.uniform(-0.03, 0.03)), float(rng.uniform(-0.03, 0.03)), yaw)
            else:
                pose = _beside(document, outlines[int(rng.integers(len(outlines)))], yaw,
                               float(rng.uniform(low, high)), float(rng.uniform(0, 2 * math.pi)))
            outline = world_outline(document, pose)
            if np.any(np.abs(outline) > area):
                continue
            if all(outline_gap(outline, other) >= low - 1e-6 for other in outlines):
                placed.append({**document, 'pose': [round(v, 5) for v in pose]})
                outlines.append(outline)
                break
        else:
            raise ValueError(f"{document.get('name', 'an object')} does not fit on the table "
                             f'beside {len(placed)} others')
    return placed


def draw(documents: list[dict], count: int, per_scene: int, rng: np.random.Generator
         ) -> list[list[dict]]:
    """``count`` scenes of ``per_scene`` distinct ``documents`` each, named
    ``<name>_<k>`` (k: the place in its scene) and laid out by :func:`layout`; a draw that
    does not fit is drawn again, at most 100 times per scene (then ValueError)."""
    drawn: list[list[dict]] = []
    for _ in range(100 * count):
        if len(drawn) == count:
            return drawn
        chosen = [{**documents[i], 'name': f"{documents[i].get('name', 'object')}_{k}"}
                  for k, i in enumerate(rng.choice(len(documents), per_scene, replace=False))]
        try:
            drawn.append(layout(chosen, rng))
        except ValueError:
            continue  # these do not fit together: draw others
    if len(drawn) < count:
        raise ValueError(f'{per_scene} of these objects rarely fit on the table together')
    return drawn


def _beside(document: dict, neighbour: np.ndarray, yaw: float, gap: float,
            heading: float) -> tuple[float, float, float]:
    """The pose (x, y, yaw) that puts ``document`` ``gap`` from ``neighbour`` along
    ``heading`` from the neighbour's vertex mean (bisection on the distance out)."""
    centre = neighbour.mean(axis=0)
    way = np.array([math.cos(heading), math.sin(heading)])
    near, far = 0.0, 0.5
    for _ in range(40):
        middle = 0.5 * (near + far)
        x, y = centre + middle * way
        if outline_gap(world_outline(document, (x, y, yaw)), neighbour) < gap:
            near = middle
        else:
            far = middle
    x, y = centre + far * way
    return float(x), float(y), yaw
