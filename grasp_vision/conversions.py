"""The one place where ROS messages and the detector core's numpy data meet.

Images: ``sensor_msgs/Image`` <-> ndarray for mono8, mono16, rgb8, bgr8, rgba8 and bgra8,
honouring ``step`` row padding and ``is_bigendian`` for 16-bit data. Colour arrays are
returned in the message's own channel order (the segmentation is channel-order agnostic);
:func:`image_to_rgb` gives RGB for drawing. Camera: ``sensor_msgs/CameraInfo`` ->
:class:`PinholeCamera`. Results: :class:`Detection` -> ``PoseArray`` / ``MarkerArray``,
poses in the camera optical frame on the object plane (the candidates message:
:mod:`grasp_vision.candidates_msg`).
"""
from __future__ import annotations

import array
import math

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from grasp_vision.camera import PinholeCamera
from grasp_vision.detector import Detection

MAX_PIXELS = 4096 * 4096  # larger frames are refused unread: one would stall the node
ENCODINGS = {  # encoding -> (channels, dtype)
    'mono8': (1, np.uint8), 'mono16': (1, np.uint16), 'rgb8': (3, np.uint8),
    'bgr8': (3, np.uint8), 'rgba8': (4, np.uint8), 'bgra8': (4, np.uint8),
}


class ImageError(ValueError):
    """An image message that cannot be converted; ``key`` names the kind of problem."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


def stamp_seconds(stamp) -> float:
    """A ``builtin_interfaces/Time`` (or ``Duration``) in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def image_to_array(message: Image) -> np.ndarray:
    """(H, W) or (H, W, C) view of an Image's pixels; raises :class:`ImageError`."""
    encoding = message.encoding.lower()
    if encoding not in ENCODINGS:
        raise ImageError(f'encoding:{encoding}', f'unsupported image encoding '
                         f'{message.encoding!r} (supported: {", ".join(ENCODINGS)})')
    channels, dtype = ENCODINGS[encoding]
    height, width, step = message.height, message.width, message.step
    if height == 0 or width == 0:
        raise ImageError('empty', f'empty image ({width}x{height})')
    if height * width > MAX_PIXELS:
        raise ImageError('too_large', f'image {width}x{height} has more than {MAX_PIXELS} '
                         'pixels')
    row_bytes = width * channels * np.dtype(dtype).itemsize
    if step < row_bytes:
        raise ImageError('step', f'step {step} is smaller than width x pixel size {row_bytes}')
    data = np.frombuffer(message.data, dtype=np.uint8)
    if data.size != height * step:
        raise ImageError('size', f'data has {data.size} bytes, expected height x step = '
                         f'{height * step}')
    rows = data.reshape(height, step)[:, :row_bytes]
    order = '>' if message.is_bigendian else '<'
    pixels = np.ascontiguousarray(rows).view(np.dtype(dtype).newbyteorder(order))
    pixels = pixels.astype(dtype, copy=False).reshape(height, width, channels)
    return pixels[..., 0] if channels == 1 else pixels


def image_to_rgb(pixels: np.ndarray, encoding: str) -> np.ndarray:
    """Pixels from :func:`image_to_array` in RGB(A) channel order (grey unchanged)."""
    if encoding.lower().startswith('bgr'):
        swapped = pixels.copy()
        swapped[..., [0, 2]] = pixels[..., [2, 0]]
        return swapped
    return pixels


def rgb_to_image(pixels: np.ndarray, header: Header) -> Image:
    """An rgb8 Image message from an (H, W, 3) uint8 array."""
    message = Image(header=header, height=pixels.shape[0], width=pixels.shape[1],
                    encoding='rgb8', is_bigendian=0, step=pixels.shape[1] * 3)
    message.data = array.array('B', np.ascontiguousarray(pixels, dtype=np.uint8).tobytes())
    return message


def camera_from_info(message: CameraInfo) -> PinholeCamera:
    """The pinhole intrinsics of a CameraInfo (K); raises ValueError for invalid ones."""
    return PinholeCamera.from_k(list(message.k))


def _quaternion_about_z(angle: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(angle / 2.0), w=math.cos(angle / 2.0))


def grasps_to_pose_array(detection: Detection, camera: PinholeCamera, depth_m: float,
                         header: Header) -> PoseArray:
    """Three poses per grasp, best first: contact on the object plane, x along its force."""
    poses = []
    for grasp in detection.grasps:
        for contact in grasp.contacts:
            x, y, z = camera.back_project(contact.point, depth_m)[0]
            du, dv = contact.direction
            angle = math.atan2(dv / camera.fy, du / camera.fx)
            poses.append(Pose(position=Point(x=float(x), y=float(y), z=float(z)),
                              orientation=_quaternion_about_z(angle)))
    return PoseArray(header=header, poses=poses)


def grasps_to_markers(detection: Detection, camera: PinholeCamera, depth_m: float,
                      header: Header) -> MarkerArray:
    """RViz markers: object outlines (line strips) and the best grasp's force arrows."""
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    outline = ColorRGBA(r=0.2, g=0.9, b=0.2, a=1.0)
    for obj in detection.objects:
        for index, contour in enumerate(obj.contours):
            strip = Marker(header=header, ns='contours', id=obj.object_id * 100 + index,
                           type=Marker.LINE_STRIP, action=Marker.ADD, color=outline)
            strip.pose.orientation.w = 1.0
            strip.scale.x = 0.002
            closed = np.vstack([contour.points[::4], contour.points[:1]])
            strip.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                            for p in camera.back_project(closed, depth_m)]
            markers.append(strip)
    seen = set()
    arrow_colour = ColorRGBA(r=1.0, g=0.1, b=0.9, a=1.0)
    for rank, grasp in enumerate(detection.grasps):
        if grasp.object_id in seen:
            continue
        seen.add(grasp.object_id)
        for finger, contact in enumerate(grasp.contacts):
            start = contact.point - 30.0 * contact.direction
            ends = camera.back_project(np.vstack([start, contact.point]), depth_m)
            arrow = Marker(header=header, ns='grasps', id=rank * 3 + finger,
                           type=Marker.ARROW, action=Marker.ADD, color=arrow_colour)
            arrow.pose.orientation.w = 1.0
            arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.003, 0.006, 0.008
            arrow.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in ends]
            markers.append(arrow)
    return MarkerArray(markers=markers)
