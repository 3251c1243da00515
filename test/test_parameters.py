"""Every parameter of the three nodes, set over the parameter services as ``ros2 param set``
does: out-of-range and wrong-type values are rejected with a reason and change nothing; a
valid value is taken and acts without a restart (SPEC 6)."""
import math
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from rcl_interfaces.msg import Parameter as ParameterMessage  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters, SetParametersAtomically  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from grasp_executor.node import PlannerNode  # noqa: E402
from grasp_vision.node import DetectorNode, HandOverExecutor  # noqa: E402
from grasp_vision_interfaces.action import ExecuteGrasp  # noqa: E402
from grasp_vision_interfaces.msg import GraspCandidates  # noqa: E402
from sim_bridge import world  # noqa: E402
from sim_bridge.node import SimBridgeNode  # noqa: E402

ROS_OWN = {'use_sim_time', 'start_type_description_service'}
# Hostile and valid values of the parameters whose type alone does not bound them.
BAD_TEXT = {'grasp_source': 'nearest', 'scene': 'top', 'hand': 'robotiq',
            'image_encoding': 'mono8', 'object': '/no/such/spec.json',
            'hand_config': '/no/such/hand.yaml', 'stereo_segmentation': 'depth'}
GOOD_TEXT = {'grasp_source': 'centroid', 'scene': 'side', 'hand': 'none',
             'image_encoding': 'bgr8', 'object': 'ring', 'hand_config': '',
             'stereo_segmentation': 'colour'}
NAN = float('nan')


def hostile_values(name, descriptor):
    """Values ``name`` must refuse, from its descriptor and :data:`BAD_TEXT`."""
    if descriptor.read_only:
        return ['anything']
    if descriptor.floating_point_range:
        span = descriptor.floating_point_range[0]
        width = span.to_value - span.from_value
        return [span.from_value - width - 1.0, span.to_value + width + 1.0, NAN, -math.inf,
                'text', True, None]
    if descriptor.integer_range:
        span = descriptor.integer_range[0]
        return [span.from_value - 1, span.to_value + 1, 'text', 2.5, None]
    if descriptor.type == ParameterType.PARAMETER_STRING:
        assert name in BAD_TEXT, f'no hostile value for the string parameter {name}'
        return [BAD_TEXT[name], 42]
    if descriptor.type == ParameterType.PARAMETER_BOOL:
        return ['yes', 1]
    if descriptor.type == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return [[1.0, 2.0], [0.0, 0.0, 1.0, NAN, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 2.0, 0.0,
                                                                  0.0, 0.0], 'text']
    raise AssertionError(f'{name}: no hostile values for type {descriptor.type}')


def valid_value(name, descriptor):
    if descriptor.floating_point_range:
        span = descriptor.floating_point_range[0]
        return span.from_value + 0.37 * (span.to_value - span.from_value)
    if descriptor.integer_range:
        span = descriptor.integer_range[0]
        return span.from_value + (span.to_value - span.from_value) // 3
    if descriptor.type == ParameterType.PARAMETER_STRING:
        return GOOD_TEXT[name]
    if descriptor.type == ParameterType.PARAMETER_BOOL:
        return True
    return [0.1, 0.2, 1.0, 1.0, 0.0, 0.0, 0.0]


class Graph:
    """One node and a helper with a parameter client, spinning on a private context."""

    def __init__(self, factory):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = factory(self.context)
        self.helper = rclpy.create_node('parameter_test_helper', context=self.context)
        self.client = AsyncParameterClient(self.helper, self.node.get_name())
        self.executor = HandOverExecutor(num_threads=3, context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.helper)
        self.spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self.spinner.start()
        assert self.client.wait_for_services(timeout_sec=30.0)

    def call(self, future, timeout=30.0):
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        assert future.done()
        return future.result()

    def set(self, name, value):
        parameter = Parameter(name) if value is None else Parameter(name, value=value)
        return self.call(self.client.set_parameters([parameter])).results[0]

    def value(self, name):
        (value,) = self.call(self.client.get_parameters([name])).values
        return parameter_value_to_python(value)

    def close(self):
        self.executor.shutdown()
        self.spinner.join(timeout=10.0)
        self.node.destroy_node()
        self.helper.destroy_node()
        rclpy.try_shutdown(context=self.context)


NODES = {
    'detector': lambda context: DetectorNode(context=context),
    'planner': lambda context: PlannerNode(context=context),
    'sim_bridge': lambda context: SimBridgeNode(context=context, parameter_overrides=[
        Parameter('real_time_factor', value=5.0)]),
}


@pytest.mark.parametrize('node_name', NODES)
def test_every_parameter_refuses_bad_values_with_a_reason_and_takes_a_valid_one(node_name):
    graph = Graph(NODES[node_name])
    try:
        names = [n for n in graph.call(graph.client.list_parameters()).result.names
                 if n not in ROS_OWN]
        assert len(names) >= 9
        descriptors = graph.call(graph.client.describe_parameters(names)).descriptors
        for name, descriptor in zip(names, descriptors, strict=True):
            assert descriptor.description, name
            before = graph.value(name)
            for value in hostile_values(name, descriptor):
                result = graph.set(name, value)
                assert not result.successful and result.reason, (name, value)
                assert graph.value(name) == before, (name, value)
            if descriptor.read_only:
                continue
            value = valid_value(name, descriptor)
            result = graph.set(name, value)
            assert result.successful, (name, value, result.reason)
            assert graph.value(name) == pytest.approx(value), name
            assert graph.set(name, before).successful, name
    finally:
        graph.close()



@pytest.mark.parametrize('node_name', NODES)
def test_parameter_messages_rclpy_cannot_read_are_refused_and_the_node_lives_on(node_name):
    """A type code that is no parameter type, sent as a raw request: rclpy's service raised
    ValueError out of the executor, which ended the node. An empty name: rclpy declared it."""
    graph = Graph(NODES[node_name])
    try:
        name = next(n for n in graph.call(graph.client.list_parameters()).result.names
                    if n not in ROS_OWN)
        before = graph.value(name)
        valid = Parameter(name, value=before).to_parameter_msg()
        bogus = ParameterMessage(name=name, value=ParameterValue(type=200))
        nameless = ParameterMessage(name='', value=ParameterValue(
            type=ParameterType.PARAMETER_INTEGER, integer_value=1))
        services = {kind: graph.helper.create_client(kind, f'/{node_name}/{path}') for kind, path
                    in ((SetParameters, 'set_parameters'),
                        (SetParametersAtomically, 'set_parameters_atomically'))}
        results = graph.call(services[SetParameters].call_async(SetParameters.Request(
            parameters=[bogus, nameless, valid]))).results
        assert [r.successful for r in results] == [False, False, True]
        assert results[0].reason == f'{name}: unknown parameter type 200'
        assert results[1].reason == 'a parameter needs a name'
        result = graph.call(services[SetParametersAtomically].call_async(
            SetParametersAtomically.Request(parameters=[valid, bogus]))).result
        assert not result.successful and 'unknown parameter type' in result.reason
        assert graph.spinner.is_alive()
        assert '' not in graph.call(graph.client.list_parameters()).result.names
        assert graph.value(name) == before
    finally:
        graph.close()


def test_detector_parameter_set_acts_on_the_next_frame():
    from test_node import Harness, ring_message

    harness = Harness()
    try:
        harness.wait_for_subscribers()
        harness.send(ring_message(stamp_sec=1))
        assert harness.spin_until(lambda: harness.received['grasp_candidates'])
        assert len(harness.received['grasp_candidates'][-1].grasps) > 1
        (result,) = harness.node.set_parameters([Parameter('max_grasps', value=1)])
        assert result.successful
        harness.send(ring_message(stamp_sec=2))
        assert harness.spin_until(
            lambda: harness.received['grasp_candidates'][-1].header.stamp.sec == 2)
        assert len(harness.received['grasp_candidates'][-1].grasps) == 1
    finally:
        harness.close()


def test_bridge_rate_parameters_act_without_a_reset():
    graph = Graph(NODES['sim_bridge'])
    try:
        assert graph.set('real_time_factor', 20.0).successful
        assert graph.node.tick_timer.timer_period_ns == pytest.approx(world.TICK_S / 20.0 * 1e9,
                                                                      abs=1)
        assert graph.set('camera_rate_hz', 10.0).successful
        node = graph.node
        start = node.next_frame_s
        deadline = time.monotonic() + 30.0
        while node.next_frame_s < start + 0.35 and time.monotonic() < deadline:
            time.sleep(0.01)
        first = node.next_frame_s
        while node.next_frame_s == first and time.monotonic() < deadline:
            time.sleep(0.005)
        assert node.next_frame_s - first == pytest.approx(0.1)
    finally:
        graph.close()


def planner_inputs(graph):
    """Publishers of the planner's candidates and joint states and a client of its action,
    once the planner subscribes; with the deadline (monotonic s) the test keeps to."""
    publisher = graph.helper.create_publisher(GraspCandidates, 'grasp_candidates', 10)
    joints = graph.helper.create_publisher(JointState, 'joint_states', 10)
    execute = ActionClient(graph.helper, ExecuteGrasp, 'planner/execute_grasp')
    deadline = time.monotonic() + 30.0
    while (publisher.get_subscription_count() == 0 or joints.get_subscription_count() == 0
           ) and time.monotonic() < deadline:
        time.sleep(0.01)
    return publisher, joints, execute, deadline


def test_a_goal_waits_for_fresh_candidates_on_the_robots_clock():
    """Candidates stale when the goal arrives, fresh ones a moment later (a detector lagging
    on a loaded machine): the goal plans on them instead of failing as stale."""
    graph = Graph(NODES['planner'])
    try:
        publisher, joints, execute, deadline = planner_inputs(graph)
        planner = graph.node

        def send(candidates_s: int, robot_s: float) -> None:
            candidates = GraspCandidates(schema='grasp_vision/candidates/1', width=640,
                                         height=480)
            candidates.header.stamp.sec = candidates_s
            publisher.publish(candidates)
            state = JointState()
            state.header.stamp.sec, fraction = int(robot_s), robot_s % 1.0
            state.header.stamp.nanosec = int(round(fraction * 1e9))
            joints.publish(state)
            while (planner.candidates_stamp != candidates_s or planner.robot_time() < robot_s
                   ) and time.monotonic() < deadline:
                time.sleep(0.01)

        send(1, 6.0)
        assert execute.wait_for_server(timeout_sec=30.0)
        handle = graph.call(execute.send_goal_async(ExecuteGrasp.Goal()))
        result = handle.get_result_async()
        for step in range(1, 5):  # the robot's clock runs on, still without fresh candidates
            send(1, 6.0 + 0.1 * step)
        assert not result.done()
        send(6, 6.5)
        assert 'camera_info' in graph.call(result).result.message  # past the staleness
    finally:
        graph.close()


def test_planner_parameter_set_acts_on_the_next_execute():
    graph = Graph(NODES['planner'])
    try:
        publisher, joints, execute, deadline = planner_inputs(graph)
        planner = graph.node
        candidates = GraspCandidates(schema='grasp_vision/candidates/1', width=640, height=480)
        candidates.header.stamp.sec = 1
        publisher.publish(candidates)
        state = JointState()
        state.header.stamp.sec = 6
        joints.publish(state)
        while (planner.candidates is None or planner.robot_time() < 6.0) \
                and time.monotonic() < deadline:
            time.sleep(0.01)
        assert execute.wait_for_server(timeout_sec=30.0)

        def outcome():
            handle = graph.call(execute.send_goal_async(ExecuteGrasp.Goal()))
            return graph.call(handle.get_result_async()).result.message

        assert 'old' in outcome()
        assert graph.set('candidates_max_age_s', 10).successful  # an integer is taken
        assert 'camera_info' in outcome()
        assert planner._pose_parameter() is None
        assert graph.set('camera_pose', [0.1, 0.2, 1.0, 1.0, 0.0, 0.0, 0.0]).successful
        position, rotation = planner._pose_parameter()
        assert list(position) == [0.1, 0.2, 1.0] and rotation[2, 2] == pytest.approx(-1.0)
    finally:
        graph.close()
