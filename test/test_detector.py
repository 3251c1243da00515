"""The whole detector core on synthetic scenes with known outlines (SPEC 3.1, 3.2, 5)."""
import itertools

import numpy as np
import pytest

from grasp_vision import detector, groundtruth, synthetic, triplets
from grasp_vision.camera import PinholeCamera
from grasp_vision.config import DetectorConfig

# the synthetic scenes are seen 0.5 m away (f = 600 px) and hand-agnostic: no span limit
CONFIG = DetectorConfig(max_span_m=0.0, object_plane_depth_m=0.5)
CAMERA = PinholeCamera.default_for(640, 480)
FINGER_PX = 0.02 / (0.5 / 600)
LIBRARY = synthetic.shape_library()


def run(shapes, look=None, seed=0, config=CONFIG):
    image = synthetic.render(shapes, look=look, seed=seed)
    result = detector.detect(image, CAMERA, config)
    return result, result.to_document('scene.png')


def assert_all_valid(document, shapes, mu=0.4):
    boundary = groundtruth.Boundary.of(shapes)
    for grasp in document['grasps']:
        assert groundtruth.grasp_problems(grasp, boundary, mu, FINGER_PX) == []
        assert grasp['mu_min'] <= mu


def on_contour(points, polygon):
    distance, _ = groundtruth.Boundary.of([synthetic.Shape('p', polygon)]).nearest(points)
    return bool((distance < 2.5).all())


@pytest.mark.parametrize('angle', [0.0, 0.5, 1.3])
def test_rectangle_gets_valid_grasps(angle):
    shape = LIBRARY['rectangle'].moved(np.array([320.0, 240.0]), angle)
    result, document = run([shape], seed=int(angle * 10))
    assert len(result.objects) == 1 and document['grasps']
    assert_all_valid(document, [shape])


def test_disk_too_curved_gets_point_grasps_only():
    """No grasp region on a disk curved beyond the criterion: its grasps are point contacts,
    each verified for its stated tolerance along the outline, and valid on the true one."""
    shape = LIBRARY['disk_small'].moved(np.array([320.0, 240.0]))
    result, document = run([shape])
    assert len(result.objects) == 1 and result.objects[0].regions == []
    assert document['grasps']
    assert {g['guarantee'] for g in document['grasps']} == {'point'}
    assert_all_valid(document, [shape])
    for grasp in document['grasps']:
        for contact in grasp['contacts']:
            stretch = np.linalg.norm(np.subtract(*contact['region_px']))
            tolerance_px = contact['tolerance_m'] / (0.5 / 600)
            assert 0 < tolerance_px and stretch >= 2 * tolerance_px - 1.0


def test_ring_gets_an_expanding_grasp_inside_its_hole():
    shape = LIBRARY['ring'].moved(np.array([320.0, 240.0]))
    _, document = run([shape])
    assert_all_valid(document, [shape])
    expanding = [g for g in document['grasps'] if g['kind'] == 'expand']
    assert expanding
    for grasp in expanding:
        assert on_contour(np.array([c['point_px'] for c in grasp['contacts']]), shape.holes[0])
        focus = np.array(grasp['focus_px'])
        assert np.linalg.norm(focus - [320, 240]) < 15  # forces meet at the hole's centre


def test_frame_gets_an_expanding_grasp_on_its_hole():
    shape = LIBRARY['frame'].moved(np.array([320.0, 240.0]), 0.2)
    _, document = run([shape])
    assert_all_valid(document, [shape])
    assert any(g['kind'] == 'expand' and on_contour(
        np.array([c['point_px'] for c in g['contacts']]), shape.holes[0])
        for g in document['grasps'])


def test_lower_friction_gives_fewer_and_better_grasps():
    shape = LIBRARY['hexagon'].moved(np.array([320.0, 240.0]), 0.1)
    _, loose = run([shape])
    _, strict = run([shape], config=CONFIG.replace(friction_coefficient=0.35))
    assert loose['grasps'] and all(g['mu_min'] <= 0.35 for g in strict['grasps'])
    assert len(strict['grasps']) <= len(loose['grasps'])


def test_object_cut_by_the_border_is_not_grasped_through_the_border():
    shape = LIBRARY['frame'].moved(np.array([40.0, 240.0]))
    result, document = run([shape])
    assert result.objects[0].touches_border
    assert document['objects'][0]['touches_border'] is True
    for grasp in document['grasps']:
        for contact in grasp['contacts']:
            for u, _ in [contact['point_px']] + contact['region_px']:
                assert u > 3.0


def test_empty_table_gives_no_objects():
    result, document = run([])
    assert result.objects == [] and document['grasps'] == []


def test_document_follows_the_schema():
    shape = LIBRARY['plate_offset_hole'].moved(np.array([300.0, 250.0]), 0.3)
    result, document = run([shape])
    assert document['schema'] == 'grasp_vision/candidates/1'
    assert (document['width'], document['height']) == (640, 480)
    (obj,) = document['objects']
    assert [c['kind'] for c in obj['contours']] == ['outer', 'hole']
    assert obj['area_px'] == pytest.approx(210 * 150 - 80 * 80, rel=0.02)
    np.testing.assert_allclose(obj['centroid_px'], result.objects[0].centroid, atol=0.01)
    assert [g['rank'] for g in document['grasps']] == list(range(len(document['grasps'])))
    scores = [g['score'] for g in document['grasps']]
    assert scores == sorted(scores, reverse=True)
    for grasp in document['grasps']:
        assert grasp['kind'] in ('squeeze', 'expand', 'mixed') and len(grasp['contacts']) == 3
        for contact in grasp['contacts']:
            assert np.linalg.norm(contact['direction']) == pytest.approx(1.0, abs=1e-3)
    assert document['timing_ms']['total'] > 0


def test_random_scenes_are_mostly_graspable_and_all_grasps_valid():
    rng = np.random.default_rng(11)
    with_grasp = 0
    for _ in range(8):
        image, shapes = synthetic.random_scene(rng)
        document = detector.detect(image, CAMERA, CONFIG).to_document(None)
        assert_all_valid(document, shapes)
        with_grasp += bool(document['grasps'])
    assert with_grasp >= 5


def test_photograph_like_scenes_give_only_valid_grasps():
    rng = np.random.default_rng(21)
    with_grasp = 0
    for seed in range(6):
        _, shapes = synthetic.random_scene(rng, varied=True)
        image = synthetic.photo_like(shapes, seed=seed)
        document = detector.detect(image, CAMERA, CONFIG).to_document(None)
        assert_all_valid(document, shapes)
        with_grasp += bool(document['grasps'])
    assert with_grasp >= 4


def test_nothing_is_found_on_empty_textured_tables():
    rng = np.random.default_rng(4)
    for seed in range(4):
        assert detector.detect(synthetic.photo_like([], seed=seed), CAMERA, CONFIG).objects == []
        look = synthetic.random_appearance(rng)
        assert detector.detect(synthetic.render([], look=look, seed=seed), CAMERA,
                               CONFIG).objects == []


@pytest.mark.parametrize('value', [0, 128, 255])
def test_uniform_frames_give_no_objects_and_no_error(value):
    frame = np.full((480, 640, 3), value, np.uint8)
    assert detector.detect(frame, CAMERA, CONFIG).objects == []


def test_document_stamps_are_written_with_nine_nanosecond_digits():
    assert detector.document_stamp({'stamp': {'sec': 3, 'nanosec': 5000}}) == '3.000005000'
    for bad in ({}, {'stamp': 'now'}, {'stamp': {'sec': 1}}, None,
                {'stamp': {'sec': float('inf'), 'nanosec': 0}},  # OverflowError before
                {'stamp': {'sec': 1, 'nanosec': -5}}, {'stamp': {'sec': 1, 'nanosec': 10**9}},
                {'stamp': {'sec': True, 'nanosec': 0}}, {'stamp': {'sec': 1.5, 'nanosec': 0}}):
        assert detector.document_stamp(bad) is None


def test_a_plate_is_squeezed_across_both_its_sides():
    """Nearly every two-against-one on a rectangle closes at the normal margin alone; the
    published ones must not all cross the same pair of sides."""
    shape = synthetic.Shape('plate', synthetic.rectangle(138.0, 108.0, (320.0, 240.0)))
    _, document = run([shape])
    assert_all_valid(document, [shape])
    across = set()
    for grasp in document['grasps']:
        points = np.array([c['point_px'] for c in grasp['contacts']]) - [320.0, 240.0]
        on_long_sides = np.abs(np.abs(points[:, 1]) - 54.0) < 3.0
        across.add('height' if on_long_sides.all() else
                   'width' if not on_long_sides.any() else 'mixed')
    assert {'height', 'width'} <= across


def test_published_grasps_of_an_l_are_distinct():
    """Many triplets of an L tie on friction, shifted a few millimetres along the same edges;
    the published ones must offer different grasps (a hand reaches few of them)."""
    shape = LIBRARY['letter_l'].moved(np.array([320.0, 240.0]), 0.3)
    _, document = run([shape])
    assert len(document['grasps']) >= 5
    assert_all_valid(document, [shape])
    contacts = [np.array([c['point_px'] for c in g['contacts']]) for g in document['grasps']]
    separation = CONFIG.min_region_length_m / (0.5 / 600) * triplets.DISTINCT_FRACTION
    for i, first in enumerate(contacts):
        for second in contacts[i + 1:]:
            gaps = [np.linalg.norm(first[list(order)] - second, axis=1).max()
                    for order in itertools.permutations(range(3))]
            assert min(gaps) >= separation - 1.0
