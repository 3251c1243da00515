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
