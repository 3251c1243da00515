"""Finger adaptation criterion: regions on known shapes (SPEC 3.1)."""
import numpy as np

from grasp_vision import contours, regions, segmentation, synthetic

LIBRARY = synthetic.shape_library()
LIMIT_PX = 25.0 * 0.5 / 600  # curvature_threshold 25 1/m at 0.5 m, fx 600
MIN_LENGTH_PX = 0.028 / (0.5 / 600)


def regions_of(shape, end_growth_px=0):
    image = synthetic.render([shape.moved(np.array([320.0, 240.0]), 0.4)], seed=5)
    seg = segmentation.segment(image, 0.2, 0.3, 400)
    found = contours.object_contours(seg, 0, 6.0, 576)
    return found, [r for k, c in enumerate(found)
                   for r in regions.find_regions(c, k, LIMIT_PX, MIN_LENGTH_PX, end_growth_px)]


def test_rectangle_has_one_region_per_side_ending_before_the_corners():
    found, result = regions_of(LIBRARY['rectangle'])
    assert len(result) == 4
    lengths = sorted(r.length for r in result)
    assert 130 < lengths[-1] < 170 and 60 < lengths[0] < 100


def test_fine_normals_bring_a_sides_region_ends_nearer_its_corners():
    """At the 6 px scale a 90-degree corner reads as curved up to about 9 px from it (the
    threshold at 1.5 scales); the 2 px normals stay on the edge's to about 4 px from it."""
    found, coarse = regions_of(LIBRARY['rectangle'])
    _, grown = regions_of(LIBRARY['rectangle'], end_growth_px=12)
    assert len(grown) == 4
    points = found[0].points
    corners = LIBRARY['rectangle'].moved(np.array([320.0, 240.0]), 0.4).outer
    for before, after in zip(sorted(coarse, key=lambda r: r.start),
                             sorted(grown, key=lambda r: r.start), strict=True):
        assert 6 <= after.length - before.length <= 24
        ends = points[[after.start, (after.start + after.length - 1) % len(points)]]
        nearest = np.linalg.norm(ends[:, None] - corners[None], axis=-1).min(axis=1)
        assert (nearest > 2.0).all() and (nearest < 8.0).all()


def test_curved_regions_barely_grow_at_their_ends():
    _, coarse = regions_of(LIBRARY['ellipse'])
    _, grown = regions_of(LIBRARY['ellipse'], end_growth_px=12)
    growth = sum(r.length for r in grown) - sum(r.length for r in coarse)
    assert coarse and growth <= 4 * len(coarse)


def test_disk_too_curved_for_the_threshold_has_no_region():
    _, result = regions_of(LIBRARY['disk_small'])  # radius 30 px = 2.5 cm: 40 1/m
    assert result == []


def test_large_disk_is_one_closed_region():
    found, result = regions_of(LIBRARY['disk_large'])  # radius 80 px = 6.7 cm: 15 1/m
    assert len(result) == 1 and result[0].length == len(found[0].points)


def test_ring_has_regions_on_the_outer_contour_and_on_the_hole():
    _, result = regions_of(LIBRARY['ring'])
    assert sorted(r.contour for r in result) == [0, 1]


def test_windows_tile_a_region_symmetrically_about_its_centre():
    region = regions.Region(0, 0, 120)
    starts = regions.window_starts(region, 30, closed_loop=False)
    assert starts == [0, 15, 45, 75, 90]
    assert regions.window_starts(regions.Region(0, 0, 100), 30, closed_loop=False) == [5, 35, 65]
    assert all(b - a >= 15 for a, b in zip(starts, starts[1:], strict=False))


def test_windows_at_half_a_pitch_keep_their_ends_half_a_pitch_apart():
    assert regions.window_starts(regions.Region(0, 0, 100), 30, False, 15) == [5, 20, 35, 50, 65]
    assert regions.window_starts(regions.Region(0, 0, 120), 30, True, 15) == list(
        range(0, 120 - 7, 15))


def test_contacts_are_sampled_over_the_middle_of_each_window():
    found, result = regions_of(LIBRARY['rectangle'])
    windows = regions.build_windows(found, result, 34.0, contact_px=24.0)
    whole = regions.build_windows(found, result, 34.0)
    np.testing.assert_array_equal(windows.start, whole.start)
    contact = np.linalg.norm(windows.points[:, -1] - windows.points[:, 0], axis=-1)
    window = np.linalg.norm(whole.points[:, -1] - whole.points[:, 0], axis=-1)
    assert np.all(np.abs(contact - 24.0) < 1.5) and np.all(np.abs(window - 33.0) < 1.5)
    middles = 0.5 * (windows.points[:, -1] + windows.points[:, 0])
    assert np.all(np.linalg.norm(middles - 0.5 * (whole.points[:, -1] + whole.points[:, 0]),
                                 axis=-1) < 1.5)
