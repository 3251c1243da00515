"""The detector node in stereo mode on a private rclpy Context: a textured pair on
stereo_image_proc's topics gives candidates with the table and the height measured, and
disparity and points2 for RViz; unpaired stamps, mismatched images, a bad rig and a plain
table are each logged once, counted, and never give a measured height."""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, PointCloud2  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from stereo_msgs.msg import DisparityImage  # noqa: E402
from stereo_scenes import PLATE, projections, render  # noqa: E402

from grasp_vision import conversions  # noqa: E402
from grasp_vision.node import LATCHED, DetectorNode  # noqa: E402
from grasp_vision_interfaces.msg import GraspCandidates  # noqa: E402

DEADLINE_S = 30.0


@pytest.fixture(scope='module')
def scenes():
    textured = render([PLATE], 0.04, 0.25, 0.8)
    plain = render([PLATE], 0.0, 0.0, 0.0, textures=False)
    return {'textured': textured, 'plain': plain}


class StereoHarness:
    def __init__(self, overrides=()):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = DetectorNode(context=self.context, parameter_overrides=[
            Parameter('input_mode', value='stereo'), *overrides])
        self.helper = rclpy.create_node('stereo_test_helper', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.helper)
        self.received = {'grasp_candidates': [], 'disparity': [], 'points2': []}
        for topic, kind, qos in [('grasp_candidates', GraspCandidates, LATCHED),
                                 ('disparity', DisparityImage, qos_profile_sensor_data),
                                 ('points2', PointCloud2, qos_profile_sensor_data)]:
            self.helper.create_subscription(kind, topic, self.received[topic].append, qos)
        self.diagnostics = []
        self.helper.create_subscription(DiagnosticArray, '/diagnostics',
                                        self.diagnostics.append, 10)
        self.images = {side: self.helper.create_publisher(Image, f'{side}/image_rect',
                                                          qos_profile_sensor_data)
                       for side in ('left', 'right')}
        self.infos = {side: self.helper.create_publisher(CameraInfo, f'{side}/camera_info',
                                                         qos_profile_sensor_data)
                      for side in ('left', 'right')}
        assert self.spin_until(lambda: all(
            p.get_subscription_count() > 0 for p in (*self.images.values(),
                                                     *self.infos.values())))

    def spin_until(self, condition, timeout=DEADLINE_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def send(self, scene, stamp_s=1.0, right_stamp_s=None, right_pixels=None,
             right_p=None):
        """One pair of ``scene`` with its camera infos (the right's P ``right_p``)."""
        left, right, _, camera, _ = scene
        left_p, default_right_p = projections(camera)
        for side, p in (('left', left_p), ('right', default_right_p if right_p is None
                                           else right_p)):
            info = CameraInfo(width=640, height=480, k=[float(v) for v in camera.k.ravel()],
                              p=[float(v) for v in np.ravel(p)])
            info.header.frame_id = 'left_optical'
            self.infos[side].publish(info)
        self.spin_until(lambda: False, timeout=0.2)
        for side, pixels, at in (('left', left, stamp_s),
                                 ('right', right if right_pixels is None else right_pixels,
                                  stamp_s if right_stamp_s is None else right_stamp_s)):
            header = Header(frame_id='left_optical')
            header.stamp.sec, header.stamp.nanosec = int(at), int(round(at % 1 * 1e9))
            self.images[side].publish(conversions.rgb_to_image(pixels, header))

    def problems(self):
        return self.node.problems.counts

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.helper.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture()
def harness():
    running = StereoHarness()
    yield running
    running.close()


def test_a_pair_gives_measured_candidates_disparity_and_points(harness, scenes):
    scene = scenes['textured']
    harness.send(scene)
    received = harness.received
    assert harness.spin_until(lambda: received['grasp_candidates'] and received['disparity']
                              and received['points2'])
    message = received['grasp_candidates'][-1]
    camera, (top,) = scene[3], scene[4]
    assert message.table.measured
    assert -message.table.offset_m == pytest.approx(camera.position[2] - 0.04, abs=0.002)
    obj = message.objects[0]
    assert obj.height_measured
    assert obj.height_m == pytest.approx(top[0][:, 2].mean() - 0.04, abs=0.002)
    assert message.grasps and (message.header.stamp.sec, message.header.stamp.nanosec) == (1, 0)
    disparity = received['disparity'][-1]
    assert disparity.t == pytest.approx(0.06) and disparity.image.encoding == '32FC1'
    values = np.frombuffer(disparity.image.data, '<f4')
    assert (values > 0).any() and disparity.min_disparity > 0
    cloud = received['points2'][-1]
    points = np.frombuffer(cloud.data, '<f4').reshape(-1, 3)
    assert cloud.width == len(points) > 100
    assert np.median(points[:, 2]) == pytest.approx(0.55, abs=0.08)  # the table, 0.6 m away
    assert 'unsynchronised' not in harness.problems()


def test_unpaired_stamps_are_reported_until_the_skew_allows_them(harness, scenes):
    scene = scenes['textured']
    for k in range(5):  # the right camera 30 ms behind the left, every frame
        harness.send(scene, 1.0 + k * 0.2, 1.03 + k * 0.2)
        harness.spin_until(lambda: False, timeout=0.1)
    assert harness.spin_until(lambda: 'unsynchronised' in harness.problems())
    assert not harness.received['grasp_candidates']
    assert harness.node.set_parameters([Parameter('stereo_max_skew_s', value=0.05)])[
        0].successful
    harness.send(scene, 3.0, 3.03)
    assert harness.spin_until(lambda: harness.received['grasp_candidates'])
    assert harness.problems()['unsynchronised'] >= 1


def test_segmentation_by_colour_alone_is_a_parameter(harness, scenes):
    refused = harness.node.set_parameters([Parameter('stereo_segmentation', value='depth')])[0]
    assert not refused.successful and 'height' in refused.reason
    assert harness.node.set_parameters([Parameter('stereo_segmentation', value='colour')])[
        0].successful
    harness.send(scenes['textured'], 1.0, 1.0)
    assert harness.spin_until(lambda: harness.received['grasp_candidates'])
    assert harness.received['grasp_candidates'][-1].objects


@pytest.mark.parametrize('change, key', [
    ('right_size', 'stereo_mismatch'), ('zero_baseline', 'stereo_rig'),
    ('vertical_offset', 'stereo_rig')])
def test_a_bad_pair_or_rig_is_refused_once_per_kind(harness, scenes, change, key):
    scene = scenes['textured']
    camera = scene[3]
    right_p = projections(camera)[1]
    right_pixels = None
    if change == 'right_size':
        right_pixels = np.ascontiguousarray(scene[1][:, :600])
    elif change == 'zero_baseline':
        right_p = right_p.copy()
        right_p[0, 3] = 0.0
    else:
        right_p = right_p.copy()
        right_p[1, 3] = 5.0
    for k in range(3):
        harness.send(scene, 1.0 + k, right_pixels=right_pixels, right_p=right_p)
    assert harness.spin_until(lambda: harness.problems().get(key, 0) >= 3)
    assert not harness.received['grasp_candidates']  # nothing published from it


def test_a_plain_table_gives_candidates_without_measured_heights(harness, scenes):
    harness.send(scenes['plain'])
    assert harness.spin_until(lambda: harness.received['grasp_candidates'])
    message = harness.received['grasp_candidates'][-1]
    assert not message.table.measured
    assert message.objects and not any(obj.height_measured for obj in message.objects)
    assert 'stereo_unmeasured' in harness.problems()
    assert harness.spin_until(lambda: any(
        value.key == 'pairs_unmeasured' and value.value == '1'
        for array in harness.diagnostics for status in array.status for value in status.values))


def test_an_unknown_input_mode_is_refused_at_start():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(InvalidParameterValueException):
            DetectorNode(context=context, parameter_overrides=[
                Parameter('input_mode', value='trinocular')])
    finally:
        rclpy.shutdown(context=context)
