"""Capture of standing pyramidal-like objects (paper B), ROS-free: decision and conditions.

Vertical-plane coordinates: x along the table, y up, metres; the table is y = 0. A standing
object's outline (its silhouette in the plane through the centre of gravity, Pi_1) is reduced
to its triangle: the top corner ``a`` and the base corners on the table. ``psi`` is the top
angle. With friction half-angle ``alpha = atan(mu)`` a direct two-finger pinch of the flanks
reaches equilibrium iff ``psi <= 2 alpha``; otherwise the object is captured by tipping it
about the base corner ``b`` on the side of the centre of gravity (paper B, section 3):

- ``m_b = (r_a - r_b) x f_1 + (r_g - r_b) x f_g > 0``: F1's push at ``a`` rotates the object
  about ``b`` against gravity (2-D cross product x1 y2 - x2 y1);
- the positive span margin ``gamma``, the angle between the table normal and ``r_g - r_b``,
  stays positive while tipping; the rotation stops at ``gamma = epsilon`` with
  ``0 < epsilon < alpha``;
- F1 then pushes the centre of gravity past the vertical through ``b`` so the object leans on
  F2 with ``epsilon > |gamma_3|``; F2 moves onto the flank s1 and both fingers lift keeping
  their distance (above the centre of gravity: the stable pendulum grasp).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from grasp_executor.outline import area_centroid, signed_area

GRAVITY = 9.81


def cross(u: np.ndarray, v: np.ndarray) -> float:
    """2-D cross product u_x v_y - u_y v_x."""
    return float(u[0] * v[1] - u[1] * v[0])


@dataclass(frozen=True)
class Triangle:
    """Top corner ``a``, base corners ``left``/``right`` (on the table) and the centre of
    gravity ``g`` of a standing object, vertical-plane coordinates (m)."""

    a: np.ndarray
    left: np.ndarray
    right: np.ndarray
    g: np.ndarray

    @property
    def top_angle(self) -> float:
        """psi (rad)."""
        u, v = self.left - self.a, self.right - self.a
        return math.acos(float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))))

    @property
    def pivot_is_left(self) -> bool:
        """Paper B tips about the base corner on the side of the centre of gravity."""
        return bool(self.g[0] <= 0.5 * (self.left[0] + self.right[0]))


def triangle_of_outline(outline: np.ndarray, centroid: np.ndarray) -> Triangle:
    """The triangle of a standing outline (N, 2), y up, resting on its lowest point(s).

    The top corner is the highest vertex; the base corners are the extreme vertices of the
    lowest edge. Raises ValueError when the outline does not stand on an edge or its top
    angle is not below pi/2 (paper B's assumption).
    """
    points = np.asarray(outline, float)
    low = points[:, 1].min()
    base = points[np.abs(points[:, 1] - low) < 1e-6]
    if len(base) < 2:
        raise ValueError('the outline does not stand on an edge')
    offset = np.array([0.0, low])
    triangle = Triangle(points[np.argmax(points[:, 1])] - offset,
                        base[np.argmin(base[:, 0])] - offset,
                        base[np.argmax(base[:, 0])] - offset, np.asarray(centroid) - offset)
    if not triangle.top_angle < math.pi / 2:
        raise ValueError(f'top angle {math.degrees(triangle.top_angle):.1f} deg is not below 90')
    return triangle


def triangle_of_silhouette(points: np.ndarray, min_fill: float = 0.9,
                           pixel_m: float = 0.0) -> Triangle:
    """The triangle of an observed standing silhouette (N, 2), x along the table and y up:
    the least-area triangle enclosing it with its base on the table (the lowest point moved
    to y = 0; :func:`standing_enclosing_triangle`), with the silhouette's area centroid as the
    centre of gravity. Raises ValueError when the silhouette fills less than ``min_fill`` of
    that triangle (it is not pyramidal-like) or the top angle is not below pi/2. The image
    resolves the outline to half a pixel (``pixel_m``, m): the fill counts that strip along
    it (a 16 mm by 81 mm wedge at 1 mm per pixel filled 89 % without it, its pixels' hull
    being blunt at the top)."""
    points = np.asarray(points, float).reshape(-1, 2)
    if len(points) < 3 or not np.isfinite(points).all():
        raise ValueError('the silhouette needs three or more finite points')
    points = points - [0.0, points[:, 1].min()]
    left, right, top = standing_enclosing_triangle(points)
    area = 0.5 * (right[0] - left[0]) * top[1]
    perimeter = float(np.linalg.norm(points - np.roll(points, 1, axis=0), axis=1).sum())
    own = abs(signed_area(points)) + 0.5 * pixel_m * perimeter
    if own < min_fill * area:
        raise ValueError(f'the silhouette fills {own / area:.0%} of its enclosing '
                         'triangle: not a pyramidal-like object')
    return triangle_of_outline(np.array([left, right, top]), area_centroid(points))


def standing_enclosing_triangle(points: np.ndarray, samples: int = 41, rounds: int = 4
                                ) -> np.ndarray:
    """Least-area triangle (3, 2: left and right base corners, top) enclosing points (N, 2)
    whose lowest lie on y = 0, with its base on that line. For a top corner (x, h) above
    the points each flank is the steepest line from it past the points, so the base runs
    between the extreme x-intercepts of the lines through the points; the top is searched on
    a grid refined ``rounds`` times around the best (OpenCV's minEnclosingTriangle failed
    on some prism silhouettes, and on an 83 degree one returned a triangle tipped on its
    side with a 99 degree top)."""
    points = cv2.convexHull(np.asarray(points, np.float32).reshape(-1, 1, 2)).reshape(-1, 2)
    points = points.astype(float)
    x_low, x_high = float(points[:, 0].min()), float(points[:, 0].max())
    peak = float(points[:, 1].max())
    xs, hs = (x_low, x_high), (peak * 1.001, peak * 2.0)
    best = None
    for _ in range(rounds):
        tops_x, tops_h = np.meshgrid(np.linspace(*xs, samples), np.linspace(*hs, samples))
        tops_x, tops_h = tops_x.ravel()[:, None], tops_h.ravel()[:, None]
        intercepts = tops_x + (points[:, 0] - tops_x) * tops_h / (tops_h - points[:, 1])
        left, right = intercepts.min(axis=1), intercepts.max(axis=1)
        k = int(np.argmin((right - left) * tops_h[:, 0]))
        best = np.array([[left[k], 0.0], [right[k], 0.0], [tops_x[k, 0], tops_h[k, 0]]])
        step_x = (xs[1] - xs[0]) / (samples - 1)
        step_h = (hs[1] - hs[0]) / (samples - 1)
        xs = (best[2, 0] - step_x, best[2, 0] + step_x)
        hs = (max(best[2, 1] - step_h, peak * (1 + 1e-6)), best[2, 1] + step_h)
    return best


def choose_strategy(top_angle: float, mu: float) -> str:
    """``direct`` iff psi <= 2 atan(mu) (an equilibrium pinch exists), else ``capture``."""
    return 'direct' if top_angle <= 2.0 * math.atan(mu) else 'capture'


def moment_about_pivot(r_a: np.ndarray, r_b: np.ndarray, r_g: np.ndarray, f_1: np.ndarray,
                       mass: float) -> float:
    """m_b (N m) of F1's force ``f_1`` at ``a`` and gravity at ``g`` about ``b``."""
    return cross(r_a - r_b, f_1) + cross(r_g - r_b, np.array([0.0, -mass * GRAVITY]))


def span_margin(r_b: np.ndarray, r_g: np.ndarray, pivot_is_left: bool) -> float:
    """gamma (rad): angle from the table normal to r_g - r_b, positive while the centre of
    gravity is still on the object's side of the vertical through ``b``."""
    dx, dy = r_g - r_b
    return math.atan2(dx if pivot_is_left else -dx, dy)


def rotate_about(points: np.ndarray, pivot: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return (np.asarray(points) - pivot) @ np.array([[c, s], [-s, c]]) + pivot


@dataclass
class Phase:
    name: str
    targets: dict
    conditions: dict = field(default_factory=dict)


def direct_pinch_force(mass: float, top_angle: float, mu: float) -> float:
    """Least squeeze (N) that holds a wedge of top angle psi in a flank pinch:
    (m g / 2)(1 + mu t) / (mu - t), t = tan(psi / 2) (SPEC 3.4's checked probe)."""
    t = math.tan(top_angle / 2.0)
    if mu <= t:
        return math.inf
    return 0.5 * mass * GRAVITY * (1.0 + mu * t) / (mu - t)


def check_capture(triangle: Triangle, mass: float, mu: float, epsilon: float,
                  push_margin: float = 1.5) -> tuple[float, np.ndarray, dict]:
    """Paper B's conditions for tipping about the pivot up to ``gamma = epsilon``, in the
    triangle's own frame (any pivot side). Returns the rotation to the stop (rad, about the
    pivot, positive away from the table), the push F1 needs at ``a`` along the normal of
    the flank s2 = ac (paper B: a normal push always gives m_b > 0 for psi < pi/2) on 16
    poses from the start to the stop (N) and the conditions checked on those poses."""
    alpha = math.atan(mu)
    left = triangle.pivot_is_left
    b = triangle.left if left else triangle.right
    gamma0 = span_margin(b, triangle.g, left)
    stop = gamma0 - epsilon  # rotating about b turns r_g - r_b by the same angle
    sign = 1.0 if left else -1.0  # counter-clockwise about the left corner
    far = triangle.right if left else triangle.left
    pushes, moments, margins = [], [], []
    for angle in np.linspace(0.0, stop, 16):
        a, g, c = rotate_about(np.vstack([triangle.a, triangle.g, far]), b, sign * angle)
        arm = a - b
        flank = (c - a) / np.linalg.norm(c - a)
        direction = np.array([flank[1], -flank[0]])  # s2's normal at a, into the object
        if np.dot(direction, g - a) < 0:
            direction = -direction
        needed = -cross(g - b, np.array([0.0, -mass * GRAVITY])) / cross(arm, direction)
        pushes.append(max(needed, 0.0))
        force = push_margin * max(needed, 1e-3) * direction
        moments.append(sign * moment_about_pivot(a, b, g, force, mass))
        margins.append(span_margin(b, g, left))
    conditions = {'psi': triangle.top_angle, 'two_alpha': 2 * alpha, 'mu': mu,
                  'psi_gt_two_alpha': triangle.top_angle > 2 * alpha, 'gamma_start': gamma0,
                  'epsilon': epsilon, 'epsilon_below_alpha': 0.0 < epsilon < alpha,
                  'm_b_min': min(moments), 'm_b_positive': min(moments) > 0.0,
                  'gamma_min': min(margins), 'gamma_positive': min(margins) > 0.0}
    return stop, np.array(pushes), conditions
