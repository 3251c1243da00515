"""Paper B's capture core: decision, m_b, gamma, phases and plan_capture (hand-derived)."""
import json
import math
import pathlib

import cv2
import numpy as np
import pytest

from grasp_executor import capture, hands, standing
from grasp_executor.hands import load_finger_units
from sim_bridge import plan_capture

UNITS = load_finger_units(hands.default_hand_config('finger_units'))

SCALENE = capture.Triangle(np.array([0.03, 0.09]), np.array([0.0, 0.0]), np.array([0.1, 0.0]),
                           np.array([0.13 / 3, 0.03]))


def isosceles(top_deg, height=0.08):
    half = height * math.tan(math.radians(top_deg) / 2)
    return capture.Triangle(np.array([0.0, height]), np.array([-half, 0.0]),
                            np.array([half, 0.0]), np.array([0.0, height / 3]))


@pytest.mark.parametrize('mu', [0.1, 0.3, 0.5, 0.8])
@pytest.mark.parametrize('top_deg', [10, 20, 30, 40, 50, 60, 70, 80, 89])
def test_direct_exactly_when_the_top_angle_is_within_twice_the_friction_angle(mu, top_deg):
    expected = 'direct' if math.radians(top_deg) <= 2 * math.atan(mu) else 'capture'
    assert capture.choose_strategy(isosceles(top_deg).top_angle, mu) == expected
    assert plan(isosceles(top_deg), mu)[0] == expected


def plan(triangle, mu, mass=0.1):
    return standing.plan_standing(triangle, mass, mu, UNITS.tip_radius, 0.0, 0.04,
                                  UNITS.max_effort)


def test_top_angle_and_pivot_of_a_scalene_triangle():
    # a = (0.03, 0.09), b = (0, 0), c = (0.1, 0): cos psi = 0.006 / (0.09487 * 0.11402)
    assert math.degrees(SCALENE.top_angle) == pytest.approx(56.31, abs=0.01)
    assert SCALENE.pivot_is_left  # g at x = 0.0433, left of the base midpoint 0.05


def test_m_b_and_gamma_against_hand_computed_values():
    # gamma = atan2(0.0433, 0.03); m_b = 0.09 F - 0.0433 m g for a horizontal push -F at a
    assert math.degrees(capture.span_margin(SCALENE.left, SCALENE.g, True)) == pytest.approx(
        55.30, abs=0.01)
    m_b = capture.moment_about_pivot(SCALENE.a, SCALENE.left, SCALENE.g, np.array([-1.0, 0.0]),
                                     0.1)
    assert m_b == pytest.approx(0.09 - 0.13 / 3 * 0.1 * 9.81, abs=1e-9)
    threshold = 0.13 / 3 * 0.1 * 9.81 / 0.09  # F at which m_b changes sign
    for force, sign in ((threshold * 0.99, -1), (threshold * 1.01, 1)):
        value = capture.moment_about_pivot(SCALENE.a, SCALENE.left, SCALENE.g,
                                           np.array([-force, 0.0]), 0.1)
        assert np.sign(value) == sign


def test_push_along_the_flank_normal_against_hand_computed_values():
    # s2 = ac = (0.07, -0.09) / 0.1140; its inward normal n = (-0.7894, -0.6140);
    # (a - b) x n = 0.03 (-0.6140) - 0.09 (-0.7894) = 0.05263; gravity's moment about b is
    # -0.04333 * 0.981 = -0.04251, so F1 needs 0.04251 / 0.05263 = 0.8078 N at the start
    stop, pushes, conditions = capture.check_capture(SCALENE, 0.1, 0.3, 0.1)
    assert pushes[0] == pytest.approx(0.8078, abs=1e-4)
    assert stop == pytest.approx(math.atan2(0.13 / 3, 0.03) - 0.1)
    mirrored = capture.Triangle(SCALENE.a * [-1, 1], SCALENE.right * [-1, 1],
                                SCALENE.left * [-1, 1], SCALENE.g * [-1, 1])
    np.testing.assert_allclose(capture.check_capture(mirrored, 0.1, 0.3, 0.1)[1], pushes)


def test_capture_plan_checks_paper_b_conditions():
    strategy, phases = plan(SCALENE, 0.3)
    assert strategy == 'capture' and [p.name for p in phases] == [
        'approach', 'tip', 'reposition', 'lean', 'place', 'lift', 'hold']
    tip = phases[1].conditions
    assert tip['m_b_positive'] and tip['gamma_positive'] and tip['epsilon_below_alpha']
    assert tip['gamma_min'] == pytest.approx(tip['epsilon'])
    assert tip['rotate_rad'] == pytest.approx(tip['gamma_start'] - tip['epsilon'])
    assert phases[3].conditions['epsilon_gt_abs_gamma_3']
    assert phases[4].conditions['fingers_above_centre_of_gravity']
    for phase in phases:
        times = [point[0] for point in phase.targets['waypoints']]
        assert times[0] > 0 and np.all(np.diff(times) > 0)
        standing.joint_trajectory(UNITS, phase)  # within the units' reach


def test_tip_phase_follows_an_arc_about_the_pivot():
    _, phases = plan(SCALENE, 0.3)
    # after the restated start (where the approach's guarded move began)
    f1 = np.array([point[1] for point in phases[1].targets['waypoints'][1:]])[:, [0, 2]]
    radii = np.linalg.norm(f1 - SCALENE.left, axis=1)
    np.testing.assert_allclose(radii, radii[0], atol=1e-9)
    # the arc starts at F1's contact: 12 mm below a on s2, the tip centre a tip radius (less
    # the push depth) outside s2, whose outward normal is (0.7894, 0.6140)
    flank = (SCALENE.right - SCALENE.a) / np.linalg.norm(SCALENE.right - SCALENE.a)
    contact = SCALENE.a + 0.012 * flank + (UNITS.tip_radius - standing.PUSH_DEPTH_M) * np.array(
        [0.7894, 0.6140])
    assert radii[0] == pytest.approx(np.linalg.norm(contact - SCALENE.left), abs=1e-4)


def test_f1_pushes_deeper_where_its_arc_grazes_the_flank():
    pivot, contact = np.zeros(2), np.array([0.0, 0.05])  # the arc leaves contact along -x
    facing = {deg: np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
              for deg in (0.0, 85.0, 90.0, 120.0)}
    # outward normal +x: the arc runs straight into s2; +y: along it; 85 deg: 5 deg into it
    assert standing.push_depth(pivot, contact, facing[0.0]) == standing.PUSH_DEPTH_M
    deepest = standing.PUSH_DEPTH_M + standing.GRAZE_DEPTH_M
    assert standing.push_depth(pivot, contact, facing[90.0]) == pytest.approx(deepest)
    assert standing.push_depth(pivot, contact, facing[120.0]) == pytest.approx(deepest)
    assert standing.push_depth(pivot, contact, facing[85.0]) == pytest.approx(
        standing.PUSH_DEPTH_M + 0.5 * standing.GRAZE_DEPTH_M)


def test_direct_pinch_force_matches_the_probe():
    # SPEC 3.4: psi 25 deg at mu 0.3 needs (m g / 2)(1 + mu t)/(mu - t) = 8.0 N (m = 0.12 kg)
    force = capture.direct_pinch_force(0.1198, math.radians(25), 0.3)
    assert force == pytest.approx(8.0, abs=0.05)
    assert capture.direct_pinch_force(0.1, math.radians(60), 0.3) == math.inf


def test_the_pivot_follows_the_centre_of_gravity():
    mirrored = capture.Triangle(np.array([0.07, 0.09]), np.array([0.0, 0.0]),
                                np.array([0.1, 0.0]), np.array([0.17 / 3, 0.03]))
    assert not mirrored.pivot_is_left
    tip = plan(mirrored, 0.3)[1][1]
    assert tip.targets['f1_side'] == 'left'  # F1 pushes from the left, tipping about right
    f1 = np.array([point[1] for point in tip.targets['waypoints'][1:]])[:, [0, 2]]
    radii = np.linalg.norm(f1 - mirrored.right, axis=1)
    np.testing.assert_allclose(radii, radii[0], atol=1e-9)


def test_outline_must_stand_on_an_edge_with_a_sharp_top():
    with pytest.raises(ValueError, match='edge'):
        capture.triangle_of_outline(np.array([[0, 0], [0.1, 0.01], [0.05, 0.08]]),
                                    np.array([0.05, 0.03]))
    with pytest.raises(ValueError, match='90'):
        capture.triangle_of_outline(np.array([[0, 0], [0.2, 0], [0.1, 0.03]]),
                                    np.array([0.1, 0.01]))


def test_plan_capture_cli(tmp_path, capsys):
    spec = tmp_path / 'prism.json'
    spec.write_text(json.dumps({'name': 'equilateral', 'outer': [[-0.04, 0], [0.04, 0],
                                                                  [0, 0.0693]],
                                'mass_kg': 0.1, 'friction': 0.3, 'standing': True}))
    assert plan_capture.main(['--object', str(spec), '--json']) == 0
    document = json.loads(capsys.readouterr().out)
    assert document['strategy'] == 'capture' and document['top_angle_deg'] == pytest.approx(
        60.0, abs=0.1)
    assert plan_capture.main(['--object', str(spec), '--mu', '0.7', '--json']) == 0
    assert json.loads(capsys.readouterr().out)['strategy'] == 'direct'
    lying = tmp_path / 'box.json'
    lying.write_text(json.dumps({'name': 'box', 'outer': [[0, 0], [0.1, 0], [0.1, 0.05],
                                                          [0, 0.05]]}))
    assert plan_capture.main(['--object', str(lying)]) == 2
    assert 'lying' in capsys.readouterr().err


@pytest.mark.parametrize('mu', [0.2, 0.3, 0.6])
def test_plan_capture_chooses_direct_exactly_up_to_twice_the_friction_angle(tmp_path, capsys,
                                                                            mu):
    boundary = math.degrees(2 * math.atan(mu))
    for top in (boundary - 1.0, boundary + 1.0, 50.0, 80.0):
        half = 0.08 * math.tan(math.radians(top) / 2)
        spec = tmp_path / 'prism.json'
        spec.write_text(json.dumps({'name': 'p', 'outer': [[-half, 0], [half, 0], [0, 0.08]],
                                    'friction': mu, 'standing': True}))
        assert plan_capture.main(['--object', str(spec), '--json']) == 0
        document = json.loads(capsys.readouterr().out)
        assert document['strategy'] == ('direct' if top <= boundary else 'capture')
        assert isinstance(document['within_reach'], bool)
        if document['strategy'] == 'capture':
            checked = document['phases'][1]['conditions']
            assert checked['m_b_positive'] and checked['gamma_positive']
            assert {'m_b_min', 'gamma_start', 'gamma_min', 'epsilon'} <= set(checked)


def test_triangle_of_an_observed_silhouette():
    rng = np.random.default_rng(3)
    corners = np.array([[-0.04, 0.0], [0.05, 0.0], [0.01, 0.07]])
    edges = [corners[k] + np.linspace(0, 1, 60, endpoint=False)[:, None]
             * (corners[(k + 1) % 3] - corners[k]) for k in range(3)]
    outline = np.vstack(edges) + rng.normal(0.0, 2e-4, (180, 2)) + [0.2, 0.013]
    triangle = capture.triangle_of_silhouette(outline)
    np.testing.assert_allclose(triangle.a, corners[2] + [0.2, 0.0], atol=2e-3)
    np.testing.assert_allclose([triangle.left[0], triangle.right[0]], [0.16, 0.25], atol=2e-3)
    assert triangle.left[1] == triangle.right[1] == 0.0  # standing on the table
    np.testing.assert_allclose(triangle.g, corners.mean(axis=0) + [0.2, 0.0], atol=1e-3)
    with pytest.raises(ValueError, match='finite'):
        capture.triangle_of_silhouette(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.05]]))
    square = np.array([[0.0, 0.0], [0.05, 0.0], [0.05, 0.05], [0.0, 0.05]])
    with pytest.raises(ValueError, match='not a pyramidal'):
        capture.triangle_of_silhouette(square)


def traced(corners: np.ndarray, pixel_m: float, shape=(100, 200)) -> np.ndarray:
    """The outline (N, 2; m, y up) findContours traces on a triangle rasterised at
    ``pixel_m`` per pixel."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round((corners * [1, -1] + [0, 0.09]) / pixel_m * 16).astype(
        np.int32)], 255, shift=4)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return contours[0].reshape(-1, 2).astype(float) * pixel_m * [1, -1]


def test_a_wide_prism_seen_by_the_side_camera_keeps_its_base_on_the_table():
    """The silhouette (metres on the contour plane) of a 14.7 cm by 8.3 cm prism, psi 83
    degrees, 5.7 mm off centre, as the node had it in a run_trials scene: OpenCV's
    least-area enclosing triangle came out tipped on its side, with a 99 degree top."""
    with open(pathlib.Path(__file__).parent / 'data' / 'prism83_side_silhouette.json',
              encoding='utf-8') as stream:
        observed = json.load(stream)
    triangle = capture.triangle_of_silhouette(np.array(observed['points_m']),
                                              pixel_m=observed['pixel_m'])
    assert math.degrees(triangle.top_angle) == pytest.approx(83.0, abs=1.5)
    assert triangle.right[0] - triangle.left[0] == pytest.approx(0.147, abs=0.003)
    assert triangle.a[1] == pytest.approx(0.083, abs=0.003)


def test_a_thin_wedge_traced_through_pixel_centres_is_pyramidal():
    """A 16 mm by 81 mm wedge at 1 mm per pixel: the hull of its pixels is blunt at the top,
    so the least enclosing triangle is 12 % larger than the traced area, unless the fill
    counts the half-pixel strip along the outline that the image cannot resolve."""
    pixel_m = 0.001
    corners = np.array([[-0.008, 0.0], [0.008, 0.0], [0.003, 0.081]]) + [0.02, 0.0]
    outline = traced(corners, pixel_m)
    with pytest.raises(ValueError, match='not a pyramidal'):
        capture.triangle_of_silhouette(outline)
    triangle = capture.triangle_of_silhouette(outline, pixel_m=pixel_m)
    assert math.degrees(triangle.top_angle) == pytest.approx(11.3, abs=1.5)


def test_pinch_contacts_lie_on_a_chord_across_the_top_angle_bisector():
    upright = isosceles(2 * math.degrees(math.atan(0.125)))  # base +-1 cm, 8 cm high
    np.testing.assert_allclose(standing.pinch_contacts(upright),
                               [[0.01 / 3, 0.16 / 3], [-0.01 / 3, 0.16 / 3]], atol=1e-9)
    leaning = capture.Triangle(np.array([0.0, 0.08]), np.array([-0.01, 0.0]),
                               np.array([0.02, 0.0]), np.array([0.01 / 3, 0.08 / 3]))
    right, left = standing.pinch_contacts(leaning)
    chord = (left - right) / np.linalg.norm(left - right)
    for contact, corner in ((right, leaning.right), (left, leaning.left)):
        flank = (corner - leaning.a) / np.linalg.norm(corner - leaning.a)
        assert abs(capture.cross(contact - leaning.a, flank)) < 1e-12  # on its flank
        # the squeeze along the chord meets each flank at 90 - psi/2 degrees
        assert math.degrees(math.acos(abs(chord @ flank))) == pytest.approx(
            90.0 - 0.5 * math.degrees(leaning.top_angle), abs=1e-9)
    assert 0.5 * (right[1] + left[1]) == pytest.approx(0.08 / 3 + 0.5 * (0.08 - 0.08 / 3))
