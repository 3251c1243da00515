"""Image and CameraInfo conversion: encodings, padding, endianness, bad messages."""
import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from grasp_vision import conversions  # noqa: E402


def make_image(pixels, encoding, padding=0, bigendian=False):
    pixels = np.asarray(pixels)
    height, width = pixels.shape[:2]
    if bigendian:
        pixels = pixels.astype(pixels.dtype.newbyteorder('>'))
    rows = pixels.reshape(height, -1).view(np.uint8).reshape(height, -1)
    padded = np.zeros((height, rows.shape[1] + padding), np.uint8)
    padded[:, :rows.shape[1]] = rows
    message = Image(height=height, width=width, encoding=encoding,
                    is_bigendian=int(bigendian), step=padded.shape[1])
    message.data = padded.tobytes()
    return message


@pytest.mark.parametrize('encoding, channels, dtype', [
    ('mono8', 1, np.uint8), ('mono16', 1, np.uint16), ('rgb8', 3, np.uint8),
    ('bgr8', 3, np.uint8), ('rgba8', 4, np.uint8), ('bgra8', 4, np.uint8)])
@pytest.mark.parametrize('padding', [0, 5])
def test_round_trip_of_every_encoding_with_padding(encoding, channels, dtype, padding):
    rng = np.random.default_rng(0)
    shape = (7, 9) if channels == 1 else (7, 9, channels)
    pixels = rng.integers(0, np.iinfo(dtype).max, shape).astype(dtype)
    out = conversions.image_to_array(make_image(pixels, encoding, padding))
    np.testing.assert_array_equal(out, pixels)


def test_big_endian_mono16():
    pixels = np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000
    out = conversions.image_to_array(make_image(pixels, 'mono16', bigendian=True))
    np.testing.assert_array_equal(out, pixels)


@pytest.mark.parametrize('mutate, key', [
    (lambda m: setattr(m, 'encoding', '32FC3'), 'encoding:32fc3'),
    (lambda m: setattr(m, 'step', 2), 'step'),
    (lambda m: setattr(m, 'height', 8), 'size'),
    (lambda m: setattr(m, 'width', 0), 'empty'),
    (lambda m: (setattr(m, 'width', 8000), setattr(m, 'height', 8000)), 'too_large')])
def test_bad_images_raise_a_keyed_error(mutate, key):
    message = make_image(np.zeros((7, 9, 3), np.uint8), 'rgb8')
    mutate(message)
    with pytest.raises(conversions.ImageError) as raised:
        conversions.image_to_array(message)
    assert raised.value.key == key


def test_bgr_becomes_rgb_and_back_to_a_message():
    pixels = np.zeros((2, 2, 3), np.uint8)
    pixels[..., 0] = 200
    rgb = conversions.image_to_rgb(pixels, 'bgr8')
    assert (rgb[..., 2] == 200).all() and (rgb[..., 0] == 0).all()
    message = conversions.rgb_to_image(rgb, Header(frame_id='cam'))
    assert message.encoding == 'rgb8' and message.step == 6 and len(message.data) == 12


@pytest.mark.parametrize('k, ok', [([600, 0, 320, 0, 600, 240, 0, 0, 1], True),
                                   ([0, 0, 320, 0, 600, 240, 0, 0, 1], False),
                                   ([math.nan, 0, 320, 0, 600, 240, 0, 0, 1], False)])
def test_camera_info(k, ok):
    message = CameraInfo(k=[float(v) for v in k])
    if ok:
        assert conversions.camera_from_info(message).fx == 600
    else:
        with pytest.raises(ValueError):
            conversions.camera_from_info(message)
