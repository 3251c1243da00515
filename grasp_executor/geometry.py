"""Image contacts to the world (ROS-free): rays through pixels meet the table plane.

The camera optical frame follows REP 103 (x right, y down, z forward); ``camera_pose`` is
that frame in the world (position (3,), rotation (3, 3) whose columns are its axes). A pixel
(u, v) back-projects along ``K^-1 (u, v, 1)``; a contact seen on a lying object's top face is
the ray's point at height ``plane_z`` (the table plus the object's thickness). Directions
in the image map to the plane through the same projection of two nearby points.

Error model: a pixel error e (px) at distance Z (m) with focal length f (px) is e Z / f on the
plane (0.8 mm per pixel at 0.5 m and 600 px); a thickness error dz moves points by
dz tan(theta) sideways, theta being the ray's angle from the plane normal (zero at the image
centre of an overhead camera).
"""
from __future__ import annotations

import numpy as np


def _rays(pixels: np.ndarray, k: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """World directions (N, 3) of the rays through pixels (N, 2): R K^-1 (u, v, 1)."""
    pixels = np.asarray(pixels, float).reshape(-1, 2)
    return np.linalg.solve(np.asarray(k, float), np.column_stack(
        [pixels, np.ones(len(pixels))]).T).T @ np.asarray(rotation, float).T


def pixels_to_plane(pixels: np.ndarray, k: np.ndarray, position: np.ndarray,
                    rotation: np.ndarray, plane_z: float) -> np.ndarray:
    """World points (N, 3) where the rays through pixels (N, 2) meet the plane z = plane_z.

    Raises ValueError for rays parallel to the plane or pointing away from it.
    """
    rays = _rays(pixels, k, rotation)
    height = plane_z - position[2]
    if np.any(np.abs(rays[:, 2]) < 1e-9) or np.any(height / rays[:, 2] <= 0):
        raise ValueError('a pixel ray does not meet the table plane in front of the camera')
    return position + rays * (height / rays[:, 2])[:, None]


def world_to_pixels(points: np.ndarray, k: np.ndarray, position: np.ndarray,
                    rotation: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of world points (N, 3), the inverse of :func:`pixels_to_plane`. Raises
    ValueError for a point not in front of the camera."""
    optical = (np.asarray(points, float).reshape(-1, 3) - position) @ np.asarray(rotation,
                                                                                 float)
    if not (optical[:, 2] > 0).all():
        raise ValueError('a point is not in front of the camera')
    image = optical @ np.asarray(k, float).T
    return image[:, :2] / image[:, 2:3]


def directions_to_plane(pixels: np.ndarray, directions: np.ndarray, k: np.ndarray,
                        position: np.ndarray, rotation: np.ndarray, plane_z: float,
                        step_px: float = 5.0) -> np.ndarray:
    """Unit world directions (N, 2) in the plane of image directions (N, 2) at pixels."""
    start = pixels_to_plane(pixels, k, position, rotation, plane_z)
    end = pixels_to_plane(np.asarray(pixels) + step_px * np.asarray(directions), k, position,
                          rotation, plane_z)
    delta = (end - start)[:, :2]
    return delta / np.linalg.norm(delta, axis=1, keepdims=True)


def silhouette_to_plane(pixels: np.ndarray, k: np.ndarray, position: np.ndarray,
                        rotation: np.ndarray, lowest_px: int = 5,
                        face: tuple[np.ndarray, float] | None = None
                        ) -> tuple[np.ndarray, float]:
    """A standing object's outline (N, 2) pixels to its vertical plane: world points (N, 3)
    and the plane's depth (m along the camera's horizontal viewing direction).

    The camera looks side-on (its optical axis horizontal, within 0.3 rad); the silhouette
    is taken to lie in the vertical plane facing the camera through the object's front face.
    With ``face`` (a pixel and the measured depth along the optical axis of the front face
    there, stereo) the plane goes through that point. Without, through the object's front
    bottom edge: where the rays through the ``lowest_px`` lowest outline pixels meet the
    table (z = 0). Error model of the latter: the depth comes from grazing rays, so a pixel
    error e at distance Z, camera height h, gives a depth error of about e Z^2 / (f h).
    """
    pixels = np.asarray(pixels, float).reshape(-1, 2)
    rotation = np.asarray(rotation, float)
    axis = rotation[:, 2]
    horizontal = np.array([axis[0], axis[1], 0.0])
    if np.linalg.norm(horizontal) < np.cos(0.3):
        raise ValueError('the camera does not look side-on at the table')
    normal = horizontal / np.linalg.norm(horizontal)
    if face is not None:
        pixel, optical_depth = face  # the ray R K^-1 (u, v, 1) is 1 m deep along the axis
        depth = float(optical_depth * _rays(pixel, k, rotation)[0] @ normal)
    else:
        lowest = pixels[np.argsort(pixels[:, 1])[-lowest_px:]]
        base = pixels_to_plane(lowest, k, position, rotation, 0.0)
        depth = float(np.median((base - position) @ normal))
    rays = _rays(pixels, k, rotation)
    along = rays @ normal
    if np.any(along <= 1e-9):
        raise ValueError('a pixel ray does not meet the silhouette plane')
    return position + rays * (depth / along)[:, None], depth


def weight_shares(contacts: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """Share of the object's weight carried by each contact's vertical friction in a lift
    (3,): the barycentric coordinates of the centre of mass in the contacts' triangle (top
    view). Three point contacts at one height balance the weight w and its moments about the
    horizontal axes only with vertical forces w * share; inside the triangle every share is
    in [0, 1], outside one is negative (friction pressing down) and another above 1, and for
    collinear contacts they are unbounded (inf)."""
    system = np.vstack([np.asarray(contacts, float).T, np.ones(3)])
    if abs(np.linalg.det(system)) < 1e-12:
        return np.full(3, np.inf)
    return np.linalg.solve(system, np.r_[np.asarray(centroid, float), 1.0])
