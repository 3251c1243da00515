"""Robust three-finger force-closure triplets of grasp windows (SPEC 3.2).

Robust test. A triplet of windows is accepted when *every combination* of contact points
taken from the windows' start, middle and end points (27 combinations) is force-closure at
the friction half-angle ``atan(mu) - normal_margin`` (the margin absorbs the error of the
estimated normals), by the exact wrench test of :mod:`grasp_vision.force_closure`. Each
combination's closure angle (the least half-angle at which it is force-closure) is found by
bisection; ``mu_min`` is ``tan(worst combination's angle + normal_margin)``.

The focus. Three planar contacts are force-closure when their lines of action meet at a
focus x from which every force lies strictly inside its friction cone and the forces
balance: with s_i = +1 when finger i's force points from its contact towards x and -1 when
away, the barycentric coordinates of x in the contact triangle have the signs of s or of -s.
The focus of the middle combination, the one minimising its largest cone angle over a set
of candidate foci refined by a pattern search, gives the kind and the score's focus term.

(A single focus shared by all combinations, the Ponce-Faverjon style certificate, would be
a sufficient test too, but on rectangles and squares at mu = 0.4 with finger-sized windows it
rejects every triplet, so the per-combination test is used.)

Kinds follow the signs at the middle combination: all s_i = +1 is a squeezing grasp, all -1
an expanding one, anything else mixed (e.g. a pinch of a ring's wall). When the forces are
nearly parallel (two fingers against one across a rectangle, whose lines meet far away) the
signs say whether each force points towards the contacts' centroid (see
:func:`parallel_signs`).

Speed: triplets whose normals cannot positively span the plane are culled, then the middle
combination of every triplet is roughly bisected (ranking; a triplet stops once enough
others of its kind are known to close where it does not), the eight end-sample combinations
of the best of each kind are bisected (numpy, all triplets of all objects at once); only the
best triplets of each kind get the full 27-combination test. Later bisections skip the
steps that earlier tests already decided (the same results, fewer tests).

Score (higher is better, in [0, 1]): ``0.6 (1 - mu_min / mu) + 0.25 focus + 0.15 length``,
with ``focus = max(0, 1 - |x - centroid| / r)`` (x the middle combination's focus, or for
near-parallel forces the nearest point of the contacts' triangle, see :func:`focus_offsets`;
r = sqrt(area / pi)) and ``length`` the shortest window over twice
the minimal region length, capped at 1.
"""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from grasp_vision.force_closure import Contacts
from grasp_vision.regions import SAMPLES_PER_WINDOW as SAMPLES
from grasp_vision.regions import Windows

MAX_POOL_WINDOWS = 60  # windows per object; more are subsampled evenly
MAX_POOL = 500  # triplets per object after the cheap culls; more are subsampled evenly
BALANCE_MARGIN = 0.02  # least |barycentric coordinate| of a balanced focus
PARALLEL_FOCUS = 4.0  # a focus this many contact spreads away means near-parallel forces
_FAR_FOCI = (12.0, 300.0)  # distances of the far candidate foci, in contact spreads
_REFINE_ITERATIONS = 4  # pattern-search steps of the middle combination's focus
_EDGE_FRACTIONS = (0.05, 0.2)  # candidate foci from a pair's midpoint towards the third
# Published triplets differ by at least this fraction of the minimal region length at
# one contact or more.
DISTINCT_FRACTION = 0.5
DISTINCT_DEPTH = 4  # near-duplicates are looked for among this many times the triplets kept
RANKING_ITERATIONS = 4  # bisection steps of the closure angles that only rank the pool
# Triplets per kind and object checked for robustness (so at most three times this many are
# published): a fixed number, so publishing more of them costs no search and keeps the best.
SHORTLIST_PER_KIND = 7
_DIRECTIONS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1],
                        [0.7071, 0.7071], [-0.7071, 0.7071], [0.7071, -0.7071],
                        [-0.7071, -0.7071]])
_MIDDLE = SAMPLES // 2
_NEXT_CORNER = [1, 2, 0]
_PERMUTATIONS = np.array(list(itertools.permutations(range(3))))


_KIND_NAMES = ('squeeze', 'expand', 'mixed')


@dataclass(frozen=True)
class Triplet:
    """One accepted triplet: window indices, force signs, kind, focus (px) and its quality."""

    windows: tuple[int, int, int]
    signs: tuple[int, int, int]
    kind: str
    focus: np.ndarray
    mu_min: float
    score: float


def _kind_codes(signs: np.ndarray) -> np.ndarray:
    """0 = squeeze, 1 = expand, 2 = mixed, from signs (..., 3)."""
    negative = (np.asarray(signs) < 0).sum(axis=-1)
    return np.where(negative == 0, 0, np.where(negative == 3, 1, 2))


@functools.lru_cache(maxsize=1)
def _all_combinations() -> np.ndarray:
    """The (C, 3) index triplets of :data:`MAX_POOL_WINDOWS` windows, in lexicographic order."""
    return np.array(list(itertools.combinations(range(MAX_POOL_WINDOWS), 3)), dtype=np.intp)


@functools.lru_cache(maxsize=MAX_POOL_WINDOWS + 1)
def _combinations(count: int) -> np.ndarray:
    """The (C, 3) index triplets of ``count`` <= :data:`MAX_POOL_WINDOWS` windows, in
    lexicographic order (those of all the windows whose last index is below ``count``);
    read-only, cached per count."""
    combinations = _all_combinations()
    chosen = combinations[combinations[:, 2] < count]
    chosen.flags.writeable = False
    return chosen


def _sample_choices(picks: tuple[int, ...]) -> np.ndarray:
    """All (len(picks)^3, 3) choices of one sample index per window."""
    return np.array(list(itertools.product(picks, repeat=3)), dtype=np.intp)


ALL_CHOICES = _sample_choices(tuple(range(SAMPLES)))
COARSE_CHOICES = np.vstack([np.full((1, 3), _MIDDLE), _sample_choices((0, SAMPLES - 1))])


def compatible_pairs(windows: Windows) -> np.ndarray:
    """(R, R) True where two windows can hold two fingers at once (no shared contour)."""
    same = windows.contour[:, None] == windows.contour[None, :]
    loop = windows.contour_lengths[windows.contour][:, None]
    gap = (windows.start[None, :] - windows.start[:, None]) % loop
    overlap = (gap < windows.length[:, None]) | (loop - gap < windows.length[None, :])
    return ~(same & overlap)


def tips_apart(points: np.ndarray, normals: np.ndarray, finger_px: float, gap_px: float
               ) -> np.ndarray:
    """(R, R) True where two fingertips, discs of diameter ``finger_px`` touching contacts
    ``points`` (R, 2) from outside the material (``normals`` (R, 2) point into it), keep at
    least ``gap_px`` between their edges: their centres ``finger_px + gap_px`` apart. Two
    contacts 1 cm apart on one face cannot both hold a 2 cm finger; a finger in a hole and
    one outside its wall can be as close as the wall is thin."""
    tips = points - finger_px / 2.0 * normals
    return np.linalg.norm(tips[:, None] - tips[None], axis=-1) >= finger_px + gap_px


def spanning_candidates(angles: np.ndarray, half_widths: np.ndarray) -> np.ndarray:
    """Necessary condition: cone unions (T, 3) of the three windows can positively span.

    The three directions are put in order of angle by three compare-and-swaps (stable, as
    numpy's sort of three), written out per column (reductions over tiny axes are slow).
    """
    a, w = [angles[:, k] for k in range(3)], [half_widths[:, k] for k in range(3)]
    for i, j in ((0, 1), (1, 2), (0, 1)):
        swap = a[i] > a[j]
        a[i], a[j] = np.where(swap, a[j], a[i]), np.where(swap, a[i], a[j])
        w[i], w[j] = np.where(swap, w[j], w[i]), np.where(swap, w[i], w[j])
    return ((a[1] - a[0] - (w[0] + w[1]) < np.pi) & (a[2] - a[1] - (w[1] + w[2]) < np.pi)
            & (a[0] + 2 * np.pi - a[2] - (w[2] + w[0]) < np.pi))


def candidate_foci(points: np.ndarray, normals: np.ndarray, far_normals: int = 3,
                   reaches: tuple[float, ...] = _FAR_FOCI) -> np.ndarray:
    """Candidate foci (N, 10 + 2 far_normals len(reaches), 2) for contact triplets (N, 3, 2).

    The centroid of the contacts, the pairwise crossings of their normal lines (the pair's
    midpoint when the normals are near-parallel), points a little way from each pair's
    midpoint towards the third contact (two fingers across a slab and one pushing along it
    meet there) and far points along +-the first
    ``far_normals`` normals from the centroid, at ``reaches`` times the contacts' spread:
    nearly parallel forces meet far away, parallel ones at infinity.
    """
    pu, pv = points[..., 0], points[..., 1]
    nu, nv = normals[..., 0], normals[..., 1]
    cu, cv = (pu[:, 0] + pu[:, 1] + pu[:, 2]) / 3.0, (pv[:, 0] + pv[:, 1] + pv[:, 2]) / 3.0
    us, vs = [cu], [cv]
    for i, j in ((0, 1), (1, 2), (0, 2)):
        denominator = nu[:, i] * nv[:, j] - nv[:, i] * nu[:, j]
        parallel = np.abs(denominator) < 0.05
        t = ((pu[:, j] - pu[:, i]) * nv[:, j] - (pv[:, j] - pv[:, i]) * nu[:, j]) / np.where(
            parallel, 1.0, denominator)
        us.append(np.where(parallel, 0.5 * (pu[:, i] + pu[:, j]), pu[:, i] + t * nu[:, i]))
        vs.append(np.where(parallel, 0.5 * (pv[:, i] + pv[:, j]), pv[:, i] + t * nv[:, i]))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (0, 2, 1)):
        middle_u, middle_v = 0.5 * (pu[:, i] + pu[:, j]), 0.5 * (pv[:, i] + pv[:, j])
        for fraction in _EDGE_FRACTIONS:
            us.append(middle_u + fraction * (pu[:, k] - middle_u))
            vs.append(middle_v + fraction * (pv[:, k] - middle_v))
    spread = np.sqrt(np.maximum(np.maximum((pu[:, 0] - cu) ** 2 + (pv[:, 0] - cv) ** 2,
                                           (pu[:, 1] - cu) ** 2 + (pv[:, 1] - cv) ** 2),
                                (pu[:, 2] - cu) ** 2 + (pv[:, 2] - cv) ** 2))
    for reach in reaches:
        for k in range(far_normals):
            for sign in (1.0, -1.0):
                distance = (sign * reach) * spread
                us.append(cu + distance * nu[:, k])
                vs.append(cv + distance * nv[:, k])
    return np.stack([np.stack(us, axis=1), np.stack(vs, axis=1)], axis=-1)


def focus_need(points: np.ndarray, normals: np.ndarray, focus: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Tangent of the largest cone angle the contacts need for a focus, and the force signs.

    points/normals (N, 3, 2) against foci (N, K, 2); returns need (N, K) as a tangent, inf
    where the forces cannot balance at that focus, and signs (N, K, 3). Written out per
    contact and coordinate (reductions over tiny axes are slow): this is the innermost loop
    of the search.
    """
    fu, fv = focus[..., 0], focus[..., 1]
    ou = [fu - points[:, k, None, 0] for k in range(3)]
    ov = [fv - points[:, k, None, 1] for k in range(3)]
    signs, ratios = [], []
    with np.errstate(divide='ignore', invalid='ignore'):
        for k in range(3):
            nu, nv = normals[:, k, None, 0], normals[:, k, None, 1]
            along = ou[k] * nu + ov[k] * nv
            signs.append(np.where(along >= 0.0, 1.0, -1.0))
            ratios.append(np.abs(nu * ov[k] - nv * ou[k]) / np.abs(along))
        need = np.maximum(np.maximum(ratios[0], ratios[1]), ratios[2])
        # Twice the signed areas of the sub-triangles (x, b, c), (x, c, a), (x, a, b).
        weights = [ou[(k + 1) % 3] * ov[(k + 2) % 3] - ov[(k + 1) % 3] * ou[(k + 2) % 3]
                   for k in range(3)]
        inverse = 1.0 / (weights[0] + weights[1] + weights[2])
        weights = [weights[k] * inverse * signs[k] for k in range(3)]
    low = np.minimum(np.minimum(weights[0], weights[1]), weights[2])
    high = np.maximum(np.maximum(weights[0], weights[1]), weights[2])
    ok = ((low > BALANCE_MARGIN) | (high < -BALANCE_MARGIN)) & np.isfinite(need)
    return np.where(ok, need, np.inf), np.stack(signs, axis=-1)


def best_foci(points: np.ndarray, normals: np.ndarray, thorough: bool, refine: bool
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Focus minimising the needed cone angle for each contact triplet (N, 3, 2).

    Returns need (N,) in rad (inf when no candidate balances), focus (N, 2), signs (N, 3).
    ``thorough`` tries all candidates (else only the nearer far points along the first
    normal); ``refine`` improves the best candidate by a pattern search.
    """
    foci = (candidate_foci(points, normals) if thorough
            else candidate_foci(points, normals, 1, _FAR_FOCI[:1]))
    need, signs = focus_need(points, normals, foci)
    rows = np.arange(len(points))
    best = np.argmin(need, axis=1)
    focus, worst, sign = foci[rows, best], need[rows, best], signs[rows, best]
    if not refine:
        return np.arctan(worst), focus, sign
    centre = points.mean(axis=1)
    spread = np.linalg.norm(points - centre[:, None], axis=-1).mean(axis=1)
    step = np.maximum(0.1 * np.maximum(spread, 1.0),
                      0.2 * np.linalg.norm(focus - centre, axis=-1))
    for _ in range(_REFINE_ITERATIONS):
        trial = focus[:, None, :] + step[:, None, None] * _DIRECTIONS[None]
        value, trial_signs = focus_need(points, normals, trial)
        pick = np.argmin(value, axis=1)
        better = value[rows, pick] < worst
        focus = np.where(better[:, None], trial[rows, pick], focus)
        sign = np.where(better[:, None], trial_signs[rows, pick], sign)
        worst = np.where(better, value[rows, pick], worst)
        step = np.where(better, step, step * 0.5)
    return np.arctan(worst), focus, sign


def worst_combination_angle(points: np.ndarray, normals: np.ndarray, choices: np.ndarray,
                            limit: float, iterations: int = 10,
                            open_at: np.ndarray | None = None,
                            closed_at: np.ndarray | None = None,
                            probe_at: np.ndarray | None = None) -> np.ndarray:
    """Largest exact closure angle (rad, (T,)) over sample combinations of window triplets
    (T, 3, S, 2): the least half-angle at which all of them are force-closure.

    ``choices`` (C, 3) holds one sample index per window for each combination. One bisection
    of ``iterations`` steps on [0, ``limit``] tests all combinations of a triplet at once; when
    some do not close at the middle, those that do cannot be the worst and are not tested
    again (the result is that of bisecting the worst combination alone). Triplets with a
    combination that is not force-closure at ``limit`` get pi/2. ``open_at`` and
    ``closed_at`` (T,) are angles where earlier tests found that not all the combinations
    close, and that all do: the steps they decide are not tested again (force closure only
    grows with the cones), so the result is the same. ``probe_at`` (T,) are angles tested
    first, before the bisection: each becomes an ``open_at`` or a ``closed_at``.
    """
    fingers = np.arange(3)
    count, width = len(points), len(choices)
    contacts = Contacts(points[:, fingers, choices].reshape(-1, 3, 2),
                        normals[:, fingers, choices].reshape(-1, 3, 2))
    open_at = np.zeros(count) if open_at is None else np.asarray(open_at, float)
    closed_at = np.full(count, np.inf) if closed_at is None else np.asarray(closed_at, float)
    if probe_at is not None:
        probe_at = np.asarray(probe_at, float)
        closes = contacts.closes(np.repeat(np.tan(probe_at), width)).reshape(-1, width).all(axis=1)
        open_at = np.where(closes, open_at, np.maximum(open_at, probe_at))
        closed_at = np.where(closes, np.minimum(closed_at, probe_at), closed_at)
    closes = closed_at <= limit
    untested = np.flatnonzero(~closes)
    if len(untested):
        sets = (untested[:, None] * width + np.arange(width)).ravel()
        closes[untested] = contacts.closes(np.tan(limit), sets).reshape(-1, width).all(axis=1)
    rows = np.flatnonzero(closes)
    open_at, closed_at = open_at[rows], closed_at[rows]
    low, high = np.zeros(len(rows)), np.full(len(rows), float(limit))
    candidates = np.ones((len(rows), width), bool)  # may still be the worst
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        tested = (middle > open_at) & (middle < closed_at)
        row, combination = np.nonzero(candidates & tested[:, None])
        closed = np.ones_like(candidates)
        if len(row):
            closed[row, combination] = contacts.closes(np.tan(middle[row]),
                                                       rows[row] * width + combination)
        all_closed = np.where(tested, closed.all(axis=1), middle >= closed_at)
        high = np.where(all_closed, middle, high)
        low = np.where(all_closed, low, middle)
        candidates &= ~closed | all_closed[:, None] | ~tested[:, None]
    worst = np.full(count, np.pi / 2)
    worst[rows] = high
    return worst


def parallel_signs(points: np.ndarray, normals: np.ndarray, focus: np.ndarray,
                   signs: np.ndarray) -> np.ndarray:
    """Force signs (T, 3) of the middle combination, made meaningful for parallel forces.

    When the focus is more than :data:`PARALLEL_FOCUS` contact spreads away the lines of
    action are nearly parallel and which side of infinity the focus lies on is arbitrary;
    then s_i = +1 when force i points towards the contacts' centroid (pushing inwards, as in
    a squeeze) and -1 when it points away (as in an expanding grasp).
    """
    contacts, directions = points[:, :, _MIDDLE], normals[:, :, _MIDDLE]
    centre = contacts.mean(axis=1)
    spread = np.linalg.norm(contacts - centre[:, None], axis=-1).max(axis=1)
    far = np.linalg.norm(focus - centre, axis=-1) > PARALLEL_FOCUS * spread
    inward = np.where(((centre[:, None] - contacts) * directions).sum(axis=-1) >= 0, 1.0, -1.0)
    return np.where(far[:, None], inward, signs)


def focus_offsets(points: np.ndarray, focus: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Distance (T,) of each object centroid (T, 2) from the middle combination's focus.

    When the focus is more than :data:`PARALLEL_FOCUS` contact spreads away (near-parallel
    forces, e.g. two fingers against one across a slab) its position along the lines is
    arbitrary; then the distance is from the triangle of the contacts (zero inside it): a
    squeeze across a slab with the centroid between its fingers holds the object's weight
    when lifted, one across a frame's band with the centroid far aside twists it.
    """
    contacts = points[:, :, _MIDDLE]
    centre = contacts.mean(axis=1)
    spread = np.linalg.norm(contacts - centre[:, None], axis=-1).max(axis=1)
    far = np.linalg.norm(focus - centre, axis=-1) > PARALLEL_FOCUS * spread
    return np.where(far, _triangle_distance(contacts, centroids),
                    np.linalg.norm(focus - centroids, axis=-1))


def _triangle_distance(corners: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (T,) of points (T, 2) from the triangles (T, 3, 2), zero inside.

    Written out per coordinate (reductions over tiny axes are slow).
    """
    su, sv = corners[..., 0], corners[..., 1]  # (T, 3) edge starts
    eu, ev = su[:, _NEXT_CORNER] - su, sv[:, _NEXT_CORNER] - sv
    pu, pv = points[:, 0, None] - su, points[:, 1, None] - sv
    t = np.clip((pu * eu + pv * ev) / np.maximum(eu * eu + ev * ev, 1e-12), 0.0, 1.0)
    du, dv = su + t * eu - points[:, 0, None], sv + t * ev - points[:, 1, None]
    distances = np.sqrt(du * du + dv * dv)
    nearest = np.minimum(np.minimum(distances[:, 0], distances[:, 1]), distances[:, 2])
    sides = eu * pv - ev * pu
    inside = (sides >= 0).all(axis=1) | (sides <= 0).all(axis=1)
    return np.where(inside, 0.0, nearest)


def _triplet_pool(windows: Windows, limit: float, max_span: float, finger_px: float = 0.0,
                  tip_gap_px: float = 0.0) -> np.ndarray:
    """Window triplets (T, 3) that survive the cheap necessary conditions: no two windows
    overlapping, no two middles farther apart than ``max_span`` (px), fingertips at the
    middles apart (:func:`tips_apart`), normals able to positively span. At most
    :data:`MAX_POOL_WINDOWS` windows and :data:`MAX_POOL` triplets, both subsampled
    evenly."""
    chosen = np.arange(windows.count)
    if windows.count > MAX_POOL_WINDOWS:
        chosen = np.unique(np.linspace(0, windows.count - 1, MAX_POOL_WINDOWS).round()
                           .astype(int))
    combos = chosen[_combinations(len(chosen))]
    middles = windows.points[:, _MIDDLE]
    near = np.linalg.norm(middles[:, None] - middles[None], axis=-1) <= max_span
    usable = compatible_pairs(windows) & near
    if tip_gap_px > 0.0:
        usable &= tips_apart(middles, windows.normals[:, _MIDDLE], finger_px, tip_gap_px)
    i, j, k = combos.T
    combos = combos[usable[i, j] & usable[i, k] & usable[j, k]]
    angles = np.arctan2(windows.normals[:, _MIDDLE, 1], windows.normals[:, _MIDDLE, 0])
    half = limit + windows.turning / 2.0
    combos = combos[spanning_candidates(angles[combos], half[combos])]
    if len(combos) > MAX_POOL:
        combos = combos[np.linspace(0, len(combos) - 1, MAX_POOL).round().astype(int)]
    return combos


def _best_per_group(need: np.ndarray, groups: np.ndarray, limit: float, per_group: int,
                    tie: np.ndarray) -> np.ndarray:
    """Indices of the ``per_group`` lowest needs below ``limit`` in each group label, equal
    needs (rough bisection gives many) ordered by ``tie``, lowest first."""
    order = _ranked(need, groups, limit, tie)
    return order[_rank_in_group(groups[order]) < per_group]


def _distinct_per_group(need: np.ndarray, groups: np.ndarray, limit: float, per_group: int,
                        tie: np.ndarray, contacts: np.ndarray, separation: float
                        ) -> np.ndarray:
    """Like :func:`_best_per_group`, skipping near-duplicates: a triplet whose three contacts
    (T, 3, 2) all lie within ``separation`` (px) of those of a better one kept, matched in
    their best order. Each group's best ``DISTINCT_DEPTH * per_group`` are looked at.

    Returned by rank within the group, then by group: each group's best, then each group's
    second best, and so on.
    """
    order = _ranked(need, groups, limit, tie)
    order = order[_rank_in_group(groups[order]) < DISTINCT_DEPTH * per_group]
    labels = groups[order]
    bounds, duplicates = _near_duplicates(contacts[order], labels, separation)
    bounds, duplicates = bounds.tolist(), duplicates.tolist()  # per-row work in plain Python
    kept_by_group: dict[int, list[int]] = {}
    kept = [False] * len(order)
    for row, label in enumerate(labels.tolist()):
        chosen = kept_by_group.setdefault(label, [])
        if len(chosen) < per_group and not any(
                kept[earlier] for earlier in duplicates[bounds[row]:bounds[row + 1]]):
            chosen.append(row)
            kept[row] = True
    by_label = [chosen for _, chosen in sorted(kept_by_group.items())]
    picked = [chosen[rank] for rank in range(per_group) for chosen in by_label
              if rank < len(chosen)]
    return order[np.array(picked, dtype=int)]


def _near_duplicates(contacts: np.ndarray, labels: np.ndarray, separation: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """For each triplet (contacts (M, 3, 2)), the earlier ones with the same label whose
    contacts all lie within ``separation`` of its own, matched in their best order: those of
    triplet m are ``earlier[bounds[m]:bounds[m + 1]]`` of the returned ``(bounds, earlier)``.

    Only pairs whose contact centroids lie within ``separation`` (a necessary condition,
    taken with a margin) get the full test.
    """
    centres = contacts.mean(axis=1)
    earlier, later = _pairs_within_runs(labels)
    du = centres[earlier, 0] - centres[later, 0]
    dv = centres[earlier, 1] - centres[later, 1]
    close = du * du + dv * dv <= 1.001 * separation ** 2 + 1e-9
    earlier, later = earlier[close], later[close]
    mine, theirs = contacts[later], contacts[earlier]  # (P, 3, 2)
    du = mine[:, :, None, 0] - theirs[:, None, :, 0]  # (P, mine, theirs)
    dv = mine[:, :, None, 1] - theirs[:, None, :, 1]
    gaps = du * du + dv * dv
    # For each matching (theirs' finger f against mine's permutation[f]) its worst gap.
    worst = gaps[:, _PERMUTATIONS, np.arange(3)].max(axis=2)  # (P, permutations)
    near = worst.min(axis=1, initial=np.inf) < separation ** 2
    firsts, seconds = earlier[near], later[near]
    order = np.argsort(seconds, kind='stable')
    bounds = np.searchsorted(seconds[order], np.arange(len(contacts) + 1))
    return bounds, firsts[order]


def _pairs_within_runs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All index pairs (i, j), i < j, of equal labels, in row-major order of (i, j); the
    labels come in runs (equal labels next to each other, as :func:`_ranked` leaves them)."""
    if len(labels) < 2:
        return np.zeros(0, int), np.zeros(0, int)
    starts = np.r_[0, np.flatnonzero(np.diff(labels)) + 1]
    ends = np.repeat(np.r_[starts[1:], len(labels)], np.diff(np.r_[starts, len(labels)]))
    index = np.arange(len(labels))
    counts = ends - index - 1  # later members of the same run
    earlier = np.repeat(index, counts)
    first_later = np.repeat(np.cumsum(counts) - counts, counts)
    later = earlier + 1 + (np.arange(len(earlier)) - first_later)
    return earlier, later


def _ranked(need: np.ndarray, groups: np.ndarray, limit: float, tie: np.ndarray
            ) -> np.ndarray:
    """Indices with ``need`` below ``limit`` by group, then need, then ``tie``."""
    candidates = np.flatnonzero(need < limit)
    return candidates[np.lexsort((tie[candidates], need[candidates], groups[candidates]))]


def _rank_in_group(labels: np.ndarray) -> np.ndarray:
    """Position of each entry within its run of equal (sorted) labels."""
    first_of_group = np.r_[0, np.flatnonzero(np.diff(labels)) + 1]
    sizes = np.diff(np.r_[first_of_group, len(labels)])
    return np.arange(len(labels)) - np.repeat(first_of_group, sizes)


def _middle_foci(points: np.ndarray, normals: np.ndarray, thorough: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Largest cone angle needed at the best focus found (T,), that focus (T, 2) and the
    force signs (T, 3) of each triplet's middle combination, the signs made meaningful for
    near-parallel forces (:func:`parallel_signs`)."""
    need, focus, signs = best_foci(points[:, :, _MIDDLE], normals[:, :, _MIDDLE], thorough,
                                   thorough)
    return need, focus, parallel_signs(points, normals, focus, signs)


def _ranking_angles(points: np.ndarray, normals: np.ndarray, groups: np.ndarray, limit: float,
                    depth: int) -> np.ndarray:
    """Closure angles (T,) of contacts (T, 3, 2) to :data:`RANKING_ITERATIONS` bisection steps
    on [0, ``limit``] (pi/2 where they do not close at ``limit``), exact for the best
    ``depth`` of each group label and what ties with them.

    A triplet stops being bisected once ``depth`` others of its group are known to close at
    an angle where it does not: it then ranks after them whatever its angle, and keeps the
    upper end of its bracket, which is not below its angle. The others are bisected as by
    :func:`closure_angle`, so their angles are the same.
    """
    contacts = Contacts(points, normals)
    angle = np.full(len(points), np.pi / 2)
    closing = np.flatnonzero(contacts.closes(np.tan(limit)))
    labels = groups[closing] * (2 ** RANKING_ITERATIONS + 1)
    low, high = np.zeros(len(closing)), np.full(len(closing), float(limit))
    live = np.arange(len(closing))
    for _ in range(RANKING_ITERATIONS):
        if not len(live):
            break
        middle = 0.5 * (low[live] + high[live])
        closed = contacts.closes(np.tan(middle), closing[live])
        high[live] = np.where(closed, middle, high[live])
        low[live] = np.where(closed, low[live], middle)
        # Grid steps (exact integers) so that brackets compare exactly within a label.
        known = np.sort(labels + np.rint(high / limit * 2 ** RANKING_ITERATIONS))
        floor = labels[live] + np.rint(low[live] / limit * 2 ** RANKING_ITERATIONS)
        below = (np.searchsorted(known, floor, side='right')
                 - np.searchsorted(known, labels[live], side='left'))
        live = live[below < depth]
    angle[closing] = high
    return angle


def _shortlist(points: np.ndarray, normals: np.ndarray, owners: np.ndarray,
               centroids: np.ndarray, limit: float, per_kind: int, separation: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the most promising ``per_kind`` distinct triplets of each kind of each owner,
    and their worst closure angles over the coarse combinations to
    :data:`RANKING_ITERATIONS` bisection steps.

    First the middle combination of every triplet, then for the best ``2 per_kind`` of each
    kind the worst of the middle and the eight end-sample combinations, both by closure
    angles below ``limit`` to :data:`RANKING_ITERATIONS` bisection steps; equal angles by the
    focus's offset from the owner's centroid (T, 2) (:func:`focus_offsets`; without it the
    pool's order would decide, all on one pair of edges). Triplets whose middle contacts
    all lie within ``separation`` (px) of a better one's are skipped (on a T the best dozen
    are one grasp across the bar, shifted a few millimetres). The kind is that of the middle
    combination.
    """
    _, focus, signs = _middle_foci(points, normals, False)
    groups = owners * 3 + _kind_codes(signs)
    offsets = focus_offsets(points, focus, centroids)
    fingers, middle = np.arange(3), COARSE_CHOICES[0]
    rough = _ranking_angles(points[:, fingers, middle], normals[:, fingers, middle], groups,
                            limit, DISTINCT_DEPTH * 2 * per_kind)
    first = _distinct_per_group(rough, groups, limit, 2 * per_kind, offsets,
                                points[:, :, _MIDDLE], separation)
    worst = worst_combination_angle(points[first], normals[first], COARSE_CHOICES, limit,
                                    RANKING_ITERATIONS)
    kept = _best_per_group(worst, groups[first], limit, per_kind, offsets[first])
    return first[kept], worst[kept]


def _worst_angles(points: np.ndarray, normals: np.ndarray, ranked: np.ndarray, limit: float
                  ) -> np.ndarray:
    """Worst exact closure angle (T,) over all sample combinations, given ``ranked``, the
    worst over the coarse ones to :data:`RANKING_ITERATIONS` bisection steps (not all of them
    close a step below it).

    All combinations are tested at ``ranked`` first: where they close, the bisection resumes
    in the ranking's last bracket; elsewhere it goes on above ``ranked``.
    """
    return worst_combination_angle(points, normals, ALL_CHOICES, limit,
                                   open_at=ranked - limit / 2 ** RANKING_ITERATIONS,
                                   probe_at=ranked)


@dataclass(frozen=True)
class Problem:
    """The windows of one object with the centroid (px) and radius (px) used in its score,
    the largest distance (px) between two contacts of a triplet (the hand's span) and the
    fingertips: each a disc of diameter ``finger_px`` touching its contact from outside the
    material, no two of them closer than ``tip_gap_px`` edge to edge (0: only the windows'
    overlap is checked, :func:`compatible_pairs`)."""

    windows: Windows
    centroid: np.ndarray
    radius: float
    max_span: float = np.inf
    finger_px: float = 0.0
    tip_gap_px: float = 0.0


def search(windows: Windows, mu: float, normal_margin: float, centroid: np.ndarray,
           radius: float, min_length_px: float, max_grasps: int) -> list[Triplet]:
    """Best robust triplets of one object's windows (see :func:`search_many`)."""
    return search_many([Problem(windows, centroid, radius)], mu, normal_margin, min_length_px,
                       max_grasps)[0]


def search_many(problems: list[Problem], mu: float, normal_margin: float,
                min_length_px: float, max_grasps: int) -> list[list[Triplet]]:
    """Best robust triplets of each problem's windows, at most ``max_grasps``, best first.

    All problems go through each stage together (one set of array operations per stage for
    the whole image). Per problem the best triplet of each kind (squeeze, expand, mixed) is
    always kept; the rest are the highest scores.
    """
    results: list[list[Triplet]] = [[] for _ in problems]
    limit = np.arctan(mu) - normal_margin
    if limit <= 0 or not problems:
        return results
    pools = [_triplet_pool(p.windows, limit, p.max_span, p.finger_px, p.tip_gap_px)
             if p.windows.count >= 3 else np.zeros((0, 3), int) for p in problems]
    owners = np.concatenate([np.full(len(pool), k) for k, pool in enumerate(pools)]).astype(int)
    if len(owners) == 0:
        return results
    points = np.concatenate([p.windows.points[pool] for p, pool in zip(problems, pools,
                                                                        strict=True)])
    normals = np.concatenate([p.windows.normals[pool] for p, pool in zip(problems, pools,
                                                                          strict=True)])
    combos = np.concatenate(pools)
    centroids = np.array([problems[o].centroid for o in owners]).reshape(-1, 2)
    keep, ranked = _shortlist(points, normals, owners, centroids, limit, SHORTLIST_PER_KIND,
                              min_length_px * DISTINCT_FRACTION)
    points, normals, combos, owners = points[keep], normals[keep], combos[keep], owners[keep]
    centroids = centroids[keep]
    worst = _worst_angles(points, normals, ranked, limit)
    mu_min = np.tan(worst + normal_margin)
    accepted = np.flatnonzero(worst < limit)
    _, focus, signs = _middle_foci(points, normals, True)
    lengths = [p.windows.length for p in problems]
    length = np.array([lengths[o][c].min() for o, c in zip(owners, combos, strict=True)])
    radii = np.array([problems[o].radius for o in owners])
    focus_term = np.clip(1.0 - focus_offsets(points, focus, centroids) / radii, 0.0, 1.0)
    score = (0.6 * (1.0 - mu_min / mu) + 0.25 * focus_term
             + 0.15 * np.minimum(length / (2.0 * min_length_px), 1.0))
    kinds = _kind_codes(signs)
    for i in accepted:
        results[owners[i]].append(Triplet(tuple(int(w) for w in combos[i]),
                                          tuple(int(s) for s in signs[i]), _KIND_NAMES[kinds[i]],
                                          focus[i], float(mu_min[i]), float(score[i])))
    return [select(found, max_grasps) for found in results]


def select(found: list, max_grasps: int) -> list:
    """Best of each kind first, then by score; returned best score first.

    Works on anything with ``kind`` and ``score`` attributes (triplets, grasps).
    """
    ranked = sorted(found, key=lambda t: -t.score)
    picked: list = []
    for kind in _KIND_NAMES:
        best = next((t for t in ranked if t.kind == kind), None)
        if best is not None:
            picked.append(best)
    picked.sort(key=lambda t: -t.score)
    for triplet in ranked:
        if len(picked) >= max_grasps:
            break
        if not any(triplet is other for other in picked):
            picked.append(triplet)
    return sorted(picked[:max_grasps], key=lambda t: -t.score)
