"""The planner node with the sim_bridge and detector nodes on one private rclpy Context:
an ExecuteGrasp goal captures what the camera sees, through the topics (SPEC 4)."""
import functools
import json
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from action_msgs.msg import GoalStatus  # noqa: E402
from closed_loop import ClosedLoop  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from grasp_executor import configuration  # noqa: E402
from grasp_executor.node import LATCHED as SCHEMA_QOS  # noqa: E402
from grasp_executor.node import SCHEMA, CaptureError, PlannerNode, RosRobot  # noqa: E402
from grasp_vision.candidates import Candidates  # noqa: E402
from grasp_vision.node import HandOverExecutor  # noqa: E402
from grasp_vision_interfaces.action import ExecuteGrasp  # noqa: E402
from grasp_vision_interfaces.msg import (  # noqa: E402
    CandidateObject,
    Contour,
    Grasp,
    GraspCandidates,
)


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
    # the result and the last status travel apart: the status may come a little later
    assert graph.wait_for(lambda: statuses and statuses[-1].message == 'done', 10.0)
    phases = [s.values[1].value for s in statuses if s.message in ('planned', 'running')]
    assert phases == ['plan', 'approach', 'descend', 'close', 'lift', 'hold']
    assert all(s.level == DiagnosticStatus.OK for s in statuses)  # corrections too
    planned = {v.key: v.value for v in statuses[0].values}
    assert statuses[0].message == 'planned' and int(planned['rank']) >= 0
    assert 0.0 <= float(planned['palm_tilt_rad']) <= configuration.MAX_TILT_RAD


@pytest.mark.parametrize('graph', [('overhead', [
    Parameter('object', value='box'), Parameter('stereo', value=True),
    Parameter('textures', value=True), Parameter('table_height_m', value=0.05),
    Parameter('camera_tilt_rad', value=0.25), Parameter('camera_azimuth_rad', value=0.7)],
    [], [Parameter('input_mode', value='stereo')])], indirect=True)
def test_a_stereo_head_over_a_raised_table_lifts_the_box(graph):
    """The sim's textured pair over a table 5 cm high, seen 0.25 rad off the vertical, through
    the detector in stereo mode to the planner, which grasps at the measured table and
    height (configured for a table at 0 and a 2 cm top, it would miss both)."""
    statuses = graph.statuses
    response = graph.execute()
    assert response.success, response.message
    planned = {v.key: v.value for v in statuses[0].values}
    assert planned['geometry'] == 'measured'
    assert float(planned['table_z_m']) == pytest.approx(0.05, abs=0.002)
    # The box is 2 cm thick and rests on the collision margin, 0.5 mm up.
    assert float(planned['object_top_height_m']) == pytest.approx(0.0205, abs=0.002)
    assert graph.lowest_point() > 0.05 + 0.08


@pytest.mark.parametrize('graph', [('side', [Parameter('object', value='equilateral')],
                                    [Parameter('friction_coefficient', value=0.3)])],
                         indirect=True)
def test_execute_captures_an_upright_equilateral_prism_by_paper_b(graph):
    statuses = graph.statuses
    # About 40 s of simulated time: a generous deadline, not a timing check.
    response = graph.execute(timeout=600.0)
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
    executor = HandOverExecutor(num_threads=3, context=context)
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


def connected_publishers(helper, deadline: float, *topics):
    """Publishers of ``topics`` ((type, name) each) on ``helper`` once the planner
    subscribes to every one."""
    publishers = [helper.create_publisher(kind, name, 10) for kind, name in topics]
    wait_for(lambda: all(p.get_subscription_count() > 0 for p in publishers), deadline)
    return publishers


def publish_and_wait(publisher, message, measure, deadline: float):
    """Publish and wait until ``measure()`` changes; returns its new value."""
    before = measure()
    publisher.publish(message)
    wait_for(lambda: measure() != before, deadline)
    return measure()


def candidates(stamp_sec: int = 1, objects=(), grasps=(), schema=SCHEMA) -> GraspCandidates:
    message = GraspCandidates(schema=schema, width=640, height=480, objects=list(objects),
                              grasps=list(grasps))
    message.header.stamp.sec = stamp_sec
    return message


def square(object_id: int = 0, points=(100.0, 100.0, 200.0, 100.0, 200.0, 200.0, 100.0,
                                       200.0)) -> CandidateObject:
    return CandidateObject(id=object_id, area_px=1e4, centroid_px=[150.0, 150.0],
                           contours=[Contour(kind='outer', points_px=list(points))])


def goal(helper_client, rank: int, deadline: float, **fields):
    """(accepted, status, result) of one ExecuteGrasp goal."""
    sent = helper_client.send_goal_async(ExecuteGrasp.Goal(rank=rank, **fields))
    wait_for(sent.done, deadline)
    handle = sent.result()
    if not handle.accepted:
        return False, None, None, handle
    done = handle.get_result_async()
    wait_for(done.done, deadline)
    return True, done.result().status, done.result().result, handle


def test_goals_without_candidates_and_inconsistent_candidates_get_clear_answers(lone_planner):
    planner, helper = lone_planner
    publisher = helper.create_publisher(GraspCandidates, 'grasp_candidates', 10)
    diagnostics = []
    helper.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    client = ActionClient(helper, ExecuteGrasp, 'planner/execute_grasp')
    deadline = time.monotonic() + 30.0
    wait_for(lambda: publisher.get_subscription_count() > 0, deadline)
    assert client.wait_for_server(timeout_sec=20.0)
    accepted, status, result, _ = goal(client, -1, deadline)
    assert accepted and status == GoalStatus.STATUS_ABORTED and not result.success
    assert 'no grasp candidates' in result.message and result.phase == 'plan'
    assert not goal(client, -2, deadline)[0]  # a rank below -1 is rejected at once
    assert not goal(client, -1, deadline, object_id=-2)[0]  # so is an object id
    lonely = Grasp(object_id=5, kind='squeeze', guarantee='region')
    for message, key in ((candidates(schema='grasp_vision/candidates/0'), 'schema'),
                         (candidates(objects=[square(points=[1.0, 2.0, 3.0])]), 'structure'),
                         (candidates(objects=[square(0), square(0)]), 'structure'),
                         (candidates(objects=[square()], grasps=[lonely]), 'structure')):
        count = planner.problems.counts.get(key, 0)
        publish_and_wait(publisher, message,  # one at a time: the planner keeps two
                         functools.partial(planner.problems.counts.get, key, 0), deadline)
        assert planner.problems.counts.get(key, 0) == count + 1, key
        assert planner.candidates is None  # refused whole
    good = candidates(stamp_sec=0, objects=[square()])
    publish_and_wait(publisher, good, lambda: planner.candidates, deadline)
    assert planner.candidates.objects[0].contours[0].points_px[1].tolist() == [200.0, 100.0]
    accepted, status, result, handle = goal(client, 7, deadline)
    assert accepted and status == GoalStatus.STATUS_ABORTED
    assert 'camera_info' in result.message or 'rank 7' in result.message, result.message
    late = handle.cancel_goal_async()  # a cancel after the result: refused, nothing breaks
    wait_for(late.done, deadline)
    assert late.result().goals_canceling == []

    def planner_values():
        for array in diagnostics:
            for status in array.status:
                values = {v.key: v.value for v in status.values}
                if status.name.startswith('planner') and values['captures_run'] == '2':
                    return status, values
        return None, None

    wait_for(lambda: planner_values()[0] is not None, deadline)
    status, values = planner_values()
    assert status.level == DiagnosticStatus.WARN
    assert values['problem.schema'] == '1' and values['problem.structure'] == '3'


def test_a_goal_naming_an_object_not_there_gets_a_clear_answer(lone_planner):
    planner, _ = lone_planner
    planner.candidates = Candidates.from_document({'objects': [
        {'id': 2, 'contours': [{'kind': 'outer', 'points_px': [[100, 100], [200, 100],
                                                              [200, 200], [100, 200]]}]},
        {'id': 4, 'contours': [{'kind': 'outer', 'points_px': [[400, 100], [500, 100],
                                                              [500, 200], [400, 200]]}]}],
        'grasps': []})
    planner.camera_k = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    assert planner._named_object(ExecuteGrasp.Goal()) is None
    assert planner._named_object(ExecuteGrasp.Goal(object_id=4)) == 4
    with pytest.raises(CaptureError, match=r'object 3 is not in the newest candidates '
                                           r'\(objects: 2, 4\)'):
        planner._named_object(ExecuteGrasp.Goal(object_id=3))
    # (0.2, -0.1, 0.5) m in the optical frame is pixel (520, 140): 20 px from object 4
    near = ExecuteGrasp.Goal(object_id=2, pick_nearest=True)
    near.near.x, near.near.y, near.near.z = 0.2, -0.1, 0.5
    assert planner._named_object(near) == 4
    near.near.z = -0.5
    with pytest.raises(CaptureError, match='in front of the camera'):
        planner._named_object(near)
    planner.candidates = Candidates()
    near.near.z = 0.5
    with pytest.raises(CaptureError, match='no object in the newest candidates'):
        planner._named_object(near)


def test_unusable_joint_states_and_palm_poses_are_reported_and_change_nothing(lone_planner):
    planner, helper = lone_planner
    deadline = time.monotonic() + 20.0
    joints, palms = connected_publishers(helper, deadline, (JointState, 'joint_states'),
                                         (PoseStamped, 'palm/pose'))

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


class _SlowRobotNode(_SilentRobotNode):
    """A robot whose clock advances 0.05 s each time it is read, in wall time however slow."""

    def __init__(self):
        self.now = 5.0

    def robot_time(self) -> float:
        self.now += 0.05
        return self.now


def test_a_phase_budget_is_robot_time_not_wall_time():
    node = _SlowRobotNode()
    robot = RosRobot(node, timeout_s=0.1, stall_s=30.0)
    robot.start_phase(0.4)
    time.sleep(0.6)  # a loaded machine: more than the phase's whole budget passes on the wall
    robot.wait(0.3)  # within its 0.5 s of robot time
    with pytest.raises(CaptureError, match="budget of 0.5 s of the robot's time"):
        robot.wait(0.5)
    assert 5.5 < node.now < 5.5 + 0.25  # it failed within a few readings of its budget


def test_grasp_tool_sends_goals_and_echoes_candidates(capsys):
    from grasp_executor import grasp_tool

    context = rclpy.Context()  # a namespace of its own: no other test's planner answers
    rclpy.init(context=context)
    planner = PlannerNode(context=context, namespace='grasp_tool_test')
    helper = rclpy.create_node('grasp_tool_helper', namespace='grasp_tool_test',
                               context=context)
    executor = HandOverExecutor(num_threads=3, context=context)
    executor.add_node(planner)
    executor.add_node(helper)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        action = '/grasp_tool_test/planner/execute_grasp'
        assert grasp_tool.main(['goal', '--action', action]) == 1  # no candidates yet
        out, err = capsys.readouterr()
        assert 'feedback: plan' in out and 'result: ABORTED' in out, out + err
        assert 'no grasp candidates' in out
        publisher = helper.create_publisher(GraspCandidates, 'grasp_candidates', SCHEMA_QOS)
        publisher.publish(candidates(stamp_sec=3, objects=[square()]))
        topic = '/grasp_tool_test/grasp_candidates'
        assert grasp_tool.main(['echo', '--json', '--topic', topic]) == 0
        document = json.loads(capsys.readouterr().out)
        assert document['stamp'] == {'sec': 3, 'nanosec': 0} and len(document['objects']) == 1
        assert grasp_tool.main(['echo', '--topic', topic]) == 0
        assert '1 objects, 0 grasps' in capsys.readouterr().out
        with pytest.raises(SystemExit):
            grasp_tool.main(['fly'])
    finally:
        executor.shutdown()
        spinner.join(timeout=10.0)
        planner.destroy_node()
        helper.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_detector_depth_that_contradicts_the_camera_pose_is_reported_once(lone_planner):
    planner, helper = lone_planner
    (result,) = planner.set_parameters([Parameter(  # looking straight down from 0.6 m
        'camera_pose', value=[0.0, 0.0, 0.6, 1.0, 0.0, 0.0, 0.0])])
    assert result.successful
    deadline = time.monotonic() + 20.0
    (publisher,) = connected_publishers(helper, deadline, (GraspCandidates, 'grasp_candidates'))
    for stamp, depth in ((1, 0.58), (2, 0.5), (3, 0.5)):  # the top face is 0.58 m away
        message = candidates(stamp_sec=stamp, objects=[square()])
        message.object_plane_depth_m = depth
        publish_and_wait(publisher, message, lambda: planner.candidates_stamp, deadline)
    assert planner.problems.counts.get('object_plane_depth') == 2
    assert '14 % off' in planner.problems.last


def test_bad_tactile_pads_are_reported_once_and_the_rest_is_used(lone_planner):
    import numpy as np

    from grasp_executor.tactile import PadReading
    from grasp_executor.tactile_msg import readings_to_message
    from grasp_vision_interfaces.msg import TactileState
    planner, helper = lone_planner
    deadline = time.monotonic() + 20.0
    joints, pads = connected_publishers(helper, deadline, (JointState, 'joint_states'),
                                        (TactileState, 'tactile'))
    state = JointState(name=['a'], position=[0.0])
    state.header.stamp.sec = 3
    joints.publish(state)
    wait_for(lambda: planner.robot_time() == 3.0, deadline)
    assert planner.fresh_tactile() is None
    assert not planner._check_pads()  # silent: the capture closes by the efforts alone
    assert planner.problems.counts['tactile_silent'] == 1

    def pad(name, pressure=0.0, normal=0.0):
        return PadReading(name, name, np.full((4, 3), pressure), np.zeros(3), normal,
                          np.zeros(3), normal > 0)

    message = readings_to_message([pad('bh_finger_1_pad', 800.0, 2.0),
                                   pad('bh_finger_2_pad', float('nan')), pad('foo_pad'),
                                   pad('bh_finger_3_pad')], state.header)
    message.pads[3].cols = 4  # 12 pressures for 4 x 4 taxels
    for _ in range(2):  # the same problems again: logged once, counted twice
        pads.publish(message)
        wait_for(lambda: planner.problems.counts.get('tactile_size', 0) >= 1, deadline)
    wait_for(lambda: planner.problems.counts.get('tactile_size', 0) == 2, deadline)
    for key in ('tactile_nan', 'tactile_unknown_pad', 'tactile_size'):
        assert planner.problems.counts[key] == 2, key
    assert list(planner.fresh_tactile()) == ['bh_finger_1_pad']
    # finger 1 reads a touch with the hand in free space: stuck, left out of the capture
    assert not planner._check_pads() and planner.stuck_pads == {'bh_finger_1_pad'}
    assert planner.problems.counts['tactile_stuck'] == 1
    state.header.stamp.sec = 4  # a second later the readings are stale
    joints.publish(state)
    wait_for(lambda: planner.robot_time() == 4.0, deadline)
    assert planner.fresh_tactile() is None
