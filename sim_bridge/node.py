"""The ``sim_bridge`` node: the PyBullet world behind a ROS graph (SPEC 4).

The table, the objects of parameter ``object`` (a built-in name, an object spec file, or a
scene file of several lying objects, :mod:`sim_bridge.scenes`), the ``overhead`` or
``side`` camera (the side scene adds a table-coloured
backdrop), a hand (``hand``: ``barrett``, the overhead
scene's default, ``finger_units``, the side scene's default, or ``none``), ``~/reset`` and
``~/nudge_object`` (``grasp_vision_interfaces/NudgeObject``: the (first) object moved
unannounced, a test input for the tactile corrections) and ``~/take_object``
(``std_srvs/Trigger``: the object held highest, at least :data:`TAKE_MIN_RISE_M` above where
it was spawned, is taken away, as an operator takes a picked object from the hand).
Publishes ``camera/image_raw`` (rgb8) and ``camera/camera_info`` at ``camera_rate_hz`` of
simulated time, ``camera_pose`` (transient local, the optical frame in ``world``),
ground-truth ``object_pose`` (the first object on the table) and ``object_poses``
(``geometry_msgs/PoseArray``: every object on the table, in the scene's order),
``joint_states``, ``palm/pose`` (Barrett hand only),
``tactile`` (``grasp_vision_interfaces/TactileState``: every pad of the hand, sampled at
every physics step, the mean since the last message at ``tactile_rate_hz`` of simulated
time; :mod:`sim_bridge.tactile`) and ``/clock`` (simulated time; all stamps use it), and with
``stereo`` a rectified pair on ``left|right/image_rect`` and ``left|right/camera_info``
(stereo_image_proc's names; one stamp for both). ``textures``, ``table_height_m`` and the
overhead camera's ``camera_tilt_rad``/``camera_azimuth_rad`` set up the scene for the stereo
head. Subscribes
``hand/joint_trajectory`` (interpolated by ``time_from_start``; point efforts, when given,
cap the joints' efforts; a trajectory naming unknown joints, with non-increasing times, NaN
or targets beyond the limits is refused whole), ``palm/target`` (in ``world``, within
:data:`PALM_WORKSPACE_M`) and ``palm/trajectory`` (``trajectory_msgs/MultiDOFJointTrajectory``
of the one joint ``palm``: a timed path of palm poses in ``world``, followed from the palm's
target when it comes, the target updated at every physics step, as an arm's Cartesian
controller would; a later ``palm/target`` or path replaces it); commands stamped in the
simulated future (sent before a reset) are refused. Bad input is refused whole, logged
once per kind and counted in ``/diagnostics`` (every simulated second).
"""
from __future__ import annotations

import math
import os
import sys
import threading

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped, Transform
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import (
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

from grasp_executor import hands, tactile_msg
from grasp_vision.candidates import stamp_text
from grasp_vision.candidates_msg import CandidatesError, message_to_document
from grasp_vision.config import choice_check
from grasp_vision.conversions import rgb_to_image, stamp_seconds
from grasp_vision.detector import document_stamp
from grasp_vision.node import CheckedParameters, GuardedNode, problem_status, run_node
from grasp_vision.problems import ProblemLog
from grasp_vision.threads import single_threaded_blas
from grasp_vision_interfaces.action import ExecuteGrasp
from grasp_vision_interfaces.msg import GraspCandidates, TactileState
from grasp_vision_interfaces.srv import NudgeObject
from sim_bridge import bodies, finger_units, hand_sim, library, tactile, trajectories, world

WORLD_FRAME = 'world'
CAMERA_FRAME = 'camera_optical_frame'
HAND_HOME = (0.0, 0.4, 0.3)  # out of the overhead camera's view, palm facing down
CAMERA_RATE_HZ = 5.0  # camera_rate_hz's default
SCENE_HANDS = {'overhead': 'barrett', 'side': 'finger_units'}
PALM_WORKSPACE_M = ((-0.75, 0.75), (-0.75, 0.75), (0.0, 1.0))  # the arm's reach, world x y z
DIAGNOSTICS_PERIOD_S = 1.0  # simulated seconds between /diagnostics messages
PALM_JOINT = 'palm'  # the one joint a palm/trajectory names
FUTURE_STAMP_S = 0.5  # commands stamped this far after the simulated time are refused
NUDGE_MAX_M = 0.1  # the largest shift ~/nudge_object makes
TAKE_MIN_RISE_M = 0.05  # ~/take_object takes an object at least this far up
KEPT_IMAGES = 40  # camera frames run_trials keeps, to find the one a plan came from
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _object_check(value: str) -> str | None:
    try:
        library.resolve_scene(value)
    except (ValueError, OSError) as error:
        return f'object: {error}'
    return None


def _hand_config_check(value: str) -> str | None:
    if value and not os.path.isfile(value):
        return f'hand_config: no such file {value!r}'
    return None


def _stamp(seconds: float) -> Time:
    whole, nanoseconds = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    return Time(sec=whole, nanosec=nanoseconds)


class SimBridgeNode(GuardedNode):
    """Steps the world on a timer and publishes what a camera and a tracker would."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_bridge', **kwargs)
        self._declare_parameters()
        self.world = world.SimWorld(gui=self.get_parameter('gui').value)
        self.stereo_pubs = {}
        self.body = None  # the first object on the table (object_pose, ~/nudge_object)
        self.objects: dict[int, tuple[str, float]] = {}  # body: name, spawn height (m)
        self.hand = None
        self.problems = ProblemLog(self.get_logger())
        self.camera = world.overhead_camera()
        self.next_frame_s = 0.0
        self.image_pub = self.create_publisher(Image, 'camera/image_raw',
                                               qos_profile_sensor_data)
        self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info',
                                              qos_profile_sensor_data)
        self.camera_pose_pub = self.create_publisher(PoseStamped, 'camera_pose', LATCHED)
        self.object_pose_pub = self.create_publisher(PoseStamped, 'object_pose', 10)
        self.object_poses_pub = self.create_publisher(PoseArray, 'object_poses', 10)
        self.clock_pub = self.create_publisher(Clock, '/clock', 10)
        self.joint_pub = self.create_publisher(JointState, 'joint_states', 10)
        self.palm_pub = self.create_publisher(PoseStamped, 'palm/pose', 10)
        self.tactile_pub = self.create_publisher(TactileState, 'tactile', 50)
        self.tactile_steps = 2
        self.sampler = None
        self.create_subscription(JointTrajectory, 'hand/joint_trajectory', self._on_trajectory,
                                 10)
        self.create_subscription(PoseStamped, 'palm/target', self._on_palm_target, 10)
        self.create_subscription(MultiDOFJointTrajectory, 'palm/trajectory',
                                 self._on_palm_trajectory, 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(NudgeObject, '~/nudge_object', self._on_nudge)
        self.create_service(Trigger, '~/take_object', self._on_take)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        ok, message = self.rebuild()
        if not ok:
            raise ValueError(message)
        self.tick_timer = self.create_timer(self._tick_period_s(), self._tick)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.log_ready(f'service {self.get_fully_qualified_name()}/reset')

    def _declare_parameters(self) -> None:
        table = CheckedParameters(self)
        table.declare('object', 'box', ParameterDescriptor(
            description='Built-in object name (' + ', '.join(library.BUILT_IN)
            + '), path of an object spec JSON file, or of a scene file of several lying '
            'objects; applied by ~/reset.'), _object_check)
        table.declare('scene', 'overhead', ParameterDescriptor(
            description='Camera set-up: overhead (looking down) or side (looking along +y); '
            'applied by ~/reset.'), choice_check('scene', tuple(SCENE_HANDS)))
        table.number('camera_rate_hz', CAMERA_RATE_HZ, 'Camera frames per second of '
                     'simulated time; 0 pauses the camera (no frames until it is raised).',
                     0.0, 60.0)
        table.number('tactile_rate_hz', 120.0,
                     'Tactile messages per second of simulated time (the pads are sampled '
                     'at every physics step; a message is the mean since the last; at most '
                     'the physics rate, 240); applied by ~/reset.', 1.0, 240.0)
        table.number('real_time_factor', 1.0, 'Simulated seconds per wall-clock second.',
                     0.1, 100.0)
        table.declare('hand', '', ParameterDescriptor(
            description='barrett, finger_units or none; empty: the scene default (barrett '
            'overhead, finger_units side); applied by ~/reset.'),
            choice_check('hand', ('', 'barrett', 'finger_units', 'none')))
        table.declare('hand_config', '', ParameterDescriptor(
            description='Hand YAML; empty: the package config/ file for the hand; applied by '
            '~/reset.'), _hand_config_check)
        table.declare('gui', False, ParameterDescriptor(
            description='Open a PyBullet window (DIRECT, headless, when false).',
            read_only=True))
        table.declare('seed', 0, ParameterDescriptor(
            description='Seed of the pose jitter applied at each reset (same seed, same run).',
            integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1, step=1)]))
        table.number('pose_jitter_m', 0.0,
                     'Uniform jitter of the object position at reset, +- this much (m).',
                     0.0, 0.1)
        table.number('pose_jitter_rad', 0.0,
                     'Uniform jitter of the object yaw at reset, +- this much (rad).', 0.0, 3.2)
        table.declare('image_encoding', 'rgb8', ParameterDescriptor(
            description='Encoding of the published images: rgb8 or bgr8.'),
            choice_check('image_encoding', ('rgb8', 'bgr8')))
        table.declare('stereo', False, ParameterDescriptor(
            description='Also publish a rectified stereo pair on left|right/image_rect and '
            'left|right/camera_info (the right P[0, 3] = -fx * baseline).'))
        table.number('stereo_baseline_m', 0.06, 'Distance between the stereo cameras (m).',
                     0.01, 0.5)
        table.declare('textures', False, ParameterDescriptor(
            description='Give the table and the object a value-noise texture a stereo '
            'matcher can work on (seeded by seed); applied by ~/reset.'))
        table.number('table_height_m', 0.0,
                     'Height of the table top in world (m); applied by ~/reset.', 0.0, 0.3)
        table.number('camera_tilt_rad', 0.0,
                     'Overhead camera: its axis this far off the vertical, 0.6 m from the '
                     'table point below the origin (rad); applied by ~/reset.', 0.0, 0.5)
        table.number('camera_azimuth_rad', 0.0,
                     'Overhead camera: the direction it leans towards, from world x '
                     '(rad); applied by ~/reset.', -3.2, 3.2)

    def _tick_period_s(self) -> float:
        return world.TICK_S / self.get_parameter('real_time_factor').value

    def _on_parameters_set(self, parameters) -> None:
        if any(parameter.name == 'real_time_factor' for parameter in parameters):
            self.tick_timer.timer_period_ns = int(self._tick_period_s() * 1e9)

    def rebuild(self) -> tuple[bool, str]:
        """Rebuild the scene from the parameters; on a bad parameter keep the old scene."""
        scene = self.get_parameter('scene').value
        hand = self.get_parameter('hand').value or SCENE_HANDS[scene]
        try:
            specs = library.resolve_scene(self.get_parameter('object').value)
            for spec in specs:
                self.world.check_loads(spec)
            model = None
            if hand == 'barrett':
                model = hands.load_barrett(self._hand_config(hand))
            elif hand == 'finger_units':
                model = hands.load_finger_units(self._hand_config(hand))
        except (ValueError, OSError) as error:
            return False, f'refused: {error}'
        rng = np.random.default_rng(self.get_parameter('seed').value)
        reach = self.get_parameter('pose_jitter_m').value
        turn = self.get_parameter('pose_jitter_rad').value
        jitter = (rng.uniform(-reach, reach), rng.uniform(-reach, reach), rng.uniform(-turn, turn))
        table = self.get_parameter('table_height_m').value
        self.world.reset(self.get_parameter('seed').value
                         if self.get_parameter('textures').value else None, table)
        self.objects = {}
        for spec in specs:  # a scene moves by one jitter, as a whole
            body = self.world.add_object(spec, jitter=jitter)
            self.objects[body] = (spec.name, bodies.body_pose(
                self.world.bullet, self.world.client, body)[0][2])
        self.body = next(iter(self.objects))
        if scene == 'side':
            self.world.add_backdrop()
        if hand == 'barrett':
            self.hand = hand_sim.SimHand(self.world, model, HAND_HOME,
                                         self.world.bullet.getQuaternionFromEuler([np.pi, 0, 0]))
        elif hand == 'finger_units':
            self.hand = finger_units.SimFingerUnits(self.world, model)
        else:
            self.hand = None
        self.sampler = None
        self.tactile_steps = max(1, round(1.0 / (world.TIME_STEP_S * self.get_parameter(
            'tactile_rate_hz').value)))
        if self.hand is not None:
            self.sampler = tactile.PadSampler(self.world.bullet, self.world.client,
                                              self.hand.pads())
            self.hand.on_step = self._on_physics_step
        if scene == 'overhead':
            self.camera = world.tilted_camera(self.get_parameter('camera_tilt_rad').value,
                                              self.get_parameter('camera_azimuth_rad').value,
                                              target=(0.0, 0.0, table))
        else:
            self.camera = world.side_camera(height_m=0.05 + table)
        self.next_frame_s = 0.0
        self.next_diagnostics_s = 0.0
        self._publish_camera_pose()
        names = ', '.join(name for name, _ in self.objects.values())
        return True, f"scene {scene} with object{'s' * (len(specs) > 1)} {names} and hand {hand}"

    def _hand_config(self, hand: str) -> str:
        return self.get_parameter('hand_config').value or hands.default_hand_config(hand)

    def _report(self, key: str, message: str) -> None:
        """Warn once per distinct problem; all are counted in ``/diagnostics``."""
        self.problems.report(key, message)

    def _publish_diagnostics(self) -> None:
        status = problem_status(f'{self.get_name()}: simulation', 'pybullet', self.problems,
                                {'sim_time_s': round(self.world.time_s, 3)})
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._header(WORLD_FRAME).stamp
        self.diagnostics_pub.publish(array)

    def _on_trajectory(self, message: JointTrajectory) -> None:
        if self.hand is None:
            self._report('no_hand', 'hand/joint_trajectory ignored: the scene has no hand')
            return
        allowed = self.hand.limits
        positions = [list(point.positions) for point in message.points]
        times = [stamp_seconds(point.time_from_start) for point in message.points]
        efforts = [list(point.effort) for point in message.points]
        if self._from_the_future('trajectory', message.header.stamp):
            return
        refusal = trajectories.validate(list(message.joint_names), positions, times, allowed,
                                        efforts)
        if refusal:
            key, reason = refusal
            self._report(f'trajectory:{key}', f'trajectory refused: {reason}')
            return
        self.hand.start_trajectory(list(message.joint_names), positions, times,
                                   efforts if any(efforts) else None)

    def _palm_command(self, topic: str, header) -> bool:
        """Whether a palm command on ``topic`` may be taken: the scene's hand has a palm,
        the command is in ``world`` and not from the simulated future (else reported)."""
        if not isinstance(self.hand, hand_sim.SimHand):
            self._report('no_palm', f"{topic} ignored: the scene's hand has no palm")
            return False
        if header.frame_id not in ('', WORLD_FRAME):
            self._report('palm_frame', f'{topic} refused: frame {header.frame_id!r} is not '
                         f'{WORLD_FRAME!r}')
            return False
        return not self._from_the_future(topic, header.stamp)

    def _on_palm_target(self, message: PoseStamped) -> None:
        if not self._palm_command('palm/target', message.header):
            return
        p, q = message.pose.position, message.pose.orientation
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
        if not np.isfinite(values).all() or abs(np.linalg.norm(values[3:]) - 1.0) > 1e-3:
            self._report('palm_values', 'palm/target refused: NaN or non-unit quaternion')
            return
        if any(not low <= v <= high for v, (low, high) in zip(values[:3], PALM_WORKSPACE_M,
                                                             strict=True)):
            self._report('palm_workspace', f'palm/target refused: ({p.x:.3f}, {p.y:.3f}, '
                         f'{p.z:.3f}) m is outside the workspace {PALM_WORKSPACE_M} m')
            return
        self.hand.set_palm_target(values[:3], values[3:])

    def _on_palm_trajectory(self, message: MultiDOFJointTrajectory) -> None:
        if not self._palm_command('palm/trajectory', message.header):
            return
        if list(message.joint_names) != [PALM_JOINT] or any(
                len(point.transforms) != 1 for point in message.points):
            self._report('palm_path:joints', f'palm/trajectory refused: it must name the one '
                         f'joint {PALM_JOINT!r}, one transform per point')
            return
        transforms = [point.transforms[0] for point in message.points]
        positions = [[t.translation.x, t.translation.y, t.translation.z] for t in transforms]
        orientations = [[t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]
                        for t in transforms]
        times = [stamp_seconds(point.time_from_start) for point in message.points]
        refusal = trajectories.validate_palm_path(positions, orientations, times,
                                                  PALM_WORKSPACE_M)
        if refusal:
            key, reason = refusal
            self._report(f'palm_path:{key}', f'palm/trajectory refused: {reason}')
            return
        self.hand.start_palm_path(positions, orientations, times)

    def _from_the_future(self, topic: str, stamp) -> bool:
        """Whether a command is stamped after the simulated time by more than
        :data:`FUTURE_STAMP_S` (reported): it was sent before a reset, for the old scene.
        Unstamped commands (zero) are taken."""
        seconds = stamp_seconds(stamp)
        if seconds <= self.world.time_s + FUTURE_STAMP_S:
            return False
        self._report('future_stamp', f'{topic} refused: stamped {seconds:.2f} s, after the '
                     f'simulated time {self.world.time_s:.2f} s (sent before a reset)')
        return True

    def _on_reset(self, request, response):
        response.success, response.message = self.rebuild()
        if not response.success:
            self.get_logger().warning(f'reset refused: {response.message}')
        return response

    def _on_nudge(self, request, response):
        """Move the object by (dx, dy) and turn it by dyaw, unannounced (a test input);
        refused for NaN, a shift beyond :data:`NUDGE_MAX_M` or a turn beyond pi."""
        values = (request.dx_m, request.dy_m, request.dyaw_rad)
        if not np.isfinite(values).all() or math.hypot(*values[:2]) > NUDGE_MAX_M \
                or abs(values[2]) > math.pi:
            response.success = False
            response.message = (f'refused: shift {values[:2]} m and turn {values[2]} rad '
                                f'must be finite, within {NUDGE_MAX_M} m and pi rad')
            self._report('nudge', f'nudge_object {response.message}')
            return response
        if self.body is None:
            response.success, response.message = False, 'refused: no object on the table'
            return response
        bodies.nudge(self.world.bullet, self.world.client, self.body, *values)
        response.success = True
        response.message = (f'object moved by ({values[0]:+.4f}, {values[1]:+.4f}) m and '
                            f'turned by {values[2]:+.3f} rad')
        return response

    def _on_take(self, request, response):
        """Take away the object held highest above where it was spawned, if at least
        :data:`TAKE_MIN_RISE_M` (a picked one)."""
        rises = {body: bodies.body_pose(self.world.bullet, self.world.client, body)[0][2] - z
                 for body, (_, z) in self.objects.items()}
        body = max(rises, key=rises.get, default=None)
        if body is None or rises[body] < TAKE_MIN_RISE_M:
            response.success = False
            response.message = (f'no object is {TAKE_MIN_RISE_M} m above where it lay: '
                                'nothing taken')
            return response
        name, _ = self.objects.pop(body)
        self.world.bullet.removeBody(body, physicsClientId=self.world.client)
        if body == self.body:
            self.body = next(iter(self.objects), None)
        response.success = True
        response.message = f'took {name} ({rises[body]:.3f} m up); {len(self.objects)} left'
        return response

    def _header(self, frame: str) -> Header:
        return Header(frame_id=frame, stamp=_stamp(self.world.time_s))

    def _publish_camera_pose(self) -> None:
        pose = PoseStamped(header=self._header(WORLD_FRAME))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(v) for v in self.camera.position)
        x, y, z, w = Rotation.from_matrix(self.camera.optical_rotation()).as_quat()
        pose.pose.orientation.x, pose.pose.orientation.y = float(x), float(y)
        pose.pose.orientation.z, pose.pose.orientation.w = float(z), float(w)
        self.camera_pose_pub.publish(pose)

    def _pose(self, body: int) -> PoseStamped:
        position, orientation = bodies.body_pose(self.world.bullet, self.world.client, body)
        pose = PoseStamped(header=self._header(WORLD_FRAME))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(v) for v in position)
        pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z, \
            pose.pose.orientation.w = (float(v) for v in orientation)
        return pose

    def _on_physics_step(self) -> None:
        """Sample the pads; at ``tactile_rate_hz`` publish their mean since the last."""
        self.sampler.sample()
        if self.sampler.steps >= self.tactile_steps:
            self.tactile_pub.publish(tactile_msg.readings_to_message(
                self.sampler.take(self.world.time_s), self._header('')))

    def _tick(self) -> None:
        if self.hand is None:
            self.world.step(world.TICK_S)
        else:
            self.hand.step(world.TICK_S)
        self.clock_pub.publish(Clock(clock=_stamp(self.world.time_s)))
        if self.world.time_s >= self.next_diagnostics_s:
            self.next_diagnostics_s = self.world.time_s + DIAGNOSTICS_PERIOD_S
            self._publish_diagnostics()
        poses = {body: self._pose(body) for body in self.objects}  # each body once a tick
        if self.body is not None:
            self.object_pose_pub.publish(poses[self.body])
        self.object_poses_pub.publish(PoseArray(header=self._header(WORLD_FRAME),
                                                poses=[p.pose for p in poses.values()]))
        if self.hand is not None:
            names, positions, velocities, efforts = self.hand.joint_states()
            self.joint_pub.publish(JointState(
                header=self._header(''), name=names, position=positions.tolist(),
                velocity=velocities.tolist(), effort=efforts.tolist()))
        if isinstance(self.hand, hand_sim.SimHand):
            self.palm_pub.publish(self._pose(self.hand.body))
        rate = self.get_parameter('camera_rate_hz').value
        if rate > 0.0 and self.world.time_s + 1e-9 >= self.next_frame_s:
            self.next_frame_s += 1.0 / rate
            if self.next_frame_s <= self.world.time_s:  # after a pause: no burst catching up
                self.next_frame_s = self.world.time_s + 1.0 / rate
            self._publish_frame()

    def _publish_frame(self) -> None:
        """The camera's frame, and with ``stereo`` the pair: its left camera is the camera
        itself (one render for both; ``camera_pose`` is then the pair's reference)."""
        header = self._header(CAMERA_FRAME)
        rgb = self._publish_view(self.camera, self.image_pub, self.info_pub, header, 0.0)
        if not self.get_parameter('stereo').value:
            return
        baseline = self.get_parameter('stereo_baseline_m').value
        if not self.stereo_pubs:
            self.stereo_pubs = {side: (
                self.create_publisher(Image, f'{side}/image_rect', qos_profile_sensor_data),
                self.create_publisher(CameraInfo, f'{side}/camera_info',
                                      qos_profile_sensor_data)) for side in ('left', 'right')}
        _, right = world.stereo_pair(self.camera, baseline)
        self._publish_view(self.camera, *self.stereo_pubs['left'], header, 0.0, rgb)
        self._publish_view(right, *self.stereo_pubs['right'],
                           self._header('stereo_right_optical_frame'),
                           -right.focal_px * baseline)

    def _publish_view(self, camera: world.Camera, image_pub, info_pub, header, tx: float,
                      rgb=None) -> np.ndarray:
        """Render one camera (unless ``rgb`` is its render) and publish its image and camera
        info (``tx`` = -f * baseline) under ``header``; returns the render."""
        if rgb is None:
            rgb, _ = self.world.render(camera)
        message = rgb_to_image(rgb, header)
        if self.get_parameter('image_encoding').value == 'bgr8':
            message = rgb_to_image(np.ascontiguousarray(rgb[..., ::-1]), header)
            message.encoding = 'bgr8'
        image_pub.publish(message)
        info = CameraInfo(header=header, width=camera.width, height=camera.height,
                          distortion_model='plumb_bob', d=[0.0] * 5)
        k = camera.k
        info.k = [float(v) for v in k.ravel()]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        info.p = [float(v) for v in camera.projection(tx).ravel()]
        info_pub.publish(info)

    def destroy_node(self) -> None:
        self.world.close()
        super().destroy_node()


def print_usage() -> None:
    print('usage: sim_bridge [--ros-args -p object:=NAME_OR_SPEC -p scene:=overhead|side '
          '-p hand:=barrett|finger_units|none ...]\n' + __doc__)


def main(args=None) -> None:
    single_threaded_blas()
    run_node(SimBridgeNode, sys.argv if args is None else args, 'sim_bridge', print_usage,
             (ValueError,))


def status_values(status) -> dict[str, str]:
    """A ``diagnostic_msgs/DiagnosticStatus``'s key-values as a dict."""
    return {value.key: value.value for value in status.values}


class GoalCall:
    """The pending result of an action goal, polled like a service call's future."""

    def __init__(self) -> None:
        self._done = threading.Event()
        self._result = None

    def finish(self, result) -> None:
        self._result = result
        self._done.set()

    def done(self) -> bool:
        return self._done.is_set()

    def result(self):
        return self._result


class TrialsClient(Node):
    """The ROS side of ``run_trials`` (:mod:`sim_bridge.trials`): keeps the newest message of
    each topic it watches, calls the nodes' services and publishes the shake's commands.
    Spun on its own thread; the trial logic polls it."""

    def __init__(self, **kwargs) -> None:
        super().__init__('run_trials', **kwargs)
        self.latest: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.statuses: list[dict[str, str]] = []  # the key-values of capture/status
        self.documents: list[dict] = []
        self.images: list[Image] = []
        self.executed: tuple[dict, dict | None, Image | None] = ({}, None, None)
        self.lock = threading.Lock()
        for topic, kind in (('object_pose', PoseStamped), ('object_poses', PoseArray),
                            ('palm/pose', PoseStamped),
                            ('joint_states', JointState),
                            ('hand/joint_trajectory', JointTrajectory),
                            ('palm/target', PoseStamped)):
            self.create_subscription(kind, topic, lambda m, t=topic: self._keep(t, m), 10)
        self.create_subscription(Image, 'camera/image_raw', self._on_image,
                                 qos_profile_sensor_data)
        self.create_subscription(GraspCandidates, 'grasp_candidates', self._on_candidates, 10)
        self.create_subscription(DiagnosticStatus, 'capture/status', self._on_status, 50)
        self.palm_pub = self.create_publisher(PoseStamped, 'palm/target', 10)
        self.palm_path_pub = self.create_publisher(MultiDOFJointTrajectory, 'palm/trajectory',
                                                   10)
        self.trajectory_pub = self.create_publisher(JointTrajectory, 'hand/joint_trajectory', 10)
        self.triggers = {name: self.create_client(Trigger, name)
                         for name in ('sim_bridge/reset', 'sim_bridge/take_object')}
        self.nudge_client = self.create_client(NudgeObject, 'sim_bridge/nudge_object')
        self.execute_client = ActionClient(self, ExecuteGrasp, 'planner/execute_grasp')
        self.parameter_clients = {name: self.create_client(SetParameters,
                                                           f'{name}/set_parameters')
                                  for name in ('sim_bridge', 'detector', 'planner')}

    def _keep(self, topic: str, message) -> None:
        with self.lock:
            self.latest[topic] = message
            self.counts[topic] = self.counts.get(topic, 0) + 1

    def _on_candidates(self, message: GraspCandidates) -> None:
        try:
            document = message_to_document(message)
        except CandidatesError:  # the planner refuses it too
            return
        with self.lock:
            self.documents.append(document)
            del self.documents[:-50]
        self._keep('grasp_candidates', message)

    def _on_image(self, message: Image) -> None:
        with self.lock:
            self.images.append(message)
            del self.images[:-KEPT_IMAGES]

    def _on_status(self, message: DiagnosticStatus) -> None:
        with self.lock:
            values = status_values(message)
            self.statuses.append(values)
            if message.message == 'planned':  # keep what the plan came from before it ages out
                plan = values
                stamp = plan.get('candidates_stamp')
                self.executed = (
                    plan,
                    next((d for d in reversed(self.documents)
                          if document_stamp(d) == stamp), None),
                    next((m for m in reversed(self.images)
                          if stamp_text(m.header.stamp.sec, m.header.stamp.nanosec)
                          == stamp), None))

    def ready(self, stereo: bool = False) -> bool:
        """Whether every service the trials use has a server and the nodes' subscriptions
        to each other's topics are in the graph (besides this node's own; with ``stereo``
        the detector's is to ``left/image_rect``, which this node does not take)."""
        services = all(c.service_is_ready() for c in (*self.triggers.values(),
                                                       *self.parameter_clients.values()))
        services = services and self.execute_client.server_is_ready() and \
            self.nudge_client.service_is_ready()
        images = ('left/image_rect', 1) if stereo else ('camera/image_raw', 2)
        return services and all(self.count_subscribers(topic) >= least for topic, least in (
            ('grasp_candidates', 2), images, ('joint_states', 2),
            ('hand/joint_trajectory', 2)))

    def nudge(self, dx: float, dy: float, dyaw: float):
        """Start a ``sim_bridge/nudge_object`` call; returns its future."""
        return self.nudge_client.call_async(NudgeObject.Request(dx_m=dx, dy_m=dy,
                                                                dyaw_rad=dyaw))

    def trigger(self, name: str):
        """Start a ``std_srvs/Trigger`` call; returns its future."""
        return self.triggers[name].call_async(Trigger.Request())

    def execute_grasp(self, rank: int = -1) -> GoalCall:
        """Send an ``ExecuteGrasp`` goal (the planner's choice of object); the call's result
        is the action's result (a rejected goal gives success False and says so)."""
        call = GoalCall()

        def on_goal(future) -> None:
            handle = future.result()
            if not handle.accepted:
                call.finish(ExecuteGrasp.Result(strategy='none', phase='none',
                                                message='goal rejected by the planner'))
                return
            handle.get_result_async().add_done_callback(
                lambda done: call.finish(done.result().result))

        self.execute_client.send_goal_async(ExecuteGrasp.Goal(rank=rank)).add_done_callback(
            on_goal)
        return call

    def set_parameters(self, node: str, values: dict):
        """Start setting parameters of ``node``; returns the future."""
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        return self.parameter_clients[node].call_async(request)

    def sim_time(self) -> float | None:
        """Simulated time (s) of the newest object poses (published with no object too)."""
        poses = self.latest.get('object_poses')
        return None if poses is None else stamp_seconds(poses.header.stamp)

    def object_positions(self) -> np.ndarray:
        """The newest positions (k, 3) of the objects on the table, in the scene's order."""
        poses = self.latest.get('object_poses')
        return np.array([[p.position.x, p.position.y, p.position.z]
                          for p in ([] if poses is None else poses.poses)]).reshape(-1, 3)

    def position(self, topic: str) -> np.ndarray | None:
        pose = self.latest.get(topic)
        if pose is None:
            return None
        p = pose.pose.position
        return np.array([p.x, p.y, p.z])

    def joint_positions(self) -> dict[str, float]:
        state = self.latest.get('joint_states')
        return {} if state is None else dict(zip(state.name, state.position, strict=False))

    def publish_palm_path(self, base: PoseStamped, times: list[float],
                          offsets: list[tuple[float, float, float]]) -> None:
        """A palm path through ``base``'s pose moved by ``offsets[k]`` (m, world) at
        ``times[k]`` (s from when the sim takes it, increasing)."""
        message = MultiDOFJointTrajectory(header=Header(frame_id=WORLD_FRAME),
                                          joint_names=[PALM_JOINT])
        position = base.pose.position
        for at, offset in zip(times, offsets, strict=True):
            whole, nanoseconds = divmod(int(round(at * 1e9)), 1_000_000_000)
            transform = Transform(rotation=base.pose.orientation)
            transform.translation.x = position.x + float(offset[0])
            transform.translation.y = position.y + float(offset[1])
            transform.translation.z = position.z + float(offset[2])
            message.points.append(MultiDOFJointTrajectoryPoint(
                transforms=[transform], time_from_start=Duration(sec=whole,
                                                                 nanosec=nanoseconds)))
        self.palm_path_pub.publish(message)

    def publish_home(self, joints: tuple[str, ...]) -> None:
        """The palm to :data:`HAND_HOME` (facing down, out of the camera's view) and
        ``joints`` open (0 rad in 0.5 s), as an arm returns a hand between picks."""
        pose = PoseStamped(header=Header(frame_id=WORLD_FRAME))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = HAND_HOME
        pose.pose.orientation.x, pose.pose.orientation.w = 1.0, 0.0  # about x by pi: down
        self.palm_pub.publish(pose)
        self.trajectory_pub.publish(JointTrajectory(joint_names=list(joints), points=[
            JointTrajectoryPoint(positions=[0.0] * len(joints),
                                 time_from_start=Duration(sec=0, nanosec=500_000_000))]))

    def publish_joints(self, base: JointTrajectory, times: list[float],
                       offsets: list[dict[str, float]]) -> None:
        """A trajectory through the final point of ``base`` (its positions and efforts) with
        ``offsets[k]`` added at ``times[k]`` (s from now, increasing, the first tiny: the sim
        starts a trajectory from the measured positions, which a squeeze is not at)."""
        point = base.points[-1]
        message = JointTrajectory(joint_names=list(base.joint_names))
        for at, offset in zip(times, offsets, strict=True):
            whole, nanoseconds = divmod(int(round(at * 1e9)), 1_000_000_000)
            message.points.append(JointTrajectoryPoint(
                positions=[p + offset.get(n, 0.0) for n, p in zip(base.joint_names,
                                                                 point.positions, strict=True)],
                effort=list(point.effort), time_from_start=Duration(sec=whole,
                                                                    nanosec=nanoseconds)))
        self.trajectory_pub.publish(message)


if __name__ == '__main__':
    main()
