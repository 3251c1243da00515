"""The hand's own grasp search (grasp_executor.hand_search): found where a three-finger grasp
exists on small features, refused where none does, and robust as stated, checked against the
exact polygons (not the search's own resampling)."""
import math
import pathlib
from collections import Counter

import numpy as np
import pytest

from grasp_executor import direct, hand_search, hands
from grasp_executor.configuration import SearchStoppedError, closing_lines
from grasp_vision.candidates import Candidates
from grasp_vision.force_closure import is_force_closure

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))


def rectangle(width, height, centre=(0.0, 0.0)):
    x, y = width / 2, height / 2
    return np.array([[-x, -y], [x, -y], [x, y], [-x, y]]) + centre


def cross(arm_length, stroke):
    """A plus sign: two bars ``arm_length`` long and ``stroke`` wide, counter-clockwise."""
    a, s = arm_length / 2, stroke / 2
    return np.array([[s, -a], [s, -s], [a, -s], [a, s], [s, s], [s, a], [-s, a], [-s, s],
                     [-a, s], [-a, -s], [-s, -s], [-s, -a]])


def exact_normal(polygon, point):
    """Inward normal of the counter-clockwise polygon's edge nearest ``point``, and the
    point's arc position along the outline."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    t = np.clip(((point - a) * edge).sum(axis=1) / (edge * edge).sum(axis=1), 0.0, 1.0)
    distance = np.linalg.norm(a + t[:, None] * edge - point, axis=1)
    k = int(np.argmin(distance))
    unit = edge[k] / np.linalg.norm(edge[k])
    return np.array([-unit[1], unit[0]]), k, t[k]


def walk(polygon, k, t, shift):
    """The point ``shift`` (m, signed) along the counter-clockwise outline from parameter
    ``t`` of edge ``k``, and the inward normal there."""
    lengths = np.linalg.norm(np.roll(polygon, -1, axis=0) - polygon, axis=1)
    position = lengths[:k].sum() + t * lengths[k] + shift
    position %= lengths.sum()
    k = int(np.searchsorted(np.cumsum(lengths), position, side='right'))
    start = position - lengths[:k].sum()
    edge = np.roll(polygon, -1, axis=0)[k] - polygon[k]
    unit = edge / lengths[k]
    return polygon[k] + start * unit, np.array([-unit[1], unit[0]])


def assert_robust(polygon, grasp):
    """Every choice of each contact at -t, 0, +t along the exact outline (t the stated
    tolerance, less the resampling's spacing) is force-closure at the stated mu_min (plus
    the search's normal margin, which it leaves for the normals' error)."""
    contacts = grasp.configuration.points
    shift = max(grasp.tolerance_m - hand_search.SPACING_M, 0.0)
    options = []
    for point in contacts:
        _, k, t = exact_normal(polygon, point)
        options.append([walk(polygon, k, t, s) for s in (-shift, 0.0, shift)])
    mu = math.tan(math.atan(grasp.mu_min) + hand_search.NORMAL_MARGIN_RAD)
    for a in options[0]:
        for b in options[1]:
            for c in options[2]:
                points = np.array([a[0], b[0], c[0]])
                normals = np.array([a[1], b[1], c[1]])
                assert is_force_closure(points, normals, mu)


@pytest.mark.parametrize('polygon', [
    cross(0.10, 0.03),  # a 10 cm cross of 3 cm strokes: no finger-sized robust region
    rectangle(0.05, 0.015),  # a 5 x 1.5 cm stick
    rectangle(0.09, 0.06),
], ids=['cross', 'stick', 'box'])
def test_grasps_of_small_features_are_found_and_robust_as_stated(polygon):
    with pytest.raises(SearchStoppedError):  # a stopped search ends before any solve
        hand_search.search_hand_grasp(MODEL, [polygon], 0.6, stop=lambda: True)
    grasp = hand_search.search_hand_grasp(MODEL, [polygon], 0.6, polygon.mean(axis=0),
                                          veto=lambda c: direct.finger_collision(
                                              MODEL, c, [polygon]))
    assert grasp is not None
    assert grasp.tolerance_m in hand_search.TOLERANCES_M
    assert grasp.mu_min < 0.6
    assert_robust(polygon, grasp)
    found = grasp.configuration
    assert direct.finger_collision(MODEL, found, [polygon]) is None
    # each contact on its finger's closing line, pushing into the material
    starts, directions = closing_lines(MODEL, found.palm, found.spread)
    for contact, finger in enumerate(found.fingers):
        offset = found.points[contact] - starts[finger]
        assert abs(directions[finger][0] * offset[1] - directions[finger][1] * offset[0]) \
            < 0.002
        normal, _, _ = exact_normal(polygon, found.points[contact])
        assert directions[finger] @ normal > math.cos(math.atan(0.6))
    tips = found.points - MODEL.link_width / 2 * directions[list(found.fingers)]
    for i, j in ((0, 1), (0, 2), (1, 2)):
        assert np.linalg.norm(tips[i] - tips[j]) >= MODEL.link_width


def test_an_object_beyond_the_span_has_no_grasp():
    big = rectangle(0.30, 0.30)
    assert hand_search.search_hand_grasp(MODEL, [big], 0.6) is None


def test_no_friction_no_grasp():
    assert hand_search.search_hand_grasp(MODEL, [rectangle(0.06, 0.04)], 0.03) is None


def test_resampled_normals_point_into_the_material():
    outer = rectangle(0.06, 0.06)[::-1]  # clockwise on purpose
    hole = rectangle(0.02, 0.02)
    outline = hand_search.resample([outer, hole])
    inside_outer = outline.points + 0.001 * outline.normals
    for point, ring in zip(inside_outer, outline.ring, strict=True):
        in_outer = np.all(np.abs(point) < 0.03)
        in_hole = np.all(np.abs(point) < 0.01)
        assert in_outer and not in_hole, (point, ring)
    assert set(outline.ring.tolist()) == {0, 1}
    assert outline.sizes.sum() == len(outline.points)


def test_rays_enter_the_material_where_the_face_is():
    outline = hand_search.resample([rectangle(0.04, 0.04)])
    starts = np.array([[-0.1, 0.0], [-0.1, 0.0], [0.0, 0.1]])
    directions = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])
    distance, edge = hand_search.first_entries(starts, directions, outline, np.zeros(3))
    assert distance[0] == pytest.approx(0.08, abs=1e-9)
    assert edge[1] == -1 and np.isinf(distance[1])  # pointing away: nothing entered
    assert distance[2] == pytest.approx(0.08, abs=1e-9)
    # beyond the least distance the near face does not count, and the far face is an exit
    distance, edge = hand_search.first_entries(starts[:1], directions[:1], outline,
                                               np.array([0.09]))
    assert edge[0] == -1


def test_the_plan_falls_back_to_the_hand_search_and_says_so():
    """A document whose only triplet is out of reach, with the object's contour: the plan
    comes from the hand search, and the rejection is counted."""
    k = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    position, rotation = np.array([0.0, 0.0, 0.6]), np.diag([1.0, -1.0, -1.0])
    height = 0.02
    depth = position[2] - height
    polygon = cross(0.10, 0.03)
    pixels = polygon * [1.0, -1.0] * (500.0 / depth) + [320.0, 240.0]
    far = [[100.0, 100.0], [600.0, 100.0], [350.0, 470.0]]
    contacts = [{'point_px': p, 'direction': [0.0, 1.0], 'region_px': [p, p]} for p in far]
    # (a grasp of the detector's beyond the hand's reach)
    document = {
        'objects': [{'id': 0, 'area_px': 1000.0, 'centroid_px': [320.0, 240.0],
                     'contours': [{'kind': 'outer', 'points_px': pixels.tolist()}]}],
        'grasps': [{'rank': 0, 'object_id': 0, 'kind': 'squeeze', 'score': 0.5,
                    'mu_min': 0.3, 'guarantee': 'region', 'contacts': contacts}]}
    rejected = Counter()
    plan = direct.plan_direct(Candidates.from_document(document), k, position, rotation,
                              MODEL, 0.6, height, rejected=rejected)
    assert plan is not None and plan.source == 'hand search' and plan.rank == -1
    assert plan.tolerance_m in hand_search.TOLERANCES_M
    assert sum(rejected.values()) == 1
    assert direct.describe_rejections(rejected).startswith('1 ')
