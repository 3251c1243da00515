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
