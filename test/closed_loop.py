"""The three nodes on one private rclpy Context, as the node tests run them (not a test)."""
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from grasp_executor.node import PlannerNode
from grasp_vision.node import DetectorNode, HandOverExecutor
from grasp_vision_interfaces.action import ExecuteGrasp
from sim_bridge.node import SimBridgeNode

CAMERA = ['--ros-args', '-r', 'image:=camera/image_raw', '-r', 'camera_info:=camera/camera_info']


class ClosedLoop:
    """sim_bridge, detector and planner with a helper node that watches ``capture/status``
    and sends ``planner/execute_grasp`` goals; the simulator and the detector spin on one
    thread, the planner and the helper on a :class:`~grasp_vision.node.HandOverExecutor` (the
    planner's goals wait on its subscriptions; rclpy's own multi-threaded executor starves
    the other threads of the process, the simulator's among them)."""

    def __init__(self, scene: str, sim_params=(), planner_params=(), detector_params=()
                 ) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        # A real-time factor this machine keeps: an always-overdue simulator timer delays the
        # planner's commands in rclpy's executor by several ticks, which guarded moves notice.
        self.sim = SimBridgeNode(context=self.context, parameter_overrides=[
            Parameter('real_time_factor', value=2.5), Parameter('camera_rate_hz', value=2.0),
            Parameter('scene', value=scene), *sim_params])
        self.depth = 0.58 if scene == 'overhead' else 0.6
        self.detector = self.new_detector(detector_params)
        # Phase budgets are robot time (the default); the joint_states watchdog is wall time
        # (a real robot's), and in one process the simulator shares the interpreter with the
        # detector and the planner, so it is wide here.
        self.planner = PlannerNode(context=self.context, cli_args=CAMERA, parameter_overrides=[
            Parameter('joint_states_timeout_s', value=30.0), *planner_params])
        self.helper = rclpy.create_node('planner_test_helper', context=self.context)
        self.statuses: list[DiagnosticStatus] = []
        self.helper.create_subscription(DiagnosticStatus, 'capture/status',
                                        self.statuses.append, 50)
        self.client = ActionClient(self.helper, ExecuteGrasp, 'planner/execute_grasp')
        self.reset_client = self.helper.create_client(Trigger, 'sim_bridge/reset')
        self.world_executor = SingleThreadedExecutor(context=self.context)
        self.planner_executor = HandOverExecutor(num_threads=3, context=self.context)
        for node, executor in ((self.sim, self.world_executor),
                               (self.detector, self.world_executor),
                               (self.planner, self.planner_executor),
                               (self.helper, self.planner_executor)):
            executor.add_node(node)
        self.spinners = [threading.Thread(target=executor.spin, daemon=True)
                         for executor in (self.world_executor, self.planner_executor)]
        for spinner in self.spinners:
            spinner.start()

    def new_detector(self, extra=()) -> DetectorNode:
        return DetectorNode(context=self.context, cli_args=CAMERA, parameter_overrides=[
            Parameter('object_plane_depth_m', value=self.depth), *extra])

    @staticmethod
    def wait_for(condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not condition():
            time.sleep(0.01)
        return condition()

    def call(self, client, timeout: float = 240.0):
        future = client.call_async(Trigger.Request())
        assert self.wait_for(future.done, timeout)
        return future.result()

    def ready(self, timeout: float = 60.0) -> None:
        """Wait until the planner has candidates, camera info and pose."""
        planner = self.planner
        assert self.wait_for(lambda: planner.candidates is not None
                             and planner.camera_k is not None
                             and planner.camera_pose is not None, timeout)
        assert self.client.wait_for_server(timeout_sec=timeout)

    def send_goal(self, rank: int = -1, feedback=None, timeout: float = 30.0):
        """Send an ExecuteGrasp goal; returns its goal handle (accepted or not)."""
        future = self.client.send_goal_async(ExecuteGrasp.Goal(rank=rank),
                                             feedback_callback=feedback)
        assert self.wait_for(future.done, timeout)
        return future.result()

    def result(self, handle, timeout: float = 240.0):
        """The ``(status, result)`` of an accepted goal."""
        future = handle.get_result_async()
        assert self.wait_for(future.done, timeout)
        answer = future.result()
        return answer.status, answer.result

    def execute(self, rank: int = -1, timeout: float = 240.0):
        """One ExecuteGrasp goal once the planner is ready; returns its result."""
        self.ready()
        handle = self.send_goal(rank)
        assert handle.accepted
        return self.result(handle, timeout)[1]

    def lowest_point(self) -> float:
        """Height (m) of the lowest point of the simulated object."""
        sim = self.sim
        return sim.world.bullet.getAABB(sim.body, physicsClientId=sim.world.client)[0][2]

    def in_sim_thread(self, action) -> None:
        """Run ``action()`` on the simulator's thread, between two of its ticks."""
        done = threading.Event()

        def once():
            timer.cancel()
            if not done.is_set():
                action()
                done.set()

        timer = self.sim.create_timer(0.001, once)
        assert done.wait(30.0)
        self.sim.destroy_timer(timer)

    def close(self) -> None:
        for executor in (self.world_executor, self.planner_executor):
            executor.shutdown()
        for spinner in self.spinners:
            spinner.join(timeout=10.0)
        for node in (self.sim, self.detector, self.planner, self.helper):
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
