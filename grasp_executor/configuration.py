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
friction and reach margins. The eighteen searches run side by side, as one batch of
damped Gauss-Newton (Levenberg-Marquardt) steps with forward-difference Jacobians
(:func:`_least_squares`): scipy's trust-region solver, one search at a time, took 0.5-4 s
of a plan on a quiet machine, most of it in its own per-call overhead. A search given
``stop`` asks it before the searches and before every veto, and raises
:class:`SearchStoppedError` once it answers True (a cancelled goal ends its planning at
once).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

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
# Each search's end point is searched on from with closing directions preferred within
# INNER_CONE of the cone, and kept if that ends reachable with more margin. The soft terms
# are zero anywhere inside their bounds, so a search stops at the first point there (scipy's
# trust-region steps overshot deeper): on 231 development searches the batch's best
# margins were 0.015 rad below scipy's without this second pass, 0.002 above with it.
INNER_CONE = 0.5

# Largest palm tilt (rad) that levels the fingertips, and the weight (m per rad) of its
# excess in the search.
MAX_TILT_RAD = 0.4
TILT_WEIGHT = 0.05
# Relative tolerances of the least-squares search (residuals are metres: 1e-5 is far below
# LINE_TOLERANCE_M), its iteration limit, forward-difference step (relative, as scipy's
# '2-point') and damping range.
SOLVER_TOLERANCE = 1e-5
SOLVER_ITERATIONS = 100
DIFFERENCE_STEP = 1.5e-8
DAMPING_RANGE = (1e-9, 1e8)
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
    tilts, angles = _levelling_tilts(np.asarray(tips, float)[None])
    return (float(tilts[0, 0]), float(tilts[0, 1])), float(angles[0])


def _levelling_tilts(tips: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`levelling_tilt` of a batch of point triples (B, 3, 3): tilts (B, 2), angles
    (B,)."""
    normal = np.cross(tips[:, 1] - tips[:, 0], tips[:, 2] - tips[:, 0])
    normal = np.where(normal[:, 2:] < 0.0, -normal, normal)
    sine = np.hypot(normal[:, 0], normal[:, 1])  # |normal x up|, unnormalised
    level = sine < 1e-15  # already level, or collinear points (no plane)
    collinear = sine + np.abs(normal[:, 2]) < 1e-15  # implies level
    angles = np.where(collinear, math.pi / 2,
                      np.where(level, 0.0, np.arctan2(sine, normal[:, 2])))
    scale = np.where(level, 0.0, angles / np.where(level, 1.0, sine))
    return np.column_stack([normal[:, 1] * scale, -normal[:, 0] * scale]), angles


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

    @property
    def tilt_rad(self) -> float:
        """How far the hand is tilted off level: the angle of :attr:`tilt` (rad)."""
        return math.hypot(*self.tilt)


def closing_lines(model: BarrettModel, palm: tuple[float, float, float], spread: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Start points (3, 2) and unit directions (3, 2) of F1, F2, F3 in table coordinates."""
    starts, directions = _closing_lines(model, np.array([[*palm, spread]], float))
    return starts[0], directions[0]


def _closing_lines(model: BarrettModel, unknowns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`closing_lines` of a batch of palm poses and spreads (B, 4: x, y, yaw,
    spread): starts and directions (B, 3, 2)."""
    yaw, spread = unknowns[:, 2], unknowns[:, 3]
    c, s = np.cos(yaw)[:, None, None], np.sin(yaw)[:, None, None]
    cs, ss = np.cos(spread), np.sin(spread)
    directions = np.stack([np.column_stack([cs, -ss]), np.column_stack([cs, ss]),
                           np.broadcast_to([-1.0, 0.0], (len(unknowns), 2))], axis=1)
    joints = np.asarray(model.finger_bases, float) - model.knuckle * directions
    flip = np.array([1.0, -1.0])  # palm facing down: palm y is table -y

    def turned(v):  # flipped, then rotated by the yaw
        v = v * flip
        return np.stack([c[..., 0] * v[..., 0] - s[..., 0] * v[..., 1],
                         s[..., 0] * v[..., 0] + c[..., 0] * v[..., 1]], axis=-1)
    return turned(joints) + unknowns[:, None, :2], turned(directions)


def _on_segments(starts: np.ndarray, directions: np.ndarray, segments: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Where each closing line meets its contact segment (..., 3, 2, 2): the contact points
    (..., 3, 2) and the lines' distances from the segments (..., 3) (zero when they
    cross)."""
    ends = np.stack([cross2(directions, segments[..., k, :] - starts) for k in (0, 1)],
                    axis=-1)
    crossing = ends[..., 0] * ends[..., 1] <= 0.0
    span = ends[..., 0] - ends[..., 1]
    t = np.where(crossing, ends[..., 0] / np.where(np.abs(span) > 1e-12, span, 1.0),
                 np.where(np.abs(ends[..., 0]) <= np.abs(ends[..., 1]), 0.0, 1.0))
    points = segments[..., 0, :] + t[..., None] * (segments[..., 1, :] - segments[..., 0, :])
    return points, np.where(crossing, 0.0, np.abs(ends).min(axis=-1))


@dataclass(frozen=True)
class _Fit:
    """Palm poses and spreads against a triplet, a batch of B: where each finger's line
    meets its contact segment (points (B, 3, 2), distances (B, 3)), the reach along the line
    (B, 3), the push sense (B, 3), the fingertip centre's reach as a fraction of the finger
    length (B, 3), the spread of the tip centres' heights (m, (B,)), the slope of the plane
    through the tip centres (rad, (B,)) with its levelling tilt (B, 2), the cosine of each
    closing direction with its contact's force direction (B, 3), and the components of both
    along the tilt's unit axis (B, 3, 2; zero when level)."""

    points: np.ndarray
    distance: np.ndarray
    reach: np.ndarray
    senses: np.ndarray
    tip: np.ndarray
    tip_spread: np.ndarray
    slope: np.ndarray
    tilt: np.ndarray
    cosine: np.ndarray
    along: np.ndarray

    def pushes(self, max_tip_spread: float) -> np.ndarray:
        """Angle (B, 3) of each finger's push from its contact's force direction, with
        the hand tilted where its tips need it (:meth:`tilted`).

        The tilt turns each finger's closing plane about the tilt's axis k (by |tilt|), so
        a push along the closing direction d leaves the table plane: its cosine with the
        force direction n becomes cos|tilt| (d . n) + (1 - cos|tilt|) (k . d)(k . n) (the
        rotation of d, whose vertical part is perpendicular to n): a tilt of 0.3 rad across
        a finger takes 0.3 rad of its friction cone."""
        turn = np.where(self.tilted(max_tip_spread), self.slope, 0.0)[:, None]
        cosine = (np.cos(turn) * self.cosine
                  + (1.0 - np.cos(turn)) * self.along[..., 0] * self.along[..., 1])
        return np.arccos(np.clip(np.abs(cosine), 0.0, 1.0))

    def tilted(self, max_tip_spread: float) -> np.ndarray:
        """(B,) True where the tips are not level within ``max_tip_spread`` with the palm
        level, so the hand is tilted by ``tilt``."""
        return self.tip_spread > max_tip_spread

    def fits_height(self, max_tip_spread: float) -> np.ndarray:
        return (self.tip_spread <= max_tip_spread) | (self.slope <= MAX_TILT_RAD)

    def height_excess(self, max_tip_spread: float) -> np.ndarray:
        """How far (m) the tips are from fitting, level or tilted."""
        return np.minimum(np.maximum(self.tip_spread - max_tip_spread, 0.0),
                          TILT_WEIGHT * np.maximum(self.slope - MAX_TILT_RAD, 0.0))


def _fit(unknowns, model, segments, normals, fingers, drops) -> _Fit:
    """The :class:`_Fit` of palm poses and spreads ``unknowns`` (B, 4) with the finger of
    each contact ``fingers`` (B, 3).

    The search's inner loop (:func:`_least_squares` calls it for every probe of every
    step): computed on (B, 3) arrays of x and y components, the same arithmetic as
    :func:`_closing_lines`, :func:`_on_segments` and :func:`_levelling_tilts` (the test
    suite checks it against them), at a third of their numpy calls."""
    yaw, spread = unknowns[:, 2:3], unknowns[:, 3]
    c, s = np.cos(yaw), np.sin(yaw)
    cs, ss = np.cos(spread), np.sin(spread)
    # Each contact's closing direction in the palm frame: F1 (cos, -sin), F2 (cos, sin),
    # F3 (-1, 0) of the spread.
    first, third = fingers == 0, fingers == 2
    dx = np.where(third, -1.0, cs[:, None])
    dy = np.where(third, 0.0, np.where(first, -ss[:, None], ss[:, None]))
    bases = np.asarray(model.finger_bases, float)
    jx = bases[fingers, 0] - model.knuckle * dx
    jy = bases[fingers, 1] - model.knuckle * dy
    # Turned into the table: palm y flipped (the palm faces down), then rotated by the yaw.
    sx = c * jx + s * jy + unknowns[:, 0:1]
    sy = s * jx - c * jy + unknowns[:, 1:2]
    ux, uy = c * dx + s * dy, s * dx - c * dy
    # Where each line meets its segment (ends 0 and 1: signed distances from the line).
    e0 = ux * (segments[:, 0, 1] - sy) - uy * (segments[:, 0, 0] - sx)
    e1 = ux * (segments[:, 1, 1] - sy) - uy * (segments[:, 1, 0] - sx)
    crossing = e0 * e1 <= 0.0
    span = e0 - e1
    a0, a1 = np.abs(e0), np.abs(e1)
    t = np.where(crossing, e0 / np.where(np.abs(span) > 1e-12, span, 1.0),
                 np.where(a0 <= a1, 0.0, 1.0))
    px = segments[:, 0, 0] + t * (segments[:, 1, 0] - segments[:, 0, 0])
    py = segments[:, 0, 1] + t * (segments[:, 1, 1] - segments[:, 0, 1])
    distance = np.where(crossing, 0.0, np.minimum(a0, a1))
    reach = (px - sx) * ux + (py - sy) * uy
    nx, ny = normals[:, 0], normals[:, 1]
    cosine = np.clip(ux * nx + uy * ny, -1.0, 1.0)
    senses = np.where(cosine >= 0.0, 1, -1)
    centre = reach - senses * model.link_width / 2
    heights = np.interp(centre, *drops)
    # The plane through the tip centres (x, y, -height): its upward normal and tilt.
    tx, ty = sx + centre * ux, sy + centre * uy
    ax, ay, az = tx[:, 1] - tx[:, 0], ty[:, 1] - ty[:, 0], heights[:, 0] - heights[:, 1]
    bx, by, bz = tx[:, 2] - tx[:, 0], ty[:, 2] - ty[:, 0], heights[:, 0] - heights[:, 2]
    n0, n1, n2 = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    down = n2 < 0.0
    n0, n1, n2 = np.where(down, -n0, n0), np.where(down, -n1, n1), np.where(down, -n2, n2)
    sine = np.hypot(n0, n1)
    level = sine < 1e-15
    slope = np.where(sine + np.abs(n2) < 1e-15, math.pi / 2,
                     np.where(level, 0.0, np.arctan2(sine, n2)))
    scale = np.where(level, 0.0, slope / np.where(level, 1.0, sine))
    tilt_x, tilt_y = n1 * scale, -n0 * scale
    unit = np.where(slope > 0.0, slope, 1.0)
    kx, ky = (tilt_x / unit)[:, None], (tilt_y / unit)[:, None]
    along = np.stack([ux * kx + uy * ky, nx * kx + ny * ky], axis=-1)
    return _Fit(np.stack([px, py], axis=-1), distance, reach, senses,
                centre / (model.proximal + model.distal),
                heights.max(axis=1) - heights.min(axis=1), slope,
                np.column_stack([tilt_x, tilt_y]), cosine, along)


def _residuals(unknowns, model, segments, normals, fingers, limit, drops, max_tip_spread,
               soft_cone=SOFT_CONE):
    """Residuals (B, 10) of a batch of palm poses and spreads (B, 4): distances of the
    contact segments from their lines, then, weighted by :data:`SOFT_WEIGHT`, how far each
    fingertip is outside its comfortable reach (:data:`FLEX_SOFT` or :data:`EXTEND_SOFT` of
    the finger length) and each closing direction outside ``soft_cone`` of the friction
    cone, and the tips' height spread beyond ``max_tip_spread`` unless a tilt up to
    :data:`MAX_TILT_RAD` levels them: the line residuals alone are zero wherever the lines
    cross the segments."""
    fit = _fit(unknowns, model, segments, normals, fingers, drops)
    low = np.where(fit.senses > 0, FLEX_SOFT[0], EXTEND_SOFT[0])
    high = np.where(fit.senses > 0, FLEX_SOFT[1], EXTEND_SOFT[1])
    outside = np.maximum(low - fit.tip, 0.0) + np.maximum(fit.tip - high, 0.0)
    beyond = np.maximum(fit.pushes(max_tip_spread) - soft_cone * limit, 0.0)
    return np.concatenate([fit.distance, SOFT_WEIGHT * outside, SOFT_WEIGHT * beyond,
                           fit.height_excess(max_tip_spread)[:, None]], axis=1)


def _least_squares(residuals: Callable[[np.ndarray, np.ndarray], np.ndarray],
                   guesses: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Minimise the sum of squares of ``residuals(points (k, n), rows (k,)) -> (k, m)``
    (``rows``: the problem of each point) from each row of ``guesses`` (B, n), side by
    side, within the bounds ``low``/``high`` (n,): damped Gauss-Newton steps on
    forward-difference Jacobians, each projected onto the bounds (an unknown on a bound the
    descent pushes against is held there for the step), the damping proportional
    to the normal matrix's diagonal and set by how much of the predicted reduction a step
    delivers (cut by 3 above three quarters, doubled under a quarter, quadrupled when the
    cost rose); a row stops when a step that delivered over a quarter of its prediction
    changes its cost by under :data:`SOLVER_TOLERANCE` of it, a step moves it by under
    :data:`SOLVER_TOLERANCE` relative,
    its cost is zero or its damping leaves :data:`DAMPING_RANGE`, or after
    :data:`SOLVER_ITERATIONS`. Returns the end points."""
    x = np.clip(np.asarray(guesses, float), low, high)
    count, n = x.shape
    identity = np.eye(n)

    def linearised(points, rows):
        """Residuals (k, m) at ``points`` (k, n) and their Jacobians (k, n, m), in one call:
        each point with its n forward-difference probes."""
        step = DIFFERENCE_STEP * np.maximum(1.0, np.abs(points))
        probes = np.concatenate([points[:, None, :],
                                 points[:, None, :] + identity[None] * step[:, :, None]],
                                axis=1)
        values = residuals(probes.reshape(-1, n), np.repeat(rows, n + 1))
        values = values.reshape(len(rows), n + 1, -1)
        return values[:, 0], (values[:, 1:] - values[:, :1]) / step[:, :, None]

    # A step's point is evaluated with its probes: an accepted step's Jacobian is the next
    # step's, and a refused one leaves the point and its Jacobian as they were.
    r, jacobians = linearised(x, np.arange(count))
    cost = (r * r).sum(axis=1)
    damping = np.full(count, 1e-3)
    active = cost > 0.0
    for _ in range(SOLVER_ITERATIONS):
        rows = np.flatnonzero(active)
        if not len(rows):
            break
        xa, ra, jacobian = x[rows], r[rows], jacobians[rows]
        normal = jacobian @ jacobian.transpose(0, 2, 1)
        gradient = jacobian @ ra[:, :, None]
        diagonal = np.diagonal(normal, axis1=1, axis2=2)
        damped = normal + identity * (damping[rows, None] * (diagonal + 1e-12))[:, :, None]
        # Unknowns on a bound that the descent would push through stay there: the step is
        # solved for the others alone (a projected full step stalls beside a bound).
        held = (((xa <= low) & (gradient[..., 0] > 0.0))
                | ((xa >= high) & (gradient[..., 0] < 0.0)))
        free = ~held
        damped = np.where(free[:, :, None] & free[:, None, :], damped, identity)
        descent = -np.linalg.solve(damped, np.where(free, gradient[..., 0], 0.0)[..., None])
        trial = np.clip(xa + descent[..., 0], low, high)
        move = trial - xa
        r_trial, j_trial = linearised(trial, rows)
        cost_trial = (r_trial * r_trial).sum(axis=1)
        # The reduction the linear model predicted for the (projected) move, against the
        # one that came: a step that delivers under a quarter of it raises the damping.
        predicted = -(2.0 * (gradient[..., 0] * move).sum(axis=1)
                      + np.einsum('bi,bij,bj->b', move, normal, move))
        actual = cost[rows] - cost_trial
        ratio = actual / np.where(predicted > 0.0, predicted, np.inf)
        better = actual > 0.0
        done = better & (((actual <= SOLVER_TOLERANCE * cost[rows]) & (ratio > 0.25))
                         | (np.abs(move) <= SOLVER_TOLERANCE
                            * (SOLVER_TOLERANCE + np.abs(xa))).all(axis=1)
                         | (cost_trial == 0.0))
        accepted = rows[better]
        x[accepted], r[accepted], cost[accepted] = trial[better], r_trial[better], \
            cost_trial[better]
        jacobians[accepted] = j_trial[better]
        damping[rows] *= np.where(~better, 4.0, np.where(ratio > 0.75, 1 / 3, np.where(
            ratio < 0.25, 2.0, 1.0)))
        active[rows[done]] = False
        active &= (damping >= DAMPING_RANGE[0]) & (damping <= DAMPING_RANGE[1])
    return x


def _evaluate(model, unknowns, segments, normals, fingers, limit, drops, max_tip_spread):
    """The search's end points (B, 4), with ``fingers`` (B, 3), checked: for each, (the
    first of :data:`REJECTIONS` it fails, or None), contacts, reach, margin, senses and
    tilt."""
    fit = _fit(unknowns, model, segments, normals, fingers, drops)
    low, high = model.spread_limits
    least = np.where(fit.senses > 0, MIN_REACH, EXTEND_MIN_REACH)
    most = np.where(fit.senses > 0, MAX_REACH, EXTEND_MAX_REACH)
    out_of_reach = ((fit.distance.max(axis=1) >= LINE_TOLERANCE_M)
                    | ~(fit.tip > least).all(axis=1) | ~(fit.tip < most).all(axis=1)
                    | ~((low <= unknowns[:, 3]) & (unknowns[:, 3] <= high)))
    pushes = fit.pushes(max_tip_spread)
    outside_cone = ~(pushes < limit).all(axis=1)
    too_steep = ~fit.fits_height(max_tip_spread)
    margins = np.minimum((limit - pushes).min(axis=1),
                         np.minimum(fit.tip - least, most - fit.tip).min(axis=1))
    tilted = fit.tilted(max_tip_spread)
    ends = []
    for k in range(len(unknowns)):
        reason = ('reach' if out_of_reach[k] else 'friction cone' if outside_cone[k]
                  else 'fingertip heights' if too_steep[k] else None)
        tilt = (float(fit.tilt[k, 0]), float(fit.tilt[k, 1])) if tilted[k] else (0.0, 0.0)
        ends.append((reason, fit.points[k], fit.reach[k], float(margins[k]), fit.senses[k],
                     tilt))
    return ends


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
    assignments, guesses = [], []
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
                assignments.append(fingers)
                guesses.append((centre[0], centre[1], yaw0, spread))
    check_stop(stop)
    best, why, stage = None, None, -1
    for found, reason in problem.solve(np.array(guesses), np.array(assignments)):
        if reason is not None:
            if REJECTIONS.index(reason) > stage:
                why, stage = reason, REJECTIONS.index(reason)
            continue
        if best is not None and found.margin <= best.margin:
            continue
        check_stop(stop)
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
    found, reason = problem.solve(np.array([[*palm, spread]], float), np.array([fingers]))[0]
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

    def solve(self, guesses: np.ndarray, fingers: np.ndarray
              ) -> list[tuple[Configuration | None, str | None]]:
        """Least-squares searches, side by side, from palm poses and spreads ``guesses``
        (B, 4: x, y, yaw, spread) with the finger of each contact ``fingers`` (B, 3): for
        each, the configuration it ends at, or why that is not one (:data:`REJECTIONS`)."""
        model = self.model
        low = np.array([-np.inf, -np.inf, -np.inf, model.spread_limits[0]])
        high = np.array([np.inf, np.inf, np.inf, model.spread_limits[1]])
        fingers = np.asarray(fingers, int)

        def ends(soft_cone, guesses):
            def residuals(unknowns, rows):
                return _residuals(unknowns, model, self.segments, self.normals,
                                  fingers[rows], self.limit, self.drops, self.max_tip_spread,
                                  soft_cone)
            points = _least_squares(residuals, guesses, low, high)
            return points, _evaluate(model, points, self.segments, self.normals, fingers,
                                     self.limit, self.drops, self.max_tip_spread)
        first, checked = ends(SOFT_CONE, guesses)
        deeper, rechecked = ends(INNER_CONE, first)
        results = []
        for k in range(len(fingers)):
            point, check = first[k], checked[k]
            if rechecked[k][0] is None and (check[0] is not None
                                            or rechecked[k][3] > check[3]):
                point, check = deeper[k], rechecked[k]
            reason, contacts, reach, margin, senses, tilt = check
            if reason is not None:
                results.append((None, reason))
                continue
            results.append((Configuration(
                tuple(float(v) for v in point[:3]), float(point[3]),
                tuple(int(v) for v in fingers[k]), tuple(float(r) for r in reach), margin,
                tuple(int(v) for v in senses), contacts, tilt), None))
        return results
