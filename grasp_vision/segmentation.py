"""Segmentation of unknown objects against the table in colour or grey images.

Model: the table is smooth in log intensity (a quadratic surface per channel absorbs the
illumination gradient), fitted robustly to the pixels that look like table. A pixel belongs
to an object when its log-ratio to the table model ``r = log(I) - log(T)`` is far from the
*shadow segment* {s (1, ..., 1) : log(1 - shadow_max_darkening) <= s <= 0}: a uniform
darkening of the table up to that fraction is shadow; anything brighter, darker or of another
colour is material, hue differences weighing :data:`CHROMA_WEIGHT` times more than brightness
differences. Texture and noise are averaged out by a Gaussian pre-blur, a log offset keeps
dark-channel noise from dominating, and the threshold rises above the contrast parameter on
tables whose own texture reaches further (see :func:`table_spread`).

Light that falls off unevenly (a lamp's pool, vignetting, a cloth's folds) is more than a
quadratic can follow: on request (``mesh_cells``, the detector's ``background_mesh_cells``) a
locally adaptive brightness correction (:func:`local_brightness`, a mesh of robust per-cell
table levels, objects masked out) is subtracted from the log-ratio before the objects are
thresholded. It assumes that objects cover less than half of the frame around any cell (a
5 x 5 block of cells); an object that fills such a block would be taken for light.

Thresholding is by hysteresis (:func:`hysteresis`): an object is a connected region above
``HYSTERESIS_FRACTION`` of the threshold (never below the contrast parameter) that holds a
seed above the full threshold or is as large as the smallest object, so that an object's
dimmer parts (relief, wear, a highlight's rim) stay with it, and a dim object whole, while
the table's texture, broken into specks, never makes an object. Objects that touch
are cut apart where the region has a waist that is also a dim seam
(:func:`split_touching`).

Segmentation runs on a working image at most :data:`WORK_SIZE_PX` pixels wide (area
averaging by a whole factor: a 640 x 480 frame at half resolution, a photograph up to 400 px
wide at full resolution, where its small objects' rims are a few pixels wide); contours are
brought back to full resolution and refined there to sub-pixel accuracy by
:mod:`grasp_vision.contours`. Images are (H, W, C) colour in any channel order or (H, W)
grey, uint8 or uint16.
"""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import cv2
import numpy as np

PRE_BLUR_SIGMA_PX = 1.0
WORK_SIZE_PX = 400
_FIT_SIZE_PX = 40
LOG_OFFSET = 8.0
_COLOUR_SUBSAMPLE = 4
_BIMODAL_EFFECTIVENESS = 0.6
CHROMA_WEIGHT = 4.0
_MESH_CELL_PX = 8  # statistics per cell on at most this many area-averaged pixels a side
_MESH_MIN_TABLE = 0.25  # a cell whose table share is smaller takes its neighbours' level
_MESH_CLIP_SIGMAS = 2.5
HYSTERESIS_FRACTION = 0.5
NECK_RATIO = 0.5  # a waist narrower than this share of both sides' inscribed radius splits
SEAM_DIMMING = 0.8  # ... when the waist is also this much dimmer than both sides
_MIN_SPLIT_RADIUS_PX = 3.0
_MAX_SPLIT_ROUNDS = 4


@dataclass(frozen=True)
class TableModel:
    """Quadratic log-intensity table model; coordinates normalised by the full image size."""

    coefficients: np.ndarray  # (6, C)
    width: int
    height: int

    def log_at(self, uv: np.ndarray) -> np.ndarray:
        """Table log intensity at full-resolution points (..., 2) -> (..., C)."""
        uv = np.asarray(uv, dtype=np.float64)
        u = (uv[..., 0] + 0.5) / self.width - 0.5
        v = (uv[..., 1] + 0.5) / self.height - 0.5
        return _design(u, v) @ self.coefficients

    def intensity_at(self, uv: np.ndarray, log_ratio: np.ndarray | float = 0.0) -> np.ndarray:
        """Intensity (0..255 scale) of a surface with ``log_ratio`` to the table at uv."""
        return np.exp(self.log_at(uv) + log_ratio) - LOG_OFFSET


@dataclass
class Segmentation:
    """Labelled objects of one image.

    ``labels`` is int32 on the working grid (0 = table, k = object k, 1-based) and
    ``scale`` the full-resolution pixels per working pixel. ``blurred`` is the pre-blurred
    full-resolution (H, W, C) image (input dtype) used for sub-pixel refinement;
    ``object_log_ratio`` holds each object's median log-ratio to the table,
    ``areas_px`` its full-resolution area and ``boxes`` (count, 4) its bounding box on the
    working grid (x, y, width, height; int). ``uncoloured`` holds the (0-based) objects found
    otherwise than by colour (by height, :func:`with_objects`), whose outlines are not
    refined on colour edges.
    """

    labels: np.ndarray
    scale: float
    blurred: np.ndarray
    table: TableModel
    object_log_ratio: list[np.ndarray]
    areas_px: list[float]
    boxes: np.ndarray
    uncoloured: frozenset[int] = frozenset()

    @property
    def count(self) -> int:
        return len(self.areas_px)


def _native_channels(image: np.ndarray) -> np.ndarray:
    """(H, W) or (H, W, C) image as (H, W, C) with at most 3 channels, dtype unchanged."""
    array = np.asarray(image)
    if array.ndim == 2:
        array = array[..., None]
    if array.ndim != 3 or array.shape[2] not in (1, 3, 4):
        raise ValueError(f'expected a (H, W), (H, W, 3) or (H, W, 4) image, got {array.shape}')
    if array.dtype not in (np.uint8, np.uint16):
        raise ValueError(f'expected a uint8 or uint16 image, got {array.dtype}')
    return np.ascontiguousarray(array[..., :3]) if array.shape[2] == 4 else array


def to_float_channels(array: np.ndarray) -> np.ndarray:
    """A (..., C) uint8/uint16 array to float32 on a 0..255 scale."""
    if array.dtype == np.uint16:
        return array.astype(np.float32) * np.float32(255.0 / 65535.0)
    return array.astype(np.float32)


def _design(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=-1)


def _as_channels(image: np.ndarray, channels: int) -> np.ndarray:
    return image.reshape(image.shape[0], image.shape[1], channels)


def fit_table(log_image: np.ndarray, full_size: tuple[int, int],
              iterations: int = 3) -> TableModel:
    """Robust quadratic table model of a (h, w, C) log image of a full_size=(W, H) frame.

    Fitted on a coarse grid: starting from the pixels near the median colour, each round
    refits by least squares to the pixels within 3 sigmas of the current model (sigma from
    the mean absolute residual of the current inliers).
    """
    height, width, channels = log_image.shape
    factor = _FIT_SIZE_PX / max(height, width)
    sw, sh = max(4, round(width * factor)), max(4, round(height * factor))
    small = _as_channels(cv2.resize(log_image, (sw, sh), interpolation=cv2.INTER_AREA),
                         channels).reshape(-1, channels).astype(np.float64)
    vv, uu = np.mgrid[0:sh, 0:sw]
    design = _design((uu.ravel() + 0.5) / sw - 0.5, (vv.ravel() + 0.5) / sh - 0.5)
    distance = np.abs(small - np.median(small, axis=0)).max(axis=1)
    inliers = distance <= max(np.median(distance), 1e-3)
    coefficients = np.zeros((design.shape[1], channels))
    for _ in range(iterations):
        chosen = design[inliers]
        coefficients = np.linalg.solve(chosen.T @ chosen + 1e-9 * np.eye(design.shape[1]),
                                       chosen.T @ small[inliers])
        residual = np.abs(small - design @ coefficients).max(axis=1)
        spread = 1.2533 * residual[inliers].mean() + 1e-3  # sigma from the mean |residual|
        updated = residual < max(3.0 * spread, 0.05)
        if updated.sum() < design.shape[1] * 4:
            break
        inliers = updated
    return TableModel(coefficients, full_size[0], full_size[1])


def _table_image(table: TableModel, width: int, height: int) -> np.ndarray:
    """The table model over a (height, width) grid covering the frame, float32 (h, w, C).

    Evaluated on a grid of at most :data:`_FIT_SIZE_PX` * 2 and resized (the model is a
    smooth quadratic, so bilinear interpolation loses nothing that matters).
    """
    scale = min(1.0, 2 * _FIT_SIZE_PX / max(width, height))
    gw, gh = max(2, round(width * scale)), max(2, round(height * scale))
    c = table.coefficients.astype(np.float32)
    u = ((np.arange(gw, dtype=np.float32) + 0.5) / gw - 0.5)[:, None]
    v = ((np.arange(gh, dtype=np.float32) + 0.5) / gh - 0.5)[:, None, None]
    grid = (c[0] + c[1] * u + c[3] * u * u)[None] + v * (c[2] + c[4] * u)[None] + v * v * c[5]
    if (gw, gh) == (width, height):
        return grid
    return _as_channels(cv2.resize(grid, (width, height), interpolation=cv2.INTER_LINEAR),
                        c.shape[1])


def object_distance(log_ratio: np.ndarray, shadow_max_darkening: float) -> np.ndarray:
    """Squared distance (h, w) of each log-ratio vector from the shadow segment, per channel.

    The colour (chroma) part counts :data:`CHROMA_WEIGHT` times the brightness part: wood
    grain, texture and shadows mostly change brightness, a different material changes hue.
    """
    channels = log_ratio.shape[2]
    mean = np.full((1, channels), 1.0 / channels, np.float32)
    brightness = cv2.transform(log_ratio, mean)
    mean_square = cv2.transform(log_ratio * log_ratio, mean)
    chroma_sq = mean_square - brightness * brightness
    floor = np.float32(np.log(max(1.0 - shadow_max_darkening, 1e-6)))
    excess = np.maximum(np.maximum(brightness, floor - brightness), 0.0)
    return np.maximum(CHROMA_WEIGHT * chroma_sq + excess * excess, 0.0).reshape(
        log_ratio.shape[:2])


@functools.lru_cache(maxsize=2)
def _log_table(dtype: np.dtype) -> np.ndarray:
    """log(intensity + LOG_OFFSET) for every value of an 8- or 16-bit dtype, float32."""
    levels = np.arange(np.iinfo(dtype).max + 1)
    return np.log(to_float_channels(levels.astype(dtype)) + np.float32(LOG_OFFSET))


def table_spread(distance: np.ndarray) -> float:
    """Distance that the table's own texture and noise stay below.

    ``distance`` holds squared distances. When they split clearly into two classes (Otsu's
    threshold with an effectiveness of at least :data:`_BIMODAL_EFFECTIVENESS`), the lower
    class is the table and the result is its 99.5th percentile widened by a quarter (texture
    peaks the subsample missed). Otherwise most pixels are table and the result is their
    median plus 8 robust sigmas.
    """
    sample = np.sqrt(distance[::3, ::3].ravel())
    rank = int(0.999 * (len(sample) - 1))
    top = float(np.partition(sample, rank)[rank])
    bins = 128
    edges = np.linspace(0.0, top + 1e-6, bins + 1)
    counts = np.bincount(np.minimum((sample * (bins / (top + 1e-6))).astype(np.intp), bins),
                         minlength=bins + 1)[:bins]
    centres = 0.5 * (edges[:-1] + edges[1:])
    weight = np.cumsum(counts).astype(float)
    moment = np.cumsum(counts * centres)
    total, mean = weight[-1], moment[-1] / weight[-1]
    with np.errstate(divide='ignore', invalid='ignore'):
        between = (mean * weight - moment) ** 2 / (weight * (total - weight))
    between = np.nan_to_num(between[:-1], nan=0.0, posinf=0.0)
    best = int(np.argmax(between))
    if between[best] > 0 and between[best] >= _BIMODAL_EFFECTIVENESS * float(sample.var()):
        return 1.25 * float(np.percentile(sample[sample <= edges[best + 1]], 99.5))
    median = float(np.median(sample))
    return median + 8.0 * 1.4826 * float(np.median(np.abs(sample - median)))


def _cell_levels(brightness: np.ndarray, valid: np.ndarray, size: int, min_share: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per cell of ``size`` px: sigma-clipped median of the valid brightness, and whether
    the cell had at least ``min_share`` of valid pixels (and at least 4)."""
    height, width = brightness.shape
    rows, cols = -(-height // size), -(-width // size)
    padded = np.full((rows * size, cols * size), np.nan, np.float32)
    padded[:height, :width] = np.where(valid, brightness, np.nan)
    values = padded.reshape(rows, size, cols, size).transpose(0, 2, 1, 3).reshape(
        rows, cols, size * size)
    inside = np.zeros((rows * size, cols * size), bool)
    inside[:height, :width] = True
    cell_area = inside.reshape(rows, size, cols, size).sum(axis=(1, 3))
    count = np.count_nonzero(~np.isnan(values), axis=2)
    known = (count >= np.maximum(4.0, min_share * cell_area))
    values = values[known]  # (K, size * size)
    level = _row_medians(values)
    for _ in range(3):
        deviation = np.abs(values - level[:, None])
        sigma = 1.4826 * _row_medians(deviation) + 1e-3
        with np.errstate(invalid='ignore'):
            clipped = np.where(deviation < _MESH_CLIP_SIGMAS * sigma[:, None], values, np.nan)
        level = np.where(np.count_nonzero(~np.isnan(clipped), axis=1) >= 4,
                         _row_medians(clipped), level)
    levels = np.zeros((rows, cols), np.float32)
    levels[known] = level
    return levels, known


def _row_medians(values: np.ndarray) -> np.ndarray:
    """Median of each row of a 2-D array, ignoring NaNs (rows with no number give NaN); one
    sort for all rows, where ``np.nanmedian`` on rows holding NaNs goes row by row."""
    ordered = np.sort(values, axis=1)  # NaNs last
    count = np.count_nonzero(~np.isnan(values), axis=1)
    rows = np.arange(len(values))
    low = ordered[rows, np.maximum(count - 1, 0) // 2]
    high = ordered[rows, np.maximum(count, 1) // 2]
    return np.where(count > 0, 0.5 * (low + high), np.nan)


def _fill_unknown(levels: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Unknown cells take the mean of their known neighbours, growing ring by ring."""
    if not known.any():
        return np.zeros_like(levels)
    levels, weight = np.where(known, levels, 0.0).astype(np.float32), known.astype(np.float32)
    while not weight.all():
        total = cv2.blur(levels * weight, (3, 3), borderType=cv2.BORDER_REPLICATE)
        count = cv2.blur(weight, (3, 3), borderType=cv2.BORDER_REPLICATE)
        new = (count > 0) & (weight == 0)
        levels[new], weight[new] = total[new] / count[new], 1.0
    return levels


def _mesh_median(levels: np.ndarray, size: int) -> np.ndarray:
    size = min(size, 2 * ((min(levels.shape) - 1) // 2) + 1)
    return cv2.medianBlur(levels, size) if size >= 3 else levels


def local_brightness(log_ratio: np.ndarray, contrast_threshold: float,
                     shadow_max_darkening: float, cells: int) -> np.ndarray:
    """Brightness correction (h, w) of the table beyond the quadratic model, float32.

    A mesh of ``cells`` cells along the longer side (at least 3), each cell's statistics taken on
    :data:`_MESH_CELL_PX` x :data:`_MESH_CELL_PX` area-averaged pixels. First pass: each
    cell's sigma-clipped median brightness (mean log-ratio over channels), then a 5 x 5
    median over the mesh, so that a cell an object fills takes its surroundings' level.
    Second pass: the objects that this first correction reveals (grown by 2 px) are masked
    out, each cell's level is taken again from the table pixels alone (cells with less than
    :data:`_MESH_MIN_TABLE` of table take their neighbours' level), then a 3 x 3 median. The
    mesh is interpolated bilinearly. Only brightness is corrected: the table's colour stays
    the quadratic's, so an object of another hue is never taken for light.
    """
    height, width = log_ratio.shape[:2]
    channels = log_ratio.shape[2]
    brightness = cv2.transform(log_ratio, np.full((1, channels), 1.0 / channels, np.float32))
    brightness = brightness.reshape(height, width)
    cells = max(3, int(cells))
    factor = min(1.0, cells * _MESH_CELL_PX / max(width, height))
    small_size = (max(1, round(width * factor)), max(1, round(height * factor)))
    small = cv2.resize(brightness, small_size, interpolation=cv2.INTER_AREA)
    size = max(2, round(max(small_size) / cells))
    first, _ = _cell_levels(small, np.ones(small.shape, bool), size, 0.0)
    correction = _mesh_image(_mesh_median(first, 5), size, small_size, (width, height))
    revealed = object_distance(log_ratio - correction[..., None], shadow_max_darkening)
    threshold = max(contrast_threshold, table_spread(revealed))
    objects = cv2.dilate((revealed > np.float32(threshold ** 2)).astype(np.uint8),
                         np.ones((5, 5), np.uint8))
    table_share = cv2.resize((objects == 0).astype(np.float32), small_size,
                             interpolation=cv2.INTER_AREA)
    second, known = _cell_levels(small, table_share > 0.999, size, _MESH_MIN_TABLE)
    return _mesh_image(_mesh_median(_fill_unknown(second, known), 3), size, small_size,
                       (width, height))


def _mesh_image(mesh: np.ndarray, size: int, small_size: tuple[int, int],
                full_size: tuple[int, int]) -> np.ndarray:
    """A mesh of cells ``size`` px wide laid from the corner of a ``small_size`` (w, h) grid
    (the last cells may reach past it), interpolated bilinearly between cell centres and
    brought to ``full_size`` (w, h)."""
    rows, cols = mesh.shape
    grid = cv2.resize(mesh, (cols * size, rows * size), interpolation=cv2.INTER_LINEAR)
    return cv2.resize(np.ascontiguousarray(grid[:small_size[1], :small_size[0]]), full_size,
                      interpolation=cv2.INTER_LINEAR)


def hysteresis(distance: np.ndarray, threshold: float, low: float,
               min_area_px: float = np.inf) -> np.ndarray:
    """uint8 object mask: the pixels above ``threshold`` (distance holds squared distances),
    opened 3 x 3, joined by the regions above ``low`` that hold such a pixel or are at least
    ``min_area_px`` large, those opened 5 x 5 first; the union is closed 3 x 3.

    The opening breaks the table's texture above ``low`` into specks: a speck beside an
    object does not join it, however far it reaches, and no speck is as large as an object.
    A dim object's whole face can lie between the two thresholds (a coin in a dark corner of
    the frame): it is kept for its size."""
    small = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    mask = cv2.morphologyEx((distance > np.float32(threshold ** 2)).astype(np.uint8),
                            cv2.MORPH_OPEN, small)
    if low < threshold:
        weak = cv2.morphologyEx((distance > np.float32(low ** 2)).astype(np.uint8),
                                cv2.MORPH_OPEN,
                                cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5)))
        found, labels, stats, _ = cv2.connectedComponentsWithStats(weak, connectivity=8)
        seeded = stats[:, cv2.CC_STAT_AREA] >= min_area_px
        seeded[np.unique(labels[mask > 0])] = True
        seeded[0] = False
        mask |= seeded[labels].astype(np.uint8)
    return cv2.morphologyEx(mask, cv2.MORPH_CLOSE, small)


def _geodesic_labels(markers: np.ndarray, mask: np.ndarray, steps: int) -> np.ndarray:
    """Grow int32 ``markers`` (0 = none) inside uint8 ``mask`` one 3 x 3 step at a time, a
    pixel reached from several labels taking the largest."""
    wide = int(markers.max(initial=0)) >= 2 ** 16  # uint16 dilates fastest
    labels = markers.astype(np.float32 if wide else np.uint16)
    kernel = np.ones((3, 3), np.uint8)
    free = (labels == 0) & (mask > 0)
    for _ in range(steps):
        if not free.any():
            break
        np.copyto(labels, cv2.dilate(labels, kernel), where=free)
        free &= labels == 0
    return labels.astype(np.int32)


def split_touching(mask: np.ndarray, distance: np.ndarray, min_area_px: float) -> np.ndarray:
    """The mask with a cut between objects that touch (the working grid's px throughout).

    A region is split where it has a waist: the set of pixels deeper inside it than ``r``
    (distance transform) falls into parts whose deepest points reach at least
    ``r / NECK_RATIO``, for some ``r``; each pixel joins its geodesically nearest part. The
    cut is kept only where it is also a seam, its median distance from the table model (the
    squared ``distance``) under ``SEAM_DIMMING`` squared times both sides' medians: two
    objects that touch show the dark line where their edges round off, while the waist of one
    object of one material (a slab's bar, a letter's stroke) is as bright as the rest.
    """
    result = mask.copy()
    changed = None  # boxes (x0, y0, x1, y1) cut in the last round; None: look at everything
    for _ in range(_MAX_SPLIT_ROUNDS):  # a cluster of several objects: one cut per round
        _, labels, stats, _ = cv2.connectedComponentsWithStats(result, connectivity=8)
        # Only regions that could hold two objects, and after a round only those meeting a
        # box cut in it: a table's texture leaves hundreds of specks (720 on a stereo pair).
        looked_at = stats[1:, cv2.CC_STAT_AREA] >= 2 * min_area_px
        if changed is not None:
            left, top, wide, tall = (stats[1:, column, None] for column in range(4))
            x0, y0, x1, y1 = np.array(changed).T
            looked_at &= ((left < x1) & (x0 < left + wide) & (top < y1)
                          & (y0 < top + tall)).any(axis=1)
        cut_boxes = []
        for index in np.flatnonzero(looked_at) + 1:
            x, y, w, h = (int(v) for v in stats[index, :4])
            crop = cv2.copyMakeBorder((labels[y:y + h, x:x + w] == index).astype(np.uint8),
                                      1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
            depth = cv2.distanceTransform(crop, cv2.DIST_L2, 5)
            cut = _waist_cut(crop, depth, cv2.copyMakeBorder(
                np.ascontiguousarray(distance[y:y + h, x:x + w]), 1, 1, 1, 1,
                cv2.BORDER_CONSTANT, value=0))
            if cut is not None:
                result[y:y + h, x:x + w][cut[1:-1, 1:-1]] = 0
                cut_boxes.append((x, y, x + w, y + h))
        if not cut_boxes:
            break
        changed = cut_boxes
    return result


def _waist_cut(crop: np.ndarray, depth: np.ndarray, distance: np.ndarray
               ) -> np.ndarray | None:
    """Boolean cut through the waists of one region that are seams, or None (see
    :func:`split_touching`); the first depth ``r`` at which the region falls into strong
    parts with at least one seam between two of them decides.

    A part's deepest pixel is a local maximum of ``depth``, and the local maxima of two
    parts are never 8-connected (adjacent local maxima are equally deep, so they would join
    the parts). So only the plateaus of local maxima at least :data:`_MIN_SPLIT_RADIUS_PX`
    deep are looked at: with fewer than two there is no cut, radii from half the second
    deepest on cannot give two strong parts, and a part's peak is that of its plateaus.
    """
    square = np.ones((3, 3), np.uint8)
    plateau = (depth >= cv2.dilate(depth, square)) & (depth >= _MIN_SPLIT_RADIUS_PX)
    count, plateaus = cv2.connectedComponents(plateau.astype(np.uint8), connectivity=8)
    if count < 3:
        return None
    rows, cols = np.nonzero(plateau)
    heights = depth[rows, cols]
    tops = np.zeros(count, np.float32)
    np.maximum.at(tops, plateaus[rows, cols], heights)
    second_top = float(np.sort(tops[1:])[-2])
    deepest = float(depth.max())
    for radius in np.arange(1.0, NECK_RATIO * second_top + 1e-9, 1.0):
        count, parts = cv2.connectedComponents((depth > radius).astype(np.uint8),
                                               connectivity=8)
        if count < 3:
            continue
        peaks = np.zeros(count, np.float32)
        np.maximum.at(peaks, parts[rows, cols], heights)
        peaks = peaks[1:]
        strong = np.flatnonzero(peaks >= max(radius / NECK_RATIO, _MIN_SPLIT_RADIUS_PX)) + 1
        if len(strong) < 2:
            continue
        markers = np.where(np.isin(parts, strong), parts, 0).astype(np.int32)
        grown = _geodesic_labels(markers, crop, int(np.ceil(deepest)) * 2 + 2)
        near = {k: cv2.dilate((grown == k).astype(np.uint8), square) > 0 for k in strong}
        cut = np.zeros(crop.shape, bool)
        for first, second in itertools.combinations(strong, 2):
            line = (near[first] & (grown == second)) | (near[second] & (grown == first))
            if not line.any():
                continue
            seam = float(np.median(distance[line]))
            sides = min(float(np.median(distance[(grown == k) & ~line])) for k in
                        (first, second))
            if seam < SEAM_DIMMING ** 2 * sides:
                cut |= line
        if cut.any():
            return cut
    return None


def segment(image: np.ndarray, contrast_threshold: float, shadow_max_darkening: float,
            min_area_px: float, mesh_cells: int = 0) -> Segmentation:
    """Label the objects of an image (see the module docstring for the model); with
    ``mesh_cells`` > 0 the table model is corrected locally by :func:`local_brightness`."""
    native = _native_channels(image)
    height, width, count = native.shape
    blurred = _as_channels(cv2.GaussianBlur(native, (5, 5), PRE_BLUR_SIGMA_PX), count)
    scale = max(1, int(np.ceil(max(width, height) / WORK_SIZE_PX)))  # integer: fast area resize
    ww, wh = max(8, round(width / scale)), max(8, round(height / scale))
    work = _as_channels(cv2.resize(blurred, (ww, wh), interpolation=cv2.INTER_AREA), count)
    table_of_logs = _log_table(work.dtype)
    log_work = (_as_channels(cv2.LUT(work, table_of_logs), count) if work.dtype == np.uint8
                else np.take(table_of_logs, work))
    table = fit_table(log_work, (width, height))
    log_ratio = log_work - _table_image(table, ww, wh)
    if mesh_cells:
        log_ratio -= local_brightness(log_ratio, contrast_threshold, shadow_max_darkening,
                                      mesh_cells)[..., None]
    distance = object_distance(log_ratio, shadow_max_darkening)
    threshold = max(contrast_threshold, table_spread(distance))
    area_scale = (width / ww) * (height / wh)
    min_area_work = min_area_px / area_scale  # the smallest object on the working grid
    mask = hysteresis(distance, threshold,
                      max(contrast_threshold, HYSTERESIS_FRACTION * threshold), min_area_work)
    mask = split_touching(mask, distance, min_area_work)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    found, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    keep = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] * area_scale >= min_area_px) + 1
    relabel = np.zeros(found, np.int32)
    relabel[keep] = np.arange(1, len(keep) + 1)
    labels = relabel[labels]
    object_log_ratio, areas = [], []
    for new_id, old_id in enumerate(keep, start=1):
        x, y, w, h = stats[old_id, :4]
        crop = (labels[y:y + h, x:x + w] == new_id).astype(np.uint8)
        inner = cv2.erode(crop, kernel, iterations=2).astype(bool)
        inside = inner if inner.any() else crop.astype(bool)
        values = log_ratio[y:y + h, x:x + w][inside][::_COLOUR_SUBSAMPLE]
        object_log_ratio.append(np.array([np.median(values[:, c]) for c in range(count)]))
        areas.append(float(stats[old_id, cv2.CC_STAT_AREA] * area_scale))
    return Segmentation(labels, width / ww, blurred, table, object_log_ratio, areas,
                        stats[keep, :4].astype(int).reshape(-1, 4))


def _cover(mask: np.ndarray, size: tuple[int, int]) -> tuple[tuple[slice, slice], np.ndarray]:
    """The share of each pixel of a working grid of ``size`` (rows, columns) that a
    full-resolution bool ``mask`` covers (area averaging), over the window of the grid that
    holds the mask's pixels (the whole grid when it is not a whole number of times
    smaller)."""
    rows, cols = size
    scale = mask.shape[0] // rows
    if scale < 1 or mask.shape != (rows * scale, cols * scale) or not mask.any():
        return (slice(0, rows), slice(0, cols)), cv2.resize(
            mask.astype(np.float32), (cols, rows), interpolation=cv2.INTER_AREA)
    u, v, w, h = cv2.boundingRect(mask.view(np.uint8))
    u0, v0 = u // scale, v // scale
    u1, v1 = -(-(u + w) // scale), -(-(v + h) // scale)
    crop = mask[v0 * scale:v1 * scale, u0 * scale:u1 * scale].astype(np.float32)
    return (slice(v0, v1), slice(u0, u1)), cv2.resize(crop, (u1 - u0, v1 - v0),
                                                      interpolation=cv2.INTER_AREA)


def with_objects(segmentation: Segmentation, objects: list[int | np.ndarray]
                 ) -> tuple[Segmentation, list[int]]:
    """The segmentation of the same image whose objects are ``objects``, in order, and the
    positions in ``objects`` of those it holds. An int is an object of ``segmentation``
    (0-based), kept as it was labelled; an array is a full-resolution (H, W) bool mask found
    otherwise (by height), taken onto the working grid where it covers at least half a
    working pixel and no kept object is, and listed in ``uncoloured``; a mask left with no
    working pixel is left out."""
    height, width = segmentation.labels.shape
    kept = [position for position, item in enumerate(objects)
            if isinstance(item, (int, np.integer))]
    lookup = np.zeros(segmentation.count + 1, np.int32)  # old label -> position + 1
    for position in kept:
        lookup[int(objects[position]) + 1] = position + 1
    labels = lookup[segmentation.labels]
    # each kept object's box on the working grid and its pixels there: a colour object's
    # are its segment's, a mask's those it was given
    found = {position: (segmentation.boxes[int(objects[position])], None) for position in kept}
    for position, item in enumerate(objects):
        if not isinstance(item, (int, np.integer)):
            window, cover = _cover(np.asarray(item, bool), (height, width))
            pixels = (cover >= 0.5) & (labels[window] == 0)
            if pixels.any():
                labels[window][pixels] = position + 1
                kept.append(position)
                u, v, w, h = cv2.boundingRect(pixels.view(np.uint8))
                found[position] = ((window[1].start + u, window[0].start + v, w, h),
                                   int(np.count_nonzero(pixels)))
    kept.sort()
    relabel = np.zeros(len(objects) + 1, np.int32)
    relabel[np.array(kept, int) + 1] = np.arange(1, len(kept) + 1)
    labels = relabel[labels]
    channels = segmentation.blurred.shape[2]
    log_ratios, areas, boxes, uncoloured = [], [], np.zeros((len(kept), 4), int), set()
    for index, position in enumerate(kept):
        boxes[index], pixels = found[position]
        item = objects[position]
        if isinstance(item, (int, np.integer)):
            log_ratios.append(segmentation.object_log_ratio[int(item)])
            areas.append(segmentation.areas_px[int(item)])
        else:
            log_ratios.append(np.zeros(channels))
            areas.append(float(pixels * segmentation.scale ** 2))
            uncoloured.add(index)
    return (Segmentation(labels, segmentation.scale, segmentation.blurred, segmentation.table,
                         log_ratios, areas, boxes, frozenset(uncoloured)), kept)
