"""The detector node on a private rclpy Context: topics, QoS, parameters, bad input."""
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseArray  # noqa: E402
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from grasp_vision import conversions, synthetic  # noqa: E402
from grasp_vision.candidates_msg import message_to_document  # noqa: E402
from grasp_vision.node import IMAGE_QOS, LATCHED, DetectorNode  # noqa: E402
from grasp_vision_interfaces.msg import GraspCandidates  # noqa: E402

DEADLINE_S = 30.0
DEPTH_M = 0.5  # the synthetic scenes are drawn 0.5 m away (f = 600 px)


class Harness:
    """A detector node and a helper node sharing one executor on a private context."""

    def __init__(self, overrides=()):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = DetectorNode(context=self.context, parameter_overrides=[
            Parameter('object_plane_depth_m', value=DEPTH_M), *overrides])
        self.helper = rclpy.create_node('detector_test_helper', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.helper)
        self.received = {'grasps': [], 'grasp_candidates': [], 'debug_image': [],
                         '/diagnostics': []}
        for topic, kind, qos in [('grasps', PoseArray, 10),
                                 ('grasp_candidates', GraspCandidates, LATCHED),
                                 ('/diagnostics', DiagnosticArray, 10)]:
            self.helper.create_subscription(kind, topic, self.received[topic].append, qos)
        self.image_pub = self.helper.create_publisher(Image, 'image', IMAGE_QOS)
        self.info_pub = self.helper.create_publisher(CameraInfo, 'camera_info', 10)

    def spin_until(self, condition, timeout=DEADLINE_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def wait_for_subscribers(self):
        assert self.spin_until(lambda: self.image_pub.get_subscription_count() > 0
                               and self.info_pub.get_subscription_count() > 0)

    def send(self, image_message, k=(600.0, 0, 319.5, 0, 600.0, 239.5, 0, 0, 1.0), d=()):
        info = CameraInfo(width=640, height=480, k=[float(v) for v in k],
                          d=[float(v) for v in d])
        info.header.frame_id = image_message.header.frame_id
        self.info_pub.publish(info)
        self.spin_until(lambda: False, timeout=0.2)
        self.image_pub.publish(image_message)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.helper.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture()
def harness():
    running = Harness()
    yield running
    running.close()


def ring_message(stamp_sec=42, encoding='rgb8'):
    shape = synthetic.shape_library()['ring'].moved(np.array([320.0, 240.0]))
    pixels = synthetic.render([shape], seed=1)
    if encoding == 'bgr8':
        pixels = pixels[..., ::-1].copy()
    message = conversions.rgb_to_image(pixels, Header(frame_id='camera_optical'))
    message.encoding = encoding
    message.header.stamp.sec = stamp_sec
    return message


def test_an_inconsistent_detection_is_reported_and_not_published(harness, monkeypatch):
    from grasp_vision import detector

    real = detector.detect

    def zero_direction(*arguments):
        found = real(*arguments)
        found.grasps[0].contacts[0].direction = np.zeros(2)  # a detector bug
        return found

    monkeypatch.setattr(detector, 'detect', zero_direction)
    harness.wait_for_subscribers()
    harness.send(ring_message())
    assert harness.spin_until(lambda: harness.node.problems.counts.get('candidates', 0) == 1
                              and harness.received['grasps'])
    harness.spin_until(lambda: harness.received['grasp_candidates'], timeout=1.0)
    assert not harness.received['grasp_candidates']  # nothing inconsistent went out


def test_image_in_grasps_out(harness):
    harness.wait_for_subscribers()
    harness.send(ring_message())
    assert harness.spin_until(lambda: harness.received['grasps']
                              and harness.received['grasp_candidates'])
    poses = harness.received['grasps'][-1]
    document = message_to_document(harness.received['grasp_candidates'][-1])
    assert poses.header.stamp.sec == 42 and poses.header.frame_id == 'camera_optical'
    assert document['schema'] == 'grasp_vision/candidates/1' and document['grasps']
    assert len(poses.poses) == 3 * len(document['grasps'])
    first = poses.poses[0].position
    assert first.z == pytest.approx(DEPTH_M)
    assert abs(first.x) < 0.2 and abs(first.y) < 0.2
    assert {g['kind'] for g in document['grasps']} >= {'expand'}


def test_out_of_range_parameter_is_rejected_and_valid_one_applies(harness):
    (result,) = harness.node.set_parameters([Parameter('friction_coefficient', value=7.0)])
    assert not result.successful and result.reason
    (result,) = harness.node.set_parameters([Parameter('friction_coefficient', value=0.3)])
    assert result.successful and harness.node.config.friction_coefficient == 0.3
    (result,) = harness.node.set_parameters([Parameter('max_grasps', value=0)])
    assert not result.successful
    (result,) = harness.node.set_parameters([Parameter('friction_coefficient', value='high')])
    assert not result.successful and 'number' in result.reason
    assert harness.node.config.friction_coefficient == 0.3


def test_parameter_overrides_reach_the_core():
    running = Harness([Parameter('max_grasps', value=2), Parameter('finger_width_m', value=0.015),
                       Parameter('curvature_threshold', value=30)])
    try:
        assert running.node.config.max_grasps == 2
        assert running.node.config.finger_width_m == 0.015
        assert running.node.config.curvature_threshold == 30.0  # an int for a float is fine
    finally:
        running.close()


def test_out_of_range_override_fails_at_start_with_the_reason():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(InvalidParameterValueException, match='friction_coefficient'):
            DetectorNode(context=context,
                         parameter_overrides=[Parameter('friction_coefficient', value=7.0)])
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('arguments, reason', [
    (['--params-file', 'missing.yaml'], "Couldn't parse params file"),
    (['--params-file', 'broken.yaml'], "Couldn't parse params file"),
    (['--no-such-flag'], 'no-such-flag'),
    (['-p', 'max_grasps:=many'], 'max_grasps'),
    (['-r', '__node:=1detector'], 'invalid name'),
])
def test_bad_ros_arguments_end_the_node_with_the_reason_and_status_2(tmp_path, arguments,
                                                                     reason):
    """They ended it with a traceback (rclpy's RCLInvalidROSArgsError) before."""
    (tmp_path / 'broken.yaml').write_text('detector:\n  ros__parameters:\n    max_grasps: [1\n')
    done = subprocess.run([sys.executable, '-m', 'grasp_vision.node', '--ros-args', *arguments],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert any(line.startswith('detector: ') for line in done.stderr.splitlines())
    assert reason in done.stderr and 'Traceback' not in done.stderr


def test_bad_encoding_is_reported_once_and_the_node_keeps_working(harness):
    harness.wait_for_subscribers()
    bad = ring_message()
    bad.encoding = '32FC3'
    for _ in range(3):
        harness.send(bad)
    harness.spin_until(lambda: harness.node.problems.counts.get('encoding:32fc3', 0) >= 2,
                       timeout=5.0)
    assert harness.node.problems.counts.get('encoding:32fc3', 0) >= 1
    harness.send(ring_message(stamp_sec=43, encoding='bgr8'))
    assert harness.spin_until(lambda: any(p.header.stamp.sec == 43
                                          for p in harness.received['grasps']))
    assert harness.spin_until(lambda: any(
        any(v.key == 'problem.encoding:32fc3' for v in array.status[0].values)
        for array in harness.received['/diagnostics']), timeout=5.0)


def test_invalid_camera_info_skips_frames(harness):
    harness.wait_for_subscribers()
    harness.send(ring_message(), k=(0.0, 0, 319.5, 0, 600.0, 239.5, 0, 0, 1.0))
    harness.spin_until(lambda: False, timeout=1.0)
    assert harness.received['grasps'] == []
    assert 'camera_info' in harness.node.problems.counts


def test_debug_image_only_when_subscribed(harness):
    harness.wait_for_subscribers()
    harness.send(ring_message())
    assert harness.spin_until(lambda: harness.received['grasps'])
    assert harness.node.debug_pub.get_subscription_count() == 0
    harness.helper.create_subscription(Image, 'debug_image',
                                       harness.received['debug_image'].append, IMAGE_QOS)
    assert harness.spin_until(lambda: harness.node.debug_pub.get_subscription_count() > 0)
    harness.send(ring_message(stamp_sec=44))
    assert harness.spin_until(lambda: harness.received['debug_image'])
    assert harness.received['debug_image'][-1].encoding == 'rgb8'


def test_a_burst_of_frames_is_not_queued_the_newest_is_processed(harness):
    harness.wait_for_subscribers()
    harness.send(ring_message(stamp_sec=1))
    assert harness.spin_until(lambda: harness.node.frames == 1)
    for stamp in range(100, 110):
        harness.image_pub.publish(ring_message(stamp_sec=stamp))
    assert harness.spin_until(lambda: any(p.header.stamp.sec == 109
                                          for p in harness.received['grasps']))
    harness.spin_until(lambda: False, timeout=0.5)
    assert harness.node.frames <= 4  # 1 + the newest, not all ten


def _with(message, **fields):
    for name, value in fields.items():
        setattr(message, name, value)
    return message


def _frame(pixels, encoding, **fields):
    """An Image of ``pixels`` (H, W[, C]) in ``encoding``, then ``fields`` overridden."""
    message = Image(height=pixels.shape[0], width=pixels.shape[1], encoding=encoding,
                    is_bigendian=0, step=pixels.shape[1] * pixels.itemsize
                    * (pixels.shape[2] if pixels.ndim == 3 else 1))
    message.header.frame_id = 'camera_optical'
    message.data = pixels.tobytes()
    return _with(message, **fields)


def hostile_images() -> list:
    """(message, problem key, or None when the frame is valid and processed)."""
    noise = np.random.default_rng(6).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    ring = synthetic.render(
        [synthetic.shape_library()['ring'].moved(np.array([320.0, 240.0]))], seed=1)[..., 1]
    return [
        (_with(ring_message(), step=100), 'step'),
        (_with(ring_message(), data=bytes(640 * 3 * 100)), 'size'),
        (_with(ring_message(), data=bytes(640 * 3 * 481)), 'size'),
        (_with(ring_message(), width=0, step=0, data=b''), 'empty'),
        (_with(ring_message(), height=0, data=b''), 'empty'),
        (_with(ring_message(), encoding='32FC3'), 'encoding:32fc3'),
        (_frame(np.zeros((480, 640), np.uint8), 'rgb8', step=640), 'step'),
        (_frame(np.zeros((8000, 8000), np.uint8), 'mono8'), 'too_large'),  # 64 MB over DDS
        (_frame(np.zeros((240, 320, 3), np.uint8), 'rgb8'), 'image_size'),
        (_frame(np.zeros((480, 640, 3), np.uint8), 'rgb8'), None),
        (_frame(np.full((480, 640, 3), 255, np.uint8), 'rgb8'), None),
        (_frame(noise, 'bgr8'), None),
        (_frame((ring.astype(np.uint16) * 257).byteswap(), 'mono16', is_bigendian=1), None),
    ]


def test_hostile_images_are_refused_with_a_reason_and_the_node_keeps_answering(harness):
    """Each hostile frame over DDS: refused with its problem key (or processed, for valid
    but useless frames), and a good frame right after it is answered."""
    harness.wait_for_subscribers()
    hostile = hostile_images()
    for index, (message, key) in enumerate(hostile):
        message.header.stamp.sec = 1000 + index
        before, frames = harness.node.problems.counts.get(key, 0), harness.node.frames
        harness.send(message)
        if key is None:
            assert harness.spin_until(lambda frames=frames: harness.node.frames > frames), index
        else:
            assert harness.spin_until(
                lambda key=key, before=before: harness.node.problems.counts.get(key, 0)
                > before, timeout=5.0), (index, key, harness.node.problems.counts)
        good = ring_message(stamp_sec=2000 + index)
        harness.send(good)
        assert harness.spin_until(lambda stamp=2000 + index: any(
            p.header.stamp.sec == stamp for p in harness.received['grasps'])), index
    big_endian = next(d for d in reversed(harness.received['grasp_candidates'])
                      if d.header.stamp.sec == 1000 + len(hostile) - 1)
    assert big_endian.grasps  # the byte-swapped ring was read correctly


@pytest.mark.parametrize('k', [(float('nan'), 0, 319.5, 0, 600.0, 239.5, 0, 0, 1.0),
                               (-600.0, 0, 319.5, 0, 600.0, 239.5, 0, 0, 1.0),
                               (600.0, 0, 319.5, 0, 0.0, 239.5, 0, 0, 1.0),
                               (1e308, 0, 319.5, 0, 1e308, 239.5, 0, 0, 1.0),  # 0 m/px
                               (600.0, 0, 319.5, 0, 600.0, 239.5, 0, 0, 0.0)])
def test_bad_camera_info_skips_frames_until_a_good_one(harness, k):
    harness.wait_for_subscribers()
    harness.send(ring_message(stamp_sec=5), k=k)
    assert harness.spin_until(lambda: 'no_camera_info' in harness.node.problems.counts, 5.0)
    assert 'camera_info' in harness.node.problems.counts
    harness.send(ring_message(stamp_sec=6))
    assert harness.spin_until(lambda: any(p.header.stamp.sec == 6
                                          for p in harness.received['grasps']))
    assert not any(p.header.stamp.sec == 5 for p in harness.received['grasps'])


def test_lens_distortion_is_reported_and_frames_still_processed(harness):
    harness.wait_for_subscribers()
    harness.send(ring_message(stamp_sec=9), d=(-0.2, 0.05, 0.0, 0.0, 0.0))
    assert harness.spin_until(lambda: any(p.header.stamp.sec == 9
                                          for p in harness.received['grasps']))
    assert harness.node.problems.counts.get('distortion', 0) >= 1


def test_an_image_from_another_frame_is_reported_and_still_processed(harness):
    harness.wait_for_subscribers()
    harness.send(ring_message(stamp_sec=7))
    assert harness.spin_until(lambda: harness.received['grasps'])
    other = _with(ring_message(stamp_sec=8), header=Header(frame_id='elsewhere'))
    other.header.stamp.sec = 8
    harness.image_pub.publish(other)
    assert harness.spin_until(lambda: any(p.header.stamp.sec == 8
                                          for p in harness.received['grasps']))
    assert harness.node.problems.counts.get('frame_id', 0) >= 1


PUBLISHES_AFTER_SHUTDOWN = """
import rclpy
from std_msgs.msg import String
from grasp_vision.node import run_node


def factory():
    node = rclpy.create_node('publishes_after_shutdown')
    publisher = node.create_publisher(String, 'chatter', 10)

    def tick():
        rclpy.try_shutdown()  # what rclpy's SIGINT handler does while a callback runs
        publisher.publish(String(data='late'))

    node.create_timer(0.05, tick)
    return node


run_node(factory, ['publishes_after_shutdown'], 'publishes_after_shutdown', print)
"""


def test_a_publish_cut_off_by_ctrl_c_ends_the_node_normally():
    """Ctrl-C during the detector's diagnostics timer ended it with status 1 and a traceback
    (RCLError: publisher's context is invalid), once in a soak."""
    done = subprocess.run([sys.executable, '-c', PUBLISHES_AFTER_SHUTDOWN],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert 'Traceback' not in done.stderr
