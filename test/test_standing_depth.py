"""A standing object's depth along the side camera's view: configured (mono) or from the
measured front face and the probed back face (stereo)."""
import pytest

pytest.importorskip('rclpy')

from grasp_executor.node import CaptureError, standing_depth  # noqa: E402


def test_the_configured_depth_in_mono():
    assert standing_depth(-0.02, 0.03, 0.04) == 0.04


def test_the_measured_depth_between_front_and_back():
    assert standing_depth(-0.006, 0.006, None) == pytest.approx(0.012)


@pytest.mark.parametrize('back', [-0.006, -0.004, -0.02])
def test_a_back_face_not_behind_the_front_is_an_error(back):
    with pytest.raises(CaptureError, match='behind the measured front face'):
        standing_depth(-0.006, back, None)
