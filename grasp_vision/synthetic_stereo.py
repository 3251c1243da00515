"""Ray-cast stereo pairs of boxes on a textured table, with exact truth (tests, benches).

World frame: z up, the table top the plane ``z = table_height``; boxes stand on it, each a
rectangle turned by its yaw about its centre and extruded to its top. The left camera is
``camera_height`` above z = 0, tilted by ``tilt`` about an axis of the table at ``azimuth``
and aimed at the table's point below its untilted view; the right camera sits ``baseline``
along the left camera's optical x (rectified: the same orientation and intrinsics). Pixels
are sampled at their centres, one ray each, so disparities are exact up to the texture's
interpolation. The texture is fixed to the surfaces: value noise of 2 mm cells,
bilinearly interpolated, over (x, y) on the table and the tops and over (x + y, z) on the
sides (so every face has texture along both of its directions); a box's ``shade`` scales its
grey levels (1, the default: it looks like the table, and only its height tells it apart).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grasp_vision.camera import PinholeCamera
from grasp_vision.stereo import StereoRig

TEXTURE_CELL_M = 0.004
_TEXTURE_SIZE = 512


@dataclass(frozen=True)
class Box:
    centre: tuple[float, float]  # m, world
    size: tuple[float, float]  # m, along its own x and y
    yaw: float  # rad
    top: float  # m, world height of its top face
    shade: float = 1.0  # its texture's grey levels times this (1: the table's own look)


@dataclass(frozen=True)
class StereoScene:
    left: np.ndarray  # (H, W) uint8
    right: np.ndarray
    rig: StereoRig
    rotation: np.ndarray  # (3, 3) optical axes (columns) in the world
    centre: np.ndarray  # (3,) the left camera's centre in the world
    table_height: float  # m, world
    boxes: tuple[Box, ...]
    masks: tuple[np.ndarray, ...]  # per box, the left pixels whose ray hits it first

    @property
    def plane_normal(self) -> np.ndarray:
        """The table's upward normal in the left optical frame."""
        return self.rotation.T @ np.array([0.0, 0.0, 1.0])

    @property
    def camera_height(self) -> float:
        """The left camera's height above the table top (m)."""
        return float(self.centre[2] - self.table_height)


def camera_pose(tilt: float, azimuth: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (optical x, y, z as world columns) and centre of a camera ``height`` above
    z = 0 looking down, its optical axis tilted by ``tilt`` from the vertical towards the
    horizontal direction ``azimuth``, aimed at the origin."""
    horizontal = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    forward = math.sin(tilt) * horizontal + np.array([0.0, 0.0, -math.cos(tilt)])
    right = np.cross(forward, horizontal if tilt == 0.0 else np.array([0.0, 0.0, 1.0]))
    if np.linalg.norm(right) < 1e-9:
        right = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.column_stack([right, down, forward]), -forward * height / math.cos(tilt)


def ray_cast(camera: PinholeCamera, rotation: np.ndarray, centre: np.ndarray,
             table_height: float, boxes: tuple[Box, ...], width: int, height: int
             ) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel the world point its ray hits first (H, W, 3) and what it hits (H, W):
    -1 the table, k box k."""
    v, u = np.mgrid[0:height, 0:width].astype(float)
    rays = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy,
                     np.ones_like(u)], axis=-1) @ rotation.T
    with np.errstate(divide='ignore', invalid='ignore'):
        best = (table_height - centre[2]) / rays[..., 2]
    best = np.where(best > 0, best, np.inf)
    label = np.full((height, width), -1, int)
    for k, box in enumerate(boxes):
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        turn = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box axes
        origin = turn @ (centre - np.array([*box.centre, 0.0]))
        local = rays @ turn.T
        low = np.array([-box.size[0] / 2, -box.size[1] / 2, table_height]) - origin
        high = np.array([box.size[0] / 2, box.size[1] / 2, box.top]) - origin
        with np.errstate(divide='ignore', invalid='ignore'):
            t0, t1 = low / local, high / local
        near = np.nanmax(np.minimum(t0, t1), axis=-1)
        far = np.nanmin(np.maximum(t0, t1), axis=-1)
        hit = (near <= far) & (near > 0) & (near < best)
        best = np.where(hit, near, best)
        label = np.where(hit, k, label)
    return centre + rays * best[..., None], label


def texture(points: np.ndarray, flat: np.ndarray, seed: int) -> np.ndarray:
    """The surface texture (module docstring) at world points (..., 3) on horizontal
    (``flat``) or vertical faces, 8-bit."""
    grid = np.random.default_rng(seed).uniform(0.0, 255.0, (2, _TEXTURE_SIZE, _TEXTURE_SIZE))

    def sample(a, b, layer):
        a = a / TEXTURE_CELL_M + _TEXTURE_SIZE / 2
        b = b / TEXTURE_CELL_M + _TEXTURE_SIZE / 2
        i = np.floor(a).astype(int) % (_TEXTURE_SIZE - 1)
        j = np.floor(b).astype(int) % (_TEXTURE_SIZE - 1)
        fa, fb = a - np.floor(a), b - np.floor(b)
        g = grid[layer]
        return ((1 - fa) * (1 - fb) * g[i, j] + fa * (1 - fb) * g[i + 1, j]
                + (1 - fa) * fb * g[i, j + 1] + fa * fb * g[i + 1, j + 1])

    hit = np.isfinite(points).all(axis=-1)  # rays that meet nothing stay black
    x, y, z = (np.where(hit, points[..., k], 0.0) for k in range(3))
    value = np.where(flat, sample(x, y, 0), sample(x + y, z, 1))
    return np.where(hit, np.clip(value, 0, 255), 0).astype(np.uint8)


def render_pair(camera: PinholeCamera, baseline: float, rotation: np.ndarray,
                centre: np.ndarray, table_height: float, boxes: tuple[Box, ...],
                width: int = 640, height: int = 480, seed: int = 0, noise: float = 0.0
                ) -> StereoScene:
    """The rectified pair of a scene (module docstring), with Gaussian sensor noise of
    ``noise`` grey levels drawn independently in each image."""
    rng = np.random.default_rng(seed)
    images, labels = [], []
    for eye in (centre, centre + rotation[:, 0] * baseline):
        points, hits = ray_cast(camera, rotation, eye, table_height, boxes, width, height)
        tops = np.array([box.top for box in boxes] + [table_height])[hits]  # -1: the table
        clean = texture(points, np.abs(points[..., 2] - tops) < 1e-7, seed)
        shades = np.array([box.shade for box in boxes] + [1.0])[hits]
        clean = np.clip(clean * shades, 0, 255).astype(np.uint8)
        images.append(np.clip(clean + rng.normal(0.0, noise, clean.shape), 0, 255).astype(
            np.uint8) if noise > 0 else clean)
        labels.append(hits)
    return StereoScene(images[0], images[1],
                       StereoRig(camera, baseline), rotation, np.asarray(centre, float),
                       table_height, tuple(boxes),
                       tuple(labels[0] == k for k in range(len(boxes))))


def random_pair(rng: np.random.Generator, thickness_range=(0.008, 0.06),
                table_range=(0.0, 0.08), max_tilt: float = 0.35, count_range=(1, 3),
                camera_height: float = 0.68, baseline: float = 0.06, noise: float = 2.0
                ) -> StereoScene:
    """A random scene: a table top ``table_range`` high, the camera ``camera_height`` above
    z = 0 and tilted up to ``max_tilt`` towards a random azimuth, 1-3 boxes 3-10 cm wide
    and ``thickness_range`` thick near the view's centre, apart from each other, sensor
    noise of ``noise`` grey levels."""
    table = float(rng.uniform(*table_range))
    rotation, centre = camera_pose(float(rng.uniform(0.0, max_tilt)),
                                   float(rng.uniform(-math.pi, math.pi)), camera_height)
    camera = PinholeCamera(600.0, 600.0, 319.5, 239.5)
    boxes: list[Box] = []
    count = int(rng.integers(count_range[0], count_range[1] + 1))
    while len(boxes) < count:
        size = tuple(float(v) for v in rng.uniform(0.03, 0.10, 2))
        middle = tuple(float(v) for v in rng.uniform(-0.08, 0.08, 2))
        if all(math.dist(middle, b.centre) > 0.5 * (max(size) + max(b.size)) * 1.45
               for b in boxes):
            boxes.append(Box(middle, size, float(rng.uniform(-math.pi, math.pi)),
                             table + float(rng.uniform(*thickness_range))))
    return render_pair(camera, baseline, rotation, centre, table, tuple(boxes),
                       seed=int(rng.integers(0, 2 ** 31)), noise=noise)
