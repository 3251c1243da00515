"""Grasp regions by the finger adaptation criterion (paper A, section 2.1).

A grasp region is a stretch of contour whose curvature magnitude stays below the threshold
and that is at least one finger width plus the positioning tolerance on both sides long, and
that does not follow the image border. Long regions are cut into *windows* of exactly that
minimal length that tile the region (the last one flush with its end): a window is what one finger is given, and the triplet
search (:mod:`grasp_vision.triplets`) combines windows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_vision.contours import Contour

SAMPLES_PER_WINDOW = 5


@dataclass(frozen=True)
class Region:
    """A maximal run of contour samples satisfying the criterion: [start, start + length)."""

    contour: int
    start: int
    length: int


@dataclass
class Windows:
    """Candidate finger windows of one object, as parallel arrays over R windows.

    ``points``/``normals`` (R, S, 2) are S samples evenly spread from the window's start to its
    end (contour order); ``turning`` (R,) is the range of normal angles inside the window
    (rad); ``contour``/``start``/``length`` (R,) locate it (samples, wrap-around).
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
                 min_length_px: float) -> list[Region]:
    """Maximal runs of |curvature| < limit off the image border, at least min_length long."""
    good = (np.abs(contour.curvature) < curvature_limit_px) & ~contour.on_border
    count = len(good)
    if good.all():
        return [Region(contour_index, 0, count)]
    if not good.any():
        return []
    first_bad = int(np.argmin(good))
    rolled = np.roll(good, -first_bad)
    edges = np.diff(np.concatenate([[0], rolled.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [Region(contour_index, int((s + first_bad) % count), int(e - s))
            for s, e in zip(starts, ends) if e - s >= min_length_px]


def window_starts(region: Region, window: int, closed_loop: bool) -> list[int]:
    """Start offsets of windows tiling a region, the last one flush with the region's end."""
    stride = window
    if closed_loop:
        return list(range(0, region.length - window // 2, stride))
    last = region.length - window
    offsets = list(range(0, last + 1, stride))
    if offsets[-1] != last:
        offsets.append(last)
    return offsets


def build_windows(contours: list[Contour], regions: list[Region], window_px: float) -> Windows:
    """Cut regions into windows of ``window_px`` samples and sample each window."""
    window = max(2, int(np.ceil(window_px)))
    points, normals, turning, owner, starts = [], [], [], [], []
    for region in regions:
        contour = contours[region.contour]
        count = len(contour.points)
        closed_loop = region.length == count
        for offset in window_starts(region, window, closed_loop):
            index = (region.start + offset + np.arange(window)) % count
            picks = index[np.linspace(0, window - 1, SAMPLES_PER_WINDOW).round().astype(int)]
            angles = np.unwrap(np.arctan2(contour.normals[index, 1], contour.normals[index, 0]))
            points.append(contour.points[picks])
            normals.append(contour.normals[picks])
            turning.append(float(angles.max() - angles.min()))
            owner.append(region.contour)
            starts.append(int(index[0]))
    count = len(turning)
    return Windows(
        points=np.asarray(points, float).reshape(count, SAMPLES_PER_WINDOW, 2),
        normals=np.asarray(normals, float).reshape(count, SAMPLES_PER_WINDOW, 2),
        turning=np.asarray(turning, float), contour=np.asarray(owner, int),
        start=np.asarray(starts, int), length=np.full(count, window, int),
        contour_lengths=np.asarray([len(c.points) for c in contours], int))
