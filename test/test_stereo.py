"""The stereo core (grasp_vision/stereo.py) against exact synthetic disparities and a
ray-cast textured pair: a table seen by a camera tilted up to 0.35 rad, boxes on it."""
import math

import numpy as np
import pytest

from grasp_vision import stereo
from grasp_vision.camera import PinholeCamera

CAMERA = PinholeCamera(600.0, 600.0, 319.5, 239.5)
BASELINE = 0.06
RIG = stereo.StereoRig(CAMERA, BASELINE)


def pose(tilt: float, height: float = 0.6):
    """Rotation (optical axes as world columns) and centre of a camera ``height`` above the
    table z = 0, looking down, tilted by ``tilt`` about the world x axis (aimed at the
    origin)."""
    forward = np.array([0.0, math.sin(tilt), -math.cos(tilt)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)
    rotation = np.column_stack([right, down, forward])
    return rotation, -forward * height / math.cos(tilt)


def ray_cast(rotation, centre, boxes, width=640, height=480):
    """Depth (m, along the optical axis) and the hit's world point for every pixel: the
    table z = 0 and boxes (x0, y0, x1, y1, top) standing on it."""
    v, u = np.mgrid[0:height, 0:width].astype(float)
    rays = np.stack([(u - CAMERA.cx) / CAMERA.fx, (v - CAMERA.cy) / CAMERA.fy,
                     np.ones_like(u)], axis=-1) @ rotation.T  # world directions, z = 1 in optics
    best = -centre[2] / rays[..., 2]  # the table
    for x0, y0, x1, y1, top in boxes:
        low = np.array([x0, y0, 0.0]) - centre
        high = np.array([x1, y1, top]) - centre
        with np.errstate(divide='ignore', invalid='ignore'):
            t0, t1 = low / rays, high / rays
        near = np.nanmax(np.minimum(t0, t1), axis=-1)
        far = np.nanmin(np.maximum(t0, t1), axis=-1)
        hit = (near <= far) & (near > 0)
        best = np.where(hit & (near < best), near, best)
    return best, centre + rays * best[..., None]


def to_optical(rotation, centre, points):
    return (points - centre) @ rotation


BOXES = [(-0.10, -0.06, -0.04, 0.00, 0.008), (0.00, -0.08, 0.06, -0.02, 0.02),
         (0.02, 0.04, 0.09, 0.10, 0.06)]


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
    for x0, y0, x1, y1, top in BOXES:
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
    for x0, y0, x1, y1, top in BOXES:
        inside = ((world[..., 0] >= x0) & (world[..., 0] <= x1) & (world[..., 1] >= y0)
                  & (world[..., 1] <= y1) & (world[..., 2] > 1e-6))
        found = stereo.top_height(heights[inside])
        assert found.height_m == pytest.approx(top, abs=0.001)
        assert 0.0 < found.uncertainty_m < 0.001
        assert abs(found.height_m - top) < 4 * found.uncertainty_m + 2e-4


def texture(points: np.ndarray, seed: int = 9) -> np.ndarray:
    """A random grey texture fixed to the surfaces (2 mm cells, bilinear), 8-bit."""
    rng = np.random.default_rng(seed)
    grid = rng.uniform(0, 255, (2, 400, 400))
    cell = 0.002

    def sample(a, b, layer):
        a, b = a / cell + 200.0, b / cell + 200.0
        i, j = np.floor(a).astype(int) % 399, np.floor(b).astype(int) % 399
        fa, fb = a - np.floor(a), b - np.floor(b)
        g = grid[layer]
        return ((1 - fa) * (1 - fb) * g[i, j] + fa * (1 - fb) * g[i + 1, j]
                + (1 - fa) * fb * g[i, j + 1] + fa * fb * g[i + 1, j + 1])

    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    # varies along the table and the tops (x, y) and along every side (x + y, z)
    return np.clip(0.5 * sample(x, y, 0) + 0.5 * sample(x + y, z, 1), 0, 255).astype(np.uint8)


def test_heights_from_a_matched_textured_pair():
    """A ray-cast pair of textured surfaces through the semi-global matcher, only over the
    boxes' part of the image: the table within 2 mm and 1 degree, each top within 2 mm."""
    rotation, centre = pose(0.25)
    right_centre = centre + rotation[:, 0] * BASELINE
    _, world_left = ray_cast(rotation, centre, BOXES)
    _, world_right = ray_cast(rotation, right_centre, BOXES)
    left, right = texture(world_left), texture(world_right)
    box = (120, 60, 540, 420)
    disparity = stereo.match(left, right, max_disparity_px=96, min_disparity_px=32, box=box)
    assert np.isnan(disparity[:, :box[0]]).all() and np.isnan(disparity[:box[1]]).all()
    measured = np.isfinite(disparity)
    assert measured[box[1]:box[3], box[0]:box[2]].mean() > 0.8
    v, u = np.mgrid[0:480, 0:640]
    points = RIG.points(u[measured], v[measured], disparity[measured])
    plane = stereo.fit_plane(points, 0.003, np.random.default_rng(2))
    up = rotation.T @ np.array([0.0, 0.0, 1.0])
    assert math.degrees(math.acos(plane.normal @ up)) < 1.0
    assert plane.offset == pytest.approx(0.6, abs=0.002)
    heights = np.full((480, 640), np.nan)
    heights[measured] = plane.height(points)
    for x0, y0, x1, y1, top in BOXES:
        inside = ((world_left[..., 0] >= x0) & (world_left[..., 0] <= x1)
                  & (world_left[..., 1] >= y0) & (world_left[..., 1] <= y1)
                  & (world_left[..., 2] > 1e-6))
        found = stereo.top_height(heights[inside])
        assert found.height_m == pytest.approx(top, abs=0.002), (top, found)


def test_a_mismatched_pair_is_refused_and_an_empty_box_matches_nothing():
    grey = np.zeros((48, 64), np.uint8)
    with pytest.raises(ValueError, match='differ in size'):
        stereo.match(grey, np.zeros((48, 63), np.uint8), 16)
    assert np.isnan(stereo.match(grey, grey, 16, box=(10, 10, 10, 20))).all()
    assert stereo.fit_plane(np.full((5, 3), np.nan), 0.001, np.random.default_rng(0)) is None
    assert stereo.top_height(np.full(50, np.nan)) is None
