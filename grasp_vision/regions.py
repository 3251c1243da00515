"""Grasp regions by the finger adaptation criterion (paper A, section 2.1).

A grasp region is a stretch of contour whose curvature magnitude stays below the threshold
and that is at least one finger width plus the positioning tolerance on both sides long, and
that does not follow the image border. Long regions are cut into *windows* (see
:func:`window_starts`): a window is the stretch one finger is given (its width plus the
positioning tolerance on both sides), and the triplet search (:mod:`grasp_vision.triplets`)
combines windows. A window's contact points are taken over the finger's width in its middle
(see :func:`build_windows`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_vision.contours import FINE_SIGMA_PX, SPACING_PX, Contour

SAMPLES_PER_WINDOW = 3
BIAS_REACH_PX = 2 * FINE_SIGMA_PX  # how far a smoothed normal sees a corner (biased_normals)
BIAS_LIMIT_RAD = 0.1  # the difference of the turns either side that marks a biased normal
END_TURN_RAD = 0.05  # an end grows while the fine normal stays this close to the edge's


@dataclass(frozen=True)
class Region:
    """A maximal run of contour samples satisfying the criterion: [start, start + length)."""

    contour: int
    start: int
    length: int


@dataclass
class Windows:
    """Candidate finger windows of one object, as parallel arrays over R windows.

    ``points``/``normals`` (R, S, 2) are S samples evenly spread over the window's contact
    stretch (its middle, contour order); ``turning`` (R,) is the range of normal angles over
    that stretch (rad); ``contour``/``start``/``length`` (R,) locate the whole window
    (samples, wrap-around).
    """

    points: np.ndarray
    normals: np.ndarray
    turning: np.ndarray
    contour: np.ndarray
    start: np.ndarray
    length: np.ndarray
    contour_lengths: np.ndarray

    @property
    def count(self) -> int:
        return len(self.turning)


def find_regions(contour: Contour, contour_index: int, curvature_limit_px: float,
                 min_length_px: float, end_growth_px: int = 0) -> list[Region]:
    """Maximal runs of |curvature| < limit off the image border, at least min_length long.

    The curvature is estimated at the contour's smoothing scale, which spreads a corner's
    turn over about two scales either side: straight edges read as curved up to 7-9 mm
    short of a 90-degree corner at a 5 mm scale. With ``end_growth_px`` each run grows at
    both ends, by at most that many samples, while the normal at the fine scale
    (``contour.fine_normals``) stays within :data:`END_TURN_RAD` of the normal
    ``end_growth_px`` samples inside the run (the edge's own; an arc's normal has already
    turned there, so curved runs barely grow) -- coarse scale to find regions, fine scale to
    place their ends.
    """
    good = (np.abs(contour.curvature) < curvature_limit_px) & ~contour.on_border
    count = len(good)
    if good.all():
        return [Region(contour_index, 0, count)]
    if not good.any():
        return []
    if end_growth_px > 0:
        good = _grown_ends(good, contour, end_growth_px)
    return [Region(contour_index, start, length) for start, length in _runs(good)
            if length >= min_length_px]


def free_samples(contour: Contour) -> np.ndarray:
    """Samples (N,) off the image border whose normals are unbiased (:func:`biased_normals`)."""
    return ~(contour.on_border | biased_normals(contour))


def free_runs(contour: Contour, contour_index: int, min_length_px: float,
              free: np.ndarray | None = None) -> list[Region]:
    """The contour as regions with the criterion set aside: the maximal runs of at least
    ``min_length_px`` of :func:`free_samples` (``free``, when already known), or the whole
    closed contour when every sample is such."""
    free = free_samples(contour) if free is None else free
    if free.all():
        return [Region(contour_index, 0, len(free))]
    if not free.any():
        return []
    return [Region(contour_index, start, length) for start, length in _runs(free)
            if length * SPACING_PX >= min_length_px]


def biased_normals(contour: Contour) -> np.ndarray:
    """Samples (N,) whose normal may be biased by smoothing across a nearby corner.

    A smoothed normal is unbiased where the contour turns alike on both sides of it (a
    straight side, a circle, any slowly changing curvature); beside a corner one side turns
    and the other does not. A sample is biased where the normal turns by more than
    :data:`BIAS_LIMIT_RAD` more over the :data:`BIAS_REACH_PX` on one side than over those on
    the other.
    """
    angles = np.unwrap(np.arctan2(contour.normals[:, 1], contour.normals[:, 0]))
    count = len(angles)
    reach = min(max(1, int(np.ceil(BIAS_REACH_PX / SPACING_PX))), count // 2)
    one_turn = angles[-1] + np.angle(np.exp(1j * (angles[0] - angles[-1]))) - angles[0]
    index = np.arange(count)
    ahead = np.where(index + reach < count, angles[(index + reach) % count],
                     angles[(index + reach) % count] + one_turn)
    behind = np.where(index - reach >= 0, angles[index - reach],
                      angles[index - reach] - one_turn)
    return np.abs((ahead - angles) - (angles - behind)) > BIAS_LIMIT_RAD


def _runs(good: np.ndarray) -> list[tuple[int, int]]:
    """(start, length) of each maximal run of True in the circular ``good`` (N,), which
    holds at least one False."""
    count = len(good)
    first_bad = int(np.argmin(good))
    rolled = np.roll(good, -first_bad)
    edges = np.diff(np.concatenate([[0], rolled.astype(np.int8), [0]]))
    return [(int((s + first_bad) % count), int(e - s)) for s, e in
            zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True)]


def _grown_ends(good: np.ndarray, contour: Contour, reach: int) -> np.ndarray:
    """``good`` (N,) with each run's ends grown (see :func:`find_regions`)."""
    count = len(good)
    normals = contour.fine_normals
    least_cosine = np.cos(END_TURN_RAD)
    grown = good.copy()
    for start, length in _runs(good):
        inside = min(reach, length // 2)
        for edge, step in ((start, -1), (start + length - 1, 1)):
            reference = normals[(edge - step * inside) % count]
            for k in range(1, reach + 1):
                index = (edge + step * k) % count
                if contour.on_border[index] or normals[index] @ reference < least_cosine:
                    break
                grown[index] = True
    return grown


def window_starts(region: Region, window: int, closed_loop: bool, pitch: int | None = None
                  ) -> list[int]:
    """Start offsets of windows inside a region.

    Windows tile the region every ``pitch`` samples (default: one window) symmetrically
    about its centre, one of them centred on it (the spot symmetric objects are best grasped
    at); two more sit flush with the region's ends when the tiling leaves at least half a
    pitch there. A closed loop is tiled all round.
    """
    pitch = pitch or window
    if closed_loop:
        return list(range(0, region.length - pitch // 2, pitch))
    middle = (region.length - window) // 2
    reach = middle // pitch
    offsets = [middle + k * pitch for k in range(-reach, reach + 1)]
    for end in (0, region.length - window):
        if all(abs(end - offset) >= pitch // 2 for offset in offsets):
            offsets.append(end)
    return sorted(offsets)


def _turning_ranges(contour: Contour, window: int) -> np.ndarray:
    """Range of normal angles (rad) inside the window starting at every contour index."""
    angles = np.unwrap(np.arctan2(contour.normals[:, 1], contour.normals[:, 0]))
    step_back_to_start = np.angle(np.exp(1j * (angles[0] - angles[-1])))
    one_turn = angles[-1] + step_back_to_start - angles[0]
    extended = np.concatenate([angles, angles[:window] + one_turn])
    views = np.lib.stride_tricks.sliding_window_view(extended, window)[:len(angles)]
    return views.max(axis=1) - views.min(axis=1)


def build_windows(contours: list[Contour], regions: list[Region], window_px: float,
                  contact_px: float | None = None, pitch_px: float | None = None) -> Windows:
    """Cut regions into windows of ``window_px`` samples, every ``pitch_px`` (default: one
    window), and sample the middle ``contact_px`` of each (default: all of it; the first and
    last samples at least ``contact_px`` apart).

    The contacts: a rounded fingertip aimed at a window's middle touches a straight stretch
    within the positioning tolerance plus ``r sin(cone half-angle)`` of its aim (r the tip
    radius; the contact slides round the tip as the closing direction tilts in the cone),
    less than the finger's half-width. The window's length keeps the whole finger, with its
    tolerance, on the region; the contact points (``points``/``normals``, ``turning``) span
    the middle ``contact_px``. ``start``/``length`` locate the whole window.
    """
    window = max(2, int(np.ceil(window_px)))
    contact = window if contact_px is None else max(2, min(window, int(np.ceil(contact_px)) + 1))
    pitch = None if pitch_px is None else max(1, int(round(pitch_px)))
    picks = ((window - contact) // 2
             + np.linspace(0, contact - 1, SAMPLES_PER_WINDOW).round().astype(int))
    ranges = {}
    indices, owner, starts = [], [], []
    for region in regions:
        contour = contours[region.contour]
        count = len(contour.points)
        if region.contour not in ranges:
            ranges[region.contour] = _turning_ranges(contour, contact)
        for offset in window_starts(region, window, region.length == count, pitch):
            indices.append((region.start + offset + picks) % count)
            starts.append((region.start + offset) % count)
            owner.append(region.contour)
    count = len(indices)
    indices = np.asarray(indices, int).reshape(count, SAMPLES_PER_WINDOW)
    owner = np.asarray(owner, int)
    points = np.zeros((count, SAMPLES_PER_WINDOW, 2))
    normals = np.zeros((count, SAMPLES_PER_WINDOW, 2))
    turning = np.zeros(count)
    for index in np.unique(owner):
        rows = owner == index
        points[rows] = contours[index].points[indices[rows]]
        normals[rows] = contours[index].normals[indices[rows]]
        turning[rows] = ranges[index][indices[rows, 0]]
    return Windows(points=points, normals=normals, turning=turning, contour=owner,
                   start=np.asarray(starts, int), length=np.full(count, window, int),
                   contour_lengths=np.asarray([len(c.points) for c in contours], int))
