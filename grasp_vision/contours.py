"""Object contours with sub-pixel positions, normals and curvature.

Conventions: points are (u, v) in full-resolution pixels, resampled every
:data:`SPACING_PX` of arc length. Outer contours run with positive shoelace area in (u, v)
and hole contours with negative area, so that for every contour the material lies on the
side of ``normal = (-t_v, t_u)`` (t the unit tangent): normals point into the material, as a
finger's force does. Curvature is signed, in 1/px, positive where the material is convex.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from grasp_vision.segmentation import Segmentation, to_float_channels

SPACING_PX = 1.0
POSITION_SIGMA_PX = 1.5
FINE_SIGMA_PX = 2.0  # scale of the fine normals (px): region ends, normals beside corners
NORMAL_SWITCH_RAD = 0.035  # fine and coarse normals differing by more: the fine one is used
_REFINE_REACH_PX = 5.0
_REFINE_STEP_PX = 0.5
_BORDER_PX = 1.5


@dataclass
class Contour:
    """One closed contour of an object; arrays are indexed by arc-length sample."""

    kind: str  # 'outer' or 'hole'
    points: np.ndarray  # (N, 2) sub-pixel boundary points (u, v), px
    normals: np.ndarray  # (N, 2) unit normals into the material (see build_contour)
    curvature: np.ndarray  # (N,) signed curvature, 1/px
    on_border: np.ndarray  # (N,) True where the contour follows the image border
    fine_normals: np.ndarray  # (N, 2) normals at the fine scale FINE_SIGMA_PX

    @property
    def length_px(self) -> float:
        return len(self.points) * SPACING_PX


def signed_area(points: np.ndarray) -> float:
    """Shoelace area of a closed polygon (N, 2) in (u, v) coordinates."""
    u, v = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(u, np.roll(v, -1)) - np.dot(np.roll(u, -1), v))


def resample_closed(points: np.ndarray, spacing: float = SPACING_PX) -> np.ndarray:
    """Resample a closed polyline (N, 2) at equal arc-length steps of about ``spacing``."""
    closed = np.vstack([points, points[:1]])
    steps = np.hypot(*np.diff(closed, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    count = max(8, int(round(arc[-1] / spacing)))
    targets = np.linspace(0.0, arc[-1], count, endpoint=False)
    return np.column_stack([np.interp(targets, arc, closed[:, 0]),
                            np.interp(targets, arc, closed[:, 1])])


def smooth_closed(values: np.ndarray, sigma: float, derivatives: int = 2,
                  position_sigma: float | None = None) -> tuple[np.ndarray, ...]:
    """Gaussian smoothing of a periodic signal (N, D) and its first ``derivatives``.

    Returns the signal smoothed at ``position_sigma`` (default ``sigma``), then its
    derivatives per sample smoothed at ``hypot(position_sigma, sigma)`` -- the derivatives of
    the smoothed signal at scale ``sigma`` when ``position_sigma`` is given. Done exactly in
    the Fourier domain (no kernel truncation, so a constant offset leaks nothing into the
    derivatives) from one forward transform.
    """
    count = len(values)
    spectrum = np.fft.rfft(values, axis=0)
    omega = 2.0 * np.pi * np.fft.rfftfreq(count)[:, None]
    own = sigma if position_sigma is None else position_sigma
    total = sigma if position_sigma is None else float(np.hypot(position_sigma, sigma))
    gain = np.exp(-0.5 * (total * omega) ** 2)
    results = [np.fft.irfft(spectrum * np.exp(-0.5 * (own * omega) ** 2), count, axis=0)]
    factor = 1j * omega
    if count % 2 == 0:
        factor[-1] = 0.0
    for order in range(1, derivatives + 1):
        results.append(np.fft.irfft(spectrum * gain * factor ** order, count, axis=0))
    return tuple(results)


def _normals_curvature(first: np.ndarray, second: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    du, dv = first[:, 0], first[:, 1]
    speed = np.maximum(np.hypot(du, dv), 1e-9)
    normals = np.column_stack([-dv, du]) / speed[:, None]
    curvature = (du * second[:, 1] - dv * second[:, 0]) / speed ** 3
    return normals, curvature


def differential_geometry(points: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Normals (N, 2) and signed curvature (N,) of a closed, evenly sampled contour.

    Derivatives are Gaussian derivatives at scale ``sigma`` samples (wrap-around), which
    suppresses the pixel staircase while keeping features larger than the scale.
    """
    _, first, second = smooth_closed(points, sigma)
    return _normals_curvature(first, second)


def _unit_normals(first: np.ndarray) -> np.ndarray:
    """Unit normals (N, 2) into the material from first derivatives (N, 2)."""
    normals = np.column_stack([-first[:, 1], first[:, 0]])
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-9)


def bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Sample an (H, W, C) image at points (N, K, 2) by bilinear interpolation -> (N, K, C).

    The result keeps the image's dtype (uint8 samples are rounded to whole levels).
    """
    maps = uv.astype(np.float32)
    sampled = cv2.remap(image, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
    return sampled.reshape(uv.shape[:-1] + (image.shape[2],))


def refine_subpixel(points: np.ndarray, normals: np.ndarray, segmentation: Segmentation,
                    object_index: int, fixed: np.ndarray | None = None) -> np.ndarray:
    """Move each point along its normal to where the pixel is half table, half object;
    points flagged in ``fixed`` (N,) stay put (the contour following the image border: there
    is no edge to find, and a move would take them off the border).

    Along each normal the coverage ``alpha`` of a pixel is the projection of its colour
    between the table colour just outside (measured locally, so a shadow at the edge does not
    bias it) and the object's colour (its median from the segmentation, under the table's
    illumination). The boundary is the outermost ``alpha = 0.5`` crossing (from table to
    object, going inwards) within +-_REFINE_REACH_PX of the initial point (more on a coarse
    working grid): dark relief or print inside an object's face makes crossings further in,
    and the mask may have followed them. Points without a crossing stay put.
    """
    reach = max(_REFINE_REACH_PX, 0.75 * segmentation.scale + 2.0)  # coarse grid's error
    offsets = np.arange(-reach, reach + 1e-9, _REFINE_STEP_PX)
    samples = points[:, None, :] + offsets[None, :, None] * normals[:, None, :]
    colour = to_float_channels(bilinear(segmentation.blurred, samples))
    material = segmentation.table.intensity_at(points, segmentation.object_log_ratio[object_index])
    outside = colour[:, :2].mean(axis=1)
    contrast = material - outside
    offset = np.einsum('nc,nc->n', outside, contrast)
    alpha = (np.einsum('nkc,nc->nk', colour, contrast) - offset[:, None]) / np.maximum(
        np.einsum('nc,nc->n', contrast, contrast), 1e-6)[:, None]
    above = alpha >= 0.5
    crossing = above[:, 1:] & ~above[:, :-1]
    distance = np.where(crossing, offsets[:-1] + _REFINE_STEP_PX / 2, np.inf)
    best = np.argmin(distance, axis=1)  # the outermost: relief inside an object is no edge
    rows = np.arange(len(points))
    found = np.isfinite(distance[rows, best])
    a0, a1 = alpha[rows, best], alpha[rows, best + 1]
    fraction = np.clip((0.5 - a0) / np.where(np.abs(a1 - a0) > 1e-9, a1 - a0, 1.0), 0.0, 1.0)
    shift = offsets[best] + fraction * _REFINE_STEP_PX
    if fixed is not None:
        found &= ~fixed
    return points + np.where(found, shift, 0.0)[:, None] * normals


def _grow(flags: np.ndarray, reach: int) -> np.ndarray:
    """Circularly dilate a boolean array by ``reach`` samples."""
    if reach <= 0 or not flags.any():
        return flags
    kernel = np.ones(2 * reach + 1)
    padded = np.concatenate([flags[-reach:], flags, flags[:reach]]).astype(float)
    return np.convolve(padded, kernel, mode='valid') > 0


def build_contour(raw: np.ndarray, kind: str, segmentation: Segmentation, object_index: int,
                  sigma_px: float) -> Contour | None:
    """Orient, resample, refine and differentiate one raw contour (full-res px).

    Normals and curvature are taken at ``sigma_px``, except the normals where those at the fine
    scale :data:`FINE_SIGMA_PX` differ by more than :data:`NORMAL_SWITCH_RAD`: there the
    coarse scale reaches across a corner (a straight side's normal turns towards it up to two
    scales away), and the fine one is nearer the side's.
    """
    if len(raw) < 4:
        return None
    area = signed_area(raw)
    if (kind == 'outer') != (area > 0):
        raw = raw[::-1]
    points = resample_closed(raw)
    if len(points) < 4 * sigma_px:
        return None
    _, first = smooth_closed(points, sigma_px, derivatives=1)
    speed = np.maximum(np.hypot(first[:, 0], first[:, 1]), 1e-9)[:, None]
    height, width = segmentation.blurred.shape[:2]
    if object_index not in segmentation.uncoloured:  # an outline found by height: no colour edge
        points = refine_subpixel(points, np.column_stack([-first[:, 1], first[:, 0]]) / speed,
                                 segmentation, object_index, _on_border(points, width, height))
    points, first, second = smooth_closed(resample_closed(points), sigma_px,
                                          position_sigma=POSITION_SIGMA_PX)
    normals, curvature = _normals_curvature(first, second)
    fine = _unit_normals(smooth_closed(points, FINE_SIGMA_PX, derivatives=1)[1])
    biased = (normals * fine).sum(axis=1) < np.cos(NORMAL_SWITCH_RAD)
    border = _grow(_on_border(points, width, height), int(np.ceil(2 * sigma_px)))
    return Contour(kind, points, np.where(biased[:, None], fine, normals), curvature, border,
                   fine)


def _on_border(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Points (N, 2) within :data:`_BORDER_PX` of the image's border."""
    u, v = points[:, 0], points[:, 1]
    return ((u < _BORDER_PX) | (v < _BORDER_PX) | (u > width - 1 - _BORDER_PX)
            | (v > height - 1 - _BORDER_PX))


def object_contours(segmentation: Segmentation, object_index: int, sigma_px: float,
                    min_hole_area_px: float) -> list[Contour]:
    """Outer contour first, then holes of at least ``min_hole_area_px``, for object k-1."""
    # The object's box and a pixel round it (where the image has one): the same contours as
    # in the whole image, found in a crop.
    x, y, w, h = segmentation.boxes[object_index]
    x0, y0 = max(int(x) - 1, 0), max(int(y) - 1, 0)
    crop = segmentation.labels[y0:y + h + 1, x0:x + w + 1]
    mask = (crop == object_index + 1).astype(np.uint8)
    found, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE,
                                        offset=(x0, y0))
    if hierarchy is None:
        return []
    scale = segmentation.scale
    result: list[Contour] = []
    order = sorted(range(len(found)), key=lambda i: hierarchy[0][i][3] != -1)
    for index in order:
        kind = 'outer' if hierarchy[0][index][3] == -1 else 'hole'
        raw = found[index].reshape(-1, 2).astype(np.float64)
        if kind == 'hole' and abs(signed_area(raw)) * scale * scale < min_hole_area_px:
            continue
        raw = (raw + 0.5) * scale - 0.5
        contour = build_contour(raw, kind, segmentation, object_index, sigma_px)
        if contour is not None:
            result.append(contour)
    return result
