"""Tactile fingertip pads, ROS-free: the typed reading, its checks, and what the executor
infers from touch (SPEC 8, #11).

Conventions. A pad is a grid of ``rows`` x ``cols`` taxels on a fingertip's inner face. Its
frame (``frame_id``) has its origin at the centre of the face, z out of the face (towards
what the finger touches), x along the finger towards the tip (rows: row 0 at -x), y across
it (columns: column 0 at -y). ``pressures`` (rows, cols) are in pascals; ``contact`` is the
pressure-weighted centroid on the face (pad frame, metres, z = 0); ``normal_force_n`` is the
force pressing on the face (N, >= 0); ``shear_n`` the tangential (friction) force the
touched thing exerts on the pad (N, pad frame). A Barrett finger's pad is
``bh_finger_<k>_pad`` (k = 1, 2, 3 in the order of the proximal joints), a finger unit's
``<unit>_pad``.

The executor uses a pad's reading for contact (:data:`TOUCH_FORCE_N`, far below what the
joint efforts show), slip (:func:`slipping`) and the object's position error from where the
fingers touched (:class:`PoseEstimate`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

# N: a pad pressed this hard touches. Free motion reads 0; a Barrett proximal effort of
# 0.5 N m, the effort rule's threshold, is about 4 N at the fingertip.
TOUCH_FORCE_N = 0.15
MAX_PRESSURE_PA = 1e7  # a taxel reading above this (or negative, or NaN) is refused
# A held contact slips when its tangential force passes this fraction of the friction
# coefficient times its normal force, or its centroid moves this far on the pad.
SLIP_CONE_FRACTION = 0.9
SLIP_TRAVEL_M = 0.002
# A yaw of 1 rad counts as this much travel in the estimate: about a fingertip's distance
# from the palm's axis, so one touch is explained mostly by a shift.
ROTATION_RADIUS_M = 0.08
TURN_PRIOR = 0.3  # weight of "no turn" against one measurement in the estimate's fit


@dataclass(frozen=True)
class PadReading:
    """One pad at one instant (conventions in the module docstring)."""

    name: str
    frame_id: str
    pressures: np.ndarray  # (rows, cols), Pa
    contact: np.ndarray  # (3,), pad frame, m
    normal_force_n: float
    shear_n: np.ndarray  # (3,), pad frame, N
    in_contact: bool
    stamp_s: float = 0.0

    @property
    def touching(self) -> bool:
        """Pressed by at least :data:`TOUCH_FORCE_N`."""
        return self.in_contact and self.normal_force_n >= TOUCH_FORCE_N


def barrett_pad_names(proximal_joints: tuple[str, ...]) -> dict[str, str]:
    """The Barrett pads by proximal joint: ``bh_finger_<k>_pad`` in joint order."""
    return {joint: f'bh_finger_{k + 1}_pad' for k, joint in enumerate(proximal_joints)}


def finger_unit_pad_names(units: int) -> tuple[str, ...]:
    """The finger units' pads: ``fu<k>_pad``, k = 1, 2, ... in the order of the units."""
    return tuple(f'fu{k + 1}_pad' for k in range(units))


def reading_problem(reading: PadReading) -> tuple[str, str] | None:
    """(key, message) of what makes a reading unusable, or None: pressures that are not
    finite, negative or above :data:`MAX_PRESSURE_PA`, a non-finite force or centroid, a
    negative normal force."""
    pressures = reading.pressures
    if pressures.size == 0:
        return 'empty', f'pad {reading.name!r} has no taxels'
    if not np.isfinite(pressures).all():
        return 'nan', f'pad {reading.name!r}: pressures that are not finite'
    if pressures.min() < 0.0 or pressures.max() > MAX_PRESSURE_PA:
        return 'range', (f'pad {reading.name!r}: pressures outside [0, {MAX_PRESSURE_PA:g}] '
                         'Pa')
    values = np.concatenate([reading.contact, reading.shear_n, [reading.normal_force_n]])
    if not np.isfinite(values).all():
        return 'nan', f'pad {reading.name!r}: a force or centroid that is not finite'
    if reading.normal_force_n < 0.0:
        return 'range', f'pad {reading.name!r}: a negative normal force'
    return None


def slipping(held: PadReading, now: PadReading, mu: float) -> bool:
    """Whether a contact held since ``held`` slips in ``now``: its tangential force at the
    edge of the friction cone (beyond :data:`SLIP_CONE_FRACTION` of ``mu`` times the normal
    force) while its centroid has moved more than :data:`SLIP_TRAVEL_M` on the pad. (Either
    alone is no slip: a squeeze through inclined fingertips loads friction near the cone's
    edge, and a contact patch on a curved fingertip shifts as the load changes.)"""
    if not now.touching or not held.touching:
        return False
    shear = float(np.linalg.norm(now.shear_n[:2]))
    moved = float(np.linalg.norm((now.contact - held.contact)[:2]))
    return shear > SLIP_CONE_FRACTION * mu * now.normal_force_n and moved > SLIP_TRAVEL_M


@dataclass
class PoseEstimate:
    """The object's planar displacement from where the plan put it, from touches.

    Each finger closes along a line of unit direction ``d`` (world x, y) towards its planned
    contact ``p``; the object moved by ``t`` and turned by ``theta`` about ``centre`` moves
    that contact's surface along the line by ``d . (t + theta J (p - centre))`` (J: a quarter
    turn), to first order and for a surface across the line. A finger that touches at a
    reach ``delta`` beyond its planned one (negative: early) with the hand already corrected
    by ``x_c`` measures ``d . x`` = ``delta`` + ``d . x_c``. The estimate fits the latest
    measurement of every finger (:meth:`solve`; ``theta`` weighed as
    :data:`ROTATION_RADIUS_M` of travel), so one touch moves the hand mostly along that
    finger's line, and three fix the translation and, as far as they show it, the yaw.
    """

    centre: np.ndarray  # (2,) world, m
    directions: dict[str, np.ndarray] = field(default_factory=dict)  # (2,) per finger
    contacts: dict[str, np.ndarray] = field(default_factory=dict)  # (2,) per finger
    measured: dict[str, float] = field(default_factory=dict)  # d . x per finger (m)
    turn: bool = True  # False: fit the shift alone (theta stays 0)

    def row(self, finger: str) -> np.ndarray:
        """The finger's measurement row over (tx, ty, theta * radius)."""
        d = self.directions[finger]
        lever = self.contacts[finger] - self.centre
        turn = np.array([-lever[1], lever[0]])  # J (p - centre)
        return np.array([d[0], d[1], float(d @ turn) / ROTATION_RADIUS_M])

    def measure(self, finger: str, delta_m: float, correction: np.ndarray) -> None:
        """Finger ``finger`` touched ``delta_m`` beyond its planned reach with the hand
        corrected by ``correction`` (tx, ty, theta)."""
        scaled = np.array([correction[0], correction[1], correction[2] * ROTATION_RADIUS_M])
        self.measured[finger] = float(delta_m + self.row(finger) @ scaled)

    def solve(self) -> np.ndarray:
        """(tx, ty, theta), metres and radians: the least-squares fit of the measurements
        with a prior of no turn (weight :data:`TURN_PRIOR` against one measurement; the
        least-norm fit where they leave it open)."""
        if not self.measured:
            return np.zeros(3)
        fingers = list(self.measured)
        rows = np.array([self.row(f) for f in fingers])
        if not self.turn:
            rows[:, 2] = 0.0
        values = np.array([self.measured[f] for f in fingers])
        prior = np.array([[0.0, 0.0, math.sqrt(TURN_PRIOR)]])
        solution = np.linalg.lstsq(np.vstack([rows, prior]), np.concatenate([values, [0.0]]),
                                   rcond=None)[0]
        return np.array([solution[0], solution[1], solution[2] / ROTATION_RADIUS_M])


def travel(correction: np.ndarray) -> float:
    """A correction's size (m): its translation and its turn as :data:`ROTATION_RADIUS_M`."""
    return math.hypot(math.hypot(correction[0], correction[1]),
                      correction[2] * ROTATION_RADIUS_M)


# The shape-matched estimate (ShapeEstimate).
SDF_CELL_M = 0.0005  # the outline's distance field: cells of half a millimetre
SDF_MARGIN_M = 0.08  # around the outline's box (farther points read this far outside)
TOUCH_TOLERANCE_M = 0.002  # a touch lies this close to where it puts the outline
SWEEP_TOLERANCE_M = 0.001  # a tip that touched nothing may graze the outline this much
PRIOR_SHIFT_M = 0.02  # the prior on the object's displacement: this shift, or
PRIOR_TURN_RAD = 0.2  # this turn, costs as much as one touch 1 mm off the outline
SEARCH_SHIFT_M = 0.04  # the coarse search's box (+- m, step SEARCH_STEP_M) and turns
SEARCH_STEP_M = 0.002
SEARCH_TURN_RAD = 0.45  # (+- rad, step SEARCH_TURN_STEP_RAD)
SEARCH_TURN_STEP_RAD = 0.03


@dataclass
class ShapeEstimate:
    """The object's planar displacement from where the plan put it, matched to its outline.

    The plan knows the object's outline (``rings``: outer ring, then holes; world x, y, m,
    as planned). The object moved by ``t`` and turned by ``theta`` about ``centre`` (the
    palm's axis as planned) has its point ``o`` at ``centre + R(theta)(o - centre) + t``;
    correcting the palm by the same (shift ``t``, turn ``theta`` about its axis) puts every
    planned contact back on the object. Touch tells three kinds of thing about the pose, each
    a set of world points (where the fingertips were, the hand already corrected):

    - ``touched`` (points, offset): a fingertip pressed on the object's side: the nearest
      of the points lies ``offset`` outside the outline (within :data:`TOUCH_TOLERANCE_M`),
      none nearer (a fingertip's centre: its radius);
    - ``clear`` (points, offset): a fingertip swept through these points and touched
      nothing: none lies nearer the outline than ``offset`` outside it, by more than
      :data:`SWEEP_TOLERANCE_M`;
    - ``landed``: a fingertip came down on the object's top: one of these points is over
      the object.

    :meth:`solve` gives the pose that breaks these the least, in squared millimetres of
    violation, plus a prior against displacement (:data:`PRIOR_SHIFT_M`,
    :data:`PRIOR_TURN_RAD`): the least displacement where the touches leave it open. It is
    found on a grid (+-:data:`SEARCH_SHIFT_M`, +-:data:`SEARCH_TURN_RAD`) and refined on a
    finer one; the outline's signed distance (negative inside) comes from a raster of
    :data:`SDF_CELL_M` cells.
    """

    centre: np.ndarray  # (2,) world, m
    rings: list[np.ndarray]  # (N, 2) world, m: the outer ring first, then holes
    touched: list[tuple[np.ndarray, float]] = field(default_factory=list)
    clear: list[tuple[np.ndarray, float]] = field(default_factory=list)
    landed: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._field, self._origin = _distance_field(self.rings)

    @property
    def empty(self) -> bool:
        return not (self.touched or self.clear or self.landed)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """The signed distance (m; negative inside) of planned-frame points (..., 2) from the
        outline, read from the raster (points beyond it read :data:`SDF_MARGIN_M` or more)."""
        cells = np.floor((points - self._origin) / SDF_CELL_M).astype(np.int64)
        rows, cols = self._field.shape
        inside = ((cells[..., 0] >= 0) & (cells[..., 0] < cols) & (cells[..., 1] >= 0)
                  & (cells[..., 1] < rows))
        values = self._field[np.clip(cells[..., 1], 0, rows - 1),
                             np.clip(cells[..., 0], 0, cols - 1)]
        return np.where(inside, values, np.maximum(values, SDF_MARGIN_M))

    def cost(self, poses: np.ndarray) -> np.ndarray:
        """The cost (:meth:`solve`) of poses (P, 3) (tx, ty m, theta rad): the prior plus
        :meth:`misfit`."""
        return ((np.hypot(poses[:, 0], poses[:, 1]) / PRIOR_SHIFT_M) ** 2
                + (poses[:, 2] / PRIOR_TURN_RAD) ** 2 + self.misfit(poses))

    def misfit(self, poses: np.ndarray) -> np.ndarray:
        """How much poses (P, 3) break the observations: the sum of squared millimetres
        beyond each one's tolerance."""
        total = np.zeros(len(poses))
        for points, offset in self.touched:
            d = self._distances(poses, points) - offset
            total += _mm2(np.maximum(np.abs(d).min(axis=1) - TOUCH_TOLERANCE_M, 0.0))
            total += _mm2(np.maximum(-d - TOUCH_TOLERANCE_M, 0.0)).sum(axis=1)
        for points, offset in self.clear:
            d = self._distances(poses, points) - offset
            total += _mm2(np.maximum(-d - SWEEP_TOLERANCE_M, 0.0)).sum(axis=1)
        for points in self.landed:
            d = self._distances(poses, points)
            total += _mm2(np.maximum(d.min(axis=1), 0.0))
        return total

    def solve(self) -> np.ndarray:
        """(tx, ty, theta), metres and radians: the least-cost pose (class docstring); zero
        without observations."""
        if self.empty:
            return np.zeros(3)
        shifts = np.arange(-SEARCH_SHIFT_M, SEARCH_SHIFT_M + 1e-9, SEARCH_STEP_M)
        turns = np.arange(-SEARCH_TURN_RAD, SEARCH_TURN_RAD + 1e-9, SEARCH_TURN_STEP_RAD)
        best = _least(self, _grid(shifts, shifts, turns))
        fine = np.arange(-1.0, 1.0 + 1e-9, 0.25)
        return _least(self, best + _grid(fine * SEARCH_STEP_M, fine * SEARCH_STEP_M,
                                         fine * SEARCH_TURN_STEP_RAD))

    def _distances(self, poses: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Signed distances (P, M) of world points (M, 2) from the outline moved by each
        pose: the points taken back into the planned frame."""
        cos, sin = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        x = points[None, :, 0] - self.centre[0] - poses[:, 0:1]
        y = points[None, :, 1] - self.centre[1] - poses[:, 1:2]
        back = np.stack([cos * x + sin * y + self.centre[0],
                         -sin * x + cos * y + self.centre[1]], axis=-1)
        return self.distance(back)


def _mm2(metres: np.ndarray) -> np.ndarray:
    return (metres * 1e3) ** 2


def _grid(xs: np.ndarray, ys: np.ndarray, turns: np.ndarray) -> np.ndarray:
    return np.stack(np.meshgrid(xs, ys, turns, indexing='ij'), axis=-1).reshape(-1, 3)


def _least(estimate: ShapeEstimate, poses: np.ndarray) -> np.ndarray:
    """The pose of least cost among ``poses`` (the first of equals)."""
    return poses[int(np.argmin(estimate.cost(poses)))]


def _distance_field(rings: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The signed distance (m; negative in the material: inside an odd number of rings) on a
    raster of :data:`SDF_CELL_M` cells over the rings' box and :data:`SDF_MARGIN_M` around
    it, and the world position of its cell (0, 0)'s corner."""
    stacked = np.vstack(rings)
    origin = stacked.min(axis=0) - SDF_MARGIN_M
    size = np.ceil((stacked.max(axis=0) + SDF_MARGIN_M - origin) / SDF_CELL_M).astype(int)
    mask = np.zeros((int(size[1]), int(size[0])), np.uint8)
    for ring in rings:  # even-odd, as the planner's inside test
        layer = np.zeros_like(mask)
        cv2.fillPoly(layer, [np.round((ring - origin) / SDF_CELL_M - 0.5).astype(np.int32)], 1)
        mask ^= layer
    # cell centres to the nearest centre across the edge, less the half cell to the edge
    outside = cv2.distanceTransform((1 - mask).astype(np.uint8), cv2.DIST_L2, 5)
    inside = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    signed = np.where(mask > 0, 0.5 - inside, outside - 0.5)
    return signed.astype(np.float32) * SDF_CELL_M, origin
