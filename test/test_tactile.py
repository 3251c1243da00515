"""Tactile readings, their checks and what the executor infers from touch (pure, no sim)."""
import math

import numpy as np
import pytest

from grasp_executor import tactile
from grasp_executor.tactile import PadReading, PoseEstimate


def reading(name='bh_finger_1_pad', pressures=None, contact=(0.0, 0.0, 0.0), normal=1.0,
            shear=(0.0, 0.0, 0.0), in_contact=True, stamp=0.0) -> PadReading:
    return PadReading(name, name, np.zeros((4, 3)) if pressures is None else
                      np.asarray(pressures, float), np.array(contact, float), normal,
                      np.array(shear, float), in_contact, stamp)


def tripod() -> PoseEstimate:
    """Three fingers at 120 degrees closing towards the origin, contacts 3 cm out."""
    estimate = PoseEstimate(np.zeros(2))
    for k, name in enumerate(('f1', 'f2', 'f3')):
        angle = math.radians(90 + 120 * k)
        outward = np.array([math.cos(angle), math.sin(angle)])
        estimate.directions[name] = -outward
        estimate.contacts[name] = 0.03 * outward
    return estimate


def test_a_pad_touches_only_when_pressed_beyond_the_threshold():
    assert reading(normal=tactile.TOUCH_FORCE_N).touching
    assert not reading(normal=tactile.TOUCH_FORCE_N * 0.5).touching
    assert not reading(normal=5.0, in_contact=False).touching


@pytest.mark.parametrize(('pressures', 'normal', 'key'), [
    ([[math.nan, 0, 0]], 1.0, 'nan'),
    ([[-1.0, 0, 0]], 1.0, 'range'),
    ([[2e7, 0, 0]], 1.0, 'range'),
    ([[0.0, 0, 0]], -0.5, 'range'),
    ([[0.0, 0, 0]], math.inf, 'nan'),
    (np.zeros((0, 3)), 0.0, 'empty'),
])
def test_unusable_readings_are_named(pressures, normal, key):
    problem = tactile.reading_problem(reading(pressures=pressures, normal=normal))
    assert problem is not None and problem[0] == key


def test_a_sound_reading_has_no_problem():
    assert tactile.reading_problem(reading(pressures=np.full((4, 3), 300.0))) is None


def test_barrett_pads_are_named_in_joint_order():
    assert tactile.barrett_pad_names(('a', 'b', 'c')) == {
        'a': 'bh_finger_1_pad', 'b': 'bh_finger_2_pad', 'c': 'bh_finger_3_pad'}


def test_slip_needs_both_the_cone_edge_and_travel_on_the_pad():
    held = reading(contact=(0.0, 0.0, 0.0), normal=10.0)
    mu = 0.5
    edge = (0.95 * mu * 10.0, 0.0, 0.0)  # beyond SLIP_CONE_FRACTION of the cone
    moved = (0.003, 0.0, 0.0)  # beyond SLIP_TRAVEL_M
    assert tactile.slipping(held, reading(contact=moved, normal=10.0, shear=edge), mu)
    assert not tactile.slipping(held, reading(contact=moved, normal=10.0), mu)
    assert not tactile.slipping(held, reading(normal=10.0, shear=edge), mu)
    assert not tactile.slipping(held, reading(contact=moved, normal=0.0, shear=edge), mu)


def test_one_touch_moves_the_hand_along_that_finger_only():
    estimate = tripod()
    # f1 closes along -y; touching 6 mm early says the object came 6 mm towards it (+y).
    estimate.measure('f1', -0.006, np.zeros(3))
    tx, ty, theta = estimate.solve()
    assert (tx, ty) == pytest.approx((0.0, 0.006), abs=2e-4)
    assert theta == pytest.approx(0.0, abs=1e-6)  # f1's line passes through the centre


def test_three_touches_recover_a_shift():
    estimate = tripod()
    shift = np.array([0.004, -0.007])
    for name in ('f1', 'f2', 'f3'):  # each surface moved by d . shift along its line
        estimate.measure(name, float(estimate.directions[name] @ shift), np.zeros(3))
    np.testing.assert_allclose(estimate.solve(), [0.004, -0.007, 0.0], atol=1e-6)


def test_a_measurement_after_a_correction_counts_what_the_hand_moved():
    estimate = tripod()
    # The hand already moved 5 mm along +y; f1 still touches 1 mm early: the object is 6 mm off.
    estimate.measure('f1', -0.001, np.array([0.0, 0.005, 0.0]))
    assert estimate.solve()[1] == pytest.approx(0.006, abs=2e-4)


def test_a_turn_shows_on_lines_that_miss_the_centre():
    estimate = PoseEstimate(np.zeros(2))
    # three fingers closing along x and y lines 2 cm off the centre: a turn moves them all
    for name, direction, contact in (('a', (1.0, 0.0), (-0.03, 0.02)),
                                     ('b', (-1.0, 0.0), (0.03, -0.02)),
                                     ('c', (0.0, 1.0), (0.0, -0.03))):
        estimate.directions[name] = np.array(direction)
        estimate.contacts[name] = np.array(contact)
    true = np.array([0.002, -0.003, 0.2])
    for name in 'abc':
        lever = estimate.contacts[name]
        moved = true[:2] + true[2] * np.array([-lever[1], lever[0]])
        estimate.measure(name, float(estimate.directions[name] @ moved), np.zeros(3))
    tx, ty, theta = estimate.solve()
    # a and b see the turn alike (lever 0.02 m each, -0.25 in units of the rotation radius)
    # and the shift oppositely; the prior against a turn shrinks it by L / (L + prior), L
    # the sum of the squared levers: 2 * 0.25 ** 2.
    lever = 2 * (0.02 / tactile.ROTATION_RADIUS_M) ** 2
    assert theta == pytest.approx(0.2 * lever / (lever + tactile.TURN_PRIOR), rel=1e-6)
    assert (tx, ty) == pytest.approx((0.002, -0.003), abs=1e-9)
    estimate.turn = False
    assert estimate.solve()[2] == 0.0


def test_travel_weighs_a_turn_by_the_rotation_radius():
    assert tactile.travel(np.array([0.003, 0.004, 0.0])) == pytest.approx(0.005)
    assert tactile.travel(np.array([0.0, 0.0, 0.1])) == pytest.approx(
        0.1 * tactile.ROTATION_RADIUS_M)


BOX = np.array([[-0.03, -0.02], [0.03, -0.02], [0.03, 0.02], [-0.03, 0.02]])  # 6 x 4 cm
RADIUS = 0.01  # a fingertip's radius


def moved(points, pose, centre=(0.0, 0.0)):
    """Points of the planned frame where the object moved by ``pose`` (about ``centre``)
    puts them."""
    centre = np.asarray(centre, float)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (np.asarray(points, float) - centre) @ np.array([[c, s], [-s, c]]) + centre + \
        np.asarray(pose[:2])


def test_the_distance_field_is_signed_and_in_metres():
    estimate = tactile.ShapeEstimate(np.zeros(2), [BOX])
    # the centre 2 cm inside, a point 1 cm beyond the right side, one on the top side; the
    # raster's half-millimetre cells put each within a cell
    distances = estimate.distance(np.array([[0.0, 0.0], [0.04, 0.0], [0.0, 0.02]]))
    np.testing.assert_allclose(distances, [-0.02, 0.01, 0.0], atol=tactile.SDF_CELL_M)
    far = estimate.distance(np.array([[1.0, 1.0]]))[0]
    assert far >= tactile.SDF_MARGIN_M


def test_a_hole_is_outside_the_material():
    hole = 0.5 * BOX[::-1]  # 3 x 2 cm, clockwise
    estimate = tactile.ShapeEstimate(np.zeros(2), [BOX, hole])
    # the centre lies 1 cm from the hole's edge, outside the material
    assert estimate.distance(np.zeros((1, 2)))[0] == pytest.approx(0.01, abs=tactile.SDF_CELL_M)


def box_touches(pose):
    """Fingertip centres a radius off the moved box: two on its bottom side, one on its left
    side (these fix a shift and a turn)."""
    # points on the planned box's sides, and the outward normals there
    sides = [((-0.02, -0.02), (0.0, -1.0)), ((0.02, -0.02), (0.0, -1.0)),
             ((-0.03, 0.0), (-1.0, 0.0))]
    touches = []
    for point, normal in sides:
        c, s = math.cos(pose[2]), math.sin(pose[2])
        turned = np.array([[c, -s], [s, c]]) @ np.array(normal)
        touches.append(moved([point], pose)[0] + RADIUS * turned)
    return touches


def test_three_touches_on_a_box_recover_its_shift_and_turn():
    pose = np.array([0.006, -0.004, 0.25])
    estimate = tactile.ShapeEstimate(np.zeros(2), [BOX])
    for centre in box_touches(pose):
        estimate.touched.append((centre[None], RADIUS))
    found = estimate.solve()
    assert estimate.misfit(found[None])[0] == pytest.approx(0.0, abs=0.5)
    # Each touch may lie its tolerance off: the two on the bottom, 4 cm apart, leave the
    # turn open by 2 x 2 mm / 4 cm, and the prior takes the smallest turn in that band
    # (less a grid step).
    slack = 2 * tactile.TOUCH_TOLERANCE_M / 0.04
    assert pose[2] - slack - tactile.SEARCH_TURN_STEP_RAD <= found[2] <= pose[2] + 0.01
    assert np.hypot(*(found[:2] - pose[:2])) < 0.004


def test_touches_where_the_plan_put_them_break_nothing_and_move_nothing():
    estimate = tactile.ShapeEstimate(np.zeros(2), [BOX])
    for centre in box_touches(np.zeros(3)):
        estimate.touched.append((centre[None], RADIUS))
    assert estimate.misfit(np.zeros((1, 3)))[0] == 0.0
    np.testing.assert_allclose(estimate.solve(), 0.0, atol=1e-9)


def test_a_sweep_through_empty_space_pushes_the_object_off_it():
    # A tip swept along y = 0 from x = -0.06 to x = -0.02 without touching: the box's left
    # side (at x = -0.03 as planned) is at least a radius beyond the sweep's end.
    estimate = tactile.ShapeEstimate(np.zeros(2), [BOX])
    sweep = np.column_stack([np.linspace(-0.06, -0.02, 21), np.zeros(21)])
    estimate.clear.append((sweep, RADIUS))
    assert estimate.misfit(np.zeros((1, 3)))[0] > 0.0
    tx, ty, theta = estimate.solve()
    # the least displacement that clears the sweep: the left side to x = -0.02 + r - 1 mm
    # (the sweep's tolerance), or the box moved off the line sideways by as much (y
    # beyond 2 cm + r): the former is smaller
    assert tx == pytest.approx(0.02 - tactile.SWEEP_TOLERANCE_M, abs=0.0015)
    assert abs(ty) < 0.002 and abs(theta) < 0.05


def test_a_landing_puts_the_object_under_the_fingertip():
    estimate = tactile.ShapeEstimate(np.zeros(2), [BOX])
    # a tip came down at x = 0.05 (2 cm beyond the box's right side): the box reaches it
    foot = np.array([[0.05 + a, b] for a in (-RADIUS, 0.0, RADIUS) for b in (-RADIUS, 0.0,
                                                                             RADIUS)])
    estimate.landed.append(foot)
    tx, ty, _ = estimate.solve()
    assert tx == pytest.approx(0.01, abs=0.0015)  # the nearest footprint point over the box
    assert abs(ty) < 0.002


def test_a_turn_about_the_centre_moves_points_as_the_palm_turns():
    centre = np.array([0.05, -0.02])
    estimate = tactile.ShapeEstimate(centre, [BOX])
    pose = np.array([0.002, 0.001, 0.2])
    points = np.array([[0.0213, 0.0037], [-0.0171, 0.0289]])
    # a point of the moved object read back: its planned point's distance (to a cell)
    np.testing.assert_allclose(estimate._distances(pose[None], moved(points, pose, centre))[0],
                               estimate.distance(points), atol=tactile.SDF_CELL_M)
    # and not the distance of the point where it lies without the turn (2 cm off)
    assert abs(estimate._distances(np.zeros((1, 3)), moved(points, pose, centre))[0, 1]
               - estimate.distance(points)[1]) > 0.003


def test_a_correction_turns_a_tilted_palm_as_one_body():
    from grasp_executor.executor import corrected
    palm = (0.1, 0.2, 0.3, 0.4, 0.1, 0.0)  # tilted about world x
    turned = corrected(palm, np.array([0.01, -0.02, math.pi / 2]))
    np.testing.assert_allclose(turned, (0.11, 0.18, 0.3, 0.4 + math.pi / 2, 0.0, 0.1),
                               atol=1e-12)
    assert corrected((0.0, 0.0, 0.3, 0.0), np.array([0.0, 0.0, 0.1]))[3] == 0.1


def test_only_a_finger_the_correction_drives_towards_the_object_opens_by_it():
    from grasp_executor import executor
    geometry = {'centre': [0.0, 0.0], 'directions': {'a': [1.0, 0.0], 'b': [-1.0, 0.0]},
                'contacts': {'a': [-0.03, 0.0], 'b': [0.03, 0.0]},
                'angles': {'a': 0.5, 'b': 0.5}}
    touch = executor.Touch(lambda: None, {'a': 'pa', 'b': 'pb'}, lambda q: 0.1 * q, (0.0, 2.0))
    sensing = executor._Sensing(touch, geometry)
    sensing.correction = np.array([0.01, 0.0, 0.0])
    openings = sensing.openings({'a': 0.5, 'b': 0.5}, np.zeros(3))
    # a closes along +x: the palm moving 1 cm along +x drives its tip 1 cm towards the
    # object; at 0.1 m of reach per radian it opens (10 + 3 mm margin) / 0.1 m
    assert openings['a'] == pytest.approx((0.01 + executor.OPENING_MARGIN_M) / 0.1)
    assert openings['b'] == executor.BACK_OFF_RAD  # moved away from the object
    # a turn about the centre moves a's contact (3 cm to -x) along -y: across its line
    sensing.correction = np.array([0.0, 0.0, 0.1])
    assert sensing.openings({'a': 0.5}, np.zeros(3))['a'] == executor.BACK_OFF_RAD
