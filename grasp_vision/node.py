"""The ``detector`` node: camera images in, ranked robust three-finger grasps out (SPEC 4).

Subscribes ``image`` (sensor-data QoS, keep last 1: a slow frame never queues a backlog, the
next callback sees the newest frame) and ``camera_info``; with ``input_mode`` ``stereo``
instead a rectified pair by stereo_image_proc's names, ``left/image_rect``,
``right/image_rect``, ``left/camera_info`` and ``right/camera_info`` (the right camera's
P[0, 3] = -fx * B), images paired by stamp (equal, or within ``stereo_max_skew_s``), the table
and the objects' heights measured (:func:`grasp_vision.detector.detect_stereo`), and then also
``disparity`` (``stereo_msgs/DisparityImage``) and ``points2`` (``sensor_msgs/PointCloud2``)
while someone subscribes. Publishes, stamped with the (left) image's header: ``grasps``
(PoseArray, three poses per triplet, best first, in the camera optical frame on the object
plane), ``grasp_candidates`` (``grasp_vision_interfaces/
GraspCandidates``: the candidates document typed, by :mod:`grasp_vision.candidates_msg`;
reliable + transient local so late joiners get the last result), ``grasp_markers``
(MarkerArray) and ``debug_image`` (both built only while someone subscribes), and
``/diagnostics`` (1 Hz). Every problem with the input is logged once per distinct kind,
counted and reported in the diagnostics.
"""
from __future__ import annotations

import dataclasses
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rcl_interfaces.srv import SetParameters
from rclpy.exceptions import (
    InvalidHandle,
    InvalidParameterTypeException,
    InvalidParameterValueException,
    NameValidationException,
)
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
)
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions, get_current_signal_handlers_options
from rclpy.subscription import Subscription
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField, RegionOfInterest
from stereo_msgs.msg import DisparityImage
from visualization_msgs.msg import MarkerArray

from grasp_vision import candidates_msg, conversions, detector, drawing
from grasp_vision import stereo as stereo_ops
from grasp_vision.allocator import keep_heap_pages
from grasp_vision.candidates import CandidatesError
from grasp_vision.config import (
    PARAMETERS,
    SPECS,
    DetectorConfig,
    check_value,
    choice_check,
    config_from_mapping,
    number_check,
)
from grasp_vision.problems import ProblemLog
from grasp_vision.threads import single_threaded_blas
from grasp_vision_interfaces.msg import GraspCandidates

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
IMAGE_QOS = QoSProfile(depth=1, reliability=qos_profile_sensor_data.reliability,
                       durability=qos_profile_sensor_data.durability,
                       history=qos_profile_sensor_data.history)
BAD_ROS_ARGUMENTS = (rclpy_implementation.RCLInvalidROSArgsError,
                     rclpy_implementation.UnknownROSArgsError)
PARAMETER_TYPES = frozenset(kind.value for kind in Parameter.Type)  # codes rclpy can read
INPUT_MODES = ('mono', 'stereo')
STEREO_SEGMENTATIONS = ('height', 'colour')
SIDES = ('left', 'right')
PAIR_QUEUE = 4  # images kept per side while the other side's image of their stamp is awaited
POINTS_STRIDE = 2  # points2 takes every this many pixels in each direction


class GuardedParameterService(ParameterService):
    """rclpy's parameter services, except that sets of a parameter with an unknown type
    code or an empty name are refused in the answer. rclpy raised ValueError for the first
    out of the executor, which ended the node (as ros2/rclcpp#3257 did for C++ nodes), and
    declared the second (its check for undeclared names skips the empty one)."""

    def _set_parameters_callback(self, request, response):
        for message in request.parameters:
            answer = SetParameters.Response()
            refusal = _refusal(message)
            if refusal is None:
                super()._set_parameters_callback(SetParameters.Request(parameters=[message]),
                                                 answer)
            else:
                answer.results.append(refusal)
            response.results.extend(answer.results)
        return response

    def _set_parameters_atomically_callback(self, request, response):
        refusal = next(filter(None, map(_refusal, request.parameters)), None)
        if refusal is not None:
            response.result = refusal
            return response
        return super()._set_parameters_atomically_callback(request, response)


def _refusal(message) -> SetParametersResult | None:
    """Why a parameter message cannot be set, or None."""
    if not message.name:
        reason = 'a parameter needs a name'
    elif message.value.type not in PARAMETER_TYPES:
        reason = f'{message.name}: unknown parameter type {message.value.type}'
    else:
        return None
    return SetParametersResult(successful=False, reason=reason)


class GuardedNode(Node):
    """A Node whose parameter services are :class:`GuardedParameterService`'s."""

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, start_parameter_services=False, **kwargs)
        self._parameter_service = GuardedParameterService(self)

    def log_ready(self, *more: str) -> None:
        """One log line: the node is up, with the (resolved) topics it subscribes and
        publishes and ``more`` (its services, actions)."""
        plumbing = {'/parameter_events', '/rosout'}
        subscribed = sorted({s.topic_name for s in self.subscriptions} - plumbing)
        published = sorted({p.topic_name for p in self.publishers} - plumbing)
        self.get_logger().info('; '.join([f"ready: subscribes {', '.join(subscribed)}",
                                          f"publishes {', '.join(published)}", *more]))


def _descriptor(spec) -> ParameterDescriptor:
    """Description and range; float parameters also accept integers (``25`` for ``25.0``)."""
    descriptor = ParameterDescriptor(description=spec.description,
                                     dynamic_typing=not spec.is_integer)
    if spec.is_integer:
        descriptor.integer_range = [IntegerRange(from_value=int(spec.low),
                                                 to_value=int(spec.high), step=1)]
    else:
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return descriptor


class CheckedParameters:
    """Declares a node's parameters with a check each, run on every set (at start, by
    ``parameter_overrides`` or ``--params-file``, and later by ``ros2 param set``): a value a
    check refuses is rejected with its reason, and the node keeps the old one. rclpy itself
    refuses read-only parameters and values of another type than a statically typed
    parameter's."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.checks: dict[str, Callable[[Any], str | None]] = {}
        node.add_on_set_parameters_callback(self._on_set)

    def number(self, name: str, default: float, description: str, low: float,
               high: float) -> None:
        """A float parameter in [low, high]; integers are taken too (``10`` for ``10.0``)."""
        descriptor = ParameterDescriptor(
            description=description, dynamic_typing=True, floating_point_range=[
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)])
        self.declare(name, float(default), descriptor, number_check(name, low, high))

    def declare(self, name: str, default, descriptor: ParameterDescriptor,
                check=None) -> None:
        if check is not None:
            self.checks[name] = check
        self.node.declare_parameter(name, default, descriptor)

    def _on_set(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            check = self.checks.get(parameter.name)
            reason = check(parameter.value) if check else None
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)


def problem_status(name: str, hardware_id: str, problems: ProblemLog, values: dict
                   ) -> DiagnosticStatus:
    """A node's status: WARN with its last problem (OK without one), ``values``, the last
    error and every problem's count (``problem.<key>``) as key-values."""
    status = DiagnosticStatus(name=name, hardware_id=hardware_id)
    if problems.last:
        status.level, status.message = DiagnosticStatus.WARN, problems.last
    else:
        status.level, status.message = DiagnosticStatus.OK, 'ok'
    values = {**values, 'last_error': problems.last or 'none',
              **{f'problem.{key}': count for key, count in problems.counts.items()}}
    status.values = [KeyValue(key=key, value=str(value)) for key, value in values.items()]
    return status


class DetectorNode(GuardedNode):
    """Thin ROS wrapper around :func:`grasp_vision.detector.detect`."""

    def __init__(self, **kwargs) -> None:
        super().__init__('detector', **kwargs)
        self.config = DetectorConfig()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for spec in PARAMETERS:
            value = int(spec.default) if spec.is_integer else float(spec.default)
            self.declare_parameter(spec.name, value, _descriptor(spec))
        self.problems = ProblemLog(self.get_logger())
        self.camera = None
        self.camera_frame = ''
        self.camera_size = (0, 0)  # camera_info's width and height (0: not given)
        self.frames = 0
        self.last_processing_ms = 0.0
        self.last_latency_ms = 0.0
        self._window_start = time.monotonic()
        self._window_frames = 0
        self.rate_hz = 0.0
        self.grasps_pub = self.create_publisher(PoseArray, 'grasps', 10)
        self.candidates_pub = self.create_publisher(GraspCandidates, 'grasp_candidates', LATCHED)
        self.markers_pub = self.create_publisher(MarkerArray, 'grasp_markers', 10)
        self.debug_pub = self.create_publisher(Image, 'debug_image', qos_profile_sensor_data)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        table = CheckedParameters(self)
        table.declare('input_mode', 'mono', ParameterDescriptor(
            description='mono: image and camera_info, at the configured object_plane_depth_m; '
            'stereo: a rectified pair on left|right/image_rect and left|right/camera_info, '
            'the table and the heights measured (read at start).', read_only=True),
            choice_check('input_mode', INPUT_MODES))
        table.number('stereo_max_skew_s', 0.0,
                     'Largest stamp difference of a left and a right image taken as a pair '
                     '(s; 0: equal stamps only).', 0.0, 1.0)
        table.declare('stereo_segmentation', 'height', ParameterDescriptor(
            description='height: objects found by what stands above the table and by colour '
            "(an object with the table's texture, a crowded table); colour: by colour alone, "
            'each segment measured (faster; the table must fill most of the view).'),
            choice_check('stereo_segmentation', STEREO_SEGMENTATIONS))
        self.mode = self.get_parameter('input_mode').value
        self.pairs = 0
        self.unmeasured = 0
        if self.mode == 'mono':
            self.create_subscription(CameraInfo, 'camera_info', self._on_camera_info,
                                     qos_profile_sensor_data)
            self.create_subscription(Image, 'image', self._on_image, IMAGE_QOS)
        else:
            self.pending = {side: deque(maxlen=PAIR_QUEUE) for side in SIDES}
            self.infos = dict.fromkeys(SIDES)
            queue = QoSProfile(depth=PAIR_QUEUE, reliability=IMAGE_QOS.reliability,
                               durability=IMAGE_QOS.durability, history=IMAGE_QOS.history)
            for side in SIDES:
                self.create_subscription(Image, f'{side}/image_rect',
                                         lambda message, s=side: self._on_stereo_image(
                                             s, message), queue)
                self.create_subscription(CameraInfo, f'{side}/camera_info',
                                         lambda message, s=side: self.infos.__setitem__(
                                             s, message), qos_profile_sensor_data)
            self.disparity_pub = self.create_publisher(DisparityImage, 'disparity',
                                                       qos_profile_sensor_data)
            self.points_pub = self.create_publisher(PointCloud2, 'points2',
                                                    qos_profile_sensor_data)
        self.create_timer(1.0, self._publish_diagnostics)
        self.log_ready(f'input_mode {self.mode}')

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate a change of detector parameters and apply it from the next frame."""
        changes = {}
        for parameter in parameters:
            if parameter.name not in SPECS:
                continue
            reason = check_value(parameter.name, parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changes[parameter.name] = parameter.value
        try:
            self.config = config_from_mapping({**dataclasses.asdict(self.config), **changes})
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _on_camera_info(self, message: CameraInfo) -> None:
        try:
            self.camera = conversions.camera_from_info(message)
            self.camera_frame = message.header.frame_id
            self.camera_size = (message.width, message.height)
        except ValueError as error:
            self.camera = None
            self.problems.report('camera_info', f'invalid camera_info, frames are skipped '
                                 f'until a valid one arrives: {error}')
            return
        if any(value != 0.0 for value in message.d):
            self.problems.report('distortion', 'camera_info has lens distortion (D is not '
                                 'zero), which the detector does not model: feed it '
                                 'rectified images (image_rect) and their camera_info')

    def _on_image(self, message: Image) -> None:
        started = time.perf_counter()
        if self.camera is None:
            self.problems.report('no_camera_info', 'image received but no valid camera_info '
                                 'yet; skipping frames until one arrives')
            return
        if self.camera_frame and message.header.frame_id != self.camera_frame:
            self.problems.report('frame_id', f'image frame_id {message.header.frame_id!r} '
                                 f'differs from camera_info frame_id {self.camera_frame!r}')
        try:
            pixels = conversions.image_to_array(message)
        except conversions.ImageError as error:
            self.problems.report(error.key, f'image rejected: {error}')
            return
        if all(self.camera_size) and (message.width, message.height) != self.camera_size:
            self.problems.report('image_size', f'image {message.width}x{message.height} '
                                 'differs from camera_info '
                                 f'{self.camera_size[0]}x{self.camera_size[1]}: its K does '
                                 'not apply, frame skipped')
            return
        try:
            result = detector.detect(pixels, self.camera, self.config)
        except Exception as error:  # a bad frame must never take the node down
            self.problems.report(f'detector:{type(error).__name__}',
                                 f'detector failed on a frame: {type(error).__name__}: {error}')
            return
        self._publish(message, pixels, result, self.config.object_plane_depth_m)
        self._count_frame(message, started)

    # --- stereo ----------------------------------------------------------------------------

    def _on_stereo_image(self, side: str, message: Image) -> None:
        self.pending[side].append(message)
        pair = self._take_pair()
        if pair is not None:
            self._on_pair(*pair)

    def _take_pair(self) -> tuple[Image, Image] | None:
        """The newest left and right images whose stamps are within ``stereo_max_skew_s``,
        taken off the queues with everything older; None while there is none (reported
        when a side's queue is full of images nothing on the other side pairs with)."""
        skew_ns = int(round(self.get_parameter('stereo_max_skew_s').value * 1e9))
        best = None
        for left in self.pending['left']:
            for right in self.pending['right']:
                if abs(_ns(left.header.stamp) - _ns(right.header.stamp)) <= skew_ns and (
                        best is None or _ns(left.header.stamp) > _ns(best[0].header.stamp)):
                    best = (left, right)
        if best is None:
            if any(len(queue) == PAIR_QUEUE for queue in self.pending.values()) and all(
                    self.pending.values()):
                newest = {side: _ns(q[-1].header.stamp) / 1e9 for side, q in self.pending.items()}
                self.problems.report('unsynchronised', 'left and right images do not pair: no '
                                     'two stamps within stereo_max_skew_s = '
                                     f"{self.get_parameter('stereo_max_skew_s').value:g} s "
                                     f"(newest left {newest['left']:.3f} s, right "
                                     f"{newest['right']:.3f} s); frames skipped")
            return None
        for side, image in zip(SIDES, best, strict=True):
            stamp = _ns(image.header.stamp)
            queue = self.pending[side]
            while queue and _ns(queue[0].header.stamp) <= stamp:
                queue.popleft()
        return best

    def _on_pair(self, left: Image, right: Image) -> None:
        started = time.perf_counter()
        if self.infos['left'] is None or self.infos['right'] is None:
            self.problems.report('no_camera_info', 'a stereo pair received but not both '
                                 'camera_infos yet; skipping pairs until they arrive')
            return
        try:
            rig = stereo_ops.StereoRig.from_projections(self.infos['left'].p,
                                                        self.infos['right'].p)
        except ValueError as error:
            self.problems.report('stereo_rig', 'stereo camera_info refused, pairs skipped '
                                 f'until a consistent one arrives: {error}')
            return
        if (left.width, left.height, left.encoding) != (right.width, right.height,
                                                        right.encoding):
            self.problems.report('stereo_mismatch', f'left image {left.width}x{left.height} '
                                 f'{left.encoding} and right {right.width}x{right.height} '
                                 f'{right.encoding} differ: pair skipped')
            return
        size = (self.infos['left'].width, self.infos['left'].height)
        if all(size) and (left.width, left.height) != size:
            self.problems.report('image_size', f'stereo images {left.width}x{left.height} '
                                 f'differ from camera_info {size[0]}x{size[1]}: its P does '
                                 'not apply, pair skipped')
            return
        try:
            pixels = [conversions.image_to_array(image) for image in (left, right)]
        except conversions.ImageError as error:
            self.problems.report(error.key, f'stereo image rejected: {error}')
            return
        try:
            by_height = self.get_parameter('stereo_segmentation').value == 'height'
            result = detector.detect_stereo(pixels[0], pixels[1], rig, self.config,
                                            by_height=by_height)
        except Exception as error:  # a bad pair must never take the node down
            self.problems.report(f'detector:{type(error).__name__}',
                                 f'detector failed on a pair: {type(error).__name__}: {error}')
            return
        self.pairs += 1
        if result.table is None:
            self.unmeasured += 1
            self.problems.report('stereo_unmeasured', 'no table plane measured in a pair (a '
                                 'side-on, textureless, occluded or out-of-range view): its '
                                 'candidates use the configured object_plane_depth_m and '
                                 'carry no measured heights, only the faces measured '
                                 '(face_depth_m)')
        elif any(obj.height is None for obj in result.objects):
            self.problems.report('stereo_object_unmeasured', "an object's height could not "
                                 'be measured (too little of its top matched): it is '
                                 'published without a measured height')
        self.camera, self.camera_frame = rig.camera, left.header.frame_id
        self._publish(left, pixels[0], result, result.depth_m)
        self._publish_stereo(left.header, rig, result)
        self._count_frame(left, started)

    def _publish_stereo(self, header, rig: stereo_ops.StereoRig,
                        result: detector.Detection) -> None:
        """``disparity`` and ``points2`` of the pair, each only while someone subscribes."""
        disparity = result.disparity
        wanted = (self.disparity_pub.get_subscription_count() > 0,
                  self.points_pub.get_subscription_count() > 0)
        if disparity is None or not any(wanted):
            return
        valid = np.isfinite(disparity)
        if wanted[0]:
            image = Image(header=header, height=disparity.shape[0], width=disparity.shape[1],
                          encoding='32FC1', is_bigendian=0, step=disparity.shape[1] * 4)
            image.data = np.where(valid, disparity, -1.0).astype('<f4').tobytes()
            rows, cols = np.nonzero(valid)
            window = (RegionOfInterest() if not len(rows) else RegionOfInterest(
                x_offset=int(cols.min()), y_offset=int(rows.min()),
                width=int(cols.max() - cols.min() + 1), height=int(rows.max() - rows.min() + 1)))
            found = disparity[valid]
            self.disparity_pub.publish(DisparityImage(
                header=header, image=image, f=float(rig.camera.fx), t=float(rig.baseline_m),
                valid_window=window, min_disparity=float(found.min()) if found.size else 0.0,
                max_disparity=float(found.max()) if found.size else 0.0,
                delta_d=1.0 / stereo_ops.SUBPIXEL))
        if wanted[1]:
            step = POINTS_STRIDE
            rows, cols = np.nonzero(valid[::step, ::step])
            rows, cols = rows * step, cols * step
            points = rig.points(cols, rows, disparity[rows, cols]).astype('<f4')
            fields = [PointField(name=name, offset=4 * k, datatype=PointField.FLOAT32, count=1)
                      for k, name in enumerate('xyz')]
            self.points_pub.publish(PointCloud2(
                header=header, height=1, width=len(points), fields=fields, is_bigendian=False,
                point_step=12, row_step=12 * len(points), data=points.tobytes(),
                is_dense=True))

    def _publish(self, message: Image, pixels, result: detector.Detection,
                 depth: float) -> None:
        header = message.header
        self.grasps_pub.publish(conversions.grasps_to_pose_array(result, self.camera, depth,
                                                                 header))
        try:
            typed = result.to_candidates()
        except CandidatesError as error:  # a detector bug: say so, publish no candidates
            self.problems.report('candidates', f'the detection is not consistent: {error}')
        else:
            self.candidates_pub.publish(candidates_msg.candidates_to_message(
                typed, header, self.camera, depth))
        if self.markers_pub.get_subscription_count() > 0:
            self.markers_pub.publish(conversions.grasps_to_markers(result, self.camera, depth,
                                                                   header))
        if self.debug_pub.get_subscription_count() > 0:
            rgb = conversions.image_to_rgb(pixels, message.encoding)
            self.debug_pub.publish(conversions.rgb_to_image(drawing.annotate(rgb, result),
                                                            header))

    def _count_frame(self, message: Image, started: float) -> None:
        self.frames += 1
        self._window_frames += 1
        self.last_processing_ms = (time.perf_counter() - started) * 1e3
        now = self.get_clock().now().nanoseconds
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        self.last_latency_ms = (now - stamp) / 1e6 if stamp else float('nan')

    def _publish_diagnostics(self) -> None:
        elapsed = time.monotonic() - self._window_start
        self.rate_hz = self._window_frames / elapsed if elapsed > 0 else 0.0
        self._window_start, self._window_frames = time.monotonic(), 0
        status = problem_status(
            f'{self.get_name()}: grasp detection', self.camera_frame or 'camera', self.problems,
            {'frames_processed': self.frames, 'rate_hz': round(self.rate_hz, 2),
             'last_processing_ms': round(self.last_processing_ms, 2),
             'last_latency_ms': round(self.last_latency_ms, 2),
             'camera_info': 'valid' if self.camera else 'missing', 'input_mode': self.mode,
             **({'pairs': self.pairs, 'pairs_unmeasured': self.unmeasured}
                if self.mode == 'stereo' else {})})
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


USAGE = """usage: detector [--help] [--ros-args --params-file PARAMS.yaml -p NAME:=VALUE ...]

ROS 2 node of grasp_vision: subscribes image and camera_info (input_mode mono) or
left|right/image_rect and left|right/camera_info (input_mode stereo), publishes grasps
(PoseArray), grasp_candidates (GraspCandidates), grasp_markers, debug_image, /diagnostics and,
in stereo, disparity and points2.

parameters:
  input_mode (default mono, read-only): mono or stereo
  stereo_max_skew_s (default 0.0, range [0, 1]): largest stamp difference of a pair (s)
  stereo_segmentation (default height): height (and colour) or colour alone
"""


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def print_usage() -> None:
    lines = [f'  {s.name} (default {s.default}, range [{s.low}, {s.high}]): {s.description}'
             for s in PARAMETERS]
    print(USAGE + '\n'.join(lines))


class HandOverExecutor(MultiThreadedExecutor):
    """rclpy's multi-threaded executor, handing each ready callback to its thread pool once.

    rclpy 7.1's executor yields a callback's task again at every turn of its loop until a
    pool thread has started it, and submits it again each time; in one Python process the
    pool threads need the GIL to start it, which the spinning thread holds, so a node
    receiving joint states at 120 Hz while a goal runs made 41 576 submissions for about 360
    messages in 15 s, its spin thread took 95 % of a core and the other threads of the
    process (the simulator of the in-process tests, the capture) crawled. This executor
    waits, with the GIL released, until the task it handed over has started
    (:data:`HANDOVER_WAIT_S` at most, so that shutdown is noticed).

    A message callback runs on the spinning thread itself, as in rclpy's single-threaded
    executor: the package's subscriptions only convert and keep their message (none waits
    on anything), and handing each of them to a pool thread cost more than the callback
    (the planner took about 700 messages a second in a trial at a real-time factor of 2.5:
    clock, joint states, palm pose, tactile pads). Services, actions and timers still go to
    the pool, where they may wait on those messages."""

    def __init__(self, num_threads: int | None = None, *, context=None) -> None:
        super().__init__(num_threads, context=context)
        self._queued: dict[Any, threading.Event] = {}  # submitted tasks not started yet

    def _start(self, handler, started: threading.Event) -> None:
        self._queued.pop(handler, None)
        started.set()
        handler()
        if self._is_shutdown:
            # Shutdown destroys the guard condition a handler triggers, so a late handler
            # ends in InvalidHandle; reading its exception marks it seen (rclpy prints
            # unseen ones when the task is collected). The spin loop is over: nothing
            # else would read it.
            handler.exception()

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        try:
            handler, entity, _ = self.wait_for_ready_callbacks(timeout_sec, None,
                                                               wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            return
        if isinstance(entity, Subscription):
            handler()
            error = handler.exception()
            if error is not None and not (isinstance(error, InvalidHandle)
                                          and self._is_shutdown):
                raise error  # (shutdown destroys the guard condition a handler triggers)
            return
        started = self._queued.get(handler)
        if started is None:
            started = self._queued[handler] = threading.Event()
            self._executor.submit(self._start, handler, started)
            if handler not in self._futures:
                self._futures.append(handler)
        started.wait(HANDOVER_WAIT_S)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                try:
                    future.result()  # raise any exception of the callback
                except InvalidHandle:  # shutdown destroyed the guard a late handler triggers
                    if not self._is_shutdown:
                        raise


HANDOVER_WAIT_S = 0.05


class CtrlCShutsDown:
    """SIGINT ends the node through rclpy's shutdown, not through an asynchronous
    ``KeyboardInterrupt``.

    rclpy's handler (installed by ``rclpy.init``) shuts the contexts down from a thread of its
    own and then calls the handler that Python had before, whose default raises
    ``KeyboardInterrupt`` at whatever line the main thread runs. A message callback runs on
    the spinning thread (:class:`HandOverExecutor`), and inside rclpy's message take the
    interrupt lands in pybind11's conversion of the message, which reports it as
    ``RuntimeError: Unable to convert call argument '0'`` (the planner died of that at the end
    of a test; a node taking 3000-name joint states on 3 of 12 Ctrl-Cs, 5 of 10 at 20 000
    names). This handler, installed before ``rclpy.init`` so that rclpy calls it, lets the
    first SIGINT pass while rclpy's handler is in place: the spin ends when the context is
    shut down. A second SIGINT, or one while rclpy's handler is not installed (before
    ``rclpy.init``, after shutdown), raises ``KeyboardInterrupt`` as Python's default does.
    Use as a context manager on the main thread; elsewhere it does nothing (only the main
    thread receives signals)."""

    def __init__(self) -> None:
        self.interrupts = 0
        self._previous = None

    def __call__(self, signum, frame) -> None:
        self.interrupts += 1
        if self.interrupts == 1 and get_current_signal_handlers_options() in (
                SignalHandlerOptions.ALL, SignalHandlerOptions.SIGINT):
            return  # rclpy's handler shuts the context down; the spin ends there
        raise KeyboardInterrupt

    def __enter__(self) -> CtrlCShutsDown:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self)
        return self

    def __exit__(self, *_) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


def run_node(factory, argv: list[str], name: str, usage, refused=(), threads: int = 1) -> None:
    """The Jazzy ``main()`` shape shared by the package's nodes.

    ``--help`` prints ``usage()`` without starting ROS. Bad ROS arguments (an unknown flag, a
    parameter file that does not parse, a remap to an invalid name) or a parameter refused
    while building the node (rclpy's invalid value or type, or an exception in ``refused``)
    end the process with the message and status 2. ``threads`` > 1 spins a multi-threaded
    executor (for nodes whose service callbacks wait on subscriptions). A callback that was
    publishing when Ctrl-C (SIGINT) shut the context down ends the node normally (status 0);
    rclpy's errors while the context is still valid propagate. The first Ctrl-C shuts the
    context down without an interrupt in the middle of a callback (:class:`CtrlCShutsDown`).
    """
    with CtrlCShutsDown():
        _run_node(factory, argv, name, usage, refused, threads)


def _run_node(factory, argv, name, usage, refused, threads) -> None:
    try:
        if {'-h', '--help'} & set(rclpy.utilities.remove_ros_args(argv)[1:]):
            usage()
            return
        rclpy.init(args=argv)
    except BAD_ROS_ARGUMENTS as error:  # an unknown --ros-args flag, a params file not YAML
        print(f'{name}: {error}', file=sys.stderr)
        sys.exit(2)
    node = None
    try:
        try:
            node = factory()
        except (InvalidParameterValueException, InvalidParameterTypeException,
                NameValidationException, *refused) as error:
            print(f'{name}: {error}', file=sys.stderr)
            sys.exit(2)
        if threads > 1:
            executor = HandOverExecutor(num_threads=threads)
            executor.add_node(node)
            executor.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except rclpy_implementation.RCLError:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def main(args=None) -> None:
    keep_heap_pages()
    single_threaded_blas()
    run_node(DetectorNode, sys.argv if args is None else args, 'detector', print_usage)


if __name__ == '__main__':
    main()
