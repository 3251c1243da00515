"""The ``sim_bridge`` node (partial, issue 3): the PyBullet world behind a ROS graph.

Built so far: the table, one object from a spec (parameter ``object``: a built-in name or a
spec file), the ``overhead`` or ``side`` camera, ``~/reset``. Publishes ``camera/image_raw``
(rgb8) and ``camera/camera_info`` at ``camera_rate_hz`` of simulated time, ``camera_pose``
(transient local, the optical frame in ``world``), ground-truth ``object_pose`` and ``/clock``
(simulated time; stamps use it). The hand, the palm constraint and ``joint_states`` come next.
"""
from __future__ import annotations

import sys

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from grasp_vision.conversions import rgb_to_image
from sim_bridge import bodies, library, world

WORLD_FRAME = 'world'
CAMERA_FRAME = 'camera_optical_frame'
TICK_S = 0.02  # simulated seconds advanced per timer tick
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _float_range(description: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, floating_point_range=[
        FloatingPointRange(from_value=low, to_value=high, step=0.0)])


def _stamp(seconds: float) -> Time:
    whole = int(seconds)
    return Time(sec=whole, nanosec=int(round((seconds - whole) * 1e9)))


class SimBridgeNode(Node):
    """Steps the world on a timer and publishes what a camera and a tracker would."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_bridge', **kwargs)
        self.declare_parameter('object', 'box', ParameterDescriptor(
            description='Built-in object name (' + ', '.join(library.BUILT_IN)
            + ') or path of an object spec JSON file; applied by ~/reset.'))
        self.declare_parameter('scene', 'overhead', ParameterDescriptor(
            description='Camera set-up: overhead (looking down) or side (looking along +y).'))
        self.declare_parameter('camera_rate_hz', 5.0, _float_range(
            'Camera frames per second of simulated time.', 0.5, 60.0))
        self.declare_parameter('real_time_factor', 1.0, _float_range(
            'Simulated seconds per wall-clock second.', 0.1, 100.0))
        self.world = world.SimWorld()
        self.body = None
        self.camera = world.overhead_camera()
        self.next_frame_s = 0.0
        self.image_pub = self.create_publisher(Image, 'camera/image_raw',
                                               qos_profile_sensor_data)
        self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info',
                                              qos_profile_sensor_data)
        self.camera_pose_pub = self.create_publisher(PoseStamped, 'camera_pose', LATCHED)
        self.object_pose_pub = self.create_publisher(PoseStamped, 'object_pose', 10)
        self.clock_pub = self.create_publisher(Clock, '/clock', 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        ok, message = self.rebuild()
        if not ok:
            raise ValueError(message)
        rate = self.get_parameter('real_time_factor').value
        self.create_timer(TICK_S / rate, self._tick)

    def rebuild(self) -> tuple[bool, str]:
        """Rebuild the scene from the parameters; on a bad parameter keep the old scene."""
        scene = self.get_parameter('scene').value
        if scene not in ('overhead', 'side'):
            return False, f'scene must be overhead or side, got {scene!r}'
        try:
            spec = library.resolve(self.get_parameter('object').value)
        except (ValueError, OSError) as error:
            return False, f'object refused: {error}'
        self.world.reset()
        self.body = self.world.add_object(spec)
        self.camera = world.overhead_camera() if scene == 'overhead' else world.side_camera()
        self.next_frame_s = 0.0
        self._publish_camera_pose()
        return True, f'scene {scene} with object {spec.name}'

    def _on_reset(self, request, response):
        response.success, response.message = self.rebuild()
        if not response.success:
            self.get_logger().warning(f'reset refused: {response.message}')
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

    def _tick(self) -> None:
        self.world.step(TICK_S)
        self.clock_pub.publish(Clock(clock=_stamp(self.world.time_s)))
        position, orientation = bodies.body_pose(self.world.bullet, self.world.client, self.body)
        pose = PoseStamped(header=self._header(WORLD_FRAME))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(v) for v in position)
        pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z, \
            pose.pose.orientation.w = (float(v) for v in orientation)
        self.object_pose_pub.publish(pose)
        if self.world.time_s + 1e-9 >= self.next_frame_s:
            self.next_frame_s += 1.0 / self.get_parameter('camera_rate_hz').value
            self._publish_frame()

    def _publish_frame(self) -> None:
        rgb, _ = self.world.render(self.camera)
        header = self._header(CAMERA_FRAME)
        self.image_pub.publish(rgb_to_image(rgb, header))
        info = CameraInfo(header=header, width=self.camera.width, height=self.camera.height,
                          distortion_model='plumb_bob', d=[0.0] * 5)
        k = self.camera.k
        info.k = [float(v) for v in k.ravel()]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        info.p = [float(v) for v in np.hstack([k, np.zeros((3, 1))]).ravel()]
        self.info_pub.publish(info)

    def destroy_node(self) -> None:
        self.world.close()
        super().destroy_node()


def main(args=None) -> None:
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    try:
        node = SimBridgeNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
