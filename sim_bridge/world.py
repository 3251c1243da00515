"""The PyBullet world of the bridge: table, gravity, objects from specs, CPU-rendered cameras.

ROS-free. PyBullet is imported when a :class:`SimWorld` is created (``DIRECT`` by default),
never at module import. World frame: z up, the table is the plane z = ``table_height_m``
(0 by default; a ``GEOM_PLANE``, which gives proper multi-point contact). Cameras follow
REP 103 for their optical frame (x right, y down, z forward); their intrinsics match the
rendering exactly: square pixels,
``f = (height / 2) / tan(fov_y / 2)`` and the principal point at the image centre, with the
centre of the top-left pixel at (0, 0).
"""
from __future__ import annotations

import importlib
import math
import os
import shutil
import tempfile
from dataclasses import dataclass

import cv2
import numpy as np

from sim_bridge import bodies
from sim_bridge.objects import ObjectSpec, UrdfSpec

TIME_STEP_S = 1.0 / 240.0
TICK_S = 5 * TIME_STEP_S  # what the bridge node advances per timer tick (s, whole steps)
SOLVER_ITERATIONS = 50
SPINNING_FRICTION = 0.003
TABLE_RGBA = (0.35, 0.3, 0.25, 1.0)
# The renderer's light falls on a vertical wall less than on the table: this colour renders
# the backdrop like the table seen from the side camera (measured in a side render).
BACKDROP_RGBA = (0.56, 0.48, 0.4, 1.0)
# Textures (opt-in, for the stereo matcher): smooth value noise, periodic over a tile of
# TEXTURE_PERIOD_M, in cells of about 8 mm, brightness 0.6-1.0 times the surface's colour.
TEXTURE_PERIOD_M = 0.5
TEXTURE_PIXELS = 2048
TEXTURE_CELL_PX = 32
TEXTURE_BRIGHTNESS = (0.6, 1.0)  # the table's
# Objects' texture stays brighter: at 0.6 their dark patches rendered as the table-coloured
# backdrop of the side scene and the segmentation cut into the silhouettes of standing prisms
# (intersection over union 0.5-0.9 with the true silhouette against 0.91-0.96 at 0.8).
OBJECT_TEXTURE_BRIGHTNESS = (0.8, 1.0)
TABLE_HALF_SIZE_M = 2.0


@dataclass(frozen=True)
class Camera:
    """A pinhole camera at ``position`` (m) looking at ``target`` with ``up`` (world frame)."""

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    width: int = 640
    height: int = 480
    fov_y_deg: float = 45.0
    near_m: float = 0.05
    far_m: float = 5.0

    @property
    def focal_px(self) -> float:
        return (self.height / 2.0) / np.tan(np.radians(self.fov_y_deg) / 2.0)

    @property
    def k(self) -> np.ndarray:
        """Row-major 3x3 intrinsic matrix of the rendered images."""
        f = self.focal_px
        return np.array([[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0],
                         [0.0, 0.0, 1.0]])

    def optical_rotation(self) -> np.ndarray:
        """Columns: the optical frame's x (right), y (down), z (forward) in the world."""
        forward = np.subtract(self.target, self.position).astype(float)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return np.column_stack([right, down, forward])

    def projection(self, tx: float = 0.0) -> np.ndarray:
        """The 3x4 projection matrix camera_info gives (``tx`` = P[0, 3], -fx * baseline for
        the right camera of a rectified pair)."""
        return np.hstack([self.k, [[tx], [0.0], [0.0]]])

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) to pixels (N, 2) (u, v)."""
        local = (np.asarray(points, float) - self.position) @ self.optical_rotation()
        uvw = local @ self.k.T
        return uvw[:, :2] / uvw[:, 2:3]


def stereo_pair(camera: Camera, baseline_m: float) -> tuple[Camera, Camera]:
    """Left and right cameras of a rectified pair: the left one is ``camera`` itself (the
    pair's reference, as a stereo head's left camera is), the right one ``baseline_m``
    along its optical x axis."""
    shift = camera.optical_rotation()[:, 0] * baseline_m
    right = Camera(tuple(np.add(camera.position, shift)), tuple(np.add(camera.target, shift)),
                   camera.up, camera.width, camera.height, camera.fov_y_deg, camera.near_m,
                   camera.far_m)
    return camera, right


def stereo_projections(camera: Camera, baseline_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The left and right projection matrices of :func:`stereo_pair`'s cameras as their
    camera_info gives them (the right P[0, 3] = -fx * baseline)."""
    return camera.projection(), camera.projection(-camera.focal_px * baseline_m)


def tilted_camera(tilt_rad: float, azimuth_rad: float, distance_m: float = 0.6,
                  target: tuple[float, float, float] = (0.0, 0.0, 0.0), **kwargs) -> Camera:
    """Looking at ``target`` from ``distance_m`` away, its axis ``tilt_rad`` off the vertical:
    the camera stands off from above the target towards the azimuth ``azimuth_rad`` (from
    world x, counter-clockwise), image v pointing as near world -y as the tilt allows; at
    tilt 0 it is :func:`overhead_camera` (image u along world x, v along -y)."""
    direction = np.array([np.sin(tilt_rad) * np.cos(azimuth_rad),
                          np.sin(tilt_rad) * np.sin(azimuth_rad), np.cos(tilt_rad)])
    position = np.add(target, distance_m * direction)
    forward = -direction
    up = np.array([0.0, 1.0, 0.0])
    up = up - forward * float(forward @ up)  # world y made perpendicular to the axis
    if np.linalg.norm(up) < 1e-9:  # looking along y: not a pose this function is for
        raise ValueError('the camera may not look along the world y axis')
    return Camera(tuple(position), tuple(float(t) for t in target),
                  tuple(up / np.linalg.norm(up)), **kwargs)


def write_texture(path: str, seed: int,
                  brightness: tuple[float, float] = TEXTURE_BRIGHTNESS) -> None:
    """A grey PNG tile of periodic value noise (module constants) for surfaces' textures,
    its values ``brightness`` (low, high) of white; a body's colour tints it."""
    cells = TEXTURE_PIXELS // TEXTURE_CELL_PX
    noise = np.random.default_rng(seed).uniform(0.0, 1.0, (cells, cells))
    size = TEXTURE_PIXELS
    smooth = cv2.resize(np.tile(noise, (3, 3)), (3 * size, 3 * size),
                        interpolation=cv2.INTER_CUBIC)[size:2 * size, size:2 * size]
    low, high = brightness
    grey = np.clip(255.0 * (low + (high - low) * np.clip(smooth, 0.0, 1.0)), 0, 255)
    cv2.imwrite(path, np.repeat(grey.astype(np.uint8)[..., None], 3, axis=2))


def surface_uvs(vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Texture coordinates (V, 2) of a mesh's vertices, in tiles of TEXTURE_PERIOD_M:
    (x, y) on faces that face up or down, (the coordinate along the face, z) on walls."""
    x, y, z = np.asarray(vertices, float).T
    nx, ny, nz = np.asarray(normals, float).T
    flat = np.abs(nz) > 0.5
    u = np.where(flat, x, ny * x - nx * y)
    v = np.where(flat, y, z)
    return np.column_stack([u, v]) / TEXTURE_PERIOD_M


def overhead_camera(height_m: float = 0.6, **kwargs) -> Camera:
    """Straight down at the table origin: image u along world x, v along -y (``overhead``)."""
    return Camera((0.0, 0.0, height_m), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), **kwargs)


def side_camera(distance_m: float = 0.6, height_m: float = 0.05, **kwargs) -> Camera:
    """Looking horizontally along +y at objects standing at the origin (``scene: side``)."""
    return Camera((0.0, -distance_m, height_m), (0.0, 0.0, height_m), (0.0, 0.0, 1.0), **kwargs)


class SimWorld:
    """A deterministic PyBullet world: table plane, gravity, objects, cameras."""

    def __init__(self, gui: bool = False) -> None:
        self.bullet = importlib.import_module('pybullet')
        self.client = self.bullet.connect(self.bullet.GUI if gui else self.bullet.DIRECT)
        self.folder = tempfile.mkdtemp(prefix='grasp_vision_sim_')
        self._folders = 0
        self.reset()

    def new_folder(self) -> str:
        """A fresh folder for generated model files (OBJ meshes, URDFs), removed by the next
        reset() or close()."""
        self._folders += 1
        path = os.path.join(self.folder, str(self._folders))
        os.makedirs(path)
        return path

    def reset(self, texture_seed: int | None = None, table_height_m: float = 0.0) -> None:
        """Remove everything, with the model files of the last scene, and rebuild the empty
        table, its top at z = ``table_height_m`` (m, 0-0.3). With ``texture_seed`` the table
        and the objects added next carry value-noise textures (:func:`write_texture`, the
        objects' in :data:`OBJECT_TEXTURE_BRIGHTNESS`) that a stereo matcher can work on;
        without, they are plain. File caching is off:
        PyBullet's cache would keep every generated mesh."""
        if not (math.isfinite(table_height_m) and 0.0 <= table_height_m <= 0.3):
            raise ValueError(f'the table height must be within 0-0.3 m, got {table_height_m}')
        bullet, client = self.bullet, self.client
        bullet.resetSimulation(physicsClientId=client)
        shutil.rmtree(self.folder, ignore_errors=True)
        os.makedirs(self.folder)
        bullet.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
        bullet.setPhysicsEngineParameter(fixedTimeStep=TIME_STEP_S,
                                         numSolverIterations=SOLVER_ITERATIONS,
                                         deterministicOverlappingPairs=1, enableFileCaching=0,
                                         physicsClientId=client)
        self.table_height_m = float(table_height_m)
        self.texture = self.object_texture = None
        if texture_seed is not None:
            folder = self.new_folder()
            write_texture(os.path.join(folder, 'table.png'), texture_seed)
            write_texture(os.path.join(folder, 'object.png'), texture_seed + 1,
                          OBJECT_TEXTURE_BRIGHTNESS)
            self.texture = bullet.loadTexture(os.path.join(folder, 'table.png'),
                                              physicsClientId=client)
            self.object_texture = bullet.loadTexture(os.path.join(folder, 'object.png'),
                                                     physicsClientId=client)
        plane = bullet.createCollisionShape(bullet.GEOM_PLANE, physicsClientId=client)
        half = TABLE_HALF_SIZE_M
        if self.texture is None:
            visual = bullet.createVisualShape(bullet.GEOM_BOX, halfExtents=[half, half, 0.005],
                                              visualFramePosition=[0.0, 0.0, -0.005],
                                              rgbaColor=list(TABLE_RGBA),
                                              physicsClientId=client)
        else:  # one square with the texture repeated across it
            corners = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0],
                                [-half, half, 0]], float)
            up = np.tile([0.0, 0.0, 1.0], (4, 1))
            path = os.path.join(self.new_folder(), 'table.obj')
            bodies.write_mesh_obj(path, corners, up, np.array([[0, 1, 2], [0, 2, 3]]),
                                  surface_uvs(corners, up))
            visual = bullet.createVisualShape(bullet.GEOM_MESH, fileName=path,
                                              physicsClientId=client)
        self.table = bullet.createMultiBody(0.0, plane, visual,
                                            basePosition=[0.0, 0.0, self.table_height_m],
                                            physicsClientId=client)
        if self.texture is not None:
            bullet.changeVisualShape(self.table, -1, textureUniqueId=self.texture,
                                     rgbaColor=list(TABLE_RGBA), physicsClientId=client)
        bullet.changeDynamics(self.table, -1, lateralFriction=1.0,
                              spinningFriction=SPINNING_FRICTION, physicsClientId=client)
        self.time_s = 0.0

    def add_backdrop(self, y_m: float = 0.45) -> int:
        """A static wall across the view of :func:`side_camera` at world ``y = y_m`` (behind
        the objects and the finger units), rendering like the table: the side camera then
        sees objects against the table's colour everywhere, as a backdrop gives it."""
        bullet, client = self.bullet, self.client
        half = [2.0, 0.005, 1.0]
        shape = bullet.createCollisionShape(bullet.GEOM_BOX, halfExtents=half,
                                            physicsClientId=client)
        visual = bullet.createVisualShape(bullet.GEOM_BOX, halfExtents=half,
                                          rgbaColor=list(BACKDROP_RGBA), physicsClientId=client)
        return bullet.createMultiBody(0.0, shape, visual, basePosition=[0.0, y_m, half[2]],
                                      physicsClientId=client)

    def close(self) -> None:
        self.bullet.disconnect(self.client)
        shutil.rmtree(self.folder, ignore_errors=True)

    def add_object(self, spec: ObjectSpec | UrdfSpec, colour=(0.85, 0.8, 0.7, 1.0),
                   jitter: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> int:
        """Spawn a spec at its pose plus ``jitter`` (dx, dy m, dyaw rad): lying flat, or
        standing upright on its lowest edge; a URDF object is dropped from just above.

        Standing objects keep the spec's y as height: the outline lies in the world x-z plane
        and is extruded along world y.
        """
        x, y, yaw = np.add(spec.pose, jitter)
        if isinstance(spec, UrdfSpec):
            return self._add_urdf(spec, (x, y, yaw))
        props = spec.mass_properties()
        margin = bodies.COLLISION_MARGIN_M
        if spec.standing:
            lowest = float(spec.outer[:, 1].min() - props.centroid[1])
            upright = self.bullet.getQuaternionFromEuler([np.pi / 2, 0.0, yaw])
            position = [x, y, self.table_height_m - lowest + margin]
        else:
            upright = self.bullet.getQuaternionFromEuler([0.0, 0.0, yaw])
            position = [x, y, self.table_height_m + spec.thickness_m / 2 + margin]
        body = bodies.create_object(self.bullet, self.client, spec, np.array(position),
                                    np.array(upright), self.new_folder(),
                                    uvs=surface_uvs if self.texture is not None else None)
        texture = {} if self.texture is None else {'textureUniqueId': self.object_texture}
        self.bullet.changeVisualShape(body, -1, rgbaColor=list(colour), **texture,
                                      physicsClientId=self.client)
        return body

    def check_loads(self, spec: ObjectSpec | UrdfSpec) -> None:
        """Raise ValueError when PyBullet cannot load a URDF spec's file; the scene is left as
        it was (the test load is removed again)."""
        if not isinstance(spec, UrdfSpec):
            return
        bullet = self.bullet
        try:
            body = bullet.loadURDF(spec.urdf, [0.0, 0.0, -10.0], globalScaling=spec.scale,
                                   physicsClientId=self.client)
        except bullet.error as error:
            raise ValueError(f'{spec.urdf}: PyBullet cannot load it ({error})') from error
        bullet.removeBody(body, physicsClientId=self.client)

    def _add_urdf(self, spec: UrdfSpec, pose) -> int:
        x, y, yaw = pose
        orientation = self.bullet.getQuaternionFromEuler([0.0, 0.0, yaw])
        body = self.bullet.loadURDF(spec.urdf, [x, y, 0.0], orientation,
                                    globalScaling=spec.scale, physicsClientId=self.client)
        low, _ = self.bullet.getAABB(body, physicsClientId=self.client)
        self.bullet.resetBasePositionAndOrientation(body, [x, y, self.table_height_m - low[2]
                                                           + 0.001], orientation,
                                                    physicsClientId=self.client)
        self.bullet.changeDynamics(body, -1, spinningFriction=SPINNING_FRICTION,
                                   physicsClientId=self.client)
        return body

    time_step = TIME_STEP_S

    def step(self, seconds: float) -> None:
        for _ in range(int(round(seconds / TIME_STEP_S))):
            self.bullet.stepSimulation(physicsClientId=self.client)
            self.time_s += TIME_STEP_S

    def render(self, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        """RGB image (H, W, 3) uint8 and body-id mask (H, W) int32 from the CPU renderer."""
        bullet = self.bullet
        view = bullet.computeViewMatrix(camera.position, camera.target, camera.up)
        projection = bullet.computeProjectionMatrixFOV(camera.fov_y_deg,
                                                       camera.width / camera.height,
                                                       camera.near_m, camera.far_m)
        _, _, rgba, _, mask = bullet.getCameraImage(
            camera.width, camera.height, view, projection, renderer=bullet.ER_TINY_RENDERER,
            physicsClientId=self.client)
        rgba = np.asarray(rgba, np.uint8).reshape(camera.height, camera.width, 4)
        return rgba[..., :3].copy(), np.asarray(mask, np.int32).reshape(camera.height,
                                                                          camera.width)
