"""The planner node with the sim_bridge and detector nodes on one private rclpy Context:
``~/execute`` captures what the camera sees, through the topics (SPEC 4)."""
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from closed_loop import ClosedLoop  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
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


def test_without_candidates_execute_refuses_and_bad_documents_are_ignored():
    context = rclpy.Context()
    rclpy.init(context=context)
    planner = PlannerNode(context=context)
    helper = rclpy.create_node('planner_refusal_helper', context=context)
    publisher = helper.create_publisher(String, 'grasp_candidates', 10)
    diagnostics = []
    helper.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    client = helper.create_client(Trigger, 'planner/execute')
    executor = MultiThreadedExecutor(num_threads=3, context=context)
    executor.add_node(planner)
    executor.add_node(helper)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 20.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        for text in ('not json', '{"schema": "grasp_vision/candidates/0", "grasps": []}',
                     '{"schema": "grasp_vision/candidates/1", "grasps": "all", "objects": [1]}',
                     '{"schema": "grasp_vision/candidates/1", "grasps": [], "objects": '
                     '[{"id": 0, "centroid_px": [NaN, 1.0]}]}'):
            count = len(planner.problems.counts)  # one at a time: the planner keeps two
            publisher.publish(String(data=text))
            while len(planner.problems.counts) == count and time.monotonic() < deadline:
                time.sleep(0.01)
        assert set(planner.problems.counts) == {'json', 'schema', 'structure', 'non_finite'}
        publisher.publish(String(data='[' * 100_000))  # deeper than the recursion limit
        while planner.problems.counts['json'] < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert planner.problems.counts['json'] == 2
        assert planner.document['objects'][0]['id'] == 0  # kept: only its object is left out
        planner.document = None
        future = client.call_async(Trigger.Request())
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        response = future.result()
        assert not response.success and 'no grasp candidates' in response.message

        def planner_values():
            for array in diagnostics:
                for status in array.status:
                    values = {v.key: v.value for v in status.values}
                    if status.name.startswith('planner') and values['captures_run'] == '1':
                        return status, values
            return None, None

        while planner_values()[0] is None and time.monotonic() < deadline:
            time.sleep(0.01)
        status, values = planner_values()
        assert status.level == DiagnosticStatus.WARN
        assert values['problem.json'] == '2' and values['problem.non_finite'] == '1'
        assert 'no grasp candidates' in values['last_capture']
    finally:
        executor.shutdown()
        spinner.join(timeout=10.0)
        planner.destroy_node()
        helper.destroy_node()
        rclpy.try_shutdown(context=context)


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
