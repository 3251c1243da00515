"""The ``planner`` node: grasp candidates in, a capture executed on the robot (SPEC 4).

Subscribes ``grasp_candidates`` (``grasp_vision_interfaces/GraspCandidates``, converted
once into typed :class:`grasp_vision.candidates.Candidates` by
:mod:`grasp_vision.candidates_msg`; an inconsistent
message is refused whole), ``camera_info`` (K), ``camera_pose`` (the optical frame in
``world``; parameter ``camera_pose`` is the fallback for a static calibration),
``joint_states``, ``palm/pose`` and ``tactile`` (``grasp_vision_interfaces/TactileState``,
typed once by :mod:`grasp_executor.tactile_msg`; the Barrett's pads correct position errors
as it executes, :func:`grasp_executor.executor.execute`, unless ``tactile_correction`` is
false or no reading is fresh). Serves the action ``~/execute_grasp``
(``grasp_vision_interfaces/ExecuteGrasp``): a goal plans on the newest candidates (``rank``
-1: the planner's choice; a rank >= 0: that triplet only; ``object_id``, or ``pick_nearest``
with a point ``near`` in the camera's optical frame: that object only; the fingers keep
clear of the other objects, :func:`grasp_executor.direct.plan_direct`; when no grasp of any
object is reachable, a push that makes room, :mod:`grasp_executor.push`, after which the
goal ends unsuccessful with strategy ``push``) and runs the capture phase by phase, with
feedback at each phase; publishes ``hand/joint_trajectory``, ``palm/target``
(world frame) and ``capture/status`` (``DiagnosticStatus``: phase, strategy and the checked
conditions as key-values) at each phase transition. One goal runs at a time: a goal sent
while one runs is rejected. A cancel stops the running phase at its next step, opens the
hand and lifts clear, and the goal ends CANCELED.

Which capture follows from the camera's pose: looking down, the object lies on the table
and the Barrett hand grasps it directly (SPEC 3.3); looking side-on along world y, the object
stands and the two finger units pinch it directly or capture it (paper B, SPEC 3.4), from
its silhouette's top angle and ``friction_coefficient``. Joint states from several
publishers (an arm's and a hand's driver) are merged by joint name. Time is the robot's:
phases wait on ``joint_states`` stamps (simulated time in the sim; the newest stamp, so
publishers a little out of step do not turn it back) and commands are stamped with it. A
phase fails when it takes longer than its plan plus ``phase_timeout_s`` of the robot's time
(so a loaded machine, which slows the sim and the planner alike, never fails a phase), when
the robot's ``joint_states`` stop for ``joint_states_timeout_s`` of wall time, and when the
robot's clock goes back by more than :data:`CLOCK_JITTER_S` (it was reset). On failure the
hand opens and lifts clear, and the goal is aborted with the phase and the reason.
"""
from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from grasp_executor import (
    baselines,
    capture,
    direct,
    executor,
    geometry,
    hands,
    push,
    standing,
    tactile,
    tactile_msg,
)
from grasp_executor.capture import Phase
from grasp_executor.configuration import SearchStoppedError
from grasp_vision.allocator import map_large_blocks, release_free_pages
from grasp_vision.camera import PinholeCamera
from grasp_vision.candidates import SCHEMA, Candidates
from grasp_vision.candidates_msg import CandidatesError, message_to_candidates
from grasp_vision.config import choice_check
from grasp_vision.conversions import stamp_seconds
from grasp_vision.node import CheckedParameters, GuardedNode, problem_status, run_node
from grasp_vision.problems import ProblemLog
from grasp_vision.threads import single_threaded_blas
from grasp_vision_interfaces.action import ExecuteGrasp
from grasp_vision_interfaces.msg import GraspCandidates, TactileState

WORLD_FRAME = 'world'
CLOCK_JITTER_S = 0.1  # joint_states this much older than the robot's time keep its clock
FUTURE_TOLERANCE_S = 1.0  # candidates stamped this far after the robot's time are stale
# A failed pick of a lying object sends it to the back of the order of later goals that name
# no object (grasp_executor.direct.pickable_objects) until a pick succeeds, for this long of
# the robot's time (and not across a clock restart).
FAILED_PICK_MEMORY_S = 120.0
DEPTH_TOLERANCE = 0.05  # the detector's object-plane depth may differ this much (fraction)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
PROBE_SLACK_M = 0.03  # the back-face probe may go this far in front of the seen front face
MIN_STANDING_DEPTH_M = 0.003  # a measured front face and the probed back closer: an error
PROBE_BUDGET_S = 30.0  # robot seconds a phase without waypoints (the probe) may take
PADS_WAIT_S = 0.5  # robot seconds a goal waits for the pads' first fresh readings
PADS_WAIT_STEP_S = 0.05


class CaptureError(Exception):
    """A capture cannot go on; the message says why."""


class CancelledError(CaptureError):
    """The ExecuteGrasp goal was cancelled: the running phase stops."""


class RosRobot:
    """The :class:`grasp_executor.executor.Robot` of the planner: commands go out on topics,
    time and joint states come from ``joint_states``."""

    def __init__(self, node: PlannerNode, timeout_s: float, stall_s: float,
                 cancelled=lambda: False) -> None:
        self.node, self.timeout_s, self.stall_s = node, timeout_s, stall_s
        self.cancelled = cancelled  # () -> bool: the goal's cancel was requested
        self.phase_started = node.robot_time()
        self.phase_budget = timeout_s
        self.on_correction = lambda kind, text: None  # told every tactile correction

    def tactile(self):
        """The newest tactile readings by pad name, or None when none is fresh."""
        return self.node.fresh_tactile()

    def start_phase(self, duration_s: float) -> None:
        """A phase of ``duration_s`` planned robot seconds starts now (robot time)."""
        self.phase_started = self.node.robot_time()
        self.phase_budget = duration_s + self.timeout_s

    def move(self, palm, joints, efforts=None) -> None:
        target = PoseStamped()
        target.header.frame_id = WORLD_FRAME
        target.header.stamp = self.node.robot_stamp()
        target.pose.position.x, target.pose.position.y, target.pose.position.z = (
            float(v) for v in palm[:3])
        (target.pose.orientation.x, target.pose.orientation.y, target.pose.orientation.z,
         target.pose.orientation.w) = hands.palm_quaternion(palm)
        self.node.palm_pub.publish(target)
        names = list(joints)
        caps = None if not efforts else np.array(
            [[efforts.get(n, self.node.barrett.effort_limit(n)) for n in names]])
        self.play(names, np.array([[joints[n] for n in names]]), np.array([0.0]), caps)

    def play(self, names, positions, times, efforts) -> None:
        message = JointTrajectory(joint_names=list(names))
        message.header.stamp = self.node.robot_stamp()
        for k, t in enumerate(times):
            whole = int(t)
            point = JointTrajectoryPoint(
                positions=[float(v) for v in positions[k]],
                time_from_start=Duration(sec=whole, nanosec=int(round((t - whole) * 1e9))))
            if efforts is not None:
                point.effort = [float(v) for v in efforts[k]]
            message.points.append(point)
        self.node.trajectory_pub.publish(message)

    def joints(self):
        values = self.node.joint_values
        return ({name: position for name, (position, _) in values.items()},
                {name: effort for name, (_, effort) in values.items()})

    def wait(self, seconds: float) -> None:
        target = self.node.robot_time() + seconds
        last_seen = self.node.robot_time()
        last_change = time.monotonic()
        while True:
            now = self.node.robot_time()
            if now >= target - 1e-6:
                return
            if now < last_seen - 1e-6:
                raise CaptureError(f"the robot's clock went back from {last_seen:.2f} s to "
                                   f'{now:.2f} s: it was reset')
            if now != last_seen:
                last_seen, last_change = now, time.monotonic()
            if time.monotonic() - last_change > self.stall_s:
                raise CaptureError(f'joint_states stopped for {self.stall_s:.1f} s')
            if now - self.phase_started > self.phase_budget:
                raise CaptureError(f'phase exceeded its budget of {self.phase_budget:.1f} s '
                                   "of the robot's time")
            if self.node.context_shutdown():
                raise CaptureError('the node is shutting down')
            if self.cancelled():
                raise CancelledError('cancelled')
            time.sleep(0.002)


class PlannerNode(GuardedNode):
    """Thin ROS wrapper around the planning cores (:mod:`grasp_executor.direct`,
    :mod:`grasp_executor.standing`) and the phase executor."""

    def __init__(self, **kwargs) -> None:
        super().__init__('planner', **kwargs)
        self._declare_parameters()
        self.barrett = hands.load_barrett(
            self.get_parameter('barrett_config').value or hands.default_hand_config('barrett'))
        self.units = hands.load_finger_units(
            self.get_parameter('finger_units_config').value
            or hands.default_hand_config('finger_units'))
        self.candidates: Candidates | None = None  # the newest, typed once at the edge
        self.camera_k = None
        self.camera_pose = None  # from the camera_pose topic
        self.joint_values: dict[str, tuple[float, float]] = {}  # name: (position, effort)
        self.joint_stamp = Time()  # the robot's time: the newest joint_states stamp
        self.palm = None  # (x, y, z, yaw) from palm/pose
        self.palm_stamp = -math.inf  # its robot time (s)
        self.busy = threading.Lock()
        self.problems = ProblemLog(self.get_logger())
        self.captures = {'run': 0, 'succeeded': 0, 'last': 'none'}
        self.failed_picks: list[tuple[float, np.ndarray]] = []  # (robot time, centroid x, y)
        self.pick_target: np.ndarray | None = None  # the planned object's centroid
        sensing = MutuallyExclusiveCallbackGroup()  # in order: the robot's clock never jumps
        self.create_subscription(GraspCandidates, 'grasp_candidates', self._on_candidates, 2,
                                 callback_group=sensing)
        self.create_subscription(CameraInfo, 'camera_info', self._on_camera_info,
                                 qos_profile_sensor_data, callback_group=sensing)
        self.create_subscription(PoseStamped, 'camera_pose', self._on_camera_pose, LATCHED,
                                 callback_group=sensing)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, 10,
                                 callback_group=sensing)
        self.trajectory_pub = self.create_publisher(JointTrajectory, 'hand/joint_trajectory', 10)
        self.palm_pub = self.create_publisher(PoseStamped, 'palm/target', 10)
        self.status_pub = self.create_publisher(DiagnosticStatus, 'capture/status', 10)
        self.create_subscription(PoseStamped, 'palm/pose', self._on_palm_pose, 10,
                                 callback_group=sensing)
        self.pads = {*tactile.barrett_pad_names(self.barrett.proximal_joints).values(),
                     *tactile.finger_unit_pad_names(len(self.units.homes))}
        self.tactile: dict[str, tactile.PadReading] = {}  # the newest reading of each pad
        self.stuck_pads: set[str] = set()  # pads pressed in free space at a goal's start
        # Its own group: 120 Hz of pads must not queue the joint_states that make the clock.
        self.create_subscription(TactileState, 'tactile', self._on_tactile, 20,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.action_server = ActionServer(
            self, ExecuteGrasp, '~/execute_grasp', execute_callback=self._on_goal,
            goal_callback=self._accept_goal, cancel_callback=self._accept_cancel,
            callback_group=ReentrantCallbackGroup())
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self._publish_diagnostics, callback_group=sensing)
        self.log_ready(f'action {self.get_fully_qualified_name()}/execute_grasp')

    def _declare_parameters(self) -> None:
        table = CheckedParameters(self)
        table.number('friction_coefficient', 0.4,
                     'Assumed finger-object friction coefficient: the friction cones of the '
                     'Barrett closing directions, and direct pinch (psi <= 2 atan mu) vs '
                     'capture.', 0.01, 2.0)
        table.number('squeeze_rad', 0.15,
                     'Barrett: how far each finger is driven past the angle where it stopped '
                     'on the object (rad), times its force weight; it bounds how far a finger '
                     'runs on if the object gives way (the effort caps set the force).', 0.0, 0.5)
        table.number('object_mass_kg', 0.1,
                     "Assumed object mass (kg): sizes the finger units' push and squeeze "
                     'forces.', 0.001, 5.0)
        table.number('approach_height_m', 0.3,
                     'Barrett: palm height above the table for the approach (m).', 0.1, 1.0)
        table.number('lift_height_m', 0.10,
                     'Barrett: how far the palm lifts the object (m).', 0.0, 0.5)
        table.number('object_top_height_m', 0.02,
                     "Height above the table of the plane in which a lying object's contours "
                     'are seen (its top face, m).', 0.0, 0.2)
        table.number('standing_depth_m', 0.04,
                     "Assumed depth of a standing object along the side camera's axis (m): "
                     'the fingertips work in its middle plane and retract behind it.',
                     0.005, 0.1)
        table.number('phase_timeout_s', 10.0,
                     'Robot time a phase may take beyond its planned duration before it fails '
                     '(s; the robot clock of joint_states, so a loaded machine does not count).',
                     0.5, 600.0)
        table.number('joint_states_timeout_s', 3.0,
                     'Wall time without a new joint_states after which the robot counts as '
                     'stopped and the phase fails (s).', 0.2, 600.0)
        table.number('candidates_max_age_s', 1.0,
                     'Newest grasp candidates older than this (robot time, s) are stale.',
                     0.0, 60.0)
        table.number('candidates_wait_s', 3.0,
                     'Robot time a goal waits for fresh candidates when the newest are stale '
                     '(a detector that lags on a loaded machine) before it fails (s).',
                     0.0, 60.0)
        table.declare('push_to_make_room', True, ParameterDescriptor(
            description='Barrett: when no grasp of any object is reachable (a goal that names '
            'no object and no rank), push one object with a fingertip to where the planner '
            'predicts a grasp of it becomes reachable (grasp_executor/push.py); the goal then '
            "ends unsuccessful with strategy 'push', and the next goal plans on the next "
            'candidates.'))
        table.declare('tactile_correction', True, ParameterDescriptor(
            description='Barrett: correct position errors by the tactile pads on the topic '
            'tactile (guarded descent, a re-grasp from the touches when a finger misses, '
            'squeeze on slip); false, or no fresh readings: by the joint efforts alone.'))
        table.number('tactile_max_age_s', 0.1,
                     'Tactile readings older than this (robot time, s) count as none.',
                     0.005, 5.0)
        table.declare('barrett_config', '', ParameterDescriptor(
            description='Barrett hand YAML (joint names, dimensions); empty: the package '
            'config/barrett_bh8_282.yaml.', read_only=True))
        table.declare('finger_units_config', '', ParameterDescriptor(
            description='Two-finger-unit hand YAML; empty: the package '
            'config/finger_units.yaml.', read_only=True))
        table.declare('grasp_source', 'detector', ParameterDescriptor(
            description='Lying objects: detector (the published triplets) or a benchmark '
            'baseline without them: centroid (three fingers at 120 degrees round the '
            "silhouette's centroid) or antipodal (the outline's best antipodal pinch)."),
            choice_check('grasp_source', baselines.SOURCES))
        table.declare('camera_pose', [0.0], ParameterDescriptor(
            description='Fallback camera pose [x, y, z, qx, qy, qz, qw] of the optical frame '
            'in world, used until camera_pose arrives; [0.0]: none.'), _camera_pose_check)

    def _pose_parameter(self):
        """The ``camera_pose`` parameter's (position, rotation), None for [0.0]."""
        values = list(self.get_parameter('camera_pose').value)
        return _unit_pose(values) if len(values) == 7 else None

    # --- subscriptions -------------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        status = problem_status(
            f'{self.get_name()}: capture planning', 'grasp_executor', self.problems,
            {'capturing': self.busy.locked(), 'captures_run': self.captures['run'],
             'captures_succeeded': self.captures['succeeded'],
             'last_capture': self.captures['last'],
             'candidates': 'received' if self.candidates is not None else 'none'})
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)

    def _on_candidates(self, message: GraspCandidates) -> None:
        if message.schema != SCHEMA:
            self.problems.report('schema', f'grasp_candidates ignored: schema is not {SCHEMA!r}')
            return
        try:
            candidates = message_to_candidates(message)
        except CandidatesError as error:
            self.problems.report('structure', f'grasp_candidates ignored: {error}')
            return
        if not message.table.measured:  # a measured plane has its own depth
            self._check_depth(message.object_plane_depth_m)
        self.candidates = candidates

    @property
    def candidates_stamp(self) -> float:
        """The newest candidates' image stamp on the robot's clock (s); -inf for none."""
        candidates = self.candidates
        return -math.inf if candidates is None else candidates.stamp_s

    def _check_depth(self, depth_m: float) -> None:
        """Warn (once) when the detector's object-plane depth contradicts the camera pose: a
        camera looking down from height h sees a lying object's top face, at
        ``object_top_height_m``, (h - top) / cos(tilt) away along its axis. (The planner maps
        the pixels with its own K, pose and height; the detector's depth sizes its regions.)"""
        pose = self.camera_pose if self.camera_pose is not None else self._pose_parameter()
        if pose is None or not depth_m > 0.0:
            return
        position, rotation = pose
        look_down = -rotation[2, 2]
        if look_down <= math.cos(0.5):
            return  # side-on: the plane is found by the probe, not from this depth
        expected = (position[2] - self.get_parameter('object_top_height_m').value) / look_down
        if abs(depth_m - expected) > DEPTH_TOLERANCE * expected:
            self.problems.report(
                'object_plane_depth', f'the detector sizes fingers, tolerances and the span '
                f'in pixels for an object plane {depth_m:.3f} m away (object_plane_depth_m), '
                f'but the camera is {position[2]:.3f} m above the table, so a top face at '
                f'object_top_height_m is {expected:.3f} m away: its grasp regions are '
                f"{abs(depth_m / expected - 1) * 100:.0f} % off in size; set the detector's "
                'object_plane_depth_m')

    def _on_camera_info(self, message: CameraInfo) -> None:
        try:
            PinholeCamera.from_k(list(message.k))
        except ValueError as error:
            self.problems.report('camera_info', f'camera_info ignored: {error}')
            return
        self.camera_k = np.array(message.k, float).reshape(3, 3)

    def _on_camera_pose(self, message: PoseStamped) -> None:
        pose = _world_pose(message)
        if pose is None:
            self.problems.report('camera_pose',
                                 'camera_pose ignored: not a unit pose in world')
            return
        self.camera_pose = pose

    def _on_joint_state(self, message: JointState) -> None:
        problem = _joint_state_problem(message)
        if problem is not None:
            self.problems.report(*problem)
            return
        now = stamp_seconds(message.header.stamp)
        restarted = now < self.robot_time() - CLOCK_JITTER_S
        if restarted and self.candidates_stamp > now + FUTURE_TOLERANCE_S:
            self.candidates = None  # the robot's clock restarted (a sim reset): stale ones
        efforts = message.effort if len(message.effort) == len(message.name) else [0.0] * len(
            message.name)
        merged = {} if restarted else dict(self.joint_values)  # a new dict: executes read it
        merged.update(zip(message.name, zip(message.position, efforts, strict=True), strict=True))
        self.joint_values = merged
        if restarted or now > self.robot_time():
            self.joint_stamp = message.header.stamp

    def _on_tactile(self, message: TactileState) -> None:
        readings, problems = tactile_msg.message_to_readings(message)
        for key, text in problems:
            self.problems.report(f'tactile_{key}', f'tactile pad ignored: {text}')
        unknown = sorted(set(readings) - self.pads)
        if unknown:
            self.problems.report('tactile_unknown_pad', f'tactile pads {unknown} ignored: the '
                                 f'hand has {sorted(self.pads)}')
        self.tactile = {**self.tactile, **{name: reading for name, reading in readings.items()
                                           if name in self.pads}}

    def fresh_tactile(self) -> dict[str, tactile.PadReading] | None:
        """The pads' newest readings within ``tactile_max_age_s`` of the robot's time (a
        stuck pad left out), or None when there are none."""
        oldest = self.robot_time() - self.get_parameter('tactile_max_age_s').value
        fresh = {name: reading for name, reading in self.tactile.items()
                 if reading.stamp_s >= oldest and name not in self.stuck_pads}
        return fresh or None

    def _check_pads(self, wait: Callable[[float], None] | None = None) -> bool:
        """At a goal's start (the hand open in free space): whether fresh tactile readings
        of a pad that is not stuck are there; a pad that reads a touch now is stuck
        (flooding) and left out of this capture. Each finding is logged once. With ``wait``
        (robot seconds: the execution's), readings are awaited for up to
        :data:`PADS_WAIT_S` of robot time: on a loaded machine the pads' messages may trail
        the joint states by more than ``tactile_max_age_s``."""
        self.stuck_pads = set()
        readings = self.fresh_tactile()
        waited = 0.0
        while readings is None and wait is not None and waited < PADS_WAIT_S - 1e-9:
            wait(PADS_WAIT_STEP_S)
            waited += PADS_WAIT_STEP_S
            readings = self.fresh_tactile()
        if readings is None:
            self.problems.report('tactile_silent', 'no fresh tactile readings: closing by '
                                 'the joint efforts alone')
            return False
        self.stuck_pads = {name for name, reading in readings.items() if reading.touching}
        if self.stuck_pads:
            self.problems.report('tactile_stuck', f'tactile pads {sorted(self.stuck_pads)} '
                                 'read a touch with the hand in free space: not used')
        return len(self.stuck_pads) < len(readings)

    def _on_palm_pose(self, message: PoseStamped) -> None:
        pose = _world_pose(message)
        if pose is None:
            self.problems.report('palm_pose', 'palm/pose ignored: not a unit pose in world')
            return
        position, rotation = pose
        yaw = Rotation.from_matrix(rotation).as_euler('xyz')[2]
        self.palm = (*(float(v) for v in position), float(yaw))
        self.palm_stamp = stamp_seconds(message.header.stamp)

    def robot_time(self) -> float:
        """Seconds on the robot's clock: the newest joint_states stamp."""
        return stamp_seconds(self.joint_stamp)

    def robot_stamp(self):
        """The robot's time as a stamp (commands carry it: a robot whose clock restarted
        can tell commands sent before)."""
        return self.joint_stamp

    def context_shutdown(self) -> bool:
        return not self.context.ok()

    # --- execution -----------------------------------------------------------------------

    def _status(self, level: bytes, strategy: str, phase: str, message: str,
                conditions: dict | None = None) -> None:
        values = [KeyValue(key='strategy', value=strategy), KeyValue(key='phase', value=phase)]
        values += [KeyValue(key=str(key), value=_text(value))
                   for key, value in (conditions or {}).items()]
        self.status_pub.publish(DiagnosticStatus(level=level, name='planner: capture',
                                                 message=message, hardware_id='grasp_executor',
                                                 values=values))

    def _accept_goal(self, goal) -> GoalResponse:
        """One capture at a time: a goal while one runs is rejected, as is a rank or an
        object id below -1."""
        if self.busy.locked() or goal.rank < -1 or goal.object_id < -1:
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _accept_cancel(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def _on_goal(self, goal_handle) -> ExecuteGrasp.Result:
        result = ExecuteGrasp.Result(strategy='none', phase='none')
        if not self.busy.acquire(blocking=False):
            result.message = 'rejected: a capture is running'
            goal_handle.abort()
            return result
        try:
            outcome = self._execute(goal_handle)
            result.success, result.strategy, result.phase, result.message = outcome
        except Exception as error:  # a bug must not take the node down: report it
            self.get_logger().error(f'execute_grasp failed unexpectedly: {error!r}')
            self._status(DiagnosticStatus.ERROR, 'none', 'internal', repr(error))
            result.message = f'internal error: {error!r}'
        finally:
            self.captures['run'] += 1
            self.captures['succeeded'] += int(result.success)
            self.captures['last'] = result.message
            release_free_pages()  # the capture's temporaries: see grasp_vision.allocator
            self.busy.release()
        if goal_handle.is_cancel_requested and not result.success:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _execute(self, goal_handle) -> tuple[bool, str, str, str]:
        """(success, strategy, phase reached, message) of one goal."""

        def feedback(phase: str, message: str) -> None:
            goal_handle.publish_feedback(ExecuteGrasp.Feedback(phase=phase, message=message))

        feedback('plan', 'planning on the newest candidates')
        self._await_fresh_candidates(lambda: goal_handle.is_cancel_requested)
        self.pick_target = None
        try:
            hand, strategy, run, chosen = self._plan(
                goal_handle.request.rank, lambda: goal_handle.is_cancel_requested,
                goal_handle.request)
        except SearchStoppedError:
            self._status(DiagnosticStatus.WARN, 'none', 'plan', 'cancelled')
            return False, 'none', 'plan', 'cancelled in plan: the hand did not move'
        except CaptureError as error:
            self._status(DiagnosticStatus.ERROR, 'none', 'plan', str(error))
            return False, 'none', 'plan', f'plan: {error}'
        self._status(DiagnosticStatus.OK, strategy, 'plan', 'planned', {
            'candidates_stamp': self.candidates.stamp_text, **chosen})
        robot = RosRobot(self, self.get_parameter('phase_timeout_s').value,
                         self.get_parameter('joint_states_timeout_s').value,
                         lambda: goal_handle.is_cancel_requested)
        current = {'phase': 'plan', 'count': 0}

        def on_correction(kind: str, text: str) -> None:
            self._status(DiagnosticStatus.OK, strategy, current['phase'], 'corrected',
                         {'correction': kind, 'detail': text})
            feedback(current['phase'], f'{strategy}: {text}')

        robot.on_correction = on_correction

        def on_phase(phase):
            if goal_handle.is_cancel_requested:
                raise CancelledError('cancelled')
            current['phase'] = phase.name
            current['count'] += 1
            waypoints = phase.targets.get('waypoints')
            robot.start_phase(waypoints[-1][0] if waypoints else PROBE_BUDGET_S)
            self._status(DiagnosticStatus.OK, strategy, phase.name, 'running', phase.conditions)
            feedback(phase.name, f'{strategy}: {phase.name}')

        try:
            ok, phase, message = run(robot, on_phase)
        except CancelledError:
            ok, phase, message = False, current['phase'], 'cancelled'
        except (CaptureError, ValueError) as error:
            ok, phase, message = False, current['phase'], str(error)
        if self.pick_target is not None and ok:
            self.failed_picks.clear()
        elif self.pick_target is not None and message != 'cancelled':
            self.failed_picks.append((self.robot_time(), self.pick_target))
        if ok and strategy == 'push':  # room made, nothing grasped: a new plan is next
            self.failed_picks.clear()
            self._status(DiagnosticStatus.OK, strategy, phase, 'done', {'push': chosen['push']})
            feedback('retreat', 'push done; the hand goes clear')
            self._retreat(robot, hand)
            return False, strategy, phase, (f"push: {chosen['push']}; no grasp was reachable "
                                            'before it: send the goal again on new candidates')
        if ok:
            self._status(DiagnosticStatus.OK, strategy, phase, 'done')
            return True, strategy, phase, f"{strategy}: done ({current['count']} phases)"
        self._status(DiagnosticStatus.ERROR, strategy, phase, message)
        robot.cancelled = lambda: False  # the retreat runs to its end
        feedback('retreat', 'opening the hand and lifting clear')
        self._retreat(robot, hand)
        if message == 'cancelled':
            return False, strategy, phase, f'{strategy} cancelled in {phase}: hand opened'
        return False, strategy, phase, f'{strategy} failed in {phase}: {message}'

    def _await_fresh_candidates(self, cancelled) -> None:
        """Wait while the newest candidates are stale or no camera_info or camera pose (the
        topic's, or the parameter) has come, until
        ``candidates_wait_s`` of the robot's time has passed, joint_states stop
        (``joint_states_timeout_s`` of wall time), the robot's clock goes back, or
        ``cancelled()``; :meth:`_plan` then judges them. A detector on a loaded machine lags
        the robot's clock, and a goal sent just after fresh candidates were seen elsewhere
        may find this node's newest a little old (or, just after start-up, its camera_info
        or camera_pose subscription not yet matched)."""
        max_age = self.get_parameter('candidates_max_age_s').value
        start = self.robot_time()
        until = start + self.get_parameter('candidates_wait_s').value
        stall_s = self.get_parameter('joint_states_timeout_s').value
        seen, changed = start, time.monotonic()
        while (self.robot_time() - self.candidates_stamp > max_age or self.camera_k is None
               or (self.camera_pose is None and self._pose_parameter() is None)):
            now = self.robot_time()
            if now >= until or now < seen or cancelled() or self.context_shutdown():
                return
            if now != seen:
                seen, changed = now, time.monotonic()
            elif time.monotonic() - changed > stall_s:
                return
            time.sleep(0.005)

    def _plan(self, rank: int = -1, stop=None, goal=None):
        """(hand, strategy, run(robot, on_phase), what was chosen) for the newest candidates:
        the executed grasp's rank among the candidates for the Barrett (``rank`` >= 0: that grasp
        only; the ``goal``'s named object only), the object's for the finger units. ``stop``
        () -> bool ends the Barrett's search with
        :class:`grasp_executor.configuration.SearchStoppedError`."""
        if self.candidates is None:
            raise CaptureError('no grasp candidates received yet')
        age = self.robot_time() - self.candidates_stamp
        if age > self.get_parameter('candidates_max_age_s').value:
            raise CaptureError(f'the newest grasp candidates are {age:.1f} s old')
        if age < -FUTURE_TOLERANCE_S:
            raise CaptureError(f"the newest grasp candidates are stamped {-age:.1f} s after "
                               "the robot's time (its clock restarted)")
        if self.camera_k is None:
            raise CaptureError('no valid camera_info received yet')
        pose = self.camera_pose if self.camera_pose is not None else self._pose_parameter()
        if pose is None:
            raise CaptureError('no camera_pose received and no camera_pose parameter')
        position, rotation = pose
        look_down = -rotation[2, 2]  # optical axis (z) against world up
        mu = self.get_parameter('friction_coefficient').value
        if look_down > math.cos(0.5):
            return self._plan_lying(position, rotation, mu, rank, stop,
                                    None if goal is None else self._named_object(goal))
        if abs(look_down) < math.sin(0.3):
            if rank != -1 or goal is not None and (goal.object_id != -1 or goal.pick_nearest):
                raise CaptureError('a standing object is captured as a whole (its largest '
                                   'silhouette): send rank -1 and no object')
            return self._plan_standing(position, rotation, mu)
        raise CaptureError('the camera looks neither down at the table nor side-on')

    def _require_joints(self, names) -> None:
        missing = sorted(set(names) - set(self.joint_values))
        if missing:
            raise CaptureError(f"joint_states lack the hand's joints {missing}")

    def _named_object(self, goal) -> int | None:
        """The object id a goal names (``pick_nearest``: the object nearest the image point
        of ``near``), None when it names none; :class:`CaptureError` when it names one that
        the newest candidates do not have."""
        candidates = self.candidates
        listed = ', '.join(str(obj.id) for obj in candidates.objects) or 'none'
        if goal.pick_nearest:
            near = np.array([goal.near.x, goal.near.y, goal.near.z], float)
            if not np.isfinite(near).all() or near[2] <= 0.0:
                raise CaptureError('near must be a finite point in front of the camera (z > 0 '
                                   f'in its optical frame), got {near.tolist()}')
            pixel = self.camera_k @ (near / near[2])
            found = candidates.nearest(pixel[:2])
            if found is None:
                raise CaptureError('no object in the newest candidates to pick near '
                                   f'{near.round(3).tolist()}')
            return found.id
        if goal.object_id >= 0 and candidates.object(goal.object_id) is None:
            raise CaptureError(f'object {goal.object_id} is not in the newest candidates '
                               f'(objects: {listed}); ids are per document, and a picked '
                               'object leaves them')
        return goal.object_id if goal.object_id >= 0 else None

    def _recent_failures(self) -> list[np.ndarray]:
        """The centroids of the failed picks still remembered (:data:`FAILED_PICK_MEMORY_S`)."""
        now = self.robot_time()
        self.failed_picks = [(t, c) for t, c in self.failed_picks
                             if now - FAILED_PICK_MEMORY_S <= t <= now + CLOCK_JITTER_S]
        return [c for _, c in self.failed_picks]

    def _plan_lying(self, position, rotation, mu, rank: int = -1, stop=None,
                    object_id: int | None = None):
        model = self.barrett
        self._require_joints(model.spread_joints + model.proximal_joints)
        candidates = self.candidates
        if rank >= 0:
            candidates = candidates.only_rank(rank)
            if not candidates.grasps:
                raise CaptureError(f'no grasp of rank {rank} among the '
                                   f'{len(self.candidates.grasps)} candidates')
            if object_id is not None and candidates.grasps[0].object_id != object_id:
                raise CaptureError(f'the grasp of rank {rank} is of object '
                                   f'{candidates.grasps[0].object_id}, not {object_id}')
        source = self.get_parameter('grasp_source').value
        table_z, top = direct.measured_geometry(candidates, position, rotation)
        if top is None:
            top = self.get_parameter('object_top_height_m').value
        heights = (top, self.get_parameter('approach_height_m').value,
                   self.get_parameter('lift_height_m').value)
        below = position - np.array([0.0, 0.0, table_z])  # planned as if the table were at 0
        rejected = Counter()
        centroids = direct.centroids_on_plane(candidates, self.camera_k, below, rotation, top)
        pickable = None if object_id is not None or rank >= 0 else direct.pickable_objects(
            centroids, self._recent_failures())
        if pickable is not None and source != 'detector':  # a baseline takes the largest
            object_id = max(pickable, key=lambda i: candidates.object(i).area_px)
        if source == 'detector':
            plan = direct.plan_direct(candidates, self.camera_k, below, rotation, model,
                                      mu, *heights, rejected=rejected, hand_search=rank < 0,
                                      stop=stop,
                                      pickable=pickable if object_id is None else {object_id})
        else:
            plan = baselines.plan_baseline(source, candidates, self.camera_k, below,
                                           rotation, model, mu, *heights, object_id=object_id)
        if plan is None and source == 'detector' and object_id is None and rank < 0 and \
                self.get_parameter('push_to_make_room').value:
            pushed = push.plan_push(candidates, self.camera_k, below, rotation, model, mu,
                                    top, heights[1], pickable=pickable, stop=stop)
            if pushed is not None:
                return self._push_plan(pushed, table_z, rejected)
        if plan is None:
            count = len([g for g in candidates.grasps
                         if object_id is None or g.object_id == object_id])
            why = f' ({direct.describe_rejections(rejected)})' if rejected else ''
            raise CaptureError(f'none of the {count} grasp candidates is reachable by the '
                               f'Barrett hand{why}' if source == 'detector' else
                               f'the {source} baseline found no grasp the hand reaches')
        settings = executor.ExecutionSettings(squeeze_rad=self.get_parameter('squeeze_rad').value)
        self.pick_target = centroids.get(plan.object_id)

        phases = direct.raised(plan.phases, table_z)

        def run(robot, on_phase):
            touch = None
            if self.get_parameter('tactile_correction').value and self._check_pads(robot.wait):
                touch = direct.barrett_touch(model, robot.tactile, mu, robot.on_correction)
            return executor.execute(
                robot, phases, model.proximal_joints, settings,
                lambda angles, tip: table_z + direct.palm_height(
                    model, angles, tip - table_z, plan.configuration),
                on_phase, model.distal_joints, touch)

        chosen = {'rank': plan.rank, 'source': plan.source, 'object_id': plan.object_id,
                  'palm_tilt_rad': plan.configuration.tilt_rad,
                  'table_z_m': round(table_z, 4),
                  'object_top_height_m': round(direct.object_top(candidates, plan.object_id,
                                                                 top), 4),
                  'geometry': 'measured' if candidates.table is not None else 'configured'}
        if plan.source == 'detector':  # where the contacts may lie, for the trials' residuals
            chosen['regions_m'] = direct.grasp_regions(
                candidates, plan.rank, plan.configuration, self.camera_k, below, rotation,
                top).ravel().tolist()
        if plan.tolerance_m is not None:  # the hand's own search: what its contacts tolerate
            chosen.update(tolerance_m=plan.tolerance_m, mu_min=plan.mu_min)
        if rejected:
            chosen['rejected'] = direct.describe_rejections(rejected)
        return 'barrett', 'direct', run, chosen

    def _push_plan(self, pushed: push.Push, table_z: float, rejected: Counter):
        """(hand, strategy, run, chosen) of a push that makes room (:meth:`_plan_lying`)."""
        model = self.barrett
        phases = direct.raised(pushed.phases, table_z)

        def run(robot, on_phase):
            return executor.execute(robot, phases, model.proximal_joints,
                                    executor.ExecutionSettings(), None, on_phase,
                                    model.distal_joints)
        return 'barrett', 'push', run, {
            'object_id': pushed.object_id, 'push': pushed.describe(),
            'push_length_m': round(pushed.length_m, 4),
            'gap_before_m': round(pushed.gap_before_m, 4),
            'gap_after_m': round(pushed.gap_after_m, 4), 'table_z_m': round(table_z, 4),
            'rejected': direct.describe_rejections(rejected)}

    def _plan_standing(self, position, rotation, mu):
        units = self.units
        self._require_joints(units.joint_names)
        if abs(rotation[1, 2]) < math.cos(0.1):
            raise CaptureError("the side camera must look along world y, the finger units' "
                                'approach axis')
        target = self.candidates.largest()
        if target is None:
            raise CaptureError('no object in the grasp candidates')
        measured = target.face_depth_m is not None and target.centroid_px is not None
        try:  # the largest object's outer contour, on its front face (stereo: measured)
            points, depth = geometry.silhouette_to_plane(
                target.outer, self.camera_k, position, rotation,
                face=(target.centroid_px, target.face_depth_m) if measured else None)
            triangle = capture.triangle_of_silhouette(points[:, [0, 2]],
                                                      pixel_m=depth / self.camera_k[0, 0])
        except ValueError as error:
            raise CaptureError(f'standing object: {error}') from error
        front_y = float(points[:, 1].mean())
        configured_depth = self.get_parameter('standing_depth_m').value
        mass = self.get_parameter('object_mass_kg').value
        strategy = capture.choose_strategy(triangle.top_angle, mu)

        def run(robot, on_phase):
            on_phase(Phase('probe', {}, {'front_y_m': front_y}))
            back = executor.probe_back_face(robot, units, triangle.g, front_y - PROBE_SLACK_M,
                                            max(0.5 * mu * mass * capture.GRAVITY, 0.05))
            depth_m = standing_depth(front_y, back, configured_depth if not measured else None)
            _, phases = standing.plan_standing(
                triangle, mass, mu, units.tip_radius, back - 0.5 * depth_m,
                standing.retract_y(back, units.tip_radius), units.max_effort)
            phases[0].conditions.update(back_y_m=round(back, 4), depth_m=round(depth_m, 4))
            return executor.execute_waypoints(robot, units, phases, on_phase=on_phase)

        return 'finger_units', strategy, run, {
            'object_id': target.id, 'geometry': 'measured' if measured else 'configured',
            'front_y_m': round(front_y, 4)}

    def _retreat(self, robot: RosRobot, hand: str) -> None:
        """Open the hand and lift clear after a failure (best effort, logged)."""
        robot.start_phase(5.0)
        try:
            if hand == 'barrett':
                opened = {name: 0.0 for name in self.barrett.proximal_joints}
                started = self.robot_time()
                robot.play(list(opened), np.zeros((1, len(opened))), np.array([0.5]), None)
                robot.wait(0.5)
                if not started <= self.palm_stamp <= self.robot_time() + 1e-6:
                    raise CaptureError('no palm/pose since the failure: the palm stays')
                x, y, _, yaw = self.palm
                robot.move((x, y, self.get_parameter('approach_height_m').value, yaw), opened)
                robot.wait(1.0)
            else:
                names = list(self.units.joint_names)
                positions, _ = robot.joints()
                out = [positions.get(n, 0.0) for n in names]
                for unit in self.units.joints:  # pull the tips back along y, then home
                    out[names.index(unit[2])] = self.units.limits[2][1]
                robot.play(names, np.array([out, [0.0] * len(names)]), np.array([0.8, 2.0]),
                           None)
                robot.wait(2.0)
        except CaptureError as error:
            self.get_logger().error(f'retreat after the failure failed: {error}')


def standing_depth(front_y: float, back_y: float, configured_m: float | None) -> float:
    """A standing object's depth along y (m): ``configured_m`` (``standing_depth_m``, mono),
    or with None the probed back face's y less the measured front face's (stereo). Raises
    :class:`CaptureError` when the back lies less than :data:`MIN_STANDING_DEPTH_M` behind
    the front (the probe or the measurement is wrong)."""
    if configured_m is not None:
        return configured_m
    depth = back_y - front_y
    if depth < MIN_STANDING_DEPTH_M:
        raise CaptureError(f'the probed back face (y = {back_y:.3f} m) lies {depth * 1e3:.1f} '
                           f'mm behind the measured front face (y = {front_y:.3f} m)')
    return depth


def _camera_pose_check(values) -> str | None:
    values = list(values)
    if values == [0.0] or (len(values) == 7 and _unit_pose(values) is not None):
        return None
    return ('camera_pose must be [x, y, z, qx, qy, qz, qw] with finite values and a unit '
            f'quaternion, or [0.0] for none; got {values}')


def _pose_values(message: PoseStamped) -> list[float]:
    p, q = message.pose.position, message.pose.orientation
    return [p.x, p.y, p.z, q.x, q.y, q.z, q.w]


def _world_pose(message: PoseStamped) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`_unit_pose` of a pose stamped in the world frame (or unstamped), else None."""
    if message.header.frame_id not in ('', WORLD_FRAME):
        return None
    return _unit_pose(_pose_values(message))


def _unit_pose(values: list[float]) -> tuple[np.ndarray, np.ndarray] | None:
    """Position (3,) and rotation matrix (3, 3) of [x, y, z, qx, qy, qz, qw]; None when a
    value is not finite or the quaternion is not of unit length."""
    if not np.isfinite(values).all() or abs(np.linalg.norm(values[3:]) - 1.0) > 1e-3:
        return None
    return np.array(values[:3]), Rotation.from_quat(values[3:]).as_matrix()


def _joint_state_problem(message: JointState) -> tuple[str, str] | None:
    """(key, reason) when a joint_states message cannot be used, else None. Velocities and
    efforts may be empty; efforts of another length are read as none."""
    names, positions = list(message.name), np.array(message.position, float)
    if len(positions) != len(names):
        return ('joint_states_length', f'joint_states ignored: {len(names)} names but '
                f'{len(positions)} positions')
    if len(set(names)) != len(names):
        return 'joint_states_names', 'joint_states ignored: a joint is named twice'
    if not all(np.isfinite(np.array(values, float)).all()
               for values in (positions, message.velocity, message.effort)):
        return ('joint_states_non_finite',
                'joint_states ignored: a position, velocity or effort is NaN or infinite')
    return None


def _text(value) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    if isinstance(value, dict):
        return json.dumps({k: round(v, 6) if isinstance(v, float) else v
                           for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return json.dumps([round(float(v), 6) for v in value])
    return str(value)


def print_usage() -> None:
    print('usage: planner [--ros-args -p friction_coefficient:=MU ...]\n' + __doc__)


def main(args=None) -> None:
    map_large_blocks()
    single_threaded_blas()
    run_node(PlannerNode, sys.argv if args is None else args, 'planner', print_usage,
             (ValueError,), threads=4)


if __name__ == '__main__':
    main()
