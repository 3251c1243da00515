"""Hostile messages of every kind, over DDS, to the three node processes as ``run_trials``
starts them: no process dies or logs a traceback, and afterwards a trial runs.

The in-process node tests check each refusal's key; this one catches what kills a process
(an exception escaping a callback ends ``rclpy.spin``: the planner died on a JSON integer
beyond the float range, the bridge on a URDF PyBullet could not load)."""
import json
import math
import os
import pathlib
import time

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from builtin_interfaces.msg import Duration  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image, JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from grasp_vision.config import config_path  # noqa: E402
from grasp_vision_interfaces.msg import (  # noqa: E402
    CandidateObject,
    Contour,
    Grasp,
    GraspCandidates,
    GraspContact,
)
from sim_bridge import trials  # noqa: E402
from sim_bridge.node import LATCHED  # noqa: E402

NAN = float('nan')
K = [579.0, 0.0, 319.5, 0.0, 579.0, 239.5, 0.0, 0.0, 1.0]
HAND = ['bh_j11_joint', 'bh_j12_joint', 'bh_j22_joint', 'bh_j32_joint']


def image(encoding, height, width, step, size, frame='camera_optical_frame', sec=0):
    message = Image(height=height, width=width, encoding=encoding, step=step)
    message.data = bytes(size)
    message.header.frame_id, message.header.stamp.sec = frame, sec
    return message


def info(k, d=()):
    message = CameraInfo(width=640, height=480, k=[float(v) for v in k],
                         d=[float(v) for v in d])
    message.header.frame_id = 'camera_optical_frame'
    return message


def pose(position, quaternion, frame='world', sec=0):
    message = PoseStamped()
    message.header.frame_id, message.header.stamp.sec = frame, sec
    message.pose.position.x, message.pose.position.y, message.pose.position.z = (
        float(v) for v in position)
    (message.pose.orientation.x, message.pose.orientation.y, message.pose.orientation.z,
     message.pose.orientation.w) = (float(v) for v in quaternion)
    return message


def trajectory(names, points):
    message = JointTrajectory(joint_names=names)
    for positions, sec, nanosec, effort in points:
        point = JointTrajectoryPoint(positions=[float(v) for v in positions],
                                     time_from_start=Duration(sec=sec, nanosec=nanosec))
        point.effort = [float(v) for v in effort]
        message.points.append(point)
    return message


def candidates(objects=(), grasps=(), sec: int = 0) -> GraspCandidates:
    message = GraspCandidates(schema='grasp_vision/candidates/1', width=640, height=480,
                              objects=list(objects), grasps=list(grasps))
    message.header.stamp.sec = sec
    return message


def square(object_id: int = 0, points=(300.0, 220.0, 340.0, 220.0, 340.0, 260.0, 300.0,
                                       260.0), kind: str = 'outer') -> CandidateObject:
    return CandidateObject(id=object_id, area_px=900.0, centroid_px=[320.0, 240.0],
                           contours=[Contour(kind=kind, points_px=list(points))])


def grasp(object_id: int = 0, kind: str = 'squeeze', mu_min: float = 0.1, **contact) -> Grasp:
    fields = {'point_px': [300.0, 240.0], 'direction': [1.0, 0.0],
              'region_px': [300.0, 230.0, 300.0, 250.0], 'tolerance_m': 0.004, **contact}
    return Grasp(object_id=object_id, kind=kind, guarantee='region', mu_min=mu_min, score=1.0,
                 contacts=[GraspContact(**fields)] * 3)


def hostile_messages() -> list[tuple[str, object]]:
    """(topic, message) pairs no node may die of."""
    images = [image('yuv422', 4, 4, 8, 32), image('bayer_rggb8', 4, 4, 4, 16),
              image('', 4, 4, 4, 16), image('16UC1', 4, 4, 8, 32), image('mono16', 4, 4, 9, 36),
              image('mono8', 2**31 - 1, 1, 1, 0), image('mono8', 1, 2**32 - 1, 2**32 - 1, 10),
              image('mono8', 48, 64, 2**32 - 1, 48 * 64), image('rgb8', 1, 1, 3, 3),
              image('mono8', 48, 64, 64, 48 * 64, frame='x' * 10_000),
              image('mono8', 48, 64, 64, 48 * 64, sec=-5)]
    infos = [info([0.0] * 9), info([1e308, 0, 319.5, 0, 1e308, 239.5, 0, 0, 1]),
             info(K[:8] + [0.0]), info(K, d=[NAN] * 100), info(K[:2] + [1e9] + K[3:])]
    big = [float(v) for v in range(200_000)]
    documents = [
        candidates([square(points=[1e308, 1e308, -1e308, 1e308, 0.0, -1e308])]),
        candidates([square(points=big)]),  # 100 000 points
        candidates([square(points=[NAN] * 8)]),
        candidates([square(points=[1.0, 2.0, 3.0])]),  # not pairs
        candidates([square(kind='bogus')]),
        candidates([square()], [grasp(object_id=7)]),
        candidates([square()], [grasp(kind='bogus', mu_min=NAN)]),
        candidates([square()], [grasp(tolerance_m=-1.0)]),
        candidates([square(), square()], sec=2**31 - 1),
        candidates([square()], [grasp()] * 5000)]
    joint_states = [JointState(name=[f'j{k}' for k in range(10_000)], position=[0.0] * 10_000),
                    JointState(name=['a', 'a'], position=[0.0, 0.0]),
                    JointState(name=HAND, position=[NAN, 0.0, 0.0, 0.0]),
                    JointState(name=HAND, position=[0.0])]
    commands = [
        trajectory(HAND, [([], 1, 0, [])]), trajectory(HAND, [([0.1] * 4, 1, 2**32 - 1, [])]),
        trajectory(HAND, [([0.1] * 4, 1, 0, [-5.0] * 4)]), trajectory([], [([0.1], 1, 0, [])]),
        trajectory(HAND, [([0.1] * 4, -1, 0, [])]),
        trajectory(HAND, [([0.1] * 4, k // 1000, k % 1000 * 1_000_000, [])
                          for k in range(1, 20_001)])]
    palms = [pose((0, 0, 0.3), (0, 0, 0, 0)), pose((1e308, 0, 0.3), (1, 0, 0, 0)),
             pose((0, 0, 0.3), (1, 0, 0, 0), frame='map'),
             pose((0, 0, 0.3), (1, 0, 0, 0), sec=2**31 - 1), pose((NAN, 0, 0.3), (1, 0, 0, 0))]
    return ([('camera/image_raw', m) for m in images]
            + [('camera/camera_info', m) for m in infos]
            + [('grasp_candidates', m) for m in documents]
            + [('joint_states', m) for m in joint_states]
            + [('palm/pose', m) for m in palms]
            + [('camera_pose', m) for m in palms]
            + [('hand/joint_trajectory', m) for m in commands]
            + [('palm/target', m) for m in palms])


def hostile_files(folder: pathlib.Path) -> dict[str, str]:
    """Files a path parameter may name that would block or exhaust a reader or the sim:
    name: path."""
    os.mkfifo(folder / 'fifo.json')  # open() waits for a writer
    (folder / 'deep.json').write_text('[' * 100_000 + ']' * 100_000)
    (folder / 'many.json').write_text(json.dumps({'name': 'many', 'outer': [
        [0.05 * math.cos(k * math.tau / 20_000), 0.05 * math.sin(k * math.tau / 20_000)]
        for k in range(20_000)]}))  # the crossing test needed 6 GB
    (folder / 'latin1.json').write_bytes(b'{"name": "caf\xe9"}')
    (folder / 'bad.yaml').write_text('palm: [1, 2\n  : :')
    return {'fifo': str(folder / 'fifo.json'), 'zero': '/dev/zero', 'directory': str(folder),
            'deep': str(folder / 'deep.json'), 'many': str(folder / 'many.json'),
            'latin1': str(folder / 'latin1.json'), 'yaml': str(folder / 'bad.yaml')}


def refuse_hostile_files(runner, folder: pathlib.Path) -> None:
    """Over DDS: the bridge refuses each object file with a reason when it is set, and a
    hand file that is no YAML at the reset; then it takes its own hand file again."""
    files = hostile_files(folder)
    for name in ('fifo', 'zero', 'directory', 'deep', 'many', 'latin1'):
        answer = runner.call(runner.client.set_parameters('sim_bridge', {'object': files[name]}),
                             30.0, f'setting object to the {name} file')
        reason = answer.results[0].reason
        assert not answer.results[0].successful
        assert ('20000 vertices' if name == 'many' else files[name]) in reason, reason
    for value, success in ((files['yaml'], False), ('', True)):
        answer = runner.call(runner.client.set_parameters('sim_bridge', {'hand_config': value}),
                             30.0, 'setting hand_config')
        assert answer.results[0].successful
        reset = runner.call(runner.client.trigger('sim_bridge/reset'), 60.0, 'a reset')
        assert reset.success == success and (success or 'not YAML' in reset.message)


def test_hostile_messages_kill_no_node_process_and_a_trial_runs_after(tmp_path):
    setup = yaml.safe_load(pathlib.Path(config_path('trials.yaml')).read_text())
    runner = trials.Trials(setup, int(os.environ['ROS_DOMAIN_ID']), str(tmp_path), seed=3)
    try:
        sender = rclpy.create_node('hostile_sender', context=runner.context)
        runner.executor.add_node(sender)
        kinds = {'camera/image_raw': Image, 'camera/camera_info': CameraInfo,
                 'grasp_candidates': GraspCandidates, 'joint_states': JointState,
                 'palm/pose': PoseStamped, 'camera_pose': PoseStamped,
                 'hand/joint_trajectory': JointTrajectory, 'palm/target': PoseStamped}
        publishers = {topic: sender.create_publisher(
            kind, topic, qos_profile_sensor_data if topic.startswith('camera/') else
            LATCHED if topic == 'camera_pose' else 10) for topic, kind in kinds.items()}
        runner.wait(lambda: all(p.get_subscription_count() > 0 for p in publishers.values()),
                    30.0, 'the nodes did not subscribe')
        for topic, message in hostile_messages():
            publishers[topic].publish(message)
            time.sleep(0.05)
        refuse_hostile_files(runner, tmp_path)
        futures = [runner.client.trigger('sim_bridge/reset') for _ in range(3)]
        futures.append(runner.client.execute_grasp())
        futures.append(runner.client.execute_grasp(rank=10_000))
        answers = [runner.call(future, 240.0, 'a call during the hostile burst')
                   for future in futures]
        assert all(answer.message for answer in answers)
        runner.check_nodes()
        result = runner.run(config_path('objects', 'box_8x6.json'), None, None)
        runner.check_nodes()
        assert not result['error'] and result['phase_reached'] != 'none', result
    finally:  # the sender goes with the runner's executor and context (destroying it while
        runner.close()  # the executor spins raced its wait set: InvalidHandle in the thread)
    for log in tmp_path.glob('*.log'):
        assert 'Traceback' not in log.read_text(), log.name

