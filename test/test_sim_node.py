"""The sim_bridge node (partial) on a private rclpy Context: camera, poses, clock, reset."""
import json
import time

import cv2
import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from builtin_interfaces.msg import Duration  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseArray, PoseStamped, Transform  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import (  # noqa: E402
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from grasp_vision import conversions, detector, stereo  # noqa: E402
from grasp_vision.config import DetectorConfig  # noqa: E402
from sim_bridge import library, world  # noqa: E402
from sim_bridge.node import LATCHED, SimBridgeNode  # noqa: E402


@pytest.fixture()
def graph(request):
    extra = getattr(request, 'param', [])
    context = rclpy.Context()
    rclpy.init(context=context)
    node = SimBridgeNode(context=context, parameter_overrides=[
        Parameter('object', value='ring'), Parameter('real_time_factor', value=20.0), *extra])
    helper = rclpy.create_node('sim_test_helper', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(helper)
    received = {'image': [], 'info': [], 'camera_pose': [], 'object_pose': [], 'clock': [],
                'joints': [], 'palm': [], 'left': [], 'right': [], 'left_info': [],
                'right_info': [], 'diagnostics': [], 'object_poses': []}
    for topic, kind, key, qos in [('camera/image_raw', Image, 'image', qos_profile_sensor_data),
                                  ('camera/camera_info', CameraInfo, 'info',
                                   qos_profile_sensor_data),
                                  ('camera_pose', PoseStamped, 'camera_pose', LATCHED),
                                  ('object_pose', PoseStamped, 'object_pose', 10),
                                  ('object_poses', PoseArray, 'object_poses', 10),
                                  ('/clock', Clock, 'clock', 10),
                                  ('joint_states', JointState, 'joints', 10),
                                  ('palm/pose', PoseStamped, 'palm', 10),
                                  ('left/image_rect', Image, 'left', qos_profile_sensor_data),
                                  ('right/image_rect', Image, 'right',
                                   qos_profile_sensor_data),
                                  ('left/camera_info', CameraInfo, 'left_info',
                                   qos_profile_sensor_data),
                                  ('right/camera_info', CameraInfo, 'right_info',
                                   qos_profile_sensor_data),
                                  ('/diagnostics', DiagnosticArray, 'diagnostics', 10)]:
        helper.create_subscription(kind, topic, received[key].append, qos)

    def spin_until(condition, timeout=30.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not condition():
            executor.spin_once(timeout_sec=0.05)
        return condition()

    yield node, helper, received, spin_until
    executor.shutdown()
    node.destroy_node()
    helper.destroy_node()
    rclpy.shutdown(context=context)


def test_camera_frames_with_matching_info_and_poses(graph):
    node, _, received, spin_until = graph
    assert spin_until(lambda: received['image'] and received['info'] and received['clock']
                      and received['camera_pose'] and received['object_pose'])
    image, info = received['image'][-1], received['info'][-1]
    assert (image.width, image.height, image.encoding) == (640, 480, 'rgb8')
    assert image.header.stamp == info.header.stamp
    np.testing.assert_allclose(np.reshape(info.k, (3, 3)), node.camera.k)
    assert received['camera_pose'][-1].header.frame_id == 'world'
    assert received['object_pose'][-1].pose.position.z == pytest.approx(0.01, abs=0.003)
    assert received['clock'][-1].clock.nanosec > 0 or received['clock'][-1].clock.sec > 0
    pixels = conversions.image_to_array(image)
    camera = conversions.camera_from_info(info)
    found = detector.detect(pixels, camera, DetectorConfig(object_plane_depth_m=0.59))
    assert found.objects and any(g.kind == 'expand' for g in found.grasps)


def stamp_s(message) -> float:
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


def test_a_camera_rate_of_zero_pauses_the_frames_and_they_resume_without_a_burst(graph):
    node, _, received, spin_until = graph
    assert spin_until(lambda: len(received['image']) >= 2)
    node.set_parameters([Parameter('camera_rate_hz', value=0.0)])
    paused = node.world.time_s
    assert spin_until(lambda: node.world.time_s > paused + 3.0)
    # frames stamped after the pause began: at most one already in flight
    assert sum(stamp_s(m) > paused + 1e-6 for m in received['image']) <= 1
    count = len(received['image'])
    node.set_parameters([Parameter('camera_rate_hz', value=5.0)])
    resumed = node.world.time_s
    assert spin_until(lambda: node.world.time_s > resumed + 1.0)
    stamps = [stamp_s(m) for m in received['image'][count:]]
    gaps = np.diff(stamps)
    # 5 Hz in whole ticks of 20.8 ms; a burst catching up would be one frame per tick
    assert 4 <= len(stamps) <= 7 and (gaps > 0.15).all(), stamps


def test_reset_applies_new_parameters_and_refuses_bad_ones(graph):
    node, helper, received, spin_until = graph
    client = helper.create_client(Trigger, '/sim_bridge/reset')
    assert spin_until(client.service_is_ready)
    refused = node.set_parameters([Parameter('object', value='/no/such/spec.json')])[0]
    assert not refused.successful and 'spec.json' in refused.reason
    assert node.get_parameter('object').value == 'ring'
    node.set_parameters([Parameter('object', value='prism'), Parameter('scene', value='side')])
    future = client.call_async(Trigger.Request())
    assert spin_until(future.done) and future.result().success
    received['object_pose'].clear()
    received['joints'].clear()
    assert spin_until(lambda: received['object_pose'] and received['joints'])
    assert received['object_pose'][-1].pose.position.z > 0.02  # standing on its edge
    assert 'fu1_x_joint' in received['joints'][-1].name  # the side scene's finger units


def test_a_scene_file_puts_several_objects_on_the_table_and_a_lifted_one_is_taken(graph,
                                                                                    tmp_path):
    node, helper, received, spin_until = graph
    reset = helper.create_client(Trigger, '/sim_bridge/reset')
    take = helper.create_client(Trigger, '/sim_bridge/take_object')
    assert spin_until(lambda: reset.service_is_ready() and take.service_is_ready())
    box, ring = library.BUILT_IN['box'], library.BUILT_IN['ring']
    scene = {'name': 'two', 'objects': [{**box, 'pose': [-0.12, 0.0, 0.0]},
                                        {**ring, 'pose': [0.1, 0.0, 0.0]}]}
    path = tmp_path / 'two.json'
    path.write_text(json.dumps(scene))
    assert node.set_parameters([Parameter('object', value=str(path))])[0].successful
    future = reset.call_async(Trigger.Request())
    assert spin_until(future.done) and future.result().success
    assert 'box, ring' in future.result().message
    received['object_poses'].clear()
    assert spin_until(lambda: received['object_poses'])
    poses = received['object_poses'][-1]
    assert poses.header.frame_id == 'world'
    assert [round(p.position.x, 2) for p in poses.poses] == [-0.12, 0.1]
    future = take.call_async(Trigger.Request())  # nothing is lifted: nothing taken
    assert spin_until(future.done) and not future.result().success
    ring_body, bullet, client = list(node.objects)[1], node.world.bullet, node.world.client
    bullet.changeDynamics(ring_body, -1, mass=0.0, physicsClientId=client)  # held up there,
    bullet.resetBasePositionAndOrientation(  # as a hand would hold it
        ring_body, [0.1, 0.0, 0.2], [0, 0, 0, 1], physicsClientId=client)
    future = take.call_async(Trigger.Request())
    assert spin_until(future.done) and future.result().success
    assert future.result().message.startswith('took ring')
    received['object_poses'].clear()
    assert spin_until(lambda: received['object_poses'])
    assert len(received['object_poses'][-1].poses) == 1 and list(node.objects) != [ring_body]
    bad = tmp_path / 'bad.json'
    bad.write_text(json.dumps({'name': 'none', 'objects': []}))
    refused = node.set_parameters([Parameter('object', value=str(bad))])[0]
    assert not refused.successful and 'non-empty list' in refused.reason


def test_a_urdf_pybullet_cannot_load_is_refused_at_reset_and_the_scene_stays(graph, tmp_path):
    """The spec loads (its file exists) but PyBullet refuses the URDF: the reset raised
    pybullet.error after clearing the world before, which ended the node."""
    node, helper, received, spin_until = graph
    client = helper.create_client(Trigger, '/sim_bridge/reset')
    assert spin_until(client.service_is_ready)
    (tmp_path / 'broken.urdf').write_text('<robot name="broken"><link name="a">')
    spec = tmp_path / 'broken.json'
    spec.write_text('{"name": "broken", "urdf": "broken.urdf"}')
    body = node.body
    assert node.set_parameters([Parameter('object', value=str(spec))])[0].successful
    future = client.call_async(Trigger.Request())
    assert spin_until(future.done)
    assert not future.result().success and 'broken.urdf' in future.result().message
    assert node.body == body
    received['object_pose'].clear()
    assert spin_until(lambda: received['object_pose'])
    assert received['object_pose'][-1].pose.position.z == pytest.approx(0.01, abs=0.003)
    node.set_parameters([Parameter('object', value='box')])
    future = client.call_async(Trigger.Request())
    assert spin_until(future.done) and future.result().success


def test_the_palm_follows_a_timed_path_through_its_points_and_holds_the_last(graph):
    """palm/trajectory: up 4 cm in 0.5 s of sim time, back down by 1 s; the palm passes
    near the top and ends held at the last point; a palm/target afterwards replaces it."""
    node, helper, received, spin_until = graph
    path_pub = helper.create_publisher(MultiDOFJointTrajectory, 'palm/trajectory', 10)
    palm_pub = helper.create_publisher(PoseStamped, 'palm/target', 10)
    assert spin_until(lambda: path_pub.get_subscription_count() > 0
                      and palm_pub.get_subscription_count() > 0 and received['palm'])
    palm_pub.publish(_palm(0.05, 0.35, 0.25))
    assert spin_until(lambda: abs(received['palm'][-1].pose.position.z - 0.25) < 0.002)
    count = len(received['palm'])
    path_pub.publish(_palm_path([(0.5, (0.05, 0.35, 0.29)), (1.0, (0.05, 0.35, 0.26))]))
    assert spin_until(lambda: len(received['palm']) > count and stamp_s(
        received['palm'][-1]) > stamp_s(received['palm'][count]) + 1.5)
    heights = [p.pose.position.z for p in received['palm'][count:]]
    assert max(heights) == pytest.approx(0.29, abs=0.004)
    assert heights[-1] == pytest.approx(0.26, abs=0.002)
    assert not any(key.startswith('palm_path') for key in node.problems.counts)


def test_hand_follows_trajectories_and_palm_targets_and_refuses_bad_ones(graph):
    node, helper, received, spin_until = graph
    trajectory_pub = helper.create_publisher(JointTrajectory, 'hand/joint_trajectory', 10)
    palm_pub = helper.create_publisher(PoseStamped, 'palm/target', 10)
    assert spin_until(lambda: trajectory_pub.get_subscription_count() > 0
                      and palm_pub.get_subscription_count() > 0 and received['joints'])
    bad = JointTrajectory(joint_names=['bh_j13_joint'], points=[
        JointTrajectoryPoint(positions=[0.3], time_from_start=Duration(sec=1))])
    trajectory_pub.publish(bad)
    good = JointTrajectory(joint_names=['bh_j12_joint', 'bh_j11_joint'], points=[
        JointTrajectoryPoint(positions=[0.8, 0.4], time_from_start=Duration(sec=1))])
    trajectory_pub.publish(good)
    target = PoseStamped()
    target.header.frame_id = 'world'
    target.pose.position.x, target.pose.position.y, target.pose.position.z = 0.05, 0.35, 0.25
    target.pose.orientation.x, target.pose.orientation.w = 1.0, 0.0  # palm facing down
    palm_pub.publish(target)

    def settled():
        if not received['joints'] or not received['palm']:
            return False
        state = dict(zip(received['joints'][-1].name, received['joints'][-1].position,
                         strict=True))
        palm = received['palm'][-1].pose.position
        return (abs(state['bh_j12_joint'] - 0.8) < 0.01 and abs(state['bh_j11_joint'] - 0.4)
                < 0.01 and abs(palm.z - 0.25) < 0.002 and abs(palm.x - 0.05) < 0.002)
    assert spin_until(settled)
    state = dict(zip(received['joints'][-1].name, received['joints'][-1].position, strict=True))
    assert state['bh_j22_joint'] == pytest.approx(0.0, abs=0.01)  # not commanded: held
    assert any(key.startswith('trajectory:') for key in node.problems.counts)


@pytest.mark.parametrize('graph', [[Parameter('stereo', value=True),
                                    Parameter('image_encoding', value='bgr8'),
                                    Parameter('pose_jitter_m', value=0.01),
                                    Parameter('seed', value=3)]], indirect=True)
def test_stereo_bgr8_and_seeded_jitter(graph):
    node, helper, received, spin_until = graph
    assert spin_until(lambda: received['left'] and received['right_info'] and received['image']
                      and received['object_pose'])
    assert received['image'][-1].encoding == 'bgr8' and received['left'][-1].encoding == 'bgr8'
    info = received['right_info'][-1]
    assert info.p[3] == pytest.approx(-node.camera.focal_px * 0.06)
    first = received['object_pose'][-1].pose.position
    assert 0 < np.hypot(first.x, first.y) < 0.015  # jittered, within the +-1 cm square
    client = helper.create_client(Trigger, '/sim_bridge/reset')
    assert spin_until(client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert spin_until(future.done) and future.result().success
    received['object_pose'].clear()
    assert spin_until(lambda: received['object_pose'])
    again = received['object_pose'][-1].pose.position
    assert (again.x, again.y) == pytest.approx((first.x, first.y), abs=1e-6)  # same seed


@pytest.mark.parametrize('graph', [[Parameter('stereo', value=True),
                                    Parameter('textures', value=True),
                                    Parameter('table_height_m', value=0.05),
                                    Parameter('camera_tilt_rad', value=0.3),
                                    Parameter('camera_azimuth_rad', value=1.0)]], indirect=True)
def test_the_textured_pair_on_its_topics_measures_a_raised_table_and_the_object(graph):
    """The pair as a stereo head publishes it (stereo_image_proc's names, one stamp, the
    right P[0, 3] = -fx * B), of a ring on a table 5 cm high seen 0.3 rad off the vertical,
    through the stereo core: the table's distance and the ring's thickness within 2 mm (the
    ring's mask from the renderer, as the truth)."""
    node, _, received, spin_until = graph

    def pair():
        stamps = {}
        for key in ('left', 'right', 'left_info', 'right_info'):
            for message in received[key]:
                time_s = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
                if time_s >= 0.5:  # the ring has settled
                    stamps.setdefault(time_s, {})[key] = message
        whole = [found for _, found in sorted(stamps.items()) if len(found) == 4]
        return whole[0] if whole else None

    assert spin_until(lambda: pair() is not None)
    found = pair()
    rig = stereo.StereoRig.from_projections(found['left_info'].p, found['right_info'].p)
    assert rig.baseline_m == pytest.approx(0.06)
    grey = [cv2.cvtColor(conversions.image_to_array(found[side]), cv2.COLOR_RGB2GRAY)
            for side in ('left', 'right')]
    left_camera = world.stereo_pair(node.camera, 0.06)[0]
    mask = node.world.render(left_camera)[1] == node.body
    measured = stereo.measure(grey[0], grey[1], rig, [mask])
    assert measured.plane.offset == pytest.approx(left_camera.position[2] - 0.05, abs=0.002)
    thickness = library.resolve('ring').thickness_m
    assert measured.heights[0].height_m == pytest.approx(thickness, abs=0.002)


def _trajectory(names, points):
    """A JointTrajectory of (seconds, positions) points."""
    return JointTrajectory(joint_names=names, points=[
        JointTrajectoryPoint(positions=positions, time_from_start=Duration(
            sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))) for t, positions in points])


def _palm(x, y, z, frame='world', w=0.0):
    target = PoseStamped()
    target.header.frame_id = frame
    target.pose.position.x, target.pose.position.y, target.pose.position.z = x, y, z
    target.pose.orientation.x, target.pose.orientation.w = (1.0, 0.0) if w == 0.0 else (0.0, w)
    return target


def _palm_path(points, joints=('palm',), frame='world', w=0.0):
    """A palm/trajectory of (seconds, (x, y, z)) points, the palm facing down (or turned
    about z with quaternion w, as :func:`_palm`)."""
    message = MultiDOFJointTrajectory(joint_names=list(joints))
    message.header.frame_id = frame
    for t, (x, y, z) in points:
        transform = Transform()
        transform.translation.x, transform.translation.y, transform.translation.z = x, y, z
        transform.rotation.x, transform.rotation.w = (1.0, 0.0) if w == 0.0 else (0.0, w)
        message.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[transform], time_from_start=Duration(
                sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
    return message


def _stamped(message, seconds: int):
    message.header.stamp.sec = seconds
    return message


def test_hostile_commands_are_refused_whole_and_counted_and_good_ones_still_work(graph):
    """Over DDS: each bad trajectory or palm target is refused whole (the hand does not
    move), counted under its own key in /diagnostics, and a good command afterwards works."""
    node, helper, received, spin_until = graph
    trajectory_pub = helper.create_publisher(JointTrajectory, 'hand/joint_trajectory', 10)
    palm_pub = helper.create_publisher(PoseStamped, 'palm/target', 10)
    path_pub = helper.create_publisher(MultiDOFJointTrajectory, 'palm/trajectory', 10)
    assert spin_until(lambda: trajectory_pub.get_subscription_count() > 0
                      and palm_pub.get_subscription_count() > 0
                      and path_pub.get_subscription_count() > 0 and received['palm'])
    start = received['palm'][-1].pose.position
    nan = float('nan')
    hostile = [
        (trajectory_pub, _trajectory(['no_such_joint'], [(1.0, [0.1])]),
         'trajectory:unknown_joint'),
        (trajectory_pub, _trajectory(['bh_j12_joint'], [(1.0, [0.2]), (0.5, [0.3])]),
         'trajectory:times'),
        (trajectory_pub, _trajectory(['bh_j12_joint', 'bh_j22_joint'], [(1.0, [0.2, nan])]),
         'trajectory:non_finite'),
        (trajectory_pub, _trajectory(['bh_j12_joint'], [(1.0, [9.0])]),
         'trajectory:limits'),
        (palm_pub, _palm(5.0, 0.0, 0.3), 'palm_workspace'),
        (palm_pub, _palm(0.0, 0.3, -0.5), 'palm_workspace'),
        (palm_pub, _palm(nan, 0.3, 0.3), 'palm_values'),
        (palm_pub, _palm(0.0, 0.3, 0.3, frame='camera_optical_frame'), 'palm_frame'),
        (palm_pub, _stamped(_palm(0.0, 0.3, 0.25), 9999), 'future_stamp'),
        (trajectory_pub, _stamped(_trajectory(['bh_j12_joint'], [(1.0, [0.9])]), 9999),
         'future_stamp'),
        (path_pub, _palm_path([(0.5, (0.0, 0.3, 0.3))], joints=('wrist',)),
         'palm_path:joints'),
        (path_pub, _palm_path([]), 'palm_path:no_points'),
        (path_pub, _palm_path([(0.5, (0.0, 0.3, 0.3)), (0.2, (0.0, 0.3, 0.25))]),
         'palm_path:times'),
        (path_pub, _palm_path([(0.5, (0.0, 0.3, 0.3))], w=0.5), 'palm_path:quaternion'),
        (path_pub, _palm_path([(0.5, (0.0, 0.3, 0.3)), (1.0, (0.0, 0.3, 1.5))]),
         'palm_path:workspace'),
        (path_pub, _palm_path([(0.5, (nan, 0.3, 0.3))]), 'palm_path:non_finite'),
        (path_pub, _palm_path([(0.5, (0.0, 0.3, 0.3))], frame='camera_optical_frame'),
         'palm_frame'),
    ]
    for publisher, message, key in hostile:
        before = node.problems.counts.get(key, 0)
        publisher.publish(message)
        assert spin_until(lambda key=key, before=before: node.problems.counts.get(key, 0)
                          > before, 10.0), (key, node.problems.counts)
    spin_until(lambda: False, 0.5)
    state = dict(zip(received['joints'][-1].name, received['joints'][-1].position, strict=True))
    assert abs(state['bh_j12_joint']) < 0.01 and abs(state['bh_j22_joint']) < 0.01
    palm = received['palm'][-1].pose.position
    assert abs(palm.x - start.x) < 0.002 and abs(palm.z - start.z) < 0.002
    assert spin_until(lambda: any(
        {f'problem.{key}' for _, _, key in hostile} <= {v.key for v in array.status[0].values}
        for array in received['diagnostics']), 5.0)
    trajectory_pub.publish(_trajectory(['bh_j12_joint'], [(0.5, [0.6])]))
    palm_pub.publish(_palm(0.05, 0.35, 0.25))
    assert spin_until(lambda: abs(dict(zip(received['joints'][-1].name,
                                           received['joints'][-1].position,
                                           strict=True))['bh_j12_joint'] - 0.6) < 0.01
                      and abs(received['palm'][-1].pose.position.z - 0.25) < 0.002)


def test_tactile_pads_at_over_100_hz_of_sim_time_and_a_checked_nudge(graph):
    from grasp_executor.tactile_msg import message_to_readings
    from grasp_vision_interfaces.msg import TactileState
    from grasp_vision_interfaces.srv import NudgeObject
    node, helper, received, spin_until = graph
    states = []
    helper.create_subscription(TactileState, 'tactile', states.append, 50)
    assert spin_until(lambda: len(states) >= 60)
    stamps = np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states])
    # One message every 2 physics steps (120 Hz of simulated time); a helper that falls
    # behind a simulator at 20x real time may miss some, never see one in between.
    spacing = np.round(np.diff(stamps) / (2 * world.TIME_STEP_S), 3)
    assert np.all(spacing == np.round(spacing)) and spacing.min() == 1
    readings, problems = message_to_readings(states[-1])
    assert problems == []
    assert sorted(readings) == ['bh_finger_1_pad', 'bh_finger_2_pad', 'bh_finger_3_pad']
    assert all(r.pressures.shape == (4, 3) and not r.in_contact for r in readings.values())
    client = helper.create_client(NudgeObject, 'sim_bridge/nudge_object')
    assert spin_until(client.service_is_ready)
    before = received['object_pose'][-1].pose.position
    for request, ok in ((NudgeObject.Request(dx_m=float('nan')), False),
                        (NudgeObject.Request(dx_m=0.5), False),
                        (NudgeObject.Request(dx_m=0.01, dy_m=0.02, dyaw_rad=0.1), True)):
        future = client.call_async(request)
        assert spin_until(future.done)
        assert future.result().success is ok, future.result().message
    count = len(received['object_pose'])
    assert spin_until(lambda: len(received['object_pose']) > count + 5)
    after = received['object_pose'][-1].pose.position
    assert (after.x - before.x, after.y - before.y) == pytest.approx((0.01, 0.02), abs=0.002)
