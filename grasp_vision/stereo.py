"""Geometry from a rectified stereo pair (#10, SPEC 8), ROS-free: disparity, the table plane
and each object's height above it.

Conventions, stereo_image_proc's: both images are rectified (rows aligned, the same
intrinsics); the left camera's optical frame (REP 103: x right, y down, z forward, metres)
is the reference; the right camera's projection matrix carries ``P[0, 3] = -fx * B`` with
the baseline B > 0 (m). Pixel centres are at integer (u, v) from the top-left pixel.
Disparity ``d = u_left - u_right`` (px) is positive, and a pixel (u, v) of disparity d lies
at depth ``z = fx * B / d``, at ``x = (u - cx) z / fx``, ``y = (v - cy) z / fy``.

A plane is ``n . p + c = 0`` with n of unit length pointing towards the camera, so that
``n . p + c`` is a point's height above the plane (m, positive on the camera's side) and c
is the camera's own height above it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from grasp_vision.camera import PinholeCamera

SUBPIXEL = 16  # OpenCV's matchers give disparities in 1/16 px
MIN_TEXTURE_GREY = 1.0  # least standard deviation of grey levels in a block that is matched
RIG_TOLERANCE = 1e-3  # relative: the two cameras' intrinsics must agree this well
MIN_BASELINE_M = 1e-4
MAX_BASELINE_M = 10.0
REFITS = 4  # least-squares refits of the plane after the RANSAC
SCORED_POINTS = 2000  # points on which the RANSAC hypotheses are scored


@dataclass(frozen=True)
class StereoRig:
    """A rectified pair: the (left) camera's intrinsics and the baseline (m)."""

    camera: PinholeCamera
    baseline_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.baseline_m)
                and MIN_BASELINE_M <= self.baseline_m <= MAX_BASELINE_M):
            raise ValueError(f'the stereo baseline must be within {MIN_BASELINE_M:g}..'
                             f'{MAX_BASELINE_M:g} m, got {self.baseline_m:g} m')

    @classmethod
    def from_projections(cls, left: np.ndarray | list[float], right: np.ndarray | list[float]
                         ) -> StereoRig:
        """From the two cameras' row-major 3x4 projection matrices (``CameraInfo.p``):
        the same fx, fy, cx, cy (within :data:`RIG_TOLERANCE`), and the baseline
        ``-(P_right[0, 3] - P_left[0, 3]) / fx``, which must be positive (ValueError
        otherwise, saying what is wrong)."""
        matrices = []
        for name, p in (('left', left), ('right', right)):
            p = np.asarray(p, dtype=float).reshape(-1)
            if p.size != 12:
                raise ValueError(f'the {name} projection matrix must have 12 elements, got '
                                 f'{p.size}')
            if not np.isfinite(p).all():
                raise ValueError(f'the {name} projection matrix is not finite')
            matrices.append(p.reshape(3, 4))
        left_p, right_p = matrices
        camera = PinholeCamera(fx=left_p[0, 0], fy=left_p[1, 1], cx=left_p[0, 2],
                               cy=left_p[1, 2])
        scale = max(camera.fx, camera.fy)
        differences = np.abs(left_p[:, :3] - right_p[:, :3]).max()
        if differences > RIG_TOLERANCE * scale:
            raise ValueError('the two cameras are not a rectified pair: their intrinsics '
                             f'differ by up to {differences:.3g} px')
        if abs(left_p[1, 3] - right_p[1, 3]) > RIG_TOLERANCE * scale:
            raise ValueError('the right camera is offset vertically (P[1, 3]): not a '
                             'horizontal rectified pair')
        baseline = -(right_p[0, 3] - left_p[0, 3]) / camera.fx
        if not baseline > 0.0:
            raise ValueError(f'the baseline from P[0, 3] is {baseline:g} m: the right '
                             "camera's P[0, 3] must be -fx * B with B > 0")
        return cls(camera, float(baseline))

    def depth(self, disparity: np.ndarray) -> np.ndarray:
        """Depth (m) of disparities (px); NaN where the disparity is not positive."""
        disparity = np.asarray(disparity, dtype=float)
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.where(disparity > 0.0, self.camera.fx * self.baseline_m / disparity,
                            np.nan)

    def disparity(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Disparity (px) of points at ``depth_m`` (m)."""
        return self.camera.fx * self.baseline_m / np.asarray(depth_m, dtype=float)

    def points(self, u: np.ndarray, v: np.ndarray, disparity: np.ndarray) -> np.ndarray:
        """Points (N, 3) in the optical frame of pixels (u, v) with their disparities."""
        z = self.depth(disparity).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        v = np.asarray(v, dtype=float).reshape(-1)
        cam = self.camera
        return np.column_stack([(u - cam.cx) * z / cam.fx, (v - cam.cy) * z / cam.fy, z])


@dataclass(frozen=True)
class Plane:
    """``normal . p + offset = 0`` (see the module docstring), with its fit's quality."""

    normal: np.ndarray  # (3,) unit, towards the camera
    offset: float  # m: the camera's height above the plane
    rms_m: float  # RMS height of the inliers about it
    inliers: int  # points within the fit's threshold

    def height(self, points: np.ndarray) -> np.ndarray:
        """Heights (m) of points (N, 3) above the plane."""
        return np.asarray(points, dtype=float) @ self.normal + self.offset

    @property
    def tilt_rad(self) -> float:
        """Angle between the optical axis and the plane's normal (0: looking straight at
        it)."""
        return float(math.acos(min(1.0, max(-1.0, -self.normal[2]))))


def _plane_through(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Least-squares plane of points (N >= 3, 3) as (normal towards the origin, offset), or
    None when they are collinear."""
    centre = points.mean(axis=0)
    spread = points - centre
    # the eigenvectors of the 3 x 3 scatter matrix (a tenth of the SVD's time on a few
    # thousand points): the normal is the one of the least spread
    values, vectors = np.linalg.eigh(spread.T @ spread)
    if values[1] <= 1e-12 * max(values[2], 1e-300):
        return None
    normal = vectors[:, 0]
    offset = -float(normal @ centre)
    if offset < 0.0:  # the origin (the camera) on the positive side
        normal, offset = -normal, -offset
    return normal, offset


def fit_plane(points: np.ndarray, threshold_m: float, rng: np.random.Generator,
              iterations: int = 200, max_tilt_rad: float = math.radians(60.0)
              ) -> Plane | None:
    """The plane supported by the most points (N, 3): RANSAC on triples (``iterations``,
    each scored on the same :data:`SCORED_POINTS` of them),
    only planes within ``max_tilt_rad`` of facing the camera counting, then least-squares
    refits (:data:`REFITS`) on the points within ``threshold_m`` of it, the band narrowing
    to three times the RMS distance of the points last in it. None when fewer than three
    points are finite or no triple spans a plane."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < 3:
        return None
    triples = rng.integers(0, len(points), size=(iterations, 3))
    a, b, c = points[triples[:, 0]], points[triples[:, 1]], points[triples[:, 2]]
    normals = np.cross(b - a, c - a)
    sizes = np.linalg.norm(normals, axis=1)
    good = sizes > 1e-12
    if not good.any():
        return None
    normals = normals[good] / sizes[good, None]
    offsets = -np.einsum('ij,ij->i', normals, a[good])
    flip = offsets < 0.0
    normals[flip], offsets[flip] = -normals[flip], -offsets[flip]
    facing = -normals[:, 2] >= math.cos(max_tilt_rad)
    if not facing.any():
        return None
    normals, offsets = normals[facing], offsets[facing]
    # support of every hypothesis, counted on at most SCORED_POINTS of the points
    scored = points if len(points) <= SCORED_POINTS else points[
        rng.choice(len(points), SCORED_POINTS, replace=False)]
    # in single precision (0.1 um at a metre), at a seventh of the double's time here
    distances = normals.astype(np.float32) @ np.ascontiguousarray(scored.T, np.float32)
    distances += offsets.astype(np.float32)[:, None]
    close = np.abs(distances, out=distances) < threshold_m  # (hypothesis, point)
    support = close.view(np.uint8).sum(axis=1, dtype=np.int32)
    normal, offset = normals[support.argmax()], float(offsets[support.argmax()])
    inside = np.abs(points @ normal + offset) < threshold_m
    limit = threshold_m
    for _ in range(REFITS):
        refit = _plane_through(points[inside]) if inside.sum() >= 3 else None
        if refit is None:
            break
        normal, offset = refit
        distances = np.abs(points @ normal + offset)
        # the band narrows to three RMS of the points it held (the foot of a side face, in
        # the first band, does not tilt the plane)
        limit = min(limit, max(3.0 * float(np.sqrt(np.mean(distances[inside] ** 2))), 1e-9))
        inside = distances < limit
    heights = points[inside] @ normal + offset
    return Plane(normal, offset, float(np.sqrt(np.mean(heights ** 2))) if len(heights) else 0.0,
                 int(inside.sum()))


def match(left: np.ndarray, right: np.ndarray, max_disparity_px: int,
          min_disparity_px: int = 0, block_px: int = 5,
          box: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """Disparity (px, float32, NaN where unmatched) of the left image by OpenCV's
    semi-global matcher, over the whole image or only the rows and columns of ``box``
    (u0, v0, u1, v1; end exclusive) -- the matcher also reads the ``max_disparity_px``
    columns left of it in the right image. Images grey or BGR, 8-bit, the same size."""
    if left.shape != right.shape:
        raise ValueError(f'the stereo images differ in size: {left.shape} and {right.shape}')
    grey = [image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
            for image in (left, right)]
    height, width = grey[0].shape
    u0, v0, u1, v1 = box if box is not None else (0, 0, width, height)
    u0, v0, u1, v1 = max(0, u0), max(0, v0), min(width, u1), min(height, v1)
    result = np.full((height, width), np.nan, np.float32)
    if u1 <= u0 or v1 <= v0:
        return result
    count = max(SUBPIXEL, int(math.ceil((max_disparity_px - min_disparity_px) / SUBPIXEL))
                * SUBPIXEL)
    margin = block_px // 2
    # the crop starts far enough left that every column of the box can find its match
    start = max(0, u0 - min_disparity_px - count - margin)
    top, bottom = max(0, v0 - margin), min(height, v1 + margin)
    crops = [np.ascontiguousarray(image[top:bottom, start:u1 + margin]) for image in grey]
    # OpenCV refuses crops narrower than the disparity range and the block: they are
    # matched padded on the left, and the padding's columns dropped
    pad = max(0, min_disparity_px + count + margin + 1 - crops[0].shape[1])
    matcher = cv2.StereoSGBM_create(
        minDisparity=min_disparity_px, numDisparities=count, blockSize=block_px,
        P1=8 * block_px * block_px, P2=32 * block_px * block_px, uniquenessRatio=10,
        speckleWindowSize=50, speckleRange=2, disp12MaxDiff=1,
        mode=cv2.STEREO_SGBM_MODE_SGBM)
    raw = matcher.compute(*(cv2.copyMakeBorder(crop, 0, 0, pad, 0, cv2.BORDER_CONSTANT)
                            for crop in crops)).astype(np.float32)[:, pad:] / SUBPIXEL
    raw[raw < min_disparity_px] = np.nan  # OpenCV marks unmatched pixels below the range
    # the matcher's smoothness carries disparities into textureless areas (a plain wall):
    # where the left block's grey levels vary by less than MIN_TEXTURE_GREY, none is kept
    grey_level = crops[0].astype(np.float32)
    mean = cv2.blur(grey_level, (block_px, block_px))
    spread = cv2.blur(grey_level * grey_level, (block_px, block_px)) - mean * mean
    raw[spread < MIN_TEXTURE_GREY ** 2] = np.nan
    # columns the matcher could not search fully (closer to the crop's left edge than the
    # largest disparity) stay NaN
    raw[:, :max(0, min_disparity_px + count - 1)] = np.nan
    window = raw[v0 - top:v1 - top, u0 - start:u1 - start]
    result[v0:v1, u0:u1] = window
    return result


@dataclass(frozen=True)
class Height:
    """An object's top above the table plane."""

    height_m: float
    uncertainty_m: float  # one standard deviation of the estimate
    pixels: int  # pixels of the top face that were measured


@dataclass(frozen=True)
class Face:
    """The plane of the face an object shows the camera (its top seen from above, its front
    seen side-on), refined to sub-pixel."""

    plane: Plane
    uncertainty_m: float  # one standard deviation of its depth at its pixels' centroid
    pixels: int  # pixels of the face that were measured

    def depth_at(self, camera: PinholeCamera, pixel: np.ndarray) -> float | None:
        """Depth along the optical axis (m) where the ray through ``pixel`` (u, v) meets
        the face's plane; None when the ray runs along it or meets it behind the camera."""
        ray = camera.back_project(np.asarray(pixel, float).reshape(1, 2), 1.0)[0]
        along = float(self.plane.normal @ ray)
        if abs(along) < 1e-9:
            return None
        depth = -self.plane.offset / along
        return depth if depth > 0.0 else None


def top_height(heights_m: np.ndarray, min_pixels: int = 20) -> Height | None:
    """The height of a flat top from the heights (m) of an object's pixels (NaN for
    unmeasured ones), seen from above so that its top face is most of them: the median,
    then (three times) the median of those within three robust standard deviations
    (1.4826 median absolute deviations, at least 1 um) of it, which leaves out the sides,
    the table at the edges and mismatches; its uncertainty is the standard error of that
    median. None below ``min_pixels`` measured pixels."""
    values = np.asarray(heights_m, dtype=float).reshape(-1)
    values = values[np.isfinite(values)]
    if len(values) < min_pixels:
        return None
    kept = values
    median = _median(kept)
    sigma = max(1.4826 * _median(np.abs(kept - median)), 1e-6)
    for _ in range(3):
        kept = values[np.abs(values - median) < 3.0 * sigma]
        median = _median(kept)
        sigma = max(1.4826 * _median(np.abs(kept - median)), 1e-6)
    spread = 1.4826 * _median(np.abs(kept - median))
    return Height(median, 1.2533 * spread / math.sqrt(len(kept)), int(len(kept)))


def refine_disparity_plane(left: np.ndarray, right: np.ndarray, u: np.ndarray,
                           v: np.ndarray, initial: np.ndarray, iterations: int = 8
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sub-pixel disparities of a plane seen in a rectified pair. A plane's disparity is
    affine in the pixel, ``d = c0 + c1 (u - mean u) + c2 (v - mean v)``; Gauss-Newton on
    (c0, c1, c2) from ``initial`` minimises the squared grey differences between the left
    pixels (u, v) and the right image at (u - d, v) (linear interpolation, both images
    smoothed by a 5x5 Gaussian), each step leaving out the pixels whose difference is
    beyond three robust standard deviations (occlusions, other surfaces), until a step
    moves the mean disparity by less than :data:`CONVERGED_PX` (or ``iterations``). The
    semi-global matcher's disparities lock towards whole and half pixels (0.2-0.25 px off
    on a fronto-parallel textured plane, 2.5 mm of depth at 0.6 m); this does not.

    Returns the coefficients, their covariance (px^2, from the residuals) and the mask of
    the pixels kept in the last step."""
    return _refine(_smoothed(left, right), u, v, initial, iterations)


SMOOTHING_RADIUS_PX = 2  # the pair is smoothed by a Gaussian of this radius (5 x 5)
# a refinement stops at a step this small: each step shrinks the next about tenfold here,
# so the error left is near 1e-4 px (1 um of depth at 0.6 m)
CONVERGED_PX = 1e-3


def _smoothed(left: np.ndarray, right: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The smoothed grey pair of :func:`refine_disparity_plane` and the right one's slope
    along u."""
    grey = [np.asarray(image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY),
                       np.float32) for image in (left, right)]
    size = 2 * SMOOTHING_RADIUS_PX + 1
    smooth = [cv2.GaussianBlur(image, (size, size), 0) for image in grey]
    slope = np.zeros_like(smooth[1])
    slope[:, 1:-1] = 0.5 * (smooth[1][:, 2:] - smooth[1][:, :-2])
    return smooth[0], smooth[1], slope


def _median(values: np.ndarray) -> float:
    """``np.median`` of a non-empty 1-D float array (the same value), without its
    per-call overhead (a tenth of a millisecond here, on the few hundred values of a
    refinement step)."""
    count = len(values)
    middle = count // 2
    if count % 2:
        return float(np.partition(values, middle)[middle])
    low, high = np.partition(values, (middle - 1, middle))[middle - 1:middle + 1]
    return float((low + high) / 2.0)


def _solve3(matrix: np.ndarray, vector: np.ndarray) -> list[float]:
    """``np.linalg.solve`` of a 3 x 3 system (Gaussian elimination with partial pivoting,
    in Python floats: a tenth of numpy's per-call time); LinAlgError when it is singular."""
    rows = [[float(a), float(b), float(c), float(d)]
            for (a, b, c), d in zip(matrix.tolist(), vector.tolist(), strict=True)]
    for column in range(3):
        pivot = max(range(column, 3), key=lambda row: abs(rows[row][column]))
        if rows[pivot][column] == 0.0:
            raise np.linalg.LinAlgError('singular matrix')
        rows[column], rows[pivot] = rows[pivot], rows[column]
        head = rows[column]
        for row in rows[column + 1:]:
            factor = row[column] / head[column]
            for k in range(column, 4):
                row[k] -= factor * head[k]
    solution = [0.0, 0.0, 0.0]
    for row in (2, 1, 0):
        known = sum(rows[row][k] * solution[k] for k in range(row + 1, 3))
        solution[row] = (rows[row][3] - known) / rows[row][row]
    return solution


def _refine(pair, u, v, initial, iterations):
    smooth_left, source, slope = pair
    target = smooth_left[v, u].astype(float)
    width = source.shape[1]
    # the right image and its slope read at flat indices (one gather each, not two)
    source, slope, row = source.reshape(-1), slope.reshape(-1), v * width
    du, dv = u - u.mean(), v - v.mean()
    design = np.column_stack([np.ones(len(u)), du, dv])
    c0, c1, c2 = (float(value) for value in initial)
    kept = np.ones(len(u), bool)
    last = None  # the normal matrix, residuals and their mask of the last step taken
    for _ in range(iterations):
        x = u - c0 - c1 * du - c2 * dv
        x0 = np.floor(x).astype(int)
        inside = (x0 >= 1) & (x0 < width - 2)
        x0c = np.minimum(np.maximum(x0, 0), width - 2)
        f = x - x0c
        at = row + x0c
        left_value, right_value = source[at], source[at + 1]
        value = left_value + f * (right_value - left_value)
        left_slope, right_slope = slope[at], slope[at + 1]
        gradient = left_slope + f * (right_slope - left_slope)
        residual = target - value
        spread = 1.4826 * _median(np.abs(residual[inside])) if inside.any() else 0.0
        kept = inside & (np.abs(residual) <= 3.0 * max(spread, 1e-3))
        if np.count_nonzero(kept) < 10:
            break
        jacobian = gradient[kept, None] * design[kept]  # d(residual)/d(coefficients)
        normal = jacobian.T @ jacobian
        try:
            step = _solve3(normal, jacobian.T @ residual[kept])
        except np.linalg.LinAlgError:
            break
        last = normal, residual, kept
        c0, c1, c2 = c0 - step[0], c1 - step[1], c2 - step[2]
        if abs(step[0]) < CONVERGED_PX:
            break
    covariance = np.full((3, 3), np.inf)
    if last is not None:
        normal, residual, mask = last
        try:
            covariance = np.linalg.inv(normal) * float(np.mean(residual[mask] ** 2))
        except np.linalg.LinAlgError:
            pass
    return np.array([c0, c1, c2]), covariance, kept


def affine_fit(u: np.ndarray, v: np.ndarray, disparity: np.ndarray) -> np.ndarray:
    """Least-squares ``d = c0 + c1 (u - mean u) + c2 (v - mean v)`` (see
    :func:`refine_disparity_plane`), by its normal equations (the centred columns are
    nearly orthogonal); by ``lstsq`` when they are singular (the pixels on one line)."""
    design = np.column_stack([np.ones(len(u)), u - u.mean(), v - v.mean()])
    normal = design.T @ design
    (suu, suv), (_, svv) = normal[1:, 1:].tolist()
    if suu * svv - suv * suv > 1e-9 * suu * svv:
        return np.array(_solve3(normal, design.T @ disparity))
    return np.linalg.lstsq(design, disparity, rcond=None)[0]


@dataclass(frozen=True)
class Geometry:
    """What one pair says about the table and the objects (:func:`measure`)."""

    plane: Plane | None  # the table, None when too little of it was matched
    heights: tuple[Height | None, ...]  # per object mask, None when it was not measured
    disparity: np.ndarray  # (H, W) px, NaN outside the matched box and where unmatched
    box: tuple[int, int, int, int] | None  # the matched box (u0, v0, u1, v1), end exclusive
    faces: tuple[Face | None, ...] = ()  # per object mask, None when it was not measured


def coarse_match(left: np.ndarray, right: np.ndarray, rig: StereoRig,
                 depth_range_m: tuple[float, float], box: tuple[int, int, int, int],
                 coarse: int = 1) -> np.ndarray:
    """:func:`match` over ``box`` for the depths ``depth_range_m`` (m) on the images reduced
    ``coarse`` times (area averaging), the disparities scaled back and each full-size pixel
    given its reduced pixel's: a start for :func:`refine_disparity_plane`, at an eighth
    of the matcher's time for ``coarse`` 2."""
    near, far = depth_range_m
    if not 0.0 < near < far:
        raise ValueError(f'the depth range must be 0 < near < far, got {depth_range_m}')
    focal_baseline = rig.camera.fx * rig.baseline_m / coarse
    low = max(0, int(math.floor(focal_baseline / far)))
    high = int(math.ceil(focal_baseline / near))
    height, width = left.shape[:2]
    if coarse == 1:
        return match(left, right, high, low, box=box)
    size = (width // coarse, height // coarse)
    small = [cv2.resize(image, size, interpolation=cv2.INTER_AREA) for image in (left, right)]
    u0, v0, u1, v1 = box
    reduced = match(*small, high, low, box=(u0 // coarse, v0 // coarse, -(-u1 // coarse),
                                            -(-v1 // coarse)))
    full = np.full((height, width), np.nan, np.float32)
    rows = np.minimum(np.arange(height) // coarse, size[1] - 1)
    cols = np.minimum(np.arange(width) // coarse, size[0] - 1)
    full[v0:v1, u0:u1] = coarse * reduced[np.ix_(rows[v0:v1], cols[u0:u1])]
    return full


@dataclass(frozen=True)
class StandingMap:
    """Heights above the table over the whole frame, on a reduced grid
    (:func:`standing_map`): the coarse view of what stands on the table."""

    plane: Plane | None  # the table, None when no plane was found
    heights: np.ndarray  # (H // coarse, W // coarse) m above the plane; NaN: not measured
    disparity: np.ndarray  # the same grid: full-size disparities (px), NaN where unmatched
    coarse: int  # full-size pixels per grid pixel, along each axis
    pair: tuple | None = None  # the grid's pair, smoothed (:func:`_smoothed`)


MATCH_COARSE = 4  # the matcher's images are reduced this many times
STANDING_COARSE = 2  # ... and its disparities refined on a grid reduced this many times
STANDING_BAND_M = 0.005
LK_ROUNDS = 1
STEP_SMOOTHING_PX = 5


def standing_map(left: np.ndarray, right: np.ndarray, rig: StereoRig,
                 depth_range_m: tuple[float, float] = (0.3, 1.5),
                 band_m: float = STANDING_BAND_M, seed: int = 0) -> StandingMap:
    """Every pixel's height above the table on a grid reduced :data:`STANDING_COARSE`
    times: grid pixel (i, j) covers the full-size pixels ``k i`` to ``k i + k - 1`` (rows;
    columns likewise) and stands for their centre.

    The pair is matched whole (:func:`match`) reduced :data:`MATCH_COARSE` times (area
    averaging), within the disparities of ``depth_range_m``. The matcher's disparities lock
    to whole pixels of its images (steps of up to half a pixel on a tilted table, +-20 mm
    at 0.6 m), so they are smoothed over :data:`STEP_SMOOTHING_PX` square and refined on
    the grid, pixel by pixel, by :data:`LK_ROUNDS` Lucas-Kanade steps
    (:func:`_local_steps`): 0.1 px at the 95th percentile on a table tilted 0.35 rad.
    The table is the plane :func:`fit_plane` finds (band ``band_m``) among the matched
    pixels (at most :data:`SCORED_POINTS` of them): the largest flat surface in view,
    however little of the view it fills. Heights
    are NaN where nothing was matched, and everywhere when no plane was found."""
    height, width = left.shape[:2]
    k, ratio = STANDING_COARSE, MATCH_COARSE // STANDING_COARSE
    size = (max(1, width // k), max(1, height // k))
    grid = [cv2.resize(image, size, interpolation=cv2.INTER_AREA) for image in (left, right)]
    small = [cv2.resize(image, (size[0] // ratio, size[1] // ratio),
                        interpolation=cv2.INTER_AREA) for image in grid]
    near, far = depth_range_m
    focal_baseline = rig.camera.fx * rig.baseline_m / MATCH_COARSE
    matched = match(*small, int(math.ceil(focal_baseline / near)),
                    max(0, int(math.floor(focal_baseline / far))))
    disparity = np.full((size[1], size[0]), np.nan, np.float32)
    rows, cols = matched.shape
    disparity[:rows * ratio, :cols * ratio] = ratio * cv2.resize(
        matched, (cols * ratio, rows * ratio), interpolation=cv2.INTER_NEAREST)
    # the steps smoothed into ramps first: within one window, pixels a whole pixel apart
    # would each pull the step their own way
    valid = np.isfinite(disparity).astype(np.float32)
    size = (STEP_SMOOTHING_PX, STEP_SMOOTHING_PX)
    with np.errstate(invalid='ignore', divide='ignore'):
        ramps = cv2.blur(np.nan_to_num(disparity), size) / cv2.blur(valid, size)
    grid_pair = _smoothed(*grid)
    disparity = _local_steps(grid_pair, np.where(valid > 0, ramps, np.nan), LK_ROUNDS)
    heights = np.full(disparity.shape, np.nan, np.float32)
    v, u = np.nonzero(np.isfinite(disparity))
    centre = 0.5 * (k - 1)
    rng = np.random.default_rng(seed)
    v, u = _sample(rng, SCORED_POINTS, v, u)
    plane = fit_plane(rig.points(k * u + centre, k * v + centre, k * disparity[v, u]), band_m,
                      rng)
    if plane is not None:
        heights = _grid_heights(rig, plane, k * disparity, k)
    return StandingMap(plane, heights, k * disparity, k, grid_pair)


def _grid_heights(rig: StereoRig, plane: Plane, disparity: np.ndarray, k: int) -> np.ndarray:
    """Heights (m) above ``plane`` of a grid's pixels (each standing for the centre of its
    ``k`` x ``k`` full-size pixels) with full-size ``disparity``: a pixel's point is
    ``z r`` with ``r = ((u - cx) / fx, (v - cy) / fy, 1)`` and ``z = fx B / d``, so its
    height ``fx B (n . r) / d + offset`` needs one affine ``n . r`` per pixel."""
    cam = rig.camera
    rows, cols = disparity.shape
    centre = 0.5 * (k - 1)
    u = (k * np.arange(cols, dtype=np.float32) + centre - cam.cx) / cam.fx
    v = (k * np.arange(rows, dtype=np.float32) + centre - cam.cy) / cam.fy
    nx, ny, nz = (np.float32(value) for value in plane.normal)
    along = (nx * u)[None] + (ny * v + nz)[:, None]
    with np.errstate(invalid='ignore', divide='ignore'):
        return (np.float32(cam.fx * rig.baseline_m) * along / disparity
                + np.float32(plane.offset)).astype(np.float32)


def _local_steps(pair, disparity: np.ndarray, rounds: int,
                 window_px: int = 5) -> np.ndarray:
    """Disparities (px of these images) refined pixel by pixel: each round warps the right
    image of the smoothed ``pair`` (:func:`_smoothed`) by them and moves each by the
    least-squares step over a ``window_px`` square, ``-sum(e g) / sum(g^2)`` with e the
    grey difference and g the warped slope (clipped to one pixel). Pixels whose window has
    too little texture (:data:`MIN_SLOPE_GREY`) become NaN."""
    smooth_left, source, slope = pair
    height, width = disparity.shape
    u = np.arange(width, dtype=np.float32)[None]
    v = np.ascontiguousarray(np.broadcast_to(np.arange(height, dtype=np.float32)[:, None],
                                             (height, width)))
    size = (window_px, window_px)
    result = disparity.copy()
    both = cv2.merge([source, slope])  # warped together: one remap, the same interpolation
    for _ in range(rounds):
        map_u = u - np.nan_to_num(result, nan=0.0)
        warped, gradient = cv2.split(cv2.remap(both, map_u, v, cv2.INTER_LINEAR,
                                               borderMode=cv2.BORDER_REPLICATE))
        difference = smooth_left - warped
        energy = cv2.boxFilter(gradient * gradient, -1, size)
        step = -cv2.boxFilter(difference * gradient, -1, size) / np.maximum(energy, 1e-6)
        result = result + np.clip(step, -1.0, 1.0)
        result[energy < MIN_SLOPE_GREY ** 2] = np.nan
    return result


MIN_MATCHED_SHARE = 0.1
STANDING_PIXELS = 600  # at most this many pixels of a plane go into find_standing's fits


def _sample(rng: np.random.Generator, count: int, *arrays: np.ndarray) -> tuple:
    """The arrays (of one length) at the same ``count`` random indices, or whole when they
    are no longer."""
    if len(arrays[0]) <= count:
        return arrays
    pick = rng.choice(len(arrays[0]), count, replace=False)
    return tuple(array[pick] for array in arrays)


def plane_disparities(rig: StereoRig, plane: Plane, lift_m: float = 0.0) -> np.ndarray:
    """Coefficients (a, b, c) of the disparity ``a + b u + c v`` (px) of the plane ``lift_m``
    above ``plane``: a point p on it has ``n . p + offset - lift = 0``, and with
    ``p = z ((u - cx) / fx, (v - cy) / fy, 1)`` its disparity ``fx B / z`` is affine in
    (u, v)."""
    cam = rig.camera
    nx, ny, nz = plane.normal
    scale = -cam.fx * rig.baseline_m / (plane.offset - lift_m)
    return np.array([scale * (nz - nx * cam.cx / cam.fx - ny * cam.cy / cam.fy),
                     scale * nx / cam.fx, scale * ny / cam.fy])


PARALLAX_WINDOW_PX = 5
MIN_SLOPE_GREY = 2.0  # least RMS slope (grey levels per px) of a window refined locally
OFF_PLANE_PX = 0.3  # a residual disparity above this is off the plane (parallax)
SIGNIFICANT = 2.0  # a window differs when its squared difference is this many times the noise


@dataclass(frozen=True)
class Parallax:
    """Per pixel of a box, the window means of the squared grey difference between the
    left image and the right one warped by a plane, and of the warped image's squared slope
    along u (:func:`parallax`); NaN where the plane's match falls outside the image."""

    difference: np.ndarray
    energy: np.ndarray

    def judged(self, noise: float) -> tuple[np.ndarray, np.ndarray]:
        """The pixels on the plane and those off it, given the squared difference that
        noise alone makes (``noise``, grey levels squared). A departure of delta px adds
        ``delta^2`` times the energy to the difference: off where the excess over the noise
        is more than :data:`OFF_PLANE_PX` squared times the energy and the difference
        :data:`SIGNIFICANT` times the noise; on where the excess is less and the texture
        is strong enough that such a departure would have shown above the noise. The rest
        (a plain patch) is not judged."""
        excess = self.difference - noise
        limit = OFF_PLANE_PX ** 2 * self.energy
        off = (excess > limit) & (self.difference > SIGNIFICANT * noise)
        on = (excess <= limit) & (limit >= noise)
        return on, off


def parallax(pair, coefficients: np.ndarray, box: tuple[int, int, int, int] | None = None,
             window_px: int = PARALLAX_WINDOW_PX) -> Parallax:
    """Plane plus parallax over ``box`` (u0, v0, u1, v1; the whole image when None) against
    a plane's disparities ``coefficients`` (:func:`plane_disparities`); ``pair`` is
    :func:`_smoothed`'s.

    The right image is warped onto the left by the plane (sampled at ``u - d(u, v)``, linear
    interpolation), so that a pixel on the plane finds its own grey level there and a pixel
    off it a neighbour's ``delta`` px away, ``delta`` its disparity's departure from the
    plane's. To first order the difference is ``-delta`` times the warped image's slope
    along u, so over a ``window_px`` square the mean squared difference is ``delta^2`` times
    the mean squared slope plus the noise's (:meth:`Parallax.judged`), and large (the
    texture's own contrast) once the departure passes a pixel."""
    smooth_left, source, _ = pair
    height, width = smooth_left.shape
    u0, v0, u1, v1 = box if box is not None else (0, 0, width, height)
    a, b, c = (float(value) for value in coefficients)
    u = np.arange(u0, u1, dtype=np.float32)[None]
    v = np.arange(v0, v1, dtype=np.float32)[:, None]
    map_u = np.float32(1.0 - b) * u - np.float32(c) * v - np.float32(a)
    map_v = np.ascontiguousarray(np.broadcast_to(v, map_u.shape))
    warped = cv2.remap(source, map_u, map_v, cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE)
    slope = np.zeros_like(warped)
    slope[:, 1:-1] = 0.5 * (warped[:, 2:] - warped[:, :-2])
    difference = smooth_left[v0:v1, u0:u1] - warped
    size = (window_px, window_px)
    energy = cv2.blur(slope * slope, size)
    difference = cv2.blur(difference * difference, size)
    outside = (map_u < 0) | (map_u > width - 1)  # the plane's match is out of the image
    difference[outside] = np.nan
    # nor is a pixel judged whose window's smoothing reached beyond the image's edge
    edge = SMOOTHING_RADIUS_PX + window_px // 2
    difference[:, :max(0, edge - u0)] = np.nan
    difference[:max(0, edge - v0)] = np.nan
    difference[:, max(0, width - edge - u0):] = np.nan
    difference[max(0, height - edge - v0):] = np.nan
    return Parallax(difference, energy)


@dataclass(frozen=True)
class Standing:
    """The objects that stand on the table, found by height alone (:func:`find_standing`)."""

    table: Plane | None
    masks: tuple[np.ndarray, ...]  # (H, W) bool per object: its top face in the left image
    heights: tuple[Height, ...]
    faces: tuple[Face, ...]
    bodies: tuple[np.ndarray, ...] = ()  # (H, W) bool per object: all of it off the table
    # on the map's grid (H // coarse, W // coarse; see standing_map), bool: judged and on
    # the table's plane; judged (textured, and seen by both cameras)
    on_table: np.ndarray | None = None
    judged: np.ndarray | None = None
    disparity: np.ndarray | None = None  # (H, W) px: the coarse map's, each pixel its cell's
    boxes: tuple[tuple[int, int, int, int], ...] = ()  # per object (u0, v0, u1, v1), end
    # exclusive: the window its mask and body lie in
    coarse: int = 1  # full-size pixels per grid pixel of on_table and judged, along each axis


def full_size(values: np.ndarray, k: int, shape: tuple[int, int]) -> np.ndarray:
    """A grid's values (each grid pixel covering k x k full-size pixels from the top left,
    see :func:`standing_map`) at each full-size pixel of an image of ``shape`` (rows,
    columns); the rows and columns past the grid's last take its last's."""
    rows, cols = values.shape
    big = cv2.resize(values, (cols * k, rows * k), interpolation=cv2.INTER_NEAREST)
    return cv2.copyMakeBorder(big, 0, shape[0] - rows * k, 0, shape[1] - cols * k,
                              cv2.BORDER_REPLICATE)


def find_standing(left: np.ndarray, right: np.ndarray, rig: StereoRig,
                  depth_range_m: tuple[float, float] = (0.3, 1.5),
                  min_area_px: float = 300.0, min_height_m: float = 0.003,
                  seed: int = 0) -> Standing:
    """What stands above the table, whatever it looks like (an object with the table's own
    texture, a table filling a small part of the view): grey 8-bit images of a rectified
    pair.

    1. The table: :func:`standing_map`'s plane, its inliers' disparities refined to
       sub-pixel (:func:`refine_disparity_plane`). There is none (and nothing is found)
       when less than :data:`MIN_MATCHED_SHARE` of the view was matched or the plane holds
       less than :data:`MIN_TABLE_SHARE` of what was (a side view, a plain scene).
    2. Off the table: the pixels whose :func:`parallax` against the table's disparities
       exceeds :data:`OFF_PLANE_PX` and that the coarse map does not put below the table
       (beyond its edge), opened 3 x 3; its connected parts of ``min_area_px`` or more.
    3. Each part's top: :func:`top_height` of its pixels' coarse heights, refined as in
       :func:`measure`; parts lower than ``min_height_m`` are left out. Objects whose
       sides meet make one part, so its tops are peeled off one by one (:func:`_peeled`).
    4. Each top face: the part's pixels within :data:`OFF_PLANE_PX` of the top's own plane
       by :func:`parallax` (a side face, the table beside it and the strip of table the
       right camera does not see are off it), grown by half the parallax window, which its
       edge pixels lose, and its largest connected piece; a top that reaches an edge of
       the area the map matched that is not the image's (beyond it, the columns the
       matcher cannot search) is left out: it is not seen whole.

    Pixels without texture take no part: an object as plain as its surroundings is not
    found here."""
    empty = Standing(None, (), (), ())
    coarse_map = standing_map(left, right, rig, depth_range_m, seed=seed)
    matched = np.isfinite(coarse_map.disparity)
    if (coarse_map.plane is None or matched.mean() < MIN_MATCHED_SHARE
            or coarse_map.plane.inliers < MIN_TABLE_SHARE * min(SCORED_POINTS, matched.sum())):
        return empty
    rng = np.random.default_rng(seed)
    height, width = left.shape[:2]
    k = coarse_map.coarse
    centre = k // 2
    grid = coarse_map.heights

    disparity_grid = coarse_map.disparity
    rows, cols = _sample(rng, STANDING_PIXELS, *np.nonzero(np.abs(grid) < STANDING_BAND_M))
    pair = _smoothed(left, right)
    table = _refined_plane(pair, rig, k * cols + centre, k * rows + centre,
                           disparity_grid[rows, cols], rng)
    if table is None:
        return empty
    lines, columns = np.flatnonzero(matched.any(1)), np.flatnonzero(matched.any(0))
    grid_seen = (int(columns[0]), int(lines[0]), int(columns[-1]) + 1, int(lines[-1]) + 1)
    seen = (k * grid_seen[0], k * grid_seen[1], min(width, k * grid_seen[2]),
            min(height, k * grid_seen[3]))
    # judged on the grid (its pixel j stands for full-size u = k j + (k - 1) / 2)
    a, b, c = plane_disparities(rig, table[0])
    middle = 0.5 * (k - 1)
    found = parallax(coarse_map.pair, np.array([(a + (b + c) * middle) / k, b, c]), grid_seen)
    window = (slice(grid_seen[1], grid_seen[3]), slice(grid_seen[0], grid_seen[2]))
    # the noise: the median squared difference at the pixels sampled for the table's plane
    at = found.difference[rows - grid_seen[1], cols - grid_seen[0]]
    noise = max(float(np.nanmedian(at)) if np.isfinite(at).any() else 0.0, 1e-3)
    on_table, off = (np.zeros(grid.shape, bool) for _ in range(2))
    on_table[window], off[window] = found.judged(noise)
    judged = on_table | off
    with np.errstate(invalid='ignore'):
        off &= ~(grid < -STANDING_BAND_M)
    small = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    off = cv2.morphologyEx(off.astype(np.uint8), cv2.MORPH_OPEN, small)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(off, connectivity=8)
    coarse_disparity = full_size(disparity_grid, k, (height, width))
    masks, heights, faces, bodies, windows = [], [], [], [], []
    for label in range(1, count):
        x, y, w, h = (int(k * value) for value in stats[label][:4])
        area = k * k * int(stats[label][4])
        if area < min_area_px:
            continue
        box = (max(0, x - PARALLAX_WINDOW_PX), max(0, y - PARALLAX_WINDOW_PX),
               min(width, x + w + PARALLAX_WINDOW_PX), min(height, y + h + PARALLAX_WINDOW_PX))
        window = (slice(box[1], box[3]), slice(box[0], box[2]))
        cells = (np.minimum(np.arange(box[1], box[3]) // k, grid.shape[0] - 1),
                 np.minimum(np.arange(box[0], box[2]) // k, grid.shape[1] - 1))
        part = labels[np.ix_(*cells)] == label
        found_here = _peeled(pair, rig, table, part, box, coarse_disparity[window],
                             grid[np.ix_(*cells)], min_area_px, min_height_m, noise, rng)
        for top_mask, body, top, face in zip(*found_here, strict=True):
            across, down = np.flatnonzero(top_mask.any(0)), np.flatnonzero(top_mask.any(1))
            if _cut(seen, (box[0] + across[0], box[1] + down[0], box[0] + across[-1] + 1,
                           box[1] + down[-1] + 1), width, height):
                continue  # it reaches where the matcher could not search: not seen whole
            mask = np.zeros((height, width), bool)
            mask[window] = top_mask
            masks.append(mask)
            whole = np.zeros((height, width), bool)
            whole[window] = body
            bodies.append(whole)
            heights.append(top)
            faces.append(face)
            windows.append(box)
    return Standing(table[0], tuple(masks), tuple(heights), tuple(faces), tuple(bodies),
                    on_table, judged, coarse_disparity, tuple(windows), k)


def _cut(seen: tuple[int, int, int, int], box: tuple[int, int, int, int], width: int,
         height: int) -> bool:
    """Whether ``box`` reaches an edge of the judged area ``seen`` that is not the image's
    (beyond it, the columns the matcher cannot search): what lies there is not seen whole."""
    reach = PARALLAX_WINDOW_PX
    return ((seen[0] > 0 and box[0] <= seen[0] + reach)
            or (seen[1] > 0 and box[1] <= seen[1] + reach)
            or (seen[2] < width and box[2] >= seen[2] - reach)
            or (seen[3] < height and box[3] >= seen[3] - reach))


MAX_TOPS_PER_PART = 32
BAND_ON_FACE = 0.95  # a top's first band this much on the face it gives is not refitted
MAX_PEELED_TILT_RAD = 0.35  # a top found after a part's first one is this near the table's


def _peeled(pair, rig: StereoRig, table: tuple[Plane, float], part: np.ndarray,
            box: tuple[int, int, int, int], coarse_disparity: np.ndarray, levels: np.ndarray,
            min_area_px: float, min_height_m: float, noise: float, rng
            ) -> tuple[list, list, list, list]:
    """The tops in one part (a bool mask over ``box``) of what stands off the table: objects
    whose sides meet (a tall object's side face seen across the gap to its neighbour) make
    one part. Its first top (:func:`_standing_object`) is taken out with the pixels round
    it, and the rest searched again, up to :data:`MAX_TOPS_PER_PART` times; a later top
    must lie within :data:`MAX_PEELED_TILT_RAD` of the table's plane (what is left of a
    side face is not a top), and the search ends at a top lower than ``min_height_m``
    (the table round the tops). Each top's body is the part's pixels nearer to it than to
    the others. ``levels``: the coarse heights over the box; a rest whose 90th percentile
    is below ``min_height_m`` is not searched. Returns the tops' masks, bodies, heights and
    faces."""
    tops, heights, faces = [], [], []
    remaining = part
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * PARALLAX_WINDOW_PX + 1,) * 2)
    small = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    while len(tops) < MAX_TOPS_PER_PART and remaining.sum() >= min_area_px:
        rest = levels[remaining]
        if not np.isfinite(rest).any() or np.nanpercentile(rest, 90) < min_height_m:
            break  # all of it at the table's height (the table round the tops, glare)
        standing = _standing_object(pair, rig, table, remaining, box, coarse_disparity,
                                    min_area_px, noise, rng)
        if standing is None:
            break
        top_mask, top, face = standing
        tilt = math.acos(min(1.0, abs(float(face.plane.normal @ table[0].normal))))
        if (tops and tilt > MAX_PEELED_TILT_RAD) or top.height_m < min_height_m:
            break  # what is left is a side face, or the table round the tops
        tops.append(top_mask)
        heights.append(top)
        faces.append(face)
        taken = cv2.dilate(top_mask.astype(np.uint8), grow) > 0
        remaining = cv2.morphologyEx((remaining & ~taken).astype(np.uint8), cv2.MORPH_OPEN,
                                     small) > 0
    if len(tops) < 2:
        return tops, [part] * len(tops), heights, faces
    distances = np.stack([cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
                          for mask in tops])
    nearest = np.argmin(distances, axis=0)
    return tops, [part & (nearest == k) for k in range(len(tops))], heights, faces


def _standing_object(pair, rig: StereoRig, table: tuple[Plane, float], part: np.ndarray,
                     box: tuple[int, int, int, int], coarse_disparity: np.ndarray,
                     min_area_px: float, noise: float, rng
                     ) -> tuple[np.ndarray, Height, Face] | None:
    """Steps 3 and 4 of :func:`find_standing` for one part (a bool mask over ``box``, with
    the coarse map's disparities there): its top face's mask over the box, its
    height and face; None when it has no top of ``min_area_px``. The first top (:func:`_top`
    on the coarse disparities) may hold side pixels: unless :data:`BAND_ON_FACE` of its
    band lies on the face it gives, it is refitted on that face, and the face taken again
    where the refit moved the plane by more than :data:`SAME_FACE_PX` over the box."""
    pv, pu = _sample(rng, STANDING_PIXELS,
                     *np.nonzero(part & np.isfinite(coarse_disparity)))
    u0, v0 = box[0], box[1]
    top, face, band = _top_and_band(pair, rig, table, pu + u0, pv + v0,
                                    coarse_disparity[pv, pu], rng, upper=True)
    if top is None:
        return None
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (PARALLAX_WINDOW_PX,) * 2)
    region = cv2.dilate(part.astype(np.uint8), grow)
    top_face = _top_face(pair, rig, face, box, region, noise)
    if top_face is None or top_face.sum() < min_area_px:
        return None
    if np.mean(top_face[pv[band], pu[band]]) >= BAND_ON_FACE:
        return top_face, top, face  # no side pixels in the first band: no refit
    tv, tu = _sample(rng, STANDING_PIXELS, *np.nonzero(top_face))
    tu, tv = tu + u0, tv + v0
    initial = plane_disparities(rig, face.plane)
    top, face = _top(pair, rig, table, tu, tv, initial[0] + initial[1] * tu + initial[2] * tv,
                     rng)
    if top is None:
        return None
    # the face taken again only where the refitted plane moved: within SAME_FACE_PX over the
    # box, a dozen of its thousands of pixels change (dev renders)
    u1, v1 = box[2] - 1, box[3] - 1
    corners = np.array([[1.0, u, v] for u in (u0, u1) for v in (v0, v1)])
    if np.abs(corners @ (plane_disparities(rig, face.plane) - initial)).max() > SAME_FACE_PX:
        top_face = _top_face(pair, rig, face, box, region, noise)
        if top_face is None or top_face.sum() < min_area_px:
            return None
    return top_face, top, face


EDGE_SIGMA_PX = 2.5
SAME_FACE_PX = 0.1  # planes whose disparities differ by less over a box give the same face


def _top_face(pair, rig: StereoRig, face: Face, box: tuple[int, int, int, int],
              region: np.ndarray, noise: float) -> np.ndarray | None:
    """The largest connected piece of ``region`` (a uint8 mask over ``box``) on ``face``'s
    plane by :func:`parallax` (:meth:`Parallax.judged` with ``noise``), grown by half the
    window its edge pixels lose and its outline smoothed (:data:`EDGE_SIGMA_PX`); a hole in
    it that is mostly not judged off the plane (a plain patch of the face) is filled, one
    that is (the table seen through the object) kept. None when no pixel is on the plane."""
    on, off = parallax(pair, plane_disparities(rig, face.plane), box).judged(noise)
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (PARALLAX_WINDOW_PX,) * 2)
    on_top = cv2.dilate(on.astype(np.uint8), grow)
    # the outline smoothed: a pixel's judgement is noisy, an edge is straight over a few
    on_top = (cv2.GaussianBlur(on_top.astype(np.float32), (0, 0), EDGE_SIGMA_PX) >= 0.5
              ).astype(np.uint8) & region
    pieces, labels, stats, _ = cv2.connectedComponentsWithStats(on_top, connectivity=8)
    if pieces < 2:
        return None
    top = labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    gaps, gap_labels = cv2.connectedComponents((~top).astype(np.uint8), connectivity=4)
    outside = np.unique(np.concatenate([gap_labels[0], gap_labels[-1], gap_labels[:, 0],
                                        gap_labels[:, -1]]))
    judged_off = np.bincount(gap_labels.ravel(), weights=off.ravel(), minlength=gaps)
    plain = judged_off < 0.5 * np.bincount(gap_labels.ravel(), minlength=gaps)
    plain[outside] = False
    return top | plain[gap_labels]


REFINED_PIXELS = 2000  # at most this many pixels of a plane go into its refinement
# The table holds at least this share of the pixels matched round the objects (on PyBullet's
# and the ray-cast overhead scenes 0.6-0.8; side-on, the best plane through the strip of
# table at the objects' depth and their matched rims, 0.13).
MIN_TABLE_SHARE = 0.35


def measure(left: np.ndarray, right: np.ndarray, rig: StereoRig, masks: list[np.ndarray],
            depth_range_m: tuple[float, float] = (0.3, 1.5), margin_px: int = 40,
            band_m: float = 0.004, edge_px: int = 4, coarse: int = 2, seed: int = 0
            ) -> Geometry:
    """The table plane and each object's top height from a rectified pair, given the
    objects' masks in the left image.

    Disparities are matched (:func:`coarse_match`, images reduced ``coarse`` times) only
    over the masks' joint bounding box grown by ``margin_px`` (the table around them is in
    it), within the disparities of ``depth_range_m``. The table is the plane
    :func:`fit_plane` finds (band ``band_m``) among the matched pixels farther than
    ``edge_px`` from every mask, if it holds :data:`MIN_TABLE_SHARE` of them. An object's
    top is found among its mask's pixels (the mask shrunk by ``edge_px``) as in
    :func:`top_height`; with no table (a side view), its face is the plane most of those
    pixels lie on (:func:`_dominant_face`), else its top. Each plane's disparities are
    then refined to sub-pixel (:func:`refine_disparity_plane`, on at most
    :data:`REFINED_PIXELS` of its pixels) and the heights taken from the refined planes; an
    object's uncertainty combines its refinement's and the table's."""
    height, width = left.shape[:2]
    if not masks or not any(np.asarray(mask).any() for mask in masks):
        nothing = tuple(None for _ in masks)
        return Geometry(None, nothing, np.full((height, width), np.nan, np.float32), None,
                        nothing)
    union = np.logical_or.reduce([np.asarray(mask, bool) for mask in masks])
    rows, cols = np.nonzero(union)
    box = (max(0, int(cols.min()) - margin_px), max(0, int(rows.min()) - margin_px),
           min(width, int(cols.max()) + 1 + margin_px),
           min(height, int(rows.max()) + 1 + margin_px))
    disparity = coarse_match(left, right, rig, depth_range_m, box, coarse)
    rng = np.random.default_rng(seed)
    kernel = np.ones((2 * edge_px + 1, 2 * edge_px + 1), np.uint8)
    u0, v0, u1, v1 = box
    window = (slice(v0, v1), slice(u0, u1))  # every pixel matched lies in the box
    grown = cv2.dilate(union[window].astype(np.uint8), kernel) > 0
    v, u = np.nonzero(np.isfinite(disparity[window]) & ~grown)
    u, v = _sample(rng, REFINED_PIXELS, u + u0, v + v0)
    points = rig.points(u, v, disparity[v, u])
    rough = fit_plane(points, band_m, rng)
    pair = _smoothed(left, right)
    table = None
    if rough is not None and rough.inliers >= MIN_TABLE_SHARE * len(points):
        on = np.abs(rough.height(points)) < band_m
        table = _refined_plane(pair, rig, u[on], v[on], disparity[v[on], u[on]], rng)
    found, faces = [], []
    for mask in masks:
        inner = (cv2.erode(np.asarray(mask, np.uint8)[window], kernel) > 0) & np.isfinite(
            disparity[window])
        mv, mu = _sample(rng, REFINED_PIXELS, *np.nonzero(inner))
        mu, mv = mu + u0, mv + v0
        if table is None:  # no table (a side view, a table out of view): the face alone
            found.append(None)
            faces.append(_dominant_face(pair, rig, mu, mv, disparity[mv, mu], band_m, rng))
            continue
        height, face = _top(pair, rig, table, mu, mv, disparity[mv, mu], rng)
        found.append(height)
        faces.append(face)
    return Geometry(None if table is None else table[0], tuple(found), disparity, box,
                    tuple(faces))


def _top(pair, rig: StereoRig, table: tuple[Plane, float], u, v, disparity, rng,
         iterations: int = 8, upper: bool = False) -> tuple[Height | None, Face | None]:
    """An object's top above the table from its pixels (u, v) with matcher disparities: the
    :func:`top_height` band (of the pixels at or above their median height with ``upper``:
    on a small tall object seen askew, its sides may be half of its pixels), refined (at
    most ``iterations`` Gauss-Newton steps); its height where the ray through the band's
    centroid meets the refined top, the uncertainty combining the top's and the table's."""
    return _top_and_band(pair, rig, table, u, v, disparity, rng, iterations, upper)[:2]


def _top_and_band(pair, rig: StereoRig, table: tuple[Plane, float], u, v, disparity, rng,
                  iterations: int = 8, upper: bool = False
                  ) -> tuple[Height | None, Face | None, np.ndarray | None]:
    """:func:`_top`, and which of the pixels were in its band (a bool mask over them)."""
    plane, table_sigma = table
    heights = plane.height(rig.points(u, v, disparity))
    if upper and np.isfinite(heights).any():
        rough_top = top_height(heights[heights >= _median(heights[np.isfinite(heights)])])
    else:
        rough_top = top_height(heights)
    if rough_top is None:
        return None, None, None
    band = max(3.0 * rough_top.uncertainty_m * math.sqrt(rough_top.pixels), 0.002)
    top = np.abs(heights - rough_top.height_m) < band
    refined = _refined_plane(pair, rig, u[top], v[top], disparity[top], rng, iterations)
    if refined is None:
        return None, None, None
    face = Face(refined[0], refined[1], int(top.sum()))
    centre = np.array([u[top].mean(), v[top].mean()])
    depth = face.depth_at(rig.camera, centre)
    if depth is None:
        return None, None, None
    point = rig.camera.back_project(centre, depth)
    return (Height(float(plane.height(point)[0]), math.hypot(face.uncertainty_m, table_sigma),
                   face.pixels), face, top)


def _dominant_face(pair, rig: StereoRig, u, v, disparity, band_m: float, rng) -> Face | None:
    """The plane most of an object's pixels (u, v) lie on (:func:`fit_plane` with band
    ``band_m``, any tilt short of grazing), refined; None when too few were matched."""
    if len(u) < 20:
        return None
    points = rig.points(u, v, disparity)
    rough = fit_plane(points, band_m, rng, max_tilt_rad=math.radians(75.0))
    if rough is None:
        return None
    on = np.abs(rough.height(points)) < band_m
    refined = _refined_plane(pair, rig, u[on], v[on], disparity[on], rng)
    return None if refined is None else Face(refined[0], refined[1], int(on.sum()))


def _refined_plane(pair, rig: StereoRig, u, v, disparity, rng, iterations: int = 8
                   ) -> tuple[Plane, float] | None:
    """The plane through pixels (u, v) with matcher disparities, refined to sub-pixel, and
    the standard deviation of its depth at their centroid (m)."""
    if len(u) < 10:
        return None
    u, v, disparity = _sample(rng, REFINED_PIXELS, u, v, disparity)
    u, v = u.astype(float), v.astype(float)
    coefficients, covariance, kept = _refine(pair, u.astype(int), v.astype(int),
                                             affine_fit(u, v, disparity), iterations)
    refined = coefficients[0] + coefficients[1] * (u - u.mean()) + coefficients[2] * (
        v - v.mean())
    through = _plane_through(rig.points(u[kept], v[kept], refined[kept])) if kept.sum() >= 3 \
        else None
    if through is None or not np.isfinite(covariance[0, 0]) or coefficients[0] <= 0:
        return None
    normal, offset = through
    depth = rig.camera.fx * rig.baseline_m / coefficients[0]
    return (Plane(normal, offset, 0.0, int(kept.sum())),
            depth * math.sqrt(covariance[0, 0]) / coefficients[0])
