"""Exact force-closure test for planar point contacts with Coulomb friction (SPEC 3.2).

A contact i at p_i pushing along the unit direction d_i (into the material) with friction
coefficient mu can apply any force in the cone of half-angle atan(mu) about d_i. The grasp is
force-closure iff the edge wrenches (f_x, f_y, (p - o) x f / L) of all cones positively span
R^3. Positive spanning is tested exactly: the vectors fail to span iff some closed half-space
through the origin holds them all, and such a half-space can always be bounded by a plane
through two of them, so every pair's cross product is tried as the half-space normal (a
vector off any such plane also proves rank 3).

All functions are vectorised over leading batch dimensions.
"""
from __future__ import annotations

import functools
import itertools

import numpy as np

_TOLERANCE = 1e-9


def rotate(vectors: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """Rotate (..., 2) vectors by ``angle`` (rad, positive from +u towards +v)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * vectors[..., 0] - s * vectors[..., 1],
                     s * vectors[..., 0] + c * vectors[..., 1]], axis=-1)


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of the cross product of (..., 2) vectors."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def edge_wrenches(points: np.ndarray, directions: np.ndarray, mu: float | np.ndarray
                  ) -> np.ndarray:
    """Wrenches of the friction-cone edges: (..., K, 2) contacts -> (..., 2K, 3).

    Torques are about the contacts' centroid and divided by their RMS distance from it, which
    leaves positive spanning unchanged and keeps the three components comparable.
    """
    points = np.asarray(points, dtype=float)
    directions = np.asarray(directions, dtype=float)
    directions = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    half_angle = np.arctan(np.asarray(mu, dtype=float))[..., None]
    centred = points - points.mean(axis=-2, keepdims=True)
    length = np.sqrt((centred ** 2).sum(axis=-1).mean(axis=-1))[..., None]
    length = np.where(length > 0, length, 1.0)
    wrenches = []
    for sign in (1.0, -1.0):
        force = rotate(directions, sign * half_angle)
        torque = cross2(centred, force) / length
        wrenches.append(np.concatenate([force, torque[..., None]], axis=-1))
    return np.concatenate(wrenches, axis=-2)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


@functools.lru_cache(maxsize=8)
def _pairs(count: int) -> tuple[np.ndarray, np.ndarray]:
    first, second = np.array(list(itertools.combinations(range(count), 2))).T
    return first, second


def _norms(vectors: np.ndarray) -> np.ndarray:
    """Euclidean norms over the last axis."""
    return np.sqrt(np.einsum('...i,...i->...', vectors, vectors))


def positively_spans(vectors: np.ndarray) -> np.ndarray:
    """Whether the (..., n, 3) vectors positively span R^3 (bool array of shape (...))."""
    vectors = np.asarray(vectors, dtype=float)
    vectors = vectors / np.maximum(_norms(vectors), 1e-300)[..., None]
    first, second = _pairs(vectors.shape[-2])
    normals = _cross3(vectors[..., first, :], vectors[..., second, :])  # (..., P, 3)
    size = _norms(normals)
    valid = size > 1e-12
    normals = normals / np.where(valid, size, 1.0)[..., None]
    dots = vectors @ np.swapaxes(normals, -1, -2)  # (..., n, P): reduced over n, not last
    low, high = dots.min(axis=-2), dots.max(axis=-2)
    one_side = (low >= -_TOLERANCE) | (high <= _TOLERANCE)
    rank3 = (valid & (np.maximum(high, -low) > 1e-9)).any(axis=-1)
    return ~(valid & one_side).any(axis=-1) & rank3


def is_force_closure(points: np.ndarray, directions: np.ndarray, mu: float | np.ndarray
                     ) -> np.ndarray:
    """Force closure of contacts (..., K, 2) with directions (..., K, 2) at friction mu."""
    return positively_spans(edge_wrenches(points, directions, mu))


def closure_angle(points: np.ndarray, directions: np.ndarray, upper: float = np.pi / 2,
                  iterations: int = 10) -> np.ndarray:
    """Smallest friction half-angle (rad) at which contacts (..., K, 2) are force-closure.

    Bisection on the exact test over [0, ``upper``] (force closure only grows with the
    cones), to ``upper / 2 ** iterations``; pi/2 for contacts that are not force-closure at
    ``upper``. Returns the upper end of the final bracket, so the contacts are force-closure
    at the returned angle (when it is below pi/2). Only the contacts that close at ``upper``
    are bisected.
    """
    points = np.asarray(points, dtype=float)
    directions = np.asarray(directions, dtype=float)
    shape = points.shape[:-2]
    points = points.reshape(-1, *points.shape[-2:])
    directions = directions.reshape(-1, *directions.shape[-2:])
    angle = np.full(len(points), np.pi / 2)
    closing = (np.flatnonzero(is_force_closure(points, directions, np.tan(upper)))
               if upper < np.pi / 2 else np.arange(len(points)))
    points, directions = points[closing], directions[closing]
    low, high = np.zeros(len(closing)), np.full(len(closing), float(upper))
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        closed = is_force_closure(points, directions, np.tan(middle))
        high = np.where(closed, middle, high)
        low = np.where(closed, low, middle)
    angle[closing] = high
    return angle.reshape(shape)
