"""Barrett finger configuration for contact triplets (SPEC 3.3): found when built from a
known configuration, refused when impossible."""
import math
import pathlib

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from grasp_executor import configuration, hands
from grasp_vision.force_closure import cross2

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))


def contacts_from(palm, spread, reach):
    """Contacts on each finger's closing line, pushing along it (a known configuration)."""
    starts, directions = configuration.closing_lines(MODEL, palm, spread)
    return starts + np.asarray(reach)[:, None] * directions, directions


@pytest.mark.parametrize('palm, spread, reach', [
    ((0.1, -0.05, 0.3), 0.0, (0.05, 0.05, 0.06)),
    ((0.0, 0.2, 2.0), math.pi / 3, (0.07, 0.07, 0.07)),
    ((-0.1, 0.0, -1.0), math.pi / 2, (0.04, 0.06, 0.05))])
def test_triplets_built_from_a_known_configuration_are_reachable(palm, spread, reach):
    points, normals = contacts_from(palm, spread, reach)
    order = [2, 0, 1]  # the search must also find which finger takes which contact
    found = configuration.find_configuration(MODEL, points[order], normals[order], mu=0.4)
    assert found is not None
    starts, directions = configuration.closing_lines(MODEL, found.palm, found.spread)
    for k, finger in enumerate(found.fingers):
        offset = points[order][k] - starts[finger]
        assert abs(cross2(directions[finger], offset)) < configuration.LINE_TOLERANCE_M


def test_contacts_out_of_reach_are_refused():
    points = np.array([[-0.5, 0.0], [0.5, 0.0], [0.0, 0.6]])
    normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])
    assert configuration.find_configuration(MODEL, points, normals, mu=0.4) is None
    assert configuration.search_configuration(MODEL, points, normals, mu=0.4) == (None, 'reach')


def test_forces_outside_the_closing_directions_are_refused():
    points, normals = contacts_from((0.0, 0.0, 0.0), 0.0, (0.05, 0.05, 0.06))
    tilted = np.array([[math.cos(a), math.sin(a)] for a in (1.2, -1.2, math.pi + 1.2)])
    assert configuration.find_configuration(MODEL, points, tilted, mu=0.4) is None
    found, why = configuration.search_configuration(MODEL, points, tilted, mu=0.4)
    assert found is None and why in ('friction cone', 'reach')


def test_a_collision_veto_is_named_as_the_reason():
    points, normals = contacts_from((0.0, 0.0, 0.0), 0.0, (0.05, 0.05, 0.06))
    assert configuration.find_configuration(MODEL, points, normals, mu=0.4) is not None
    found, why = configuration.search_configuration(
        MODEL, points, normals, mu=0.4, veto=lambda c: 'collision with the object')
    assert found is None and why == 'collision with the object'


def test_the_search_from_a_known_pose_finds_that_pose():
    palm, spread = (0.02, -0.01, 0.4), 0.5
    points, normals = contacts_from(palm, spread, (0.06, 0.05, 0.06))
    found, why = configuration.configuration_near(MODEL, points, normals, 0.4,
                                                  (0.025, -0.012, 0.42), 0.45)
    assert why is None and found.fingers == (0, 1, 2)
    np.testing.assert_allclose(found.points, points, atol=configuration.LINE_TOLERANCE_M)
    apart = points.mean(axis=0) + 6.0 * (points - points.mean(axis=0))  # beyond the span
    assert configuration.configuration_near(MODEL, apart, normals, 0.4, palm,
                                            spread) == (None, 'reach')


def test_where_lines_meet_segments():
    starts = np.array([[0.0, 0.0]] * 3)
    directions = np.array([[1.0, 0.0]] * 3)
    segments = np.array([[[0.05, -0.01], [0.05, 0.03]],  # crosses at (0.05, 0)
                         [[0.02, 0.004], [0.06, 0.003]],  # misses by 3 mm at its far end
                         [[0.03, 0.0], [0.03, 0.0]]])  # a point on the line
    points, distances = configuration._on_segments(starts, directions, segments)
    np.testing.assert_allclose(points, [[0.05, 0.0], [0.06, 0.003], [0.03, 0.0]], atol=1e-12)
    np.testing.assert_allclose(distances, [0.0, 0.003, 0.0], atol=1e-12)


def test_a_line_only_has_to_cross_the_contact_region():
    points, normals = contacts_from((0.0, 0.0, 0.3), 0.5, (0.05, 0.05, 0.06))
    sideways = np.column_stack([-normals[:, 1], normals[:, 0]])
    shifted = points + 0.006 * sideways  # 6 mm off every line: beyond the line tolerance
    segments = np.stack([shifted - 0.01 * sideways, shifted + 0.01 * sideways], axis=1)
    found = configuration.find_configuration(MODEL, shifted, normals, mu=0.4,
                                             segments=segments)
    assert found is not None
    starts, directions = configuration.closing_lines(MODEL, found.palm, found.spread)
    for k, finger in enumerate(found.fingers):
        offset = found.points[k] - starts[finger]
        assert abs(cross2(directions[finger], offset)) < 1e-9  # placed on the line
        along = np.dot(found.points[k] - segments[k, 0], sideways[k])
        assert -1e-9 <= along <= 0.02 + 1e-9  # and inside its region


def test_the_levelling_tilt_turns_the_plane_through_three_points_level():
    # a plane rising 1 cm per 10 cm along x: slope atan(0.1), turned about y
    tips = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.01], [0.0, 0.1, 0.0]])
    tilt, angle = configuration.levelling_tilt(tips)
    assert angle == pytest.approx(math.atan(0.1))
    assert tilt[0] == pytest.approx(0.0, abs=1e-12)
    turned = Rotation.from_rotvec([*tilt, 0.0]).apply(tips)
    assert np.ptp(turned[:, 2]) < 1e-12
    assert configuration.levelling_tilt(tips * [1, 1, 0])[1] == pytest.approx(0.0)
    assert configuration.levelling_tilt(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 1.0]]))[1] == \
        pytest.approx(math.pi / 2)


def test_tips_at_different_heights_are_levelled_by_tilting_the_hand():
    # F3 reaching far, F1 and F2 nearly straight down: their tips differ ~1 cm in height
    points, normals = contacts_from((0.0, 0.0, 0.0), 0.2, (0.03, 0.03, 0.07))
    level = configuration.find_configuration(MODEL, points, normals, mu=0.4)
    assert level is not None and level.tilt == (0.0, 0.0)
    found = configuration.find_configuration(MODEL, points, normals, mu=0.4,
                                             max_tip_spread=0.002)
    assert found is not None
    assert 0.0 < math.hypot(*found.tilt) <= configuration.MAX_TILT_RAD
    angles = [0.0] * 3
    for contact, finger in enumerate(found.fingers):
        reach = found.reach[contact] - found.senses[contact] * MODEL.link_width / 2
        angles[finger] = brentq(lambda q, r=reach: configuration.tip_centre(MODEL, q)[0] - r,
                                0.0, 1.4)
    yaw = found.palm[2]
    flat = configuration.tip_offsets(MODEL, angles, found.spread, yaw)
    tilted = configuration.tip_offsets(MODEL, angles, found.spread, yaw, found.tilt)
    assert np.ptp(flat[:, 2]) > 0.005
    assert np.ptp(tilted[:, 2]) < 1e-5  # level up to the search's interpolated drops


def test_the_batched_least_squares_solves_each_row_within_its_bounds():
    # Row k minimises |x - targets[k]|^2 + (x0 + x1 - 1)^2 (hand-worked minimum:
    # x = t + (1 - t0 - t1) / 3 * (1, 1)); row 2's x1 is bounded above by 0.1, so its minimum
    # is on the bound, x0 then minimising (x0 - t0)^2 + (x0 + 0.1 - 1)^2: x0 = (t0 + 0.9) / 2.
    targets = np.array([[0.0, 0.0], [2.0, -1.0], [0.3, 0.6]])

    def residuals(points, rows):
        t = targets[rows]
        return np.column_stack([points - t, points.sum(axis=1) - 1.0])

    low = np.array([-np.inf, -np.inf])
    high = np.array([np.inf, np.inf])
    ends = configuration._least_squares(residuals, np.zeros((2, 2)), low, high)
    for end, t in zip(ends, targets[:2], strict=True):
        assert end == pytest.approx(t + (1.0 - t.sum()) / 3.0, abs=1e-5)
    bounded = configuration._least_squares(
        lambda points, rows: residuals(points, rows + 2), np.zeros((1, 2)), low,
        np.array([np.inf, 0.1]))[0]
    assert bounded == pytest.approx([(0.3 + 0.9) / 2, 0.1], abs=1e-5)


def test_the_batched_closing_lines_and_tilts_match_one_at_a_time():
    rng = np.random.default_rng(3)
    unknowns = rng.uniform([-0.1, -0.1, -3.0, 0.0], [0.1, 0.1, 3.0, math.pi], (5, 4))
    starts, directions = configuration._closing_lines(MODEL, unknowns)
    tips = rng.normal(size=(5, 3, 3))
    tilts, angles = configuration._levelling_tilts(tips)
    for k, row in enumerate(unknowns):
        one = configuration.closing_lines(MODEL, tuple(row[:3]), row[3])
        assert starts[k] == pytest.approx(one[0]) and directions[k] == pytest.approx(one[1])
        # The tilt turns the plane's normal upright.
        normal = np.cross(tips[k, 1] - tips[k, 0], tips[k, 2] - tips[k, 0])
        normal *= np.sign(normal[2])
        turned = Rotation.from_rotvec([*tilts[k], 0.0]).apply(normal / np.linalg.norm(normal))
        assert turned == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)
        assert angles[k] == pytest.approx(math.acos(normal[2] / np.linalg.norm(normal)))


def test_the_search_fit_is_the_closing_lines_segments_and_tilts_composed():
    """_fit (the search's inner loop, in x and y components) against the readable batch
    functions it inlines: closing lines picked by finger, where they meet their segments,
    the tip centres' plane and its levelling tilt. Random poses and spreads, every finger
    assignment, segments that some lines cross and some miss, fingers flexing and
    extending."""
    rng = np.random.default_rng(11)
    count = 60
    unknowns = rng.uniform([-0.05, -0.05, -3.0, 0.0], [0.05, 0.05, 3.0, math.pi], (count, 4))
    fingers = np.array([rng.permutation(3) for _ in range(count)])
    segments = rng.uniform(-0.08, 0.08, (3, 2, 2))
    segments[2, 1] = segments[2, 0]  # a point contact
    normals = rng.normal(size=(3, 2))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    drops = configuration._drop_table(MODEL)
    fit = configuration._fit(unknowns, MODEL, segments, normals, fingers, drops)

    starts, directions = configuration._closing_lines(MODEL, unknowns)
    rows = np.arange(count)[:, None]
    starts, directions = starts[rows, fingers], directions[rows, fingers]
    points, distance = configuration._on_segments(starts, directions, segments)
    reach = ((points - starts) * directions).sum(axis=-1)
    cosine = np.clip((directions * normals).sum(axis=-1), -1.0, 1.0)
    senses = np.where(cosine >= 0.0, 1, -1)
    centre = reach - senses * MODEL.link_width / 2
    heights = np.interp(centre, *drops)
    tips = np.concatenate([starts + centre[..., None] * directions, -heights[..., None]],
                          axis=-1)
    tilt, slope = configuration._levelling_tilts(tips)
    axis = tilt / np.where(slope > 0.0, slope, 1.0)[:, None]
    assert 0 < distance.astype(bool).sum() < distance.size  # some lines miss, some cross
    assert 0 < (senses > 0).sum() < senses.size
    np.testing.assert_allclose(fit.points, points, atol=1e-15)
    np.testing.assert_allclose(fit.distance, distance, atol=1e-15)
    np.testing.assert_allclose(fit.reach, reach, atol=1e-15)
    np.testing.assert_array_equal(fit.senses, senses)
    np.testing.assert_allclose(fit.tip, centre / (MODEL.proximal + MODEL.distal), atol=1e-15)
    np.testing.assert_allclose(fit.tip_spread, np.ptp(heights, axis=-1), atol=1e-15)
    np.testing.assert_allclose(fit.slope, slope, atol=1e-12)
    np.testing.assert_allclose(fit.tilt, tilt, atol=1e-12)
    np.testing.assert_allclose(fit.cosine, cosine, atol=1e-15)
    np.testing.assert_allclose(fit.along[..., 0], (directions * axis[:, None]).sum(axis=-1),
                               atol=1e-12)
    np.testing.assert_allclose(fit.along[..., 1], (normals * axis[:, None]).sum(axis=-1),
                               atol=1e-12)


def test_a_tilt_across_a_finger_costs_its_friction_cone_and_one_along_it_nothing():
    """_Fit.pushes: three fingers pushing along their contacts' force directions, the hand
    tilted by 0.3 rad about world x. F1 closes along y (the tilt turns its push 0.3 rad out
    of the table plane), F2 along x (the axis: its push stays horizontal), F3 at 45 degrees
    to both with its force direction 0.2 rad off its push in the table plane (by hand:
    cos = cos 0.3 cos 0.2 + (1 - cos 0.3) (k.d) (k.n), k.d = cos 45 deg, k.n = cos(45 deg
    + 0.2 rad))."""
    tilt = 0.3
    directions = np.array([[0.0, 1.0], [1.0, 0.0], [math.sqrt(0.5), math.sqrt(0.5)]])
    angle = np.array([0.0, 0.0, 0.2])
    third = math.pi / 4 + 0.2
    normals = np.array([[0.0, 1.0], [1.0, 0.0], [math.cos(third), math.sin(third)]])
    axis = np.array([1.0, 0.0])
    fit = configuration._Fit(
        points=np.zeros((1, 3, 2)), distance=np.zeros((1, 3)), reach=np.zeros((1, 3)),
        senses=np.ones((1, 3)), tip=np.zeros((1, 3)),
        tip_spread=np.array([0.01]), slope=np.array([tilt]), tilt=np.array([[tilt, 0.0]]),
        cosine=np.cos(angle)[None],
        along=np.stack([directions @ axis, normals @ axis], axis=-1)[None])
    expected_third = math.acos(math.cos(tilt) * math.cos(0.2) + (1 - math.cos(tilt))
                               * math.sqrt(0.5) * math.cos(third))
    assert fit.pushes(0.003)[0] == pytest.approx([tilt, 0.0, expected_third], abs=1e-12)
    assert expected_third > 0.2
    # Tips level within the allowance: the palm is not tilted, the pushes are as planned.
    assert fit.pushes(0.02)[0] == pytest.approx(angle, abs=1e-12)
