"""Planner success through ``~/execute_grasp``: random held-out lying objects in the sim (issue 4).

    .venv/bin/python bench/planner_trials.py [--lying N] [--seed S] [--rtf RTF]

Runs the sim_bridge, detector and planner nodes in this process on a private localhost
graph; for each object (:func:`sim_bridge.library.random_lying`: eight kinds, with and
without holes): set the sim's ``object`` and ``scene``, ``~/reset``, wait for grasp
candidates of the new scene, send a ``planner/execute_grasp`` goal, and judge in the sim:
success when the object's centre of mass ends at least 0.08 m above where it started.
Detector and planner assume mu = 0.5 (the sim's finger-object friction is 0.6). Prints one
line per trial and the rate.

Upright prisms go through ``run_trials`` instead (``bench/heldout_specs.py`` writes random
ones): in one process the finger units' guarded moves (a command and a 20 ms wait per
0.15 mm step) share one interpreter with the sim and the detector and overrun their phase
budgets (0 of 3 captured at a real-time factor of 1, against 6 of 6 built-ins through
``run_trials``).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', os.path.join(
    os.path.dirname(os.path.abspath(__file__)), '..', 'config', 'fastdds_localhost.xml'))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from grasp_executor.node import PlannerNode  # noqa: E402
from grasp_vision.node import DetectorNode, HandOverExecutor  # noqa: E402
from grasp_vision_interfaces.action import ExecuteGrasp  # noqa: E402
from grasp_vision_interfaces.msg import GraspCandidates  # noqa: E402
from sim_bridge import bodies, library  # noqa: E402
from sim_bridge.node import SimBridgeNode  # noqa: E402

CAMERA = ['--ros-args', '-r', 'image:=camera/image_raw', '-r', 'camera_info:=camera/camera_info']
DETECTOR_PARAMS = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'config',
                               'detector.yaml')


def wait_for(condition, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        time.sleep(0.01)
    return condition()


class Graph:
    """The three nodes on one context: the world and the detector on one executor, the
    planner (whose service waits on its subscriptions) on a multi-threaded one."""

    def __init__(self, real_time_factor: float) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.sim = SimBridgeNode(context=self.context, parameter_overrides=[
            Parameter('real_time_factor', value=real_time_factor),
            Parameter('camera_rate_hz', value=2.0)])
        self.detector = DetectorNode(context=self.context,
                                     cli_args=CAMERA + ['--params-file', DETECTOR_PARAMS])
        self.planner = PlannerNode(context=self.context, cli_args=CAMERA)
        self.helper = rclpy.create_node('planner_trials', context=self.context)
        self.execute = ActionClient(self.helper, ExecuteGrasp, 'planner/execute_grasp')
        self.documents = 0
        self.helper.create_subscription(GraspCandidates, 'grasp_candidates', self._count, 10)
        self.reset = self.helper.create_client(Trigger, 'sim_bridge/reset')
        self.executors = [SingleThreadedExecutor(context=self.context),
                          HandOverExecutor(num_threads=3, context=self.context)]
        for node, executor in ((self.sim, 0), (self.detector, 0), (self.planner, 1),
                               (self.helper, 1)):
            self.executors[executor].add_node(node)
        self.threads = [threading.Thread(target=e.spin, daemon=True) for e in self.executors]
        for thread in self.threads:
            thread.start()

    def _count(self, _message) -> None:
        self.documents += 1

    def call(self, client, timeout: float):
        future = client.call_async(Trigger.Request())
        if not wait_for(future.done, timeout):
            return None
        return future.result()

    def goal(self, timeout: float):
        """The result of one ExecuteGrasp goal (rank -1), None when none came in time."""
        sent = self.execute.send_goal_async(ExecuteGrasp.Goal())
        if not wait_for(sent.done, 30.0) or not sent.result().accepted:
            return None
        done = sent.result().get_result_async()
        return done.result().result if wait_for(done.done, timeout) else None

    def trial(self, path: str, scene: str, mu: float, depth: float) -> dict:
        self.sim.set_parameters([Parameter('object', value=path),
                                 Parameter('scene', value=scene)])
        self.detector.set_parameters([Parameter('object_plane_depth_m', value=depth),
                                      Parameter('friction_coefficient', value=mu)])
        self.planner.set_parameters([Parameter('friction_coefficient', value=mu)])
        started = time.monotonic()
        reset = self.call(self.reset, 30.0)
        if reset is None or not reset.success:
            return {'success': False, 'error': f'reset: {reset and reset.message}'}
        seen = self.documents
        if not wait_for(lambda: self.documents >= seen + 2 and self.planner.document is not None,
                        60.0):
            return {'success': False, 'error': 'no grasp candidates after the reset'}
        start = bodies.body_pose(self.sim.world.bullet, self.sim.world.client, self.sim.body)[0]
        response = self.goal(300.0)
        end = bodies.body_pose(self.sim.world.bullet, self.sim.world.client, self.sim.body)[0]
        rise = float(end[2] - start[2])
        message = 'timeout' if response is None else response.message
        return {'success': bool(response and response.success and rise >= 0.08),
                'rise_m': round(rise, 4), 'message': message,
                'time_s': round(time.monotonic() - started, 1)}

    def close(self) -> None:
        for executor in self.executors:
            executor.shutdown()
        for thread in self.threads:
            thread.join(timeout=10.0)
        for node in (self.sim, self.detector, self.planner, self.helper):
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--lying', type=int, default=16)
    parser.add_argument('--seed', type=int, default=2026)
    parser.add_argument('--rtf', type=float, default=3.0,
                        help="the sim's real_time_factor (about 3 is what this machine keeps)")
    arguments = parser.parse_args()
    rng = np.random.default_rng(arguments.seed)
    folder = tempfile.mkdtemp(prefix='planner_trials_')
    specs = [library.random_lying(rng, k) for k in range(arguments.lying)]
    graph = Graph(arguments.rtf)
    outcomes = []
    try:
        for spec in specs:
            path = os.path.join(folder, spec['name'] + '.json')
            with open(path, 'w', encoding='utf-8') as stream:
                json.dump(spec, stream)
            outcome = graph.trial(path, 'overhead', 0.5, 0.6 - spec['thickness_m'])
            outcomes.append(outcome['success'])
            print(json.dumps({'object': spec['name'], 'set': 'lying', **outcome}), flush=True)
    finally:
        graph.close()
    if outcomes:
        print(f'lying: {sum(outcomes)}/{len(outcomes)} '
              f'({100.0 * sum(outcomes) / len(outcomes):.0f} %) lifted')


if __name__ == '__main__':
    main()
