"""Finger configuration of a Barrett-type hand for a contact triplet (SPEC 3.3), ROS-free.

Seen from above with the palm parallel to the table and facing down, every finger closes
along a line in the table plane: it starts at the finger's proximal joint and runs along its
closing direction (palm-frame conventions in :mod:`grasp_executor.hands`; the palm faces down, so
palm y is world -y). A triplet of contacts (points and force directions into the material, in
table coordinates, metres) is reachable by a palm pose (x, y, yaw) and spread s when

- each contact lies on its finger's closing line (perpendicular distance below
  :data:`LINE_TOLERANCE_M`); given the stretch of boundary where a contact may go (its robust
  region), the line only has to cross it,
- each finger pushes along its line within the contact's friction cone (angle to the force
  direction below atan(mu) - margin): by flexing (``sense`` +1, the force along the closing
  direction: squeezing) or by extending (``sense`` -1, against it: a finger inside a hole
  pushing outwards), whichever the contact's force direction asks for,
- the fingertip centre at contact (the contact minus ``sense`` times the tip radius along the
  line) is within the finger's reach: between :data:`MIN_REACH` and :data:`MAX_REACH` of
  the extended finger length ahead of the joint when flexing, between
  :data:`EXTEND_MIN_REACH` and :data:`EXTEND_MAX_REACH` when extending,
- the spread is within its limits,
- the fingertip centres at contact lie within ``max_tip_spread`` (m) of each other in height
  (the palm is rigid, so fingers reaching different distances hold their tips at different
  heights; on a thin object the highest tip would pass over its edge), or the plane through
  them slopes by at most :data:`MAX_TILT_RAD`: then the whole hand is tilted about a
  horizontal axis so that plane is level (the configuration's ``tilt``), and the tips meet
  the contacts at one height.

Every assignment of F3 to one of the contacts (and F1/F2 to the other two, both orders) is
solved by least squares from three starting spreads (palm over the contacts' centroid, F3's
line along its contact's force); the best reachable one is kept, scored by its smallest
friction and reach margins. A search given ``stop`` asks it before every solve and raises
:class:`SearchStoppedError` once it answers True (a cancelled goal ends its planning at once).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from grasp_executor.hands import BarrettModel, tilt_rotation
from grasp_vision.force_closure import cross2

LINE_TOLERANCE_M = 0.002
MIN_REACH = 0.05
MAX_REACH = 0.9
# An extending finger pushes with the back of its links: near upright (tip within
# EXTEND_MAX_REACH of the finger length from the joint) its contact normal stays near
# horizontal.
EXTEND_MIN_REACH = 0.02
EXTEND_MAX_REACH = 0.35
# The search prefers fingertips within these fractions of the finger length, and closing
# directions within SOFT_CONE of the friction cone (soft terms, SOFT_WEIGHT m per unit).
FLEX_SOFT = (0.15, 0.7)
EXTEND_SOFT = (0.05, 0.3)
SOFT_CONE = 0.7
SOFT_WEIGHT = 0.1

# Largest palm tilt (rad) that levels the fingertips, and the weight (m per rad) of its
# excess in the search.
MAX_TILT_RAD = 0.4
TILT_WEIGHT = 0.05
# Relative tolerances of the least-squares search (scipy's default 1e-8 took 2.2 times as
# long on ten-triplet documents for the same plans: residuals are metres, 1e-5 is far below
# LINE_TOLERANCE_M).
SOLVER_TOLERANCE = 1e-5
# Why a search end point is not a configuration, in the order they are checked.
REJECTIONS = ('reach', 'friction cone', 'fingertip heights')


def tip_centre(model: BarrettModel, angle: float) -> tuple[float, float]:
    """Fingertip-sphere centre at proximal angle ``angle`` (rad): its reach along the closing
    line from the proximal joint and its drop below the palm (m)."""
    distal = model.distal - model.link_width / 2
    bend = angle * (1 + model.distal_coupling)
    return (model.proximal * math.sin(angle) + distal * math.sin(bend),
            model.proximal * math.cos(angle) + distal * math.cos(bend))


def tip_offsets(model: BarrettModel, angles, spread: float, yaw: float,
                tilt: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Fingertip-sphere centres (3, 3) of F1, F2, F3 relative to the palm origin (world
    axes, m) for proximal ``angles`` (3,), the palm facing down at ``yaw`` and tilted by
    ``tilt`` (:func:`grasp_executor.hands.tilt_rotation`)."""
    starts, directions = closing_lines(model, (0.0, 0.0, yaw), spread)
    reach, drop = np.array([tip_centre(model, float(a)) for a in angles]).T
    level = np.column_stack([starts + reach[:, None] * directions, -drop])
    return tilt_rotation(tilt).apply(level)


def levelling_tilt(tips: np.ndarray) -> tuple[tuple[float, float], float]:
    """The world-horizontal rotation vector (x, y; rad) that turns the plane through three
    points (3, 3) level, and its angle (rad; pi / 2 for collinear points)."""
    (ax, ay, az), (bx, by, bz) = (tips[1] - tips[0]).tolist(), (tips[2] - tips[0]).tolist()
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    if nz < 0.0:
        nx, ny, nz = -nx, -ny, -nz
    sine = math.hypot(nx, ny)  # |normal x up|, unnormalised
    if sine + abs(nz) < 1e-15:
        return (0.0, 0.0), math.pi / 2
    angle = math.atan2(sine, nz)
    if sine < 1e-15:
        return (0.0, 0.0), 0.0
    return (ny / sine * angle, -nx / sine * angle), angle


def _drop_table(model: BarrettModel) -> tuple[np.ndarray, np.ndarray]:
    """Tip-centre reach (increasing) and drop (m) over the proximal angles up to the reach's
    maximum, for interpolating the drop at a reach."""
    reach, drop = np.array([tip_centre(model, a) for a in np.linspace(
        0.0, model.proximal_limits[1], 200)]).T
    end = int(np.argmax(reach)) + 1
    return reach[:end], drop[:end]


class SearchStoppedError(Exception):
    """A search's ``stop`` answered True: the caller no longer wants its result."""


def check_stop(stop: Callable[[], bool] | None) -> None:
    """Raise :class:`SearchStoppedError` when ``stop`` is given and answers True."""
    if stop is not None and stop():
        raise SearchStoppedError('the search was stopped')


@dataclass(frozen=True)
class Configuration:
    """A reachable hand configuration: palm (x, y, yaw), spread, finger of each contact."""

    palm: tuple[float, float, float]
    spread: float
    fingers: tuple[int, int, int]  # finger index (0 = F1, 1 = F2, 2 = F3) of each contact
    reach: tuple[float, float, float]  # distance of each contact along its closing line (m)
    margin: float  # smallest of the friction-angle and reach margins (rad, or m / length)
    senses: tuple[int, int, int] = (1, 1, 1)  # +1 flexing pushes each contact, -1 extending
    points: np.ndarray | None = None  # (3, 2) where each contact is placed (m)
    # Rotation vector (world x, y; rad) that tilts the hand so its tips meet the contacts
    # level; zero when they fit within the allowed height spread with the palm level.
    tilt: tuple[float, float] = (0.0, 0.0)


def closing_lines(model: BarrettModel, palm: tuple[float, float, float], spread: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Start points (3, 2) and unit directions (3, 2) of F1, F2, F3 in table coordinates."""
    x, y, yaw = palm
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s], [s, c]])
    directions = np.array([[math.cos(spread), -math.sin(spread)],
                           [math.cos(spread), math.sin(spread)], [-1.0, 0.0]])
    bases = np.array(model.finger_bases, float)
    joints = bases - model.knuckle * directions
    flip = np.array([1.0, -1.0])  # palm facing down: palm y is table -y
    starts = (joints * flip) @ rotation.T + [x, y]
    return starts, (directions * flip) @ rotation.T


def _on_segments(starts: np.ndarray, directions: np.ndarray, segments: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Where each closing line meets its contact segment (3, 2, 2): the contact points (3, 2)
    and the lines' distances from the segments (3,) (zero when they cross)."""
    ends = np.stack([cross2(directions, segments[:, k] - starts) for k in (0, 1)], axis=1)
    crossing = ends[:, 0] * ends[:, 1] <= 0.0
    span = ends[:, 0] - ends[:, 1]
    t = np.where(crossing, ends[:, 0] / np.where(np.abs(span) > 1e-12, span, 1.0),
                 np.where(np.abs(ends[:, 0]) <= np.abs(ends[:, 1]), 0.0, 1.0))
    points = segments[:, 0] + t[:, None] * (segments[:, 1] - segments[:, 0])
    return points, np.where(crossing, 0.0, np.abs(ends).min(axis=1))


@dataclass(frozen=True)
class _Fit:
    """A palm pose and spread against a triplet: where each finger's line meets its contact
    segment (points (3, 2), distances (3,)), the reach along the line (3,), the push sense
    (3,), the angle from the force direction (3,), the fingertip centre's reach as a
    fraction of the finger length (3,), the spread of the tip centres' heights (m) and the
    slope of the plane through the tip centres (rad) with its levelling tilt."""

    points: np.ndarray
    distance: np.ndarray
    reach: np.ndarray
    senses: np.ndarray
    angle: np.ndarray
    tip: np.ndarray
    tip_spread: float
    slope: float
    tilt: tuple[float, float]

    def fits_height(self, max_tip_spread: float) -> bool:
        return self.tip_spread <= max_tip_spread or self.slope <= MAX_TILT_RAD

    def height_excess(self, max_tip_spread: float) -> float:
        """How far (m) the tips are from fitting, level or tilted."""
        return min(max(self.tip_spread - max_tip_spread, 0.0),
                   TILT_WEIGHT * max(self.slope - MAX_TILT_RAD, 0.0))


def _fit(unknowns, model, segments, normals, fingers, drops) -> _Fit:
    starts, directions = closing_lines(model, tuple(unknowns[:3]), unknowns[3])
    starts, directions = starts[list(fingers)], directions[list(fingers)]
    points, distance = _on_segments(starts, directions, segments)
    reach = ((points - starts) * directions).sum(axis=1)
    cosine = np.clip((directions * normals).sum(axis=1), -1.0, 1.0)
    senses = np.where(cosine >= 0.0, 1, -1)
    centre = reach - senses * model.link_width / 2
    heights = np.interp(centre, *drops)
    tips = np.column_stack([starts + centre[:, None] * directions, -heights])
    tilt, slope = levelling_tilt(tips)
    return _Fit(points, distance, reach, senses, np.arccos(np.abs(cosine)),
                centre / (model.proximal + model.distal), float(np.ptp(heights)), slope, tilt)


def _residuals(unknowns, model, segments, normals, fingers, limit, drops, max_tip_spread):
    """Distances of the contact segments from their lines, then, weighted by
    :data:`SOFT_WEIGHT`, how far each fingertip is outside its comfortable reach
    (:data:`FLEX_SOFT` or :data:`EXTEND_SOFT` of the finger length) and each closing
    direction outside :data:`SOFT_CONE` of the friction cone, and the tips' height spread
    beyond ``max_tip_spread`` unless a tilt up to :data:`MAX_TILT_RAD` levels them: the line
    residuals alone are zero wherever the lines cross the segments."""
    fit = _fit(unknowns, model, segments, normals, fingers, drops)
    low = np.where(fit.senses > 0, FLEX_SOFT[0], EXTEND_SOFT[0])
    high = np.where(fit.senses > 0, FLEX_SOFT[1], EXTEND_SOFT[1])
    outside = np.maximum(low - fit.tip, 0.0) + np.maximum(fit.tip - high, 0.0)
    beyond = np.maximum(fit.angle - SOFT_CONE * limit, 0.0)
    return np.concatenate([fit.distance, SOFT_WEIGHT * outside, SOFT_WEIGHT * beyond,
                           [fit.height_excess(max_tip_spread)]])


def _evaluate(model, unknowns, segments, normals, fingers, limit, drops, max_tip_spread):
    """The search's end point checked: (the first of :data:`REJECTIONS` it fails, or None),
    contacts, reach, margin, senses and tilt."""
    fit = _fit(unknowns, model, segments, normals, fingers, drops)
    low, high = model.spread_limits
    least = np.where(fit.senses > 0, MIN_REACH, EXTEND_MIN_REACH)
    most = np.where(fit.senses > 0, MAX_REACH, EXTEND_MAX_REACH)
    if (fit.distance.max() >= LINE_TOLERANCE_M or not (fit.tip > least).all()
            or not (fit.tip < most).all() or not low <= unknowns[3] <= high):
        reason = 'reach'
    elif not (fit.angle < limit).all():
        reason = 'friction cone'
    elif not fit.fits_height(max_tip_spread):
        reason = 'fingertip heights'
    else:
        reason = None
    margin = min(float((limit - fit.angle).min()),
                 float(np.minimum(fit.tip - least, most - fit.tip).min()))
    tilt = (0.0, 0.0) if fit.tip_spread <= max_tip_spread else fit.tilt
    return reason, fit.points, fit.reach, margin, fit.senses, tilt


def find_configuration(model: BarrettModel, points: np.ndarray, normals: np.ndarray,
                       mu: float, margin_rad: float = 0.035,
                       segments: np.ndarray | None = None,
                       veto: Callable[[Configuration], str | None] | None = None,
                       max_tip_spread: float = np.inf) -> Configuration | None:
    """The best reachable configuration for contacts (3, 2) with force directions (3, 2).

    ``segments`` (3, 2, 2), when given, are the stretches of boundary where each contact may
    be placed (the detector's robust regions); a closing line then only has to cross its
    segment, and the contact is where it does. ``veto`` rejects configurations (collisions):
    it returns why, or None to keep the configuration.
    ``max_tip_spread`` (m) bounds the height differences of the tip centres at contact with
    the palm level; beyond it the configuration is tilted to level them (``tilt``).
    :func:`search_configuration` also says why nothing was found.
    """
    return search_configuration(model, points, normals, mu, margin_rad, segments, veto,
                                max_tip_spread)[0]


def search_configuration(model: BarrettModel, points: np.ndarray, normals: np.ndarray,
                         mu: float, margin_rad: float = 0.035,
                         segments: np.ndarray | None = None,
                         veto: Callable[[Configuration], str | None] | None = None,
                         max_tip_spread: float = np.inf,
                         stop: Callable[[], bool] | None = None
                         ) -> tuple[Configuration | None, str | None]:
    """:func:`find_configuration`'s result and, when it is None, why: of the reasons met by
    the search's end points (every finger assignment and starting spread), the one of the
    furthest stage, in the order of :data:`REJECTIONS` then ``veto``'s (a triplet that
    only collisions keep from the hand is reported as colliding, not as out of reach)."""
    problem = _Problem.of(model, points, normals, mu, margin_rad, segments, max_tip_spread)
    centre = problem.points.mean(axis=0)
    best, why, stage = None, None, -1
    for f3 in range(3):
        others = [k for k in range(3) if k != f3]
        for order in (others, others[::-1]):
            fingers = [0, 0, 0]
            fingers[order[0]], fingers[order[1]], fingers[f3] = 0, 1, 2
            # Start with F3 closing along its force direction when the force points towards
            # the contacts' centre (squeezing), else against it (extending into a hole).
            normal = problem.normals[f3]
            towards = float(np.dot(normal, centre - problem.points[f3])) >= 0.0
            yaw0 = math.atan2(-normal[1], -normal[0]) + (0.0 if towards else math.pi)
            for spread in (0.2, 0.8, 1.4):
                check_stop(stop)
                found, reason = problem.solve((centre[0], centre[1], yaw0), spread, fingers)
                if reason is not None:
                    if REJECTIONS.index(reason) > stage:
                        why, stage = reason, REJECTIONS.index(reason)
                    continue
                if best is not None and found.margin <= best.margin:
                    continue
                vetoed = None if veto is None else veto(found)
                if vetoed is None:
                    best = found
                elif stage < len(REJECTIONS):
                    why, stage = vetoed, len(REJECTIONS)
    return best, None if best is not None else why


def configuration_near(model: BarrettModel, points: np.ndarray, normals: np.ndarray,
                       mu: float, palm: tuple[float, float, float], spread: float,
                       fingers: tuple[int, int, int] = (0, 1, 2), margin_rad: float = 0.035,
                       segments: np.ndarray | None = None,
                       veto: Callable[[Configuration], str | None] | None = None,
                       max_tip_spread: float = np.inf,
                       stop: Callable[[], bool] | None = None
                       ) -> tuple[Configuration | None, str | None]:
    """Like :func:`search_configuration`, but one search from a known palm pose and spread
    with the finger of each contact given (``fingers``): for a caller that already placed
    the hand (:mod:`grasp_executor.hand_search`)."""
    check_stop(stop)
    problem = _Problem.of(model, points, normals, mu, margin_rad, segments, max_tip_spread)
    found, reason = problem.solve(palm, spread, list(fingers))
    if reason is None and veto is not None:
        reason = veto(found)
    return (found, None) if reason is None else (None, reason)


@dataclass(frozen=True)
class _Problem:
    """A triplet prepared for the configuration search: contacts (3, 2), unit force
    directions (3, 2), segments (3, 2, 2), the friction limit (rad), the drop table and the
    tip height spread allowed (m)."""

    model: BarrettModel
    points: np.ndarray
    normals: np.ndarray
    segments: np.ndarray
    limit: float
    drops: tuple[np.ndarray, np.ndarray]
    max_tip_spread: float

    @classmethod
    def of(cls, model, points, normals, mu, margin_rad, segments, max_tip_spread):
        points = np.asarray(points, float)
        segments = (np.repeat(points[:, None], 2, axis=1) if segments is None
                    else np.asarray(segments, float))
        normals = np.asarray(normals, float)
        normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
        return cls(model, points, normals, segments, math.atan(mu) - margin_rad,
                   _drop_table(model), max_tip_spread)

    def solve(self, palm, spread: float, fingers: list[int]
              ) -> tuple[Configuration | None, str | None]:
        """One least-squares search from ``palm`` (x, y, yaw) and ``spread``: the
        configuration it ends at, or why that is not one (:data:`REJECTIONS`)."""
        model = self.model
        bounds = ([-np.inf, -np.inf, -np.inf, model.spread_limits[0]],
                  [np.inf, np.inf, np.inf, model.spread_limits[1]])
        guess = np.array([palm[0], palm[1], palm[2],
                          float(np.clip(spread, *model.spread_limits))])
        arguments = (model, self.segments, self.normals, fingers, self.limit, self.drops,
                     self.max_tip_spread)
        solution = least_squares(_residuals, guess, args=arguments, bounds=bounds,
                                 ftol=SOLVER_TOLERANCE, xtol=SOLVER_TOLERANCE,
                                 gtol=SOLVER_TOLERANCE)
        reason, contacts, reach, margin, senses, tilt = _evaluate(
            model, solution.x, self.segments, self.normals, fingers, self.limit, self.drops,
            self.max_tip_spread)
        if reason is not None:
            return None, reason
        return Configuration(tuple(float(v) for v in solution.x[:3]), float(solution.x[3]),
                             tuple(fingers), tuple(float(r) for r in reach), margin,
                             tuple(int(v) for v in senses), contacts, tilt), None
