"""The planner node with the sim_bridge and detector nodes on one private rclpy Context:
``~/execute`` captures what the camera sees, through the topics (SPEC 4)."""
import functools
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from closed_loop import ClosedLoop  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from grasp_executor import configuration  # noqa: E402
from grasp_executor.node import CaptureError, PlannerNode, RosRobot  # noqa: E402


@pytest.fixture()
def graph(request):
    running = ClosedLoop(*request.param)
    yield running
    running.close()


@pytest.mark.parametrize('graph', [('overhead', [Parameter('object', value='box')], [])],
                         indirect=True)
def test_execute_lifts_a_box_with_the_barrett_hand(graph):
    statuses = graph.statuses
    response = graph.execute()
    assert response.success, response.message
    assert graph.lowest_point() > 0.08
    phases = [s.values[1].value for s in statuses if s.level == DiagnosticStatus.OK]
    assert phases[:6] == ['plan', 'approach', 'descend', 'close', 'lift', 'hold']
    planned = {v.key: v.value for v in statuses[0].values}
    assert statuses[0].message == 'planned' and int(planned['rank']) >= 0
    assert 0.0 <= float(planned['palm_tilt_rad']) <= configuration.MAX_TILT_RAD
    assert statuses[-1].message == 'done'


@pytest.mark.parametrize('graph', [('side', [Parameter('object', value='equilateral')],
                                    [Parameter('friction_coefficient', value=0.3)])],
                         indirect=True)
def test_execute_captures_an_upright_equilateral_prism_by_paper_b(graph):
    statuses = graph.statuses
    response = graph.execute()
    assert response.success, response.message
    assert response.message.startswith('capture')
    assert graph.lowest_point() > 0.08
    tip = next(s for s in statuses if s.values[1].value == 'tip')
    values = {v.key: v.value for v in tip.values}
    assert values['m_b_positive'] == 'True' and values['gamma_positive'] == 'True'
    assert [s.values[1].value for s in statuses][:3] == ['plan', 'probe', 'approach']


@pytest.fixture()
def lone_planner():
    """A planner node and a helper node spinning on a private Context, without a robot."""
    context = rclpy.Context()
    rclpy.init(context=context)
    planner = PlannerNode(context=context)
    helper = rclpy.create_node('planner_input_helper', context=context)
    executor = MultiThreadedExecutor(num_threads=3, context=context)
    executor.add_node(planner)
    executor.add_node(helper)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    yield planner, helper
    executor.shutdown()
    spinner.join(timeout=10.0)
    planner.destroy_node()
    helper.destroy_node()
    rclpy.try_shutdown(context=context)


def wait_for(condition, deadline: float) -> None:
    ClosedLoop.wait_for(condition, max(0.0, deadline - time.monotonic()))


def publish_and_wait(publisher, message, measure, deadline: float):
    """Publish and wait until ``measure()`` changes; returns its new value."""
    before = measure()
    publisher.publish(message)
    wait_for(lambda: measure() != before, deadline)
    return measure()


def test_without_candidates_execute_refuses_and_bad_documents_are_ignored(lone_planner):
    planner, helper = lone_planner
    publisher = helper.create_publisher(String, 'grasp_candidates', 10)
    diagnostics = []
    helper.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    client = helper.create_client(Trigger, 'planner/execute')
    deadline = time.monotonic() + 20.0
    wait_for(lambda: publisher.get_subscription_count() > 0, deadline)
    for text in ('not json', '{"schema": "grasp_vision/candidates/0", "grasps": []}',
                 '{"schema": "grasp_vision/candidates/1", "grasps": "all", "objects": [1]}',
                 '{"schema": "grasp_vision/candidates/1", "grasps": [], "objects": '
                 '[{"id": 0, "centroid_px": [NaN, 1.0]}]}'):
        publish_and_wait(publisher, String(data=text),  # one at a time: the planner keeps two
                         lambda: len(planner.problems.counts), deadline)
    assert set(planner.problems.counts) == {'json', 'schema', 'structure', 'non_finite'}
    publisher.publish(String(data='[' * 100_000))  # deeper than the recursion limit
    wait_for(lambda: planner.problems.counts['json'] >= 2, deadline)
    assert planner.problems.counts['json'] == 2
    assert planner.document['objects'][0]['id'] == 0  # kept: only its object is left out
    huge = '1' + '0' * 400  # beyond the float range: OverflowError in the callback before
    publish_and_wait(publisher, String(data='{"schema": "grasp_vision/candidates/1", "grasps": '
                                       f'[], "objects": [{{"id": 0, "centroid_px": [{huge}, 1]}}],'
                                       f' "stamp": {{"sec": {huge}, "nanosec": 0}}}}'),
                     lambda: planner.problems.counts['non_finite'], deadline)
    assert planner.problems.counts['non_finite'] == 2
    assert planner.document_stamp == planner.robot_time()  # not a stamp: the time of arrival
    planner.document = None
    future = client.call_async(Trigger.Request())
    wait_for(future.done, deadline)
    response = future.result()
    assert not response.success and 'no grasp candidates' in response.message

    def planner_values():
        for array in diagnostics:
            for status in array.status:
                values = {v.key: v.value for v in status.values}
                if status.name.startswith('planner') and values['captures_run'] == '1':
                    return status, values
        return None, None

    wait_for(lambda: planner_values()[0] is not None, deadline)
    status, values = planner_values()
    assert status.level == DiagnosticStatus.WARN
    assert values['problem.json'] == '2' and values['problem.non_finite'] == '2'
    assert 'no grasp candidates' in values['last_capture']


def test_unusable_joint_states_and_palm_poses_are_reported_and_change_nothing(lone_planner):
    planner, helper = lone_planner
    joints = helper.create_publisher(JointState, 'joint_states', 10)
    palms = helper.create_publisher(PoseStamped, 'palm/pose', 10)
    deadline = time.monotonic() + 20.0
    wait_for(lambda: joints.get_subscription_count() > 0 and palms.get_subscription_count() > 0,
             deadline)

    def state(names, positions, **fields):
        message = JointState(name=names, position=positions, **fields)
        message.header.stamp.sec = 4
        return message

    good = state(['a', 'b'], [0.1, 0.2])
    good.header.stamp.sec = 3
    joints.publish(good)
    wait_for(lambda: planner.robot_time() == 3.0, deadline)
    nan, inf = float('nan'), float('inf')
    for key, message in (('joint_states_length', state(['a', 'b'], [0.1])),
                         ('joint_states_names', state(['a', 'a'], [0.1, 0.2])),
                         ('joint_states_non_finite', state(['a', 'b'], [nan, 0.2])),
                         ('joint_states_non_finite', state(['a', 'b'], [0.1, 0.2],
                                                           effort=[0.0, inf]))):
        count = planner.problems.counts.get(key, 0)
        measure = functools.partial(planner.problems.counts.get, key, 0)
        assert publish_and_wait(joints, message, measure, deadline) == count + 1
        assert planner.robot_time() == 3.0
        assert planner.joint_values == {'a': (0.1, 0.0), 'b': (0.2, 0.0)}
    def positions_now():
        return {name: value[0] for name, value in planner.joint_values.items()}

    for seconds, names, positions, expected, clock in (
            (3.5, ['c'], [0.3], {'a': 0.1, 'b': 0.2, 'c': 0.3}, 3.5),  # another driver's joints
            (3.45, ['a'], [0.4], {'a': 0.4, 'b': 0.2, 'c': 0.3}, 3.5),  # a little out of step
            (1.0, ['a'], [0.5], {'a': 0.5}, 1.0)):  # the clock went back: a reset
        message = state(names, positions)
        message.header.stamp.sec, message.header.stamp.nanosec = int(seconds), int(
            round(seconds % 1 * 1e9))
        assert publish_and_wait(joints, message, positions_now, deadline) == expected
        assert planner.robot_time() == pytest.approx(clock)
    for frame, quaternion in (('world', (0.0, 0.0, 0.0, 0.0)), ('camera', (0.0, 0.0, 0.0, 1.0)),
                              ('world', (0.0, 0.0, 0.0, 1.0))):
        pose = PoseStamped()
        pose.header.frame_id = frame
        pose.pose.position.z = 0.3
        (pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z,
         pose.pose.orientation.w) = quaternion
        publish_and_wait(palms, pose, lambda: (planner.problems.counts.get('palm_pose', 0),
                                               planner.palm), deadline)
    assert planner.problems.counts['palm_pose'] == 2
    assert planner.palm == pytest.approx((0.0, 0.0, 0.3, 0.0))


class _SilentRobotNode:
    """A planner node stand-in whose robot's clock never advances."""

    def robot_time(self) -> float:
        return 5.0

    def context_shutdown(self) -> bool:
        return False


def test_a_robot_whose_joint_states_stop_fails_the_phase_after_the_watchdog():
    robot = RosRobot(_SilentRobotNode(), timeout_s=60.0, stall_s=0.2)
    robot.start_phase(1.0)
    started = time.monotonic()
    with pytest.raises(CaptureError, match='joint_states stopped for 0.2 s'):
        robot.wait(1.0)
    assert 0.2 <= time.monotonic() - started < 5.0
