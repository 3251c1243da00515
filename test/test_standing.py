"""Segmentation by height (grasp_vision/stereo.py find_standing, and detect_stereo's fusion
with the colour segments): plane disparities and plane plus parallax against hand-worked
cases, then ray-cast pairs whose boxes wear the table's own texture (only their height
tells them apart), a table filling less than half of the view, a side view."""
import math

import cv2
import numpy as np
import pytest

from grasp_vision import detector, segmentation, stereo, synthetic_stereo
from grasp_vision.camera import PinholeCamera
from grasp_vision.config import DetectorConfig

CAMERA = PinholeCamera(600.0, 600.0, 319.5, 239.5)
RIG = stereo.StereoRig(CAMERA, 0.06)


def tops(scene):
    """Per box the left pixels that see its top face."""
    points, label = synthetic_stereo.ray_cast(scene.rig.camera, scene.rotation, scene.centre,
                                              scene.table_height, scene.boxes, 640, 480)
    return [(label == k) & (np.abs(points[..., 2] - box.top) < 1e-7)
            for k, box in enumerate(scene.boxes)]


def outline(mask):
    found, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                cv2.CHAIN_APPROX_NONE)
    return np.vstack([c.reshape(-1, 2) for c in found]).astype(float)


@pytest.mark.parametrize('tilt', [0.0, 0.3])
def test_a_planes_disparities_are_those_of_its_points(tilt):
    rotation, centre = synthetic_stereo.camera_pose(tilt, 0.7, 0.6)
    normal = rotation.T @ np.array([0.0, 0.0, 1.0])  # the table's, towards the camera
    plane = stereo.Plane(normal, float(-normal @ (rotation.T @ -centre)), 0.0, 0)
    u, v = np.meshgrid([10.0, 320.0, 600.0], [20.0, 240.0, 470.0])
    for lift in (0.0, 0.03):
        a, b, c = stereo.plane_disparities(RIG, plane, lift)
        rays = CAMERA.back_project(np.column_stack([u.ravel(), v.ravel()]), 1.0)
        depth = (lift - plane.offset) / (rays @ normal)  # where each ray meets the plane
        assert a + b * u.ravel() + c * v.ravel() == pytest.approx(RIG.disparity(depth), rel=1e-9)
    if tilt == 0.0:  # facing the camera: one disparity, f B / z, everywhere
        assert (a, b, c) == pytest.approx((600.0 * 0.06 / 0.57, 0.0, 0.0), abs=1e-9)


def stripes(period: float, shift: float) -> np.ndarray:
    """A 64 x 200 grey image of vertical sine stripes moved ``shift`` px to the left."""
    u = np.arange(200.0)[None] + shift
    return np.repeat(128.0 + 60.0 * np.sin(2 * math.pi * u / period), 64, axis=0).astype(
        np.uint8)


def test_parallax_is_the_squared_departure_times_the_slope_energy():
    """The right image is the left moved by 10 px; against planes of 10, 10.2 and 10.5 px
    the mean squared difference is delta^2 times the energy, to first order."""
    left, right = stripes(16.0, 0.0), stripes(16.0, 10.0)
    pair = stereo._smoothed(left, right)
    box = (20, 8, 180, 56)
    found = {}
    for disparity in (10.0, 10.2, 10.5):
        result = stereo.parallax(pair, np.array([disparity, 0.0, 0.0]), box)
        found[disparity] = np.median(result.difference / result.energy)
    assert found[10.0] < 0.01
    assert found[10.2] == pytest.approx(0.2 ** 2, rel=0.25)
    assert found[10.5] == pytest.approx(0.5 ** 2, rel=0.25)


def test_judged_on_off_and_plain_by_the_noise():
    result = stereo.Parallax(np.array([4.0, 4.0 + 0.09 * 400 * 2, 4.5, 40.0]),
                             np.array([400.0, 400.0, 10.0, 10.0]))
    on, off = result.judged(4.0)
    # textured and matching; textured and 0.42 px off; plain and matching; plain, differing
    assert on.tolist() == [True, False, False, False]
    assert off.tolist() == [False, True, False, True]


@pytest.mark.parametrize('tilt', [0.0, 0.35])
def test_local_steps_undo_the_matchers_whole_pixel_steps(tilt):
    """Disparities rounded to whole pixels (the matcher's lock) on a tilted table, smoothed
    as standing_map smooths them, come back to the true ones on the half-size grid."""
    rotation, centre = synthetic_stereo.camera_pose(tilt, 0.3, 0.57)  # 31.6 px, off whole
    scene = synthetic_stereo.render_pair(CAMERA, 0.06, rotation, centre, 0.0, (), seed=4,
                                         noise=2.0)
    normal = rotation.T @ np.array([0.0, 0.0, 1.0])
    plane = stereo.Plane(normal, float(-normal @ (rotation.T @ -centre)), 0.0, 0)
    a, b, c = stereo.plane_disparities(RIG, plane)
    v, u = np.mgrid[0:240, 0:320].astype(np.float32)
    true = (a + b * (2 * u + 0.5) + c * (2 * v + 0.5)) / 2  # on the half-size grid
    pair = stereo._smoothed(*(cv2.resize(image, (320, 240), interpolation=cv2.INTER_AREA)
                              for image in (scene.left, scene.right)))
    start = cv2.blur(np.round(true).astype(np.float32), (5, 5))
    refined = stereo._local_steps(pair, start, stereo.LK_ROUNDS)
    inside = (slice(5, 235), slice(75, 315))  # the columns the right camera sees
    error = np.abs(refined - true)[inside]
    assert np.percentile(np.abs(start - true)[inside], 95) > 0.15
    assert np.isfinite(error).mean() > 0.95 and np.nanpercentile(error, 95) < 0.15


@pytest.mark.parametrize('seed', [0, 1, 2, 3])
def test_boxes_with_the_tables_texture_are_found_by_height(seed):
    scene = synthetic_stereo.random_pair(np.random.default_rng(seed))
    found = stereo.find_standing(scene.left, scene.right, scene.rig)
    assert found.table.offset == pytest.approx(scene.camera_height, abs=0.002)
    assert len(found.masks) == len(scene.boxes)
    for box, truth in zip(scene.boxes, tops(scene), strict=True):
        best = max(range(len(found.masks)), key=lambda k: (found.masks[k] & truth).sum())
        mask = found.masks[best]
        assert (mask & truth).sum() / (mask | truth).sum() > 0.8
        assert found.heights[best].height_m == pytest.approx(box.top - scene.table_height,
                                                             abs=0.002)
        edge = outline(truth)
        distances = np.hypot(*(outline(mask)[:, None] - edge[None]).transpose(2, 0, 1)).min(1)
        assert np.percentile(distances, 90) <= 2.5


def crowded(tilt: float, azimuth: float, shade: float):
    """Twenty 11 cm boxes 15-45 mm tall on a grid with 3 cm gaps, every other one ``shade``
    times as bright as the table: they cover more of the view than the table."""
    rotation, centre = synthetic_stereo.camera_pose(tilt, azimuth, 0.68)
    boxes = tuple(
        synthetic_stereo.Box((float(x), float(y)), (0.11, 0.11), 0.1 * ((i + j) % 3),
                             0.015 + 0.01 * ((3 * i + j) % 4), shade if (i + j) % 2 else 1.0)
        for i, x in enumerate(np.arange(-0.28, 0.29, 0.14))
        for j, y in enumerate(np.arange(-0.21, 0.22, 0.14)))
    return synthetic_stereo.render_pair(CAMERA, 0.06, rotation, centre, 0.0, boxes, seed=3,
                                        noise=2.0)


@pytest.mark.parametrize('tilt, azimuth, shade', [(0.0, 0.0, 0.5), (0.3, 1.0, 1.0)])
def test_a_table_filling_less_than_half_of_the_view(tilt, azimuth, shade):
    scene = crowded(tilt, azimuth, shade)
    assert np.logical_or.reduce(scene.masks).mean() > 0.5  # the boxes' share of the view
    found = detector.detect_stereo(scene.left, scene.right, scene.rig, DetectorConfig())
    assert -found.table.offset == pytest.approx(-scene.camera_height, abs=0.002)
    measured = 0
    for box, truth in zip(scene.boxes, tops(scene), strict=True):
        rows, cols = np.nonzero(truth)
        if len(rows) < 300 or cols.min() < 200 or rows.min() < 5 or rows.max() > 474 \
                or cols.max() > 634:
            continue  # not wholly in the view, or in the columns the right camera misses
        hits = [obj for obj in found.objects if truth[int(round(obj.centroid[1])),
                                                      int(round(obj.centroid[0]))]]
        assert len(hits) == 1 and hits[0].height is not None
        assert hits[0].height.height_m == pytest.approx(box.top, abs=0.002)
        measured += 1
    assert measured >= 8


def test_the_detector_grasps_boxes_only_their_height_shows():
    """Published contacts on boxes with the table's texture lie on their true top faces'
    outlines, within 3 px."""
    scene = synthetic_stereo.random_pair(np.random.default_rng(11))
    found = detector.detect_stereo(scene.left, scene.right, scene.rig, DetectorConfig())
    truths = tops(scene)
    assert len(found.objects) == len(scene.boxes) and found.grasps
    edges = np.vstack([outline(truth) for truth in truths])
    for grasp in found.grasps:
        for contact in grasp.contacts:
            assert np.hypot(*(edges - contact.point).T).min() < 3.0
    assert all(obj.height is not None for obj in found.objects)


def test_a_side_view_or_a_plain_pair_finds_no_table():
    plain = np.full((480, 640), 128, np.uint8)
    assert stereo.find_standing(plain, plain, RIG).table is None
    rotation, centre = synthetic_stereo.camera_pose(1.45, 0.0, 0.3)  # looking along the table
    scene = synthetic_stereo.render_pair(CAMERA, 0.06, rotation, centre, 0.0, (), seed=2)
    assert stereo.find_standing(scene.left, scene.right, scene.rig).masks == ()


def test_with_objects_keeps_colour_segments_and_adds_masks_where_free():
    image = np.full((40, 60), 100, np.uint8)
    image[5:15, 5:15] = 200
    image[25:35, 40:55] = 30
    seg = segmentation.segment(image, 0.1, 0.3, 20.0)
    assert seg.count == 2
    added = np.zeros((40, 60), bool)
    added[20:38, 10:30] = True
    overlapping = np.zeros((40, 60), bool)
    overlapping[5:15, 5:15] = True  # wholly under colour object 0
    result, kept = segmentation.with_objects(seg, [1, added, overlapping, 0])
    assert kept == [0, 1, 3] and result.count == 3
    assert ((result.labels == 1) == (seg.labels == 2)).all()
    assert ((result.labels == 3) == (seg.labels == 1)).all()
    assert result.uncoloured == frozenset({1}) and result.areas_px[1] == added.sum()
    for index in range(result.count):  # each box bounds its object's pixels exactly
        rows, cols = np.nonzero(result.labels == index + 1)
        assert tuple(result.boxes[index]) == (cols.min(), rows.min(), np.ptp(cols) + 1,
                                              np.ptp(rows) + 1)


def test_counts_on_the_maps_grid_are_the_full_size_counts():
    """``detector._counts_on``: labels counted where a grid mask holds, on the working grid
    when the two grids coincide and at full size otherwise: the same counts as the masks
    enlarged to full size (``stereo.full_size``)."""
    rng = np.random.default_rng(2)
    working = rng.integers(0, 5, (24, 32)).astype(np.int32)
    grid = rng.random((24, 32)) < 0.4
    labels = cv2.resize(working, (64, 48), interpolation=cv2.INTER_NEAREST)
    full = stereo.full_size(grid.astype(np.uint8), 2, (48, 64)) > 0
    expected = np.bincount(labels[full], minlength=5)
    assert np.array_equal(detector._counts_on(labels, working, grid, 2, 4), expected)
    # a segmentation grid other than the map's: counted at full size
    other = cv2.resize(working, (16, 12), interpolation=cv2.INTER_NEAREST)
    assert np.array_equal(detector._counts_on(labels, other, grid, 2, 4), expected)


def test_a_box_at_the_images_left_edge_is_matched_without_an_error():
    rng = np.random.default_rng(0)
    left = rng.integers(0, 255, (100, 200)).astype(np.uint8)
    right = np.roll(left, -10, axis=1)
    assert not np.isfinite(stereo.match(left, right, 64, 0, box=(0, 0, 30, 100))).any()
    whole = stereo.match(left, right, 64, 0)
    assert np.nanmedian(whole) == pytest.approx(10.0) and not np.isfinite(whole[:, :63]).any()
