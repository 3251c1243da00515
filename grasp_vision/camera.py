"""Pinhole camera model and the standard ROS camera-calibration YAML.

Pixel coordinates (u, v) with the centre of the top-left pixel at (0, 0), as in
``sensor_msgs/CameraInfo``. The camera optical frame follows REP 103: x right, y down,
z forward (metres). Lens distortion is not modelled (rectified images are expected).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import yaml

from grasp_vision.textfiles import load_yaml

MIN_FOCAL_PX = 1.0  # focal lengths outside these are no camera's (a 1e6 px one sees 0.04 deg)
MAX_FOCAL_PX = 1e6


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics fx, fy, cx, cy in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for name in ('fx', 'fy', 'cx', 'cy'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'camera {name} is not finite')
        if self.fx <= 0.0 or self.fy <= 0.0:
            raise ValueError(f'camera focal lengths must be positive (fx={self.fx}, fy={self.fy})')
        if max(self.fx, self.fy) > MAX_FOCAL_PX or min(self.fx, self.fy) < MIN_FOCAL_PX:
            raise ValueError(f'camera focal lengths must be within {MIN_FOCAL_PX:g}..'
                             f'{MAX_FOCAL_PX:g} px (fx={self.fx:g}, fy={self.fy:g})')

    @classmethod
    def from_k(cls, k: np.ndarray | list[float]) -> PinholeCamera:
        """From a row-major 3x3 intrinsic matrix (9 numbers) [[fx, 0, cx], [0, fy, cy],
        [0, 0, 1]]; any other form (skew, a projective last row) is refused."""
        k = np.asarray(k, dtype=float).reshape(-1)
        if k.size != 9:
            raise ValueError(f'K must have 9 elements, got {k.size}')
        if k[1] != 0.0 or k[3] != 0.0 or k[6] != 0.0 or k[7] != 0.0 or k[8] != 1.0:
            raise ValueError('K is not [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (skew or a '
                             f'projective last row): {k.tolist()}')
        return cls(fx=float(k[0]), fy=float(k[4]), cx=float(k[2]), cy=float(k[5]))

    @classmethod
    def default_for(cls, width: int, height: int, focal_px: float = 600.0) -> PinholeCamera:
        """A camera with the principal point at the image centre."""
        return cls(focal_px, focal_px, (width - 1) / 2.0, (height - 1) / 2.0)

    def metres_per_pixel(self, depth_m: float) -> float:
        """Size of one pixel on a fronto-parallel plane at ``depth_m`` (m/px)."""
        return depth_m * 2.0 / (self.fx + self.fy)

    def back_project(self, uv: np.ndarray, depth_m: float) -> np.ndarray:
        """Points (N, 2) in pixels to (N, 3) in the optical frame on the plane z = depth_m."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        x = (uv[:, 0] - self.cx) / self.fx * depth_m
        y = (uv[:, 1] - self.cy) / self.fy * depth_m
        return np.column_stack([x, y, np.full(len(uv), depth_m)])


def load_camera_yaml(path: str) -> tuple[PinholeCamera, int, int]:
    """Read a ROS camera-calibration YAML; returns the camera, image width and height."""
    document = load_yaml(path)
    try:
        matrix = document['camera_matrix']
        data = matrix['data']
        if int(matrix.get('rows', 3)) != 3 or int(matrix.get('cols', 3)) != 3:
            raise ValueError('camera_matrix must be 3x3')
        width = int(document.get('image_width', 0))
        height = int(document.get('image_height', 0))
    except (KeyError, TypeError) as error:
        raise ValueError(f'{path}: not a camera calibration YAML ({error})') from error
    return PinholeCamera.from_k(data), width, height


def write_camera_yaml(path: str, camera: PinholeCamera, width: int, height: int,
                      name: str = 'camera') -> None:
    """Write the standard calibration YAML (no distortion, identity rectification)."""
    k = [camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0]
    p = [camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    document = {
        'image_width': width, 'image_height': height, 'camera_name': name,
        'camera_matrix': {'rows': 3, 'cols': 3, 'data': k},
        'distortion_model': 'plumb_bob',
        'distortion_coefficients': {'rows': 1, 'cols': 5, 'data': [0.0] * 5},
        'rectification_matrix': {'rows': 3, 'cols': 3,
                                 'data': [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},
        'projection_matrix': {'rows': 3, 'cols': 4, 'data': p},
    }
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(document, stream, sort_keys=False)
