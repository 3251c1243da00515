"""Robust three-finger force-closure triplets of grasp windows (SPEC 3.2).

For a triplet of windows (regions) and a focus point x, with s_i = +1 when finger i's force
points from its contact towards x and -1 when away, the triplet is accepted when

1. *cones*: for every sample p of window i, s_i (x - p) lies inside the friction cone of
   half-angle atan(mu) about that sample's normal, less the normal's turning between samples
   and the ``normal_margin`` -- the smallest such mu over x is reported as ``mu_min``;
2. *balance*: x is the affine combination of the contacts with weights of signs +-s, i.e. the
   barycentric coordinates of x in the contact triangle have the signs of s (all positive:
   x strictly inside the triangle) or of -s (mixed grasps only), for every combination of the
   windows' start, middle and end points. Each barycentric coordinate is bilinear in the
   two contacts it depends on, so on straight windows the endpoints bound it.

All s_i = +1 is a squeezing grasp, all -1 an expanding one, anything else mixed. The search
culls triplets whose normals cannot positively span the plane, evaluates both conditions
on the windows' middle samples for thirteen candidate foci per triplet at once (numpy),
shortlists the best triplets of each kind, refines their foci by a pattern search and finally checks every start/middle/end combination with the exact wrench
test of :mod:`grasp_vision.force_closure`, at ``mu`` and at ``mu_min``.

Score (higher is better, in [0, 1]): ``0.6 (1 - mu_min / mu) + 0.25 focus + 0.15 length``,
with ``focus = max(0, 1 - |x - centroid| / r)`` (r = sqrt(area / pi)) and ``length`` the
shortest window over twice the minimal region length, capped at 1.
"""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from grasp_vision.force_closure import cross2, is_force_closure
from grasp_vision.regions import SAMPLES_PER_WINDOW as SAMPLES
from grasp_vision.regions import Windows

MAX_WINDOWS = 30
BALANCE_MARGIN = 0.02
_REFINE_ITERATIONS = 10
_DIRECTIONS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1],
                        [0.7071, 0.7071], [-0.7071, 0.7071], [0.7071, -0.7071],
                        [-0.7071, -0.7071]])
_FAR_FOCUS = 12.0


@dataclass(frozen=True)
class Triplet:
    """One accepted triplet: window indices, force signs, focus (px) and its quality."""

    windows: tuple[int, int, int]
    signs: tuple[int, int, int]
    focus: np.ndarray
    mu_min: float
    score: float

    @property
    def kind(self) -> str:
        if all(s > 0 for s in self.signs):
            return 'squeeze'
        if all(s < 0 for s in self.signs):
            return 'expand'
        return 'mixed'


@functools.lru_cache(maxsize=8)
def _combinations(count: int) -> np.ndarray:
    return np.array(list(itertools.combinations(range(count), 3)), dtype=np.intp).reshape(-1, 3)


def compatible_pairs(windows: Windows) -> np.ndarray:
    """(R, R) True where two windows can hold two fingers at once (no shared contour)."""
    same = windows.contour[:, None] == windows.contour[None, :]
    loop = windows.contour_lengths[windows.contour][:, None]
    gap = (windows.start[None, :] - windows.start[:, None]) % loop
    overlap = (gap < windows.length[:, None]) | (loop - gap < windows.length[None, :])
    return ~(same & overlap)


def spanning_candidates(angles: np.ndarray, half_widths: np.ndarray) -> np.ndarray:
    """Necessary condition: cone unions (T, 3) of the three windows can positively span."""
    order = np.argsort(angles, axis=1)
    sorted_angles = np.take_along_axis(angles, order, axis=1)
    widths = np.take_along_axis(half_widths, order, axis=1)
    gaps = np.diff(np.concatenate([sorted_angles, sorted_angles[:, :1] + 2 * np.pi], axis=1))
    slack = widths + np.roll(widths, -1, axis=1)
    return (gaps - slack < np.pi).all(axis=1)


def cone_angles(points: np.ndarray, normals: np.ndarray, slack: np.ndarray,
                focus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Friction half-angle each window needs for a focus, and the force signs.

    points/normals (..., 3, S, 2), slack (..., 3) added to every window's need (rad),
    focus (..., 2) -> needed (..., 3) in rad (>= pi/2 when the samples of a window disagree
    on the side of the focus) and signs (..., 3) taken at the middle sample.
    """
    offset = focus[..., None, None, :] - points
    along = (offset * normals).sum(axis=-1)
    across = np.abs(cross2(normals, offset))
    signs = np.where(along[..., points.shape[-2] // 2] >= 0.0, 1.0, -1.0)
    angles = np.arctan2(across, along * signs[..., None])
    return angles.max(axis=-1) + slack, signs


def between_sample_slack(turning: np.ndarray) -> np.ndarray:
    """Half the normal turning between two adjacent samples of a window (rad)."""
    return turning / (2.0 * (SAMPLES - 1))


def balance_coefficients(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Affine barycentric coordinates for every start/middle/end choice of three windows.

    points (T, 3, S, 2) -> edge components ``eu``, ``ev`` and ``offsets``, each (T, 27, 3),
    such that the barycentric coordinates of a focus x in the contact triangle are
    ``offsets + eu x_v - ev x_u``; NaN for degenerate (collinear) triangles.
    """
    picks = np.array([0, SAMPLES // 2, SAMPLES - 1])
    choices = np.array(list(itertools.product(range(3), repeat=3)))
    a = points[:, 0, picks[choices[:, 0]]]
    b = points[:, 1, picks[choices[:, 1]]]
    c = points[:, 2, picks[choices[:, 2]]]
    area = cross2(b - a, c - a)
    inverse = np.where(np.abs(area) > 1e-9, 1.0 / np.where(area == 0, 1.0, area), np.nan)
    edges = np.stack([c - b, a - c, b - a], axis=-2) * inverse[..., None, None]
    offsets = np.stack([cross2(b, c), cross2(c, a), cross2(a, b)], axis=-1) * inverse[..., None]
    return np.ascontiguousarray(edges[..., 0]), np.ascontiguousarray(edges[..., 1]), offsets


def balanced(coefficients: tuple[np.ndarray, ...], focus: np.ndarray,
             signs: np.ndarray) -> np.ndarray:
    """Condition 2 for every start/middle/end combination.

    coefficients from :func:`balance_coefficients` (broadcast against focus (..., 2) and
    signs (..., 3)) -> bool (...).
    """
    eu, ev, offsets = coefficients
    xu, xv = focus[..., 0, None, None], focus[..., 1, None, None]
    weights = offsets + eu * xv - ev * xu
    signed = weights * signs[..., None, :]
    flat = signed.reshape(signed.shape[:-2] + (signed.shape[-2] * signed.shape[-1],))
    return (flat > BALANCE_MARGIN).all(axis=-1) | (flat < -BALANCE_MARGIN).all(axis=-1)


def candidate_foci(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Candidate foci per triplet (T, 13, 2) from the windows' middle samples.

    The centroid of the contacts, the three pairwise crossings of their normal lines, the
    three pairwise midpoints (standing in for the crossing of near-parallel normals) and six
    far points along +-each normal from the centroid: nearly parallel forces meet far away.
    """
    mids, dirs = points[:, :, SAMPLES // 2], normals[:, :, SAMPLES // 2]
    centre = mids.mean(axis=1)
    candidates = [centre]
    for i, j in ((0, 1), (1, 2), (0, 2)):
        denominator = cross2(dirs[:, i], dirs[:, j])
        parallel = np.abs(denominator) < 0.05
        t = cross2(mids[:, j] - mids[:, i], dirs[:, j]) / np.where(parallel, 1.0, denominator)
        midpoint = 0.5 * (mids[:, i] + mids[:, j])
        crossing = mids[:, i] + t[:, None] * dirs[:, i]
        candidates.append(np.where(parallel[:, None], midpoint, crossing))
        candidates.append(midpoint)
    reach = _FAR_FOCUS * np.linalg.norm(mids - centre[:, None], axis=-1).max(axis=1)
    for k in range(3):
        for sign in (1.0, -1.0):
            candidates.append(centre + sign * reach[:, None] * dirs[:, k])
    return np.stack(candidates, axis=1)


def _evaluate(points, normals, slack, coefficients, focus):
    """Worst needed half-angle over the three windows (inf when unbalanced), and signs."""
    needed, signs = cone_angles(points, normals, slack, focus)
    ok = balanced(coefficients, focus, signs)
    return np.where(ok, needed.max(axis=-1), np.inf), signs


def refine_foci(points, normals, slack, coefficients, focus, worst):
    """Pattern search on the focus of each triplet to lower the needed half-angle."""
    middle = points[:, :, SAMPLES // 2]
    spread = np.linalg.norm(middle - middle.mean(axis=1, keepdims=True), axis=-1).mean(axis=1)
    step = 0.1 * np.maximum(spread, 1.0)
    rows = np.arange(len(points))
    expand = (slice(None), None)
    wide = tuple(array[expand] for array in coefficients)
    for _ in range(_REFINE_ITERATIONS):
        trial = focus[:, None, :] + step[:, None, None] * _DIRECTIONS[None]
        value, _ = _evaluate(points[expand], normals[expand], slack[expand], wide, trial)
        best = np.argmin(value, axis=1)
        better = value[rows, best] < worst
        focus = np.where(better[:, None], trial[rows, best], focus)
        worst = np.where(better, value[rows, best], worst)
        step = np.where(better, step, step * 0.5)
    return focus, worst


def verify(points: np.ndarray, normals: np.ndarray, mu: np.ndarray | float) -> np.ndarray:
    """Exact wrench test on every start/middle/end combination: (T, 3, S, 2) -> bool (T,)."""
    picks = (0, SAMPLES // 2, SAMPLES - 1)
    choices = np.array(list(itertools.product(picks, repeat=3)))
    windows = np.arange(3)
    contacts = points[:, windows, choices]
    directions = normals[:, windows, choices]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (len(points),))[:, None]
    ok = is_force_closure(contacts, directions, np.broadcast_to(mu, contacts.shape[:2]))
    return ok.all(axis=1)


def _triplet_pool(windows: Windows, limit: float) -> np.ndarray:
    """Window triplets (T, 3) that survive the cheap necessary conditions."""
    chosen = np.arange(windows.count)
    if windows.count > MAX_WINDOWS:
        chosen = np.unique(np.linspace(0, windows.count - 1, MAX_WINDOWS).round().astype(int))
    combos = chosen[_combinations(len(chosen))]
    compatible = compatible_pairs(windows)
    i, j, k = combos.T
    combos = combos[compatible[i, j] & compatible[i, k] & compatible[j, k]]
    angles = np.arctan2(windows.normals[:, SAMPLES // 2, 1], windows.normals[:, SAMPLES // 2, 0])
    half = limit + windows.turning / 2.0
    return combos[spanning_candidates(angles[combos], half[combos])]


def _kind_codes(signs: np.ndarray) -> np.ndarray:
    """0 = squeeze, 1 = expand, 2 = mixed, from signs (..., 3)."""
    negative = (signs < 0).sum(axis=-1)
    return np.where(negative == 0, 0, np.where(negative == 3, 1, 2))


def _coarse_shortlist(points, normals, slack, limit, per_kind):
    """Cheap first pass over all triplets and candidate foci.

    Checks the cones at the windows' end samples and the balance at their middle samples
    (both necessary for the full test) and returns (triplet index, focus) pairs: for each
    kind the ``per_kind`` triplets whose best candidate focus needs the least friction.
    """
    foci = candidate_foci(points, normals)
    ends = points[:, None, :, ::SAMPLES - 1]
    dirs = normals[:, None, :, ::SAMPLES - 1]
    offset = foci[:, :, None, None, :] - ends
    along = (offset * dirs).sum(axis=-1)
    across = np.abs(cross2(dirs, offset))
    same_side = (along[..., 0] * along[..., 1]) > 0
    need = np.arctan2(across, np.abs(along)).max(axis=-1) + slack[:, None, :]
    worst = np.where(same_side.all(axis=-1), need.max(axis=-1), np.inf)
    signs = np.where(along[..., 0] >= 0, 1.0, -1.0)
    a, b, c = (points[:, None, k, SAMPLES // 2] for k in range(3))
    area = cross2(b - a, c - a)
    weights = np.stack([cross2(b - foci, c - foci), cross2(c - foci, a - foci),
                        cross2(a - foci, b - foci)], axis=-1)
    weights = weights * signs / np.where(np.abs(area) > 1e-9, area, np.nan)[..., None]
    worst[~((weights > 0).all(axis=-1) | (weights < 0).all(axis=-1))] = np.inf
    kinds = _kind_codes(signs)
    rows, cols = [], []
    for kind in range(3):
        value = np.where((kinds == kind) & (worst < limit), worst, np.inf)
        best = np.argmin(value, axis=1)
        best_value = value[np.arange(len(points)), best]
        candidates = np.flatnonzero(np.isfinite(best_value))
        if len(candidates) > per_kind:
            candidates = candidates[np.argpartition(best_value[candidates], per_kind)[:per_kind]]
        rows.append(candidates)
        cols.append(best[candidates])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    return rows, foci[rows, cols]


def search(windows: Windows, mu: float, normal_margin: float, centroid: np.ndarray,
           radius: float, min_length_px: float, max_grasps: int) -> list[Triplet]:
    """Best robust triplets of an object's windows, at most ``max_grasps``, best first.

    The best triplet of each kind (squeeze, expand, mixed) is always among them; the rest
    are the highest scores.
    """
    limit = np.arctan(mu) - normal_margin
    if windows.count < 3 or limit <= 0:
        return []
    combos = _triplet_pool(windows, limit)
    if len(combos) == 0:
        return []
    points, normals = windows.points[combos], windows.normals[combos]
    slack = between_sample_slack(windows.turning[combos])
    rows, focus = _coarse_shortlist(points, normals, slack, limit, 2 * max_grasps + 4)
    points, normals, slack, combos = points[rows], normals[rows], slack[rows], combos[rows]
    coefficients = balance_coefficients(points)
    need, _ = _evaluate(points, normals, slack, coefficients, focus)
    focus, need = refine_foci(points, normals, slack, coefficients, focus, need)
    keep = np.flatnonzero(need < limit)
    if len(keep) == 0:
        return []
    points, normals, slack, combos = points[keep], normals[keep], slack[keep], combos[keep]
    focus, need = focus[keep], need[keep]
    mu_min = np.tan(need + normal_margin)
    passed = verify(points, normals, mu) & verify(points, normals, mu_min * 1.0001)
    _, signs = cone_angles(points, normals, slack, focus)
    length = windows.length[combos].min(axis=1) / (2.0 * min_length_px)
    focus_term = np.clip(1.0 - np.linalg.norm(focus - centroid, axis=1) / radius, 0.0, 1.0)
    score = 0.6 * (1.0 - mu_min / mu) + 0.25 * focus_term + 0.15 * np.minimum(length, 1.0)
    found = [Triplet(tuple(int(w) for w in combos[i]), tuple(int(s) for s in signs[i]),
                     focus[i], float(mu_min[i]), float(score[i]))
             for i in range(len(combos)) if passed[i] and mu_min[i] <= mu]
    return select(found, max_grasps)


def select(found: list[Triplet], max_grasps: int) -> list[Triplet]:
    """Best of each kind first, then by score; returned best score first."""
    ranked = sorted(found, key=lambda t: -t.score)
    picked: list[Triplet] = []
    for kind in ('squeeze', 'expand', 'mixed'):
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
