"""Pinhole model and calibration YAML."""
import math

import numpy as np
import pytest

from grasp_vision.camera import PinholeCamera, load_camera_yaml, write_camera_yaml


def test_metres_per_pixel_is_depth_over_focal_length():
    camera = PinholeCamera(600.0, 600.0, 319.5, 239.5)
    assert camera.metres_per_pixel(0.5) == pytest.approx(0.5 / 600.0)


def test_back_projection_of_the_principal_point_is_on_the_axis():
    camera = PinholeCamera(500.0, 520.0, 320.0, 240.0)
    points = camera.back_project(np.array([[320.0, 240.0], [420.0, 292.0]]), 2.0)
    np.testing.assert_allclose(points, [[0, 0, 2], [0.4, 0.2, 2]])


@pytest.mark.parametrize('k', [[0, 0, 1, 0, 600, 1, 0, 0, 1], [-600, 0, 1, 0, 600, 1, 0, 0, 1],
                               [math.nan, 0, 1, 0, 600, 1, 0, 0, 1], [1, 2, 3],
                               [1e308, 0, 1, 0, 1e308, 1, 0, 0, 1],  # 0 m/px: ZeroDivisionError
                               [1e-300, 0, 1, 0, 600, 1, 0, 0, 1],
                               [600, 0, 320, 0, 600, 240, 0, 0, 0],  # not an intrinsic matrix
                               [600, 0.5, 320, 0, 600, 240, 0, 0, 1],
                               [600, 0, 320, 0, 600, 240, 1e-3, 0, 1]])
def test_invalid_intrinsics_are_rejected(k):
    with pytest.raises(ValueError):
        PinholeCamera.from_k(k)


def test_calibration_yaml_round_trip(tmp_path):
    camera = PinholeCamera(610.0, 605.0, 330.0, 250.0)
    path = tmp_path / 'camera.yaml'
    write_camera_yaml(str(path), camera, 640, 480)
    assert load_camera_yaml(str(path)) == (camera, 640, 480)


def test_not_a_calibration_file(tmp_path):
    path = tmp_path / 'camera.yaml'
    path.write_text('hello: world\n')
    with pytest.raises(ValueError, match='calibration'):
        load_camera_yaml(str(path))
