"""Contours: orientation, sub-pixel accuracy, curvature of known shapes."""
import numpy as np
import pytest

from grasp_vision import contours, segmentation, synthetic
from grasp_vision.groundtruth import Boundary

LIBRARY = synthetic.shape_library()


def test_fourier_curvature_of_a_circle_is_one_over_radius():
    angles = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    points = np.column_stack([400 + 95 * np.cos(angles), 300 + 95 * np.sin(angles)])
    normals, curvature = contours.differential_geometry(points, 6.0)
    np.testing.assert_allclose(curvature, 1 / 95, rtol=5e-3)  # Gaussian shrinkage 0.2 %
    np.testing.assert_allclose(normals, -(points - [400, 300]) / 95, atol=1e-3)


def test_straight_staircase_reads_as_zero_curvature():
    u = np.arange(0, 400, dtype=float)
    v = np.floor(u * 0.3)  # a digital line: a pixel staircase
    top = np.column_stack([u, v])
    closed = np.vstack([top, top[::-1] + [0, 200]])
    points = contours.resample_closed(closed)
    _, curvature = contours.differential_geometry(points, 6.0)
    middle = np.abs(points[:, 0] - 200) < 120
    assert np.abs(curvature[middle]).max() < 25.0 * 0.5 / 600


def detect_contours(shapes, look=None):
    image = synthetic.render(shapes, look=look, seed=3)
    seg = segmentation.segment(image, 0.2, 0.3, 400)
    return [contours.object_contours(seg, k, 6.0, 576) for k in range(seg.count)]


@pytest.mark.parametrize('dark_object', [False, True])
def test_ring_contours_are_subpixel_and_oriented(dark_object):
    look = synthetic.Appearance()
    if dark_object:
        look = synthetic.Appearance(table_rgb=(200, 190, 170), object_rgb=(60, 50, 70))
    ring = LIBRARY['ring'].moved(np.array([320.0, 240.0]))
    (found,) = detect_contours([ring], look)
    assert [c.kind for c in found] == ['outer', 'hole']
    outer, hole = found
    assert contours.signed_area(outer.points) > 0 > contours.signed_area(hole.points)
    boundary = Boundary.of([ring])
    for contour in found:
        distance, normal = boundary.nearest(contour.points)
        assert np.median(distance) < 0.3 and distance.max() < 1.0
        assert np.median((normal * contour.normals).sum(axis=1)) > 0.999


def test_object_cut_by_the_border_is_flagged():
    shape = LIBRARY['rectangle'].moved(np.array([30.0, 240.0]))
    (found,) = detect_contours([shape])
    outer = found[0]
    assert outer.on_border.any() and not outer.on_border.all()
    assert (outer.points[outer.on_border][:, 0] < 20).all()
