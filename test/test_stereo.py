"""The stereo core (grasp_vision/stereo.py) against exact synthetic disparities and a
ray-cast textured pair: a table seen by a camera tilted up to 0.35 rad, boxes on it."""
import math

import cv2
import numpy as np
import pytest

from grasp_vision import stereo, synthetic_stereo
from grasp_vision.camera import PinholeCamera

CAMERA = PinholeCamera(600.0, 600.0, 319.5, 239.5)
BASELINE = 0.06
RIG = stereo.StereoRig(CAMERA, BASELINE)


def pose(tilt: float):
    """A camera 0.6 m above the table z = 0, tilted by ``tilt`` about the world x axis."""
    return synthetic_stereo.camera_pose(tilt, math.pi / 2, 0.6)


def ray_cast(rotation, centre, boxes):
    """Depth along the optical axis (H, W) and the world point hit (H, W, 3)."""
    world, _ = synthetic_stereo.ray_cast(CAMERA, rotation, centre, 0.0, boxes, 640, 480)
    return (world - centre) @ rotation[:, 2], world


def to_optical(rotation, centre, points):
    return (points - centre) @ rotation


def footprint(box):
    """The test's boxes are axis-aligned: (x0, y0, x1, y1) of a box."""
    return (box.centre[0] - box.size[0] / 2, box.centre[1] - box.size[1] / 2,
            box.centre[0] + box.size[0] / 2, box.centre[1] + box.size[1] / 2)


BOXES = tuple(synthetic_stereo.Box(((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0), 0.0, top)
              for x0, y0, x1, y1, top in [(-0.10, -0.06, -0.04, 0.00, 0.008),
                                          (0.00, -0.08, 0.06, -0.02, 0.02),
                                          (0.02, 0.04, 0.09, 0.10, 0.06)])


def test_a_rig_from_projection_matrices_and_its_refusals():
    k = [600.0, 0.0, 319.5, 0.0, 0.0, 600.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
    right = list(k)
    right[3] = -600.0 * 0.06
    rig = stereo.StereoRig.from_projections(k, right)
    assert rig.baseline_m == pytest.approx(0.06) and rig.camera == CAMERA
    assert rig.depth(np.array([60.0, 0.0, -1.0]))[0] == pytest.approx(0.6)
    assert np.isnan(rig.depth(np.array([0.0, -1.0]))).all()
    swapped = list(k)
    swapped[3] = +36.0
    with pytest.raises(ValueError, match='must be -fx'):
        stereo.StereoRig.from_projections(k, swapped)
    with pytest.raises(ValueError, match='-fx'):
        stereo.StereoRig.from_projections(k, k)  # zero baseline
    other = list(right)
    other[0] = 640.0
    with pytest.raises(ValueError, match='not a rectified pair'):
        stereo.StereoRig.from_projections(k, other)
    lifted = list(right)
    lifted[7] = 5.0
    with pytest.raises(ValueError, match='vertically'):
        stereo.StereoRig.from_projections(k, lifted)
    with pytest.raises(ValueError, match='12 elements'):
        stereo.StereoRig.from_projections(k[:9], right)
    with pytest.raises(ValueError, match='baseline'):
        stereo.StereoRig(CAMERA, 50.0)


@pytest.mark.parametrize('tilt', [0.0, 0.2, 0.35])
def test_plane_and_heights_from_exact_disparities(tilt):
    rotation, centre = pose(tilt)
    depth, world = ray_cast(rotation, centre, BOXES)
    disparity = RIG.disparity(depth)
    v, u = np.mgrid[0:480, 0:640]
    points = RIG.points(u, v, disparity)
    np.testing.assert_allclose(points, to_optical(rotation, centre, world).reshape(-1, 3),
                               atol=1e-9)
    plane = stereo.fit_plane(points, 0.002, np.random.default_rng(0))
    up = rotation.T @ np.array([0.0, 0.0, 1.0])  # the table's normal in the optical frame
    np.testing.assert_allclose(plane.normal, up, atol=1e-6)
    assert plane.offset == pytest.approx(0.6, abs=1e-6)  # the camera's height
    assert plane.tilt_rad == pytest.approx(tilt, abs=1e-6)
    heights = plane.height(points).reshape(480, 640)
    np.testing.assert_allclose(heights, world[..., 2], atol=1e-6)
    for box in BOXES:
        (x0, y0, x1, y1), top = footprint(box), box.top
        # the box's image: every pixel whose hit lies on its footprint or its sides
        inside = ((world[..., 0] >= x0 - 1e-9) & (world[..., 0] <= x1 + 1e-9)
                  & (world[..., 1] >= y0 - 1e-9) & (world[..., 1] <= y1 + 1e-9)
                  & (world[..., 2] > 1e-6))
        found = stereo.top_height(heights[inside])
        assert found.height_m == pytest.approx(top, abs=1e-6)
        assert found.uncertainty_m < 1e-6


def test_plane_and_heights_with_noisy_disparities_and_outliers():
    rotation, centre = pose(0.3)
    depth, world = ray_cast(rotation, centre, BOXES)
    rng = np.random.default_rng(4)
    disparity = RIG.disparity(depth) + rng.normal(0.0, 0.1, depth.shape)  # 1/10 px
    wrong = rng.random(depth.shape) < 0.1  # a tenth mismatched anywhere in the range
    disparity[wrong] = rng.uniform(30.0, 90.0, wrong.sum())
    disparity[rng.random(depth.shape) < 0.1] = np.nan  # and a tenth unmatched
    v, u = np.mgrid[0:480, 0:640]
    points = RIG.points(u, v, disparity)
    plane = stereo.fit_plane(points, 0.003, np.random.default_rng(1))
    up = rotation.T @ np.array([0.0, 0.0, 1.0])
    assert math.degrees(math.acos(plane.normal @ up)) < 0.2
    assert plane.offset == pytest.approx(0.6, abs=0.001)
    heights = plane.height(points).reshape(480, 640)
    for box in BOXES:
        (x0, y0, x1, y1), top = footprint(box), box.top
        inside = ((world[..., 0] >= x0) & (world[..., 0] <= x1) & (world[..., 1] >= y0)
                  & (world[..., 1] <= y1) & (world[..., 2] > 1e-6))
        found = stereo.top_height(heights[inside])
        assert found.height_m == pytest.approx(top, abs=0.001)
        assert 0.0 < found.uncertainty_m < 0.001
        assert abs(found.height_m - top) < 4 * found.uncertainty_m + 2e-4


def test_heights_from_a_matched_textured_pair():
    """A ray-cast pair of textured surfaces through the semi-global matcher, only over the
    boxes' part of the image: the table within 2 mm and 1 degree, each top within 2 mm (the
    matcher's disparities alone, before any refinement)."""
    rotation, centre = pose(0.25)
    scene = synthetic_stereo.render_pair(CAMERA, BASELINE, rotation, centre, 0.0, BOXES,
                                         seed=9)
    window = (120, 60, 540, 420)
    disparity = stereo.match(scene.left, scene.right, max_disparity_px=96,
                             min_disparity_px=32, box=window)
    assert np.isnan(disparity[:, :window[0]]).all() and np.isnan(disparity[:window[1]]).all()
    measured = np.isfinite(disparity)
    assert measured[window[1]:window[3], window[0]:window[2]].mean() > 0.8
    v, u = np.mgrid[0:480, 0:640]
    points = RIG.points(u[measured], v[measured], disparity[measured])
    plane = stereo.fit_plane(points, 0.003, np.random.default_rng(2))
    assert math.degrees(math.acos(plane.normal @ scene.plane_normal)) < 1.0
    assert plane.offset == pytest.approx(0.6, abs=0.002)
    heights = np.full((480, 640), np.nan)
    heights[measured] = plane.height(points)
    for box, mask in zip(BOXES, scene.masks, strict=True):
        found = stereo.top_height(heights[mask])
        assert found.height_m == pytest.approx(box.top, abs=0.002), (box.top, found)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_measure_gives_the_table_and_each_thickness_to_half_a_millimetre(seed):
    """Random pairs (table 0-8 cm high, tilt up to 0.35 rad, boxes 5-60 mm thick, sensor
    noise): the camera's height above the table and every box's thickness within 0.5 mm,
    each thickness within four of its standard deviations plus 0.1 mm."""
    rng = np.random.default_rng(100 + seed)
    scene = synthetic_stereo.random_pair(rng, thickness_range=(0.005, 0.06))
    found = stereo.measure(scene.left, scene.right, scene.rig, list(scene.masks))
    assert found.plane.offset == pytest.approx(scene.camera_height, abs=0.0005)
    assert math.degrees(math.acos(found.plane.normal @ scene.plane_normal)) < 0.2
    for box, height in zip(scene.boxes, found.heights, strict=True):
        thickness = box.top - scene.table_height
        assert height.height_m == pytest.approx(thickness, abs=0.0005), (thickness, height)
        assert 0.0 < height.uncertainty_m and abs(height.height_m - thickness) < (
            4 * height.uncertainty_m + 1e-4)
    u0, v0, u1, v1 = found.box  # matched only there
    outside = np.ones((480, 640), bool)
    outside[v0:v1, u0:u1] = False
    assert np.isnan(found.disparity[outside]).all()


def test_measure_without_objects_or_texture_measures_nothing():
    rng = np.random.default_rng(3)
    scene = synthetic_stereo.random_pair(rng)
    nothing = stereo.measure(scene.left, scene.right, scene.rig, [np.zeros((480, 640), bool)])
    assert nothing.plane is None and nothing.heights == (None,) and nothing.box is None
    flat = np.full((480, 640), 128, np.uint8)  # a textureless view: nothing matches
    blank = stereo.measure(flat, flat, scene.rig, list(scene.masks))
    assert blank.plane is None and all(h is None for h in blank.heights)
    with pytest.raises(ValueError, match='depth range'):
        stereo.measure(scene.left, scene.right, scene.rig, list(scene.masks),
                       depth_range_m=(1.0, 0.5))


def test_a_mismatched_pair_is_refused_and_an_empty_box_matches_nothing():
    grey = np.zeros((48, 64), np.uint8)
    with pytest.raises(ValueError, match='differ in size'):
        stereo.match(grey, np.zeros((48, 63), np.uint8), 16)
    assert np.isnan(stereo.match(grey, grey, 16, box=(10, 10, 10, 20))).all()
    assert stereo.fit_plane(np.full((5, 3), np.nan), 0.001, np.random.default_rng(0)) is None
    assert stereo.top_height(np.full(50, np.nan)) is None


def side_view(depth: float, noise: float) -> synthetic_stereo.StereoScene:
    """A 6 cm wide box 8 cm tall and ``depth`` deep standing at the origin, seen side-on
    by a level camera 0.6 m away along +y, 5 cm above the table; beyond the table's
    horizon nothing (black)."""
    rotation = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    camera = PinholeCamera(600.0, 600.0, 319.5, 239.5)
    return synthetic_stereo.render_pair(camera, 0.06, rotation, np.array([0.0, -0.6, 0.05]), 0.0,
                          (synthetic_stereo.Box((0.0, 0.0), (0.06, depth), 0.0, 0.08),), seed=3,
                          noise=noise)


@pytest.mark.parametrize('depth', [0.01, 0.03, 0.07])
@pytest.mark.parametrize('noise', [0.0, 2.0])
def test_a_side_view_measures_the_front_face_and_no_table(depth, noise):
    """Side-on the table is seen edge-on: no plane holds most of the matched pixels round
    the object (the strip of table at its depth and its matched rim do not), so there is no
    table and no height; the object's front face is measured, at 0.6 m - depth / 2 where its
    centroid's ray meets it."""
    scene = side_view(depth, noise)
    geometry = stereo.measure(scene.left, scene.right, scene.rig, list(scene.masks))
    assert geometry.plane is None and geometry.heights == (None,)
    (face,) = geometry.faces
    v, u = np.nonzero(scene.masks[0])
    measured = face.depth_at(scene.rig.camera, np.array([u.mean(), v.mean()]))
    assert measured == pytest.approx(0.6 - depth / 2, abs=0.001)
    assert 0.0 < face.uncertainty_m < 0.001 and face.pixels > 100
    assert face.plane.tilt_rad < 0.05  # it faces the camera


def test_overhead_faces_are_the_measured_tops():
    """Seen from above an object's face is its top: its depth where the centroid's ray meets
    it puts the top at the measured height above the table."""
    scene = synthetic_stereo.random_pair(np.random.default_rng(8), count_range=(2, 2), noise=0.0)
    geometry = stereo.measure(scene.left, scene.right, scene.rig, list(scene.masks))
    for mask, height, face in zip(scene.masks, geometry.heights, geometry.faces, strict=True):
        v, u = np.nonzero(mask)
        depth = face.depth_at(scene.rig.camera, np.array([u.mean(), v.mean()]))
        point = scene.rig.camera.back_project(np.array([[u.mean(), v.mean()]]), depth)
        assert geometry.plane.height(point)[0] == pytest.approx(height.height_m, abs=5e-4)


def test_textureless_blocks_are_not_matched():
    """A uniform patch in an otherwise textured pair: the matcher's smoothness would carry
    disparities into it; none is kept there, while the textured rest is matched."""
    rng = np.random.default_rng(2)
    left = rng.integers(0, 255, (120, 200)).astype(np.uint8)
    left = cv2.GaussianBlur(left, (5, 5), 1.0)
    left[40:80, 80:140] = 128
    right = np.roll(left, -10, axis=1)
    disparity = stereo.match(left, right, 32)
    assert np.isnan(disparity[50:70, 95:125]).all()
    assert np.isfinite(disparity[5:35, 60:190]).mean() > 0.9
    assert np.nanmedian(disparity[5:35, 60:190]) == pytest.approx(10.0, abs=0.5)


def test_the_fast_median_and_solver_agree_with_numpy():
    """``_median`` is ``np.median`` to the bit (odd and even counts, ties); ``_solve3`` is
    ``np.linalg.solve`` to rounding and refuses a singular system; ``affine_fit`` on pixels
    of one row (the normal equations singular) falls back to the least-norm solution."""
    rng = np.random.default_rng(3)
    for count in (1, 2, 3, 4, 7, 600, 601):
        for values in (rng.normal(size=count), np.round(rng.normal(size=count), 1)):
            assert stereo._median(values) == float(np.median(values))
    for _ in range(200):
        matrix = rng.normal(size=(3, 3))
        matrix = matrix @ matrix.T + 0.1 * np.eye(3)
        vector = rng.normal(size=3)
        np.testing.assert_allclose(stereo._solve3(matrix, vector),
                                   np.linalg.solve(matrix, vector), rtol=1e-9, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        stereo._solve3(np.zeros((3, 3)), np.ones(3))
    # d = 2 + u over one row: the v column is all zero
    u, v = np.arange(20.0), np.full(20, 5.0)
    np.testing.assert_allclose(stereo.affine_fit(u, v, 2.0 + u), [11.5, 1.0, 0.0], atol=1e-9)
    # and a tilted plane over a grid is fitted exactly
    u, v = np.meshgrid(np.arange(10.0), np.arange(8.0))
    u, v = u.ravel(), v.ravel()
    d = 30.0 + 0.2 * u - 0.1 * v
    np.testing.assert_allclose(stereo.affine_fit(u, v, d),
                               [30.0 + 0.2 * u.mean() - 0.1 * v.mean(), 0.2, -0.1], atol=1e-9)
