"""Joint trajectories for the simulated hand: validation and interpolation (ROS-free).

A trajectory is joint names, positions (P, J) in rad and times (P,) in seconds from its start,
strictly increasing. Before the first point the hand moves from where it was when the
trajectory started; between points positions are linear in time; after the last point the
last positions are held. Efforts (P, J), when given, cap each joint's effort (N m or N)
while moving towards their point and after the last one.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    names: tuple[str, ...]
    positions: np.ndarray  # (P, J)
    times: np.ndarray  # (P,)
    start_s: float
    start_positions: np.ndarray  # (J,)
    efforts: np.ndarray | None = None  # (P, J) effort limits

    def efforts_at(self, now_s: float) -> dict[str, float]:
        """Effort limits by joint name at ``now_s`` (empty without efforts)."""
        if self.efforts is None:
            return {}
        index = min(int(np.searchsorted(self.times, now_s - self.start_s)), len(self.times) - 1)
        return dict(zip(self.names, (float(v) for v in self.efforts[index]), strict=True))

    def at(self, now_s: float) -> dict[str, float]:
        """Interpolated targets by joint name at simulated time ``now_s``."""
        elapsed = now_s - self.start_s
        times = np.concatenate([[0.0], self.times])
        points = np.vstack([self.start_positions, self.positions])
        values = [np.interp(elapsed, times, points[:, j]) for j in range(len(self.names))]
        return dict(zip(self.names, (float(v) for v in values), strict=True))


def validate(names: list[str], positions: list[list[float]], times: list[float],
             allowed: dict[str, tuple[float, float]],
             efforts: list[list[float]] | None = None) -> tuple[str, str] | None:
    """Why a trajectory cannot be executed, as (problem key, reason); None when it can.

    ``allowed`` maps each commandable joint to its (lower, upper) limits in rad; ``efforts``
    are per point either empty or one positive limit per joint. Keys: ``no_joints``,
    ``unknown_joint``, ``duplicate_joint``, ``no_points``, ``shape``, ``non_finite``,
    ``times``, ``limits``, ``efforts``.
    """
    if not names:
        return 'no_joints', 'trajectory names no joints'
    unknown = sorted(set(names) - set(allowed))
    if unknown:
        return 'unknown_joint', (f'unknown or not commandable joints {unknown} '
                                 f'(commandable: {sorted(allowed)})')
    if len(set(names)) != len(names):
        return 'duplicate_joint', 'trajectory names a joint twice'
    if not positions:
        return 'no_points', 'trajectory has no points'
    array = np.asarray(positions, dtype=float)
    if array.shape != (len(times), len(names)):
        return 'shape', f'every point needs {len(names)} positions'
    if not np.isfinite(array).all() or not np.isfinite(times).all():
        return 'non_finite', 'trajectory has NaN or infinite values'
    if len(times) and (times[0] < 0 or np.any(np.diff(times) <= 0)):
        return 'times', 'time_from_start must be non-negative and strictly increasing'
    for index, name in enumerate(names):
        low, high = allowed[name]
        if array[:, index].min() < low - 1e-6 or array[:, index].max() > high + 1e-6:
            return 'limits', f'{name} target outside its limits [{low:.3f}, {high:.3f}] rad'
    if efforts and any(efforts):
        if any(len(point) != len(names) for point in efforts):
            return 'efforts', f'every point needs no efforts or {len(names)} of them'
        effort_array = np.asarray(efforts, dtype=float)
        if not np.isfinite(effort_array).all() or (effort_array <= 0).any():
            return 'efforts', 'trajectory efforts must be positive and finite'
    return None


@dataclass(frozen=True)
class PalmPath:
    """A timed path of palm poses (an arm's Cartesian trajectory): positions (P, 3) in m and
    unit quaternions (P, 4; x, y, z, w) at times (P,) in seconds from ``start_s``, strictly
    increasing; from the palm's target when it started (``start_position``,
    ``start_orientation``) to the first point, then between points, positions linear in time
    and orientations normalised-linear (the shorter way); after the last point its pose is
    held."""

    positions: np.ndarray  # (P, 3)
    orientations: np.ndarray  # (P, 4)
    times: np.ndarray  # (P,)
    start_s: float
    start_position: np.ndarray  # (3,)
    start_orientation: np.ndarray  # (4,)

    @cached_property
    def _knots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times, positions and orientations with the start prepended (once: :meth:`at`
        runs at every physics step)."""
        return (np.concatenate([[0.0], self.times]),
                np.vstack([self.start_position, self.positions]),
                np.vstack([self.start_orientation, self.orientations]))

    def at(self, now_s: float) -> tuple[list[float], list[float]]:
        """The palm target (position, quaternion) at simulated time ``now_s``."""
        times, positions, orientations = self._knots
        elapsed = now_s - self.start_s
        if elapsed >= times[-1]:
            return positions[-1].tolist(), orientations[-1].tolist()
        after = max(int(np.searchsorted(times, elapsed, side='right')), 1)
        fraction = max(elapsed - times[after - 1], 0.0) / (times[after] - times[after - 1])
        position = positions[after - 1] + fraction * (positions[after] - positions[after - 1])
        first, second = orientations[after - 1], orientations[after]
        if float(np.dot(first, second)) < 0.0:
            second = -second
        quaternion = first + fraction * (second - first)
        return position.tolist(), (quaternion / np.linalg.norm(quaternion)).tolist()


def validate_palm_path(positions: list[list[float]], orientations: list[list[float]],
                       times: list[float],
                       workspace: tuple[tuple[float, float], ...]) -> tuple[str, str] | None:
    """Why a palm path cannot be followed, as (problem key, reason); None when it can.
    Keys: ``no_points``, ``non_finite``, ``times``, ``quaternion``, ``workspace`` (each
    position within ``workspace``'s (low, high) per axis, m)."""
    if not times:
        return 'no_points', 'palm path has no points'
    position_array = np.asarray(positions, dtype=float).reshape(len(times), 3)
    orientation_array = np.asarray(orientations, dtype=float).reshape(len(times), 4)
    if not (np.isfinite(position_array).all() and np.isfinite(orientation_array).all()
            and np.isfinite(times).all()):
        return 'non_finite', 'palm path has NaN or infinite values'
    if times[0] < 0 or np.any(np.diff(times) <= 0):
        return 'times', 'time_from_start must be non-negative and strictly increasing'
    if np.any(np.abs(np.linalg.norm(orientation_array, axis=1) - 1.0) > 1e-3):
        return 'quaternion', 'palm path has a non-unit quaternion'
    for axis, (low, high) in enumerate(workspace):
        if position_array[:, axis].min() < low or position_array[:, axis].max() > high:
            return 'workspace', (f'palm path leaves the workspace {workspace} m along '
                                 f'{"xyz"[axis]}')
    return None
