"""Property tests of the cores with hypothesis (derandomised: the same examples every run).

Random polygons (with holes, degenerate, tiny, huge, cut by the image border, touching each
other at a corner) go through the whole detector core (segmentation, contours, regions,
triplets): it never raises, and every grasp it publishes is valid against the true outlines
by the SPEC 3.2 test (:func:`grasp_vision.groundtruth.grasp_problems`). Random object-spec
documents go through the simulator's loader: each is refused with a ``ValueError`` or gives
an object whose convex pieces tile the polygon with holes and whose PyBullet body has the
spec's mass.
"""
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from grasp_executor import outline
from grasp_vision import detector, groundtruth, synthetic
from grasp_vision.camera import PinholeCamera
from grasp_vision.config import DetectorConfig
from sim_bridge import objects, world

CAMERA = PinholeCamera.default_for(640, 480)
CONFIG = DetectorConfig(max_span_m=0.0, object_plane_depth_m=0.5)  # scenes 0.5 m away
FINGER_PX = CONFIG.finger_width_m / CAMERA.metres_per_pixel(CONFIG.object_plane_depth_m)
# Features smaller than half a finger are smoothed away by design (SPEC 3.1: curvature at the
# finger's scale): a finger bridges a notch that small, so the exact polygon's normals there
# are not what it meets, and the generated polygons have no shorter edges.
MIN_EDGE_PX = 0.5 * FINGER_PX
# Blunt corners, turning by more than the normals' margin but too little to break a region at
# the finger's scale (docs/design.md): the smoothed normals at a contact just beside
# one are off the face's by up to half the turn, which the robust test does not allow for.
BLUNT_TURN_RAD = (0.05, 0.8)
# The segmentation takes the colour of most of the view for the table (README, known limits).
MOSTLY_TABLE = 0.45
FUZZ = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@st.composite
def star_polygon(draw, centre, radius):
    """A simple polygon round ``centre``: 3 to 24 vertices at jittered even angles (gaps
    under pi from 4 vertices on, so it is star-shaped) and radii of 25-100 % of ``radius``,
    edges of at least :data:`MIN_EDGE_PX` (unless it is tiny); sometimes with vertices
    repeated (zero-length edges) and edges split at their middle (collinear vertices)."""
    count = draw(st.integers(3, 24))
    jitter = draw(st.lists(st.floats(-0.45, 0.45), min_size=count, max_size=count))
    factors = draw(st.lists(st.floats(0.25, 1.0), min_size=count, max_size=count))
    angles = (np.arange(count) + np.array(jitter)) * 2.0 * math.pi / count
    polygon = np.column_stack([centre[0] + radius * np.array(factors) * np.cos(angles),
                               centre[1] + radius * np.array(factors) * np.sin(angles)])
    polygon = _without_blunt_corners(_without_short_edges(polygon))
    count = len(polygon)
    repeats = draw(st.lists(st.integers(1, 3), min_size=count, max_size=count)
                   if draw(st.booleans()) else st.just([1] * count))
    polygon = np.repeat(polygon, repeats, axis=0)
    if draw(st.booleans()):
        middles = 0.5 * (polygon + np.roll(polygon, -1, axis=0))
        polygon = np.stack([polygon, middles], axis=1).reshape(-1, 2)
    return polygon


def _without_short_edges(polygon):
    """``polygon`` without the vertices that make an edge shorter than :data:`MIN_EDGE_PX`
    (at least its first three)."""
    kept = [polygon[0]]
    for vertex in polygon[1:]:
        if np.linalg.norm(vertex - kept[-1]) >= MIN_EDGE_PX and (
                np.linalg.norm(vertex - kept[0]) >= MIN_EDGE_PX or len(kept) < 3):
            kept.append(vertex)
    return np.array(kept) if len(kept) >= 3 else polygon[:3]


def _turns(polygon):
    """Turn (rad, signed) of the outline at each vertex."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    before = np.roll(edges, 1, axis=0)
    return np.arctan2(before[:, 0] * edges[:, 1] - before[:, 1] * edges[:, 0],
                      (before * edges).sum(axis=1))


def _without_blunt_corners(polygon):
    """``polygon`` without its blunt corners (see :data:`BLUNT_TURN_RAD`): such vertices are
    removed one at a time while more than three are left."""
    while len(polygon) > 3:
        turns = np.abs(_turns(polygon))
        blunt = np.flatnonzero((turns > BLUNT_TURN_RAD[0]) & (turns < BLUNT_TURN_RAD[1]))
        if len(blunt) == 0:
            break
        polygon = np.delete(polygon, blunt[0], axis=0)
    return polygon


def inner_distance(polygon, centre):
    """Distance from ``centre`` to the nearest edge of ``polygon``."""
    starts, ends = polygon, np.roll(polygon, -1, axis=0)
    edge = ends - starts
    t = np.clip(((centre - starts) * edge).sum(axis=1) / np.maximum((edge ** 2).sum(axis=1),
                                                                     1e-12), 0.0, 1.0)
    return float(np.linalg.norm(starts + t[:, None] * edge - centre, axis=1).min())


@st.composite
def shape(draw):
    """A star polygon of 2 px to 2000 px, anywhere from off the image to its middle, with at
    most one hole inside it (kept 10 % clear of its edges)."""
    centre = np.array([draw(st.floats(-150.0, 790.0)), draw(st.floats(-150.0, 630.0))])
    radius = 2.0 ** draw(st.floats(1.0, 11.0))
    outer = draw(star_polygon(centre, radius))
    holes = []
    clearance = inner_distance(outer, centre)
    if draw(st.booleans()) and clearance > 3.0:
        holes.append(draw(star_polygon(centre, 0.9 * clearance)))
    return synthetic.Shape('fuzz', outer, holes)


@st.composite
def scene(draw):
    """One or two shapes; the second, when there is one, may touch the first at a corner."""
    first = draw(shape())
    shapes = [first]
    kind = draw(st.sampled_from(['one', 'apart', 'touching']))
    if kind == 'apart':
        shapes.append(draw(shape()))
    elif kind == 'touching':
        corner = first.outer[draw(st.integers(0, len(first.outer) - 1))]
        away = corner - first.outer.mean(axis=0)
        away /= max(float(np.linalg.norm(away)), 1e-9)
        size = draw(st.floats(20.0, 150.0))
        side = np.array([-away[1], away[0]])
        triangle = np.array([corner, corner + size * away + 0.5 * size * side,
                             corner + size * away - 0.5 * size * side])
        shapes.append(synthetic.Shape('touching', triangle))
    return shapes


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


@FUZZ
@given(scene(), st.integers(0, 1000))
def test_random_polygons_give_only_valid_grasps_or_none(shapes, seed):
    assume(synthetic.coverage(shapes, 640, 480).mean() < MOSTLY_TABLE)
    result = detector.detect(synthetic.render(shapes, seed=seed), CAMERA, CONFIG)
    document = json.loads(json.dumps(result.to_document('fuzz.png'), allow_nan=False))
    assert _finite(document)
    boundary = groundtruth.Boundary.of(shapes)
    for grasp in document['grasps']:
        assert grasp['mu_min'] <= CONFIG.friction_coefficient
        assert groundtruth.grasp_problems(grasp, boundary, CONFIG.friction_coefficient,
                                          FINGER_PX) == [], grasp
    order = [(detector.GUARANTEES.index(grasp['guarantee']),
              -min(c['tolerance_m'] for c in grasp['contacts']), -grasp['score'])
             for grasp in document['grasps']]
    assert order == sorted(order)  # tier by tier, the larger tolerance first, then by score


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10),
                    st.booleans(), st.none(), st.text(max_size=3))
points = st.lists(st.one_of(st.lists(st.floats(-0.2, 0.2), min_size=2, max_size=2),
                            st.lists(numbers, max_size=3), numbers, st.dictionaries(
                                st.text(max_size=2), numbers, max_size=2)),
                  max_size=12)


@st.composite
def ring_points(draw, radius=None):
    """Mostly plausible outlines (star polygons round the origin, m), sometimes junk."""
    if draw(st.integers(0, 3)) == 0:
        return draw(st.one_of(points, numbers))
    radius = radius or 2.0 ** draw(st.floats(-12.0, 1.0))
    polygon = draw(star_polygon((0.0, 0.0), radius))
    if draw(st.booleans()):  # a vertex moved anywhere: often a self-crossing outline
        polygon[draw(st.integers(0, len(polygon) - 1))] = draw(
            st.lists(st.floats(-radius, radius), min_size=2, max_size=2))
    return polygon.tolist()


@st.composite
def spec_document(draw):
    radius = 2.0 ** draw(st.floats(-12.0, 1.0))
    document = {'name': draw(st.one_of(st.text(max_size=8), numbers)),
                'outer': draw(ring_points(radius))}
    if draw(st.booleans()):  # holes a fifth of the outline's size: often inside it
        document['holes'] = draw(st.one_of(st.lists(ring_points(0.2 * radius), max_size=2),
                                           numbers))
    for key in ('thickness_m', 'mass_kg', 'friction'):
        if draw(st.booleans()):
            document[key] = draw(st.one_of(st.floats(0.001, 0.2), numbers))
    if draw(st.booleans()):
        document['pose'] = draw(st.one_of(st.lists(numbers, max_size=4),
                                          st.lists(st.floats(-0.1, 0.1), min_size=3,
                                                   max_size=3), numbers))
    if draw(st.booleans()):
        document['standing'] = draw(st.one_of(st.booleans(), numbers))
    return document


def _area(ring) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


@pytest.fixture(scope='module')
def sim_world():
    from sim_bridge import world
    created = world.SimWorld()
    yield created
    created.close()


@FUZZ
@given(document=spec_document())
def test_random_object_specs_are_refused_with_a_reason_or_built_right(sim_world, document):
    try:
        spec = objects.spec_from_document(document)
    except ValueError as error:
        assert str(error)
        event('refused')
        return
    event('accepted')
    holes_area = sum(_area(hole) for hole in spec.holes)
    area = _area(spec.outer) - holes_area
    assert area > 0
    pieces = objects.convex_pieces(spec.outer, spec.holes)
    assert sum(_area(piece) for piece in pieces) == pytest.approx(area, rel=1e-6)
    for piece in pieces:
        assert _area(piece) > 0
        middle = piece.mean(axis=0, keepdims=True)
        assert outline.point_in_polygon(middle, spec.outer)[0]
        assert not any(outline.point_in_polygon(middle, hole)[0] for hole in spec.holes)
    sim_world.reset()
    body = sim_world.add_object(spec)
    bullet, client = sim_world.bullet, sim_world.client
    mass = sum(bullet.getDynamicsInfo(body, link, physicsClientId=client)[0]
               for link in range(-1, bullet.getNumJoints(body, physicsClientId=client)))
    assert mass == pytest.approx(spec.mass_kg, rel=1e-6)
    sim_world.step(0.5)
    position, _ = bullet.getBasePositionAndOrientation(body, physicsClientId=client)
    assert np.isfinite(position).all() and -0.05 < position[2] < 3.0


junk = st.recursive(st.none() | st.booleans() | st.floats() | st.integers(-5, 5)
                    | st.text(max_size=3),
                    lambda children: st.lists(children, max_size=3)
                    | st.dictionaries(st.text(max_size=6), children, max_size=3),
                    max_leaves=6)


def _paths(value, prefix=()):
    """Every path (tuple of keys and indices) into a JSON value, its own () first."""
    yield prefix
    items = value.items() if isinstance(value, dict) else (
        enumerate(value) if isinstance(value, list) else ())
    for key, child in items:
        yield from _paths(child, (*prefix, key))


_DELETE = object()  # a mutation that removes the key or list entry


def _replaced(value, path, new):
    if not path:
        return new
    copy = dict(value) if isinstance(value, dict) else list(value)
    if len(path) == 1 and new is _DELETE:
        del copy[path[0]]
    else:
        copy[path[0]] = _replaced(value[path[0]], path[1:], new)
    return copy


@st.composite
def mutated_candidates(draw):
    """A candidates document with a reachable grasp, one to four of its values (anything
    from a number to the whole document) replaced by random JSON or removed."""
    from test_direct import _known_grasp

    camera = world.overhead_camera()
    _, _, grasp = _known_grasp(camera, 0.02)
    document = {'schema': 'grasp_vision/candidates/1', 'objects': [
        {'id': 0, 'area_px': 900.0, 'centroid_px': grasp['contacts'][0]['point_px'],
         'contours': [{'kind': 'outer', 'points_px': [c['point_px'] for c in
                                                       grasp['contacts']]}]}],
        'grasps': [grasp, {**grasp, 'rank': 1}]}
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(document))
        path = paths[draw(st.integers(0, len(paths) - 1))]
        document = _replaced(document, path, draw(st.one_of(junk, st.just(_DELETE))))
    return {} if document is _DELETE else document


@FUZZ
@given(mutated_candidates(), st.sampled_from(('detector', 'centroid', 'antipodal')))
def test_mangled_candidate_documents_are_refused_at_the_edge_or_planned(document, source):
    from test_direct import MODEL

    from grasp_executor import baselines, direct
    from grasp_vision.candidates import Candidates, CandidatesError

    camera = world.overhead_camera()
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.6,
                 0.02)
    try:  # the one conversion into typed data: it refuses, naming the problem, or types
        candidates = Candidates.from_document(document)
    except CandidatesError as error:
        assert str(error)
        event('refused at the edge')
        return
    if source == 'detector':
        plan = direct.plan_direct(candidates, *arguments)
    else:
        plan = baselines.plan_baseline(source, candidates, *arguments)
    event('planned' if plan is not None else 'refused')
    if plan is not None:
        assert all(np.isfinite(phase.targets['palm']).all() for phase in plan.phases)
