"""Synthetic top-view scenes of planar objects on a table, with exact ground truth.

Used by the demo, the tests and the benchmark. Shapes are polygons in pixel coordinates
(u, v); circles are fine polygons. Rendering is anti-aliased by 4x supersampling, then the
table texture, an illumination gradient, soft shadows, blur and sensor noise are applied.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

SUPERSAMPLE = 4
_SHIFT_BITS = 4


@dataclass
class Shape:
    """A planar object: outer polygon and hole polygons, each (N, 2) in pixels (u, v)."""

    name: str
    outer: np.ndarray
    holes: list[np.ndarray] = field(default_factory=list)

    def moved(self, offset: np.ndarray, angle: float = 0.0) -> Shape:
        """Rotate by ``angle`` (rad) about the origin, then translate by ``offset`` (px)."""
        rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

        def move(points: np.ndarray) -> np.ndarray:
            return points @ rotation.T + offset

        return Shape(self.name, move(self.outer), [move(hole) for hole in self.holes])


def circle(radius: float, centre=(0.0, 0.0), vertices: int = 256) -> np.ndarray:
    angles = np.linspace(0.0, 2.0 * np.pi, vertices, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(angles),
                            centre[1] + radius * np.sin(angles)])


def rectangle(width: float, height: float, centre=(0.0, 0.0)) -> np.ndarray:
    cx, cy = centre
    w, h = width / 2.0, height / 2.0
    return np.array([[cx - w, cy - h], [cx + w, cy - h], [cx + w, cy + h], [cx - w, cy + h]])


def shape_library() -> dict[str, Shape]:
    """Named shapes centred on the origin, sized for a 600 px focal length at 0.5 m."""
    letter_t = np.array([[-60, -55], [60, -55], [60, -15], [20, -15], [20, 65], [-20, 65],
                         [-20, -15], [-60, -15]], dtype=float)
    letter_l = np.array([[-50, -70], [-10, -70], [-10, 30], [60, 30], [60, 70], [-50, 70]],
                        dtype=float)
    hexagon = circle(70.0, vertices=6)
    return {
        'rectangle': Shape('rectangle', rectangle(170.0, 100.0)),
        'square': Shape('square', rectangle(110.0, 110.0)),
        'disk_small': Shape('disk_small', circle(30.0)),
        'disk_large': Shape('disk_large', circle(80.0)),
        'ring': Shape('ring', circle(110.0), [circle(70.0)]),
        'frame': Shape('frame', rectangle(200.0, 160.0), [rectangle(120.0, 90.0)]),
        'plate_offset_hole': Shape('plate_offset_hole', rectangle(210.0, 150.0),
                                   [rectangle(80.0, 80.0, centre=(45.0, 5.0))]),
        'letter_t': Shape('letter_t', letter_t),
        'letter_l': Shape('letter_l', letter_l),
        'hexagon': Shape('hexagon', hexagon),
        'ellipse': Shape('ellipse', circle(1.0) * np.array([110.0, 65.0])),
        'triangle': Shape('triangle', circle(80.0, vertices=3)),
    }


@dataclass(frozen=True)
class Appearance:
    """Photometric conditions of a scene (intensities on a 0..255 scale)."""

    table_rgb: tuple[float, float, float] = (70.0, 85.0, 60.0)
    object_rgb: tuple[float, float, float] = (215.0, 205.0, 190.0)
    gradient: float = 0.35
    texture: float = 8.0
    shadow: float = 0.3
    shadow_offset: tuple[float, float] = (8.0, 10.0)
    blur_sigma: float = 1.0
    noise_sigma: float = 4.0


def random_appearance(rng: np.random.Generator) -> Appearance:
    """Light-on-dark or dark-on-light with random gradient, texture, shadow, blur and noise."""
    dark = rng.uniform(30.0, 100.0, 3)
    light = rng.uniform(160.0, 235.0, 3)
    table, obj = (dark, light) if rng.random() < 0.5 else (light, dark)
    angle = rng.uniform(0.0, 2.0 * np.pi)
    return Appearance(tuple(table), tuple(obj), gradient=rng.uniform(0.1, 0.45),
                      texture=rng.uniform(2.0, 10.0), shadow=rng.uniform(0.15, 0.35),
                      shadow_offset=(8.0 * np.cos(angle), 8.0 * np.sin(angle)),
                      blur_sigma=rng.uniform(0.6, 1.5), noise_sigma=rng.uniform(2.0, 6.0))


def coverage(shapes: list[Shape], width: int, height: int) -> np.ndarray:
    """Fraction of each pixel covered by material, float32 (H, W) in [0, 1]."""
    scale = SUPERSAMPLE
    canvas = np.zeros((height * scale, width * scale), np.uint8)
    for shape in shapes:
        polygons = [shape.outer] + list(shape.holes)
        fixed = [np.round(((p + 0.5) * scale - 0.5) * (1 << _SHIFT_BITS)).astype(np.int32)
                 for p in polygons]
        canvas_shape = np.zeros_like(canvas)
        cv2.fillPoly(canvas_shape, fixed[:1], 255, cv2.LINE_8, _SHIFT_BITS)
        if len(fixed) > 1:
            cv2.fillPoly(canvas_shape, fixed[1:], 0, cv2.LINE_8, _SHIFT_BITS)
        canvas = np.maximum(canvas, canvas_shape)
    small = cv2.resize(canvas, (width, height), interpolation=cv2.INTER_AREA)
    return small.astype(np.float32) / 255.0


def render(shapes: list[Shape], width: int = 640, height: int = 480,
           look: Appearance | None = None, seed: int = 0) -> np.ndarray:
    """Render shapes on a table; returns an RGB uint8 image (H, W, 3)."""
    look = look or Appearance()
    rng = np.random.default_rng(seed)
    alpha = coverage(shapes, width, height)[..., None]
    vv, uu = np.mgrid[0:height, 0:width].astype(np.float32)
    direction = rng.uniform(0.0, 2.0 * np.pi)
    ramp = ((uu - width / 2) * np.cos(direction) + (vv - height / 2) * np.sin(direction))
    ramp /= max(width, height)
    illumination = (1.0 + look.gradient * ramp)[..., None]
    texture = cv2.GaussianBlur(rng.normal(0.0, 1.0, (height, width)).astype(np.float32),
                               (0, 0), 3.0)
    texture *= look.texture / max(float(texture.std()), 1e-6)
    table = np.asarray(look.table_rgb, np.float32) + texture[..., None]
    shadow_mask = np.roll(alpha[..., 0], (int(round(look.shadow_offset[1])),
                                          int(round(look.shadow_offset[0]))), axis=(0, 1))
    shadow_mask = cv2.GaussianBlur(shadow_mask, (0, 0), 6.0)[..., None]
    table = table * (1.0 - look.shadow * shadow_mask)
    colour = (1.0 - alpha) * table + alpha * np.asarray(look.object_rgb, np.float32)
    colour *= illumination
    if look.blur_sigma > 0:
        colour = cv2.GaussianBlur(colour, (0, 0), look.blur_sigma)
    colour += rng.normal(0.0, look.noise_sigma, colour.shape).astype(np.float32)
    return np.clip(colour, 0, 255).astype(np.uint8)


def random_shape(rng: np.random.Generator) -> Shape:
    """A random planar object centred near the origin (sizes for fx = 600 px at 0.5 m).

    Convex and concave polygons, ellipses, plates and rings with off-centre holes, frames
    and letter shapes (C, L, T, H) with random proportions.
    """
    kind = rng.choice(['convex', 'star', 'ellipse', 'plate', 'ring', 'frame', 'letter'])
    if kind == 'convex':
        count = int(rng.integers(3, 9))
        angles = np.linspace(0, 2 * np.pi, count, endpoint=False) + rng.normal(0, 0.15, count)
        radius = rng.uniform(70, 110)
        return Shape('convex', np.column_stack([np.cos(angles), np.sin(angles)]) * radius)
    if kind == 'star':
        count = int(rng.integers(4, 7))
        angles = np.linspace(0, 2 * np.pi, 2 * count, endpoint=False)
        radii = np.where(np.arange(2 * count) % 2 == 0, rng.uniform(95, 120), rng.uniform(60, 80))
        return Shape('star', np.column_stack([np.cos(angles), np.sin(angles)]) * radii[:, None])
    if kind == 'ellipse':
        a = rng.uniform(70, 120)
        return Shape('ellipse', circle(1.0) * np.array([a, rng.uniform(0.55, 1.0) * a]))
    if kind == 'plate':
        w, h = rng.uniform(190, 250), rng.uniform(150, 190)
        offset = (rng.uniform(-0.15, 0.15) * w, rng.uniform(-0.1, 0.1) * h)
        hole = (circle(rng.uniform(45, 60), offset) if rng.random() < 0.5
                else rectangle(rng.uniform(100, 0.55 * w), rng.uniform(90, 0.6 * h), offset))
        return Shape('plate', rectangle(w, h), [hole])
    if kind == 'ring':
        outer = rng.uniform(100, 130)
        inner = rng.uniform(60, outer - 30)
        shift = rng.uniform(0, outer - inner - 25)
        return Shape('ring', circle(outer), [circle(inner, (shift, 0.0))])
    if kind == 'frame':
        w, h = rng.uniform(200, 250), rng.uniform(170, 200)
        wall = rng.uniform(30, 45)
        return Shape('frame', rectangle(w, h), [rectangle(w - 2 * wall, h - 2 * wall)])
    stroke = rng.uniform(45, 70)
    size = rng.uniform(150, 190)
    return letter_shape(str(rng.choice(['C', 'L', 'T', 'H'])), size, stroke)


def letter_shape(letter: str, size: float, stroke: float) -> Shape:
    """A letter C, L, T or H ``size`` px across with strokes ``stroke`` px wide, centred."""
    half, s = size / 2, stroke
    outlines = {
        'L': [[-half, -half], [-half + s, -half], [-half + s, half - s], [half, half - s],
              [half, half], [-half, half]],
        'T': [[-half, -half], [half, -half], [half, -half + s], [s / 2, -half + s],
              [s / 2, half], [-s / 2, half], [-s / 2, -half + s], [-half, -half + s]],
        'H': [[-half, -half], [-half + s, -half], [-half + s, -s / 2], [half - s, -s / 2],
              [half - s, -half], [half, -half], [half, half], [half - s, half],
              [half - s, s / 2], [-half + s, s / 2], [-half + s, half], [-half, half]],
    }
    if letter == 'C':
        angles = np.linspace(0.6, 2 * np.pi - 0.6, 96)
        outer = np.column_stack([np.cos(angles), np.sin(angles)]) * half
        inner = np.column_stack([np.cos(angles[::-1]), np.sin(angles[::-1])]) * (half - s)
        return Shape('letter_C', np.vstack([outer, inner]))
    return Shape(f'letter_{letter}', np.array(outlines[letter], dtype=float))


def photo_like(shapes: list[Shape], width: int = 640, height: int = 480, seed: int = 0
               ) -> np.ndarray:
    """A harder, photograph-like rendering (RGB uint8) of shapes.

    Wood-grain table, objects with a printed texture, a soft shadow, radial vignetting with a
    colour cast, blur, noise and JPEG compression at quality 80.
    """
    rng = np.random.default_rng(seed)
    vv, uu = np.mgrid[0:height, 0:width].astype(np.float32)
    grain = 0.5 + 0.5 * np.sin(uu * 0.05 + 8.0 * np.sin(vv * 0.01) + rng.uniform(0, 6))
    tables = [[150, 110, 70], [90, 90, 95], [200, 200, 195], [60, 40, 30]]
    table = np.asarray(tables[int(rng.integers(len(tables)))], np.float32)
    table = table * (0.85 + 0.25 * grain[..., None])
    table += cv2.GaussianBlur(rng.normal(0, 6, (height, width, 3)).astype(np.float32),
                              (0, 0), 1.5)
    alpha = coverage(shapes, width, height)[..., None]
    printed = cv2.GaussianBlur(rng.normal(0, 1, (height, width)).astype(np.float32),
                               (0, 0), 4.0) * 12.0
    material = np.asarray(rng.uniform(20, 235, 3), np.float32) + printed[..., None]
    shadow = cv2.GaussianBlur(np.roll(alpha[..., 0], (6, 9), axis=(0, 1)), (0, 0), 8.0)
    colour = (1 - alpha) * table * (1 - 0.3 * shadow[..., None]) + alpha * material
    radius_sq = ((uu - width / 2) ** 2 + (vv - height / 2) ** 2) / (width / 2) ** 2
    colour *= (1 - 0.35 * radius_sq)[..., None] * np.array([1.0, 0.97, 0.9], np.float32)
    colour = cv2.GaussianBlur(colour, (0, 0), 1.1)
    colour += rng.normal(0, 3, colour.shape).astype(np.float32)
    image = np.clip(colour, 0, 255).astype(np.uint8)
    _, encoded = cv2.imencode('.jpg', image, [cv2.IMWRITE_JPEG_QUALITY, 80])
    return cv2.imdecode(encoded, cv2.IMREAD_COLOR)


def random_scene(rng: np.random.Generator, width: int = 640, height: int = 480,
                 max_objects: int = 2, varied: bool = False) -> tuple[np.ndarray, list[Shape]]:
    """A random scene of 1..max_objects non-overlapping shapes; image and truth.

    Shapes come from :func:`shape_library`, or from :func:`random_shape` when ``varied``.
    """
    library = list(shape_library().values())
    count = int(rng.integers(1, max_objects + 1))
    placed: list[Shape] = []
    occupied = np.zeros((height, width), bool)
    for _ in range(count * 20):
        if len(placed) == count:
            break
        base = random_shape(rng) if varied else library[int(rng.integers(len(library)))]
        shape = base.moved(np.array([rng.uniform(120, width - 120),
                                     rng.uniform(120, height - 120)]),
                           rng.uniform(0.0, 2.0 * np.pi))
        footprint = coverage([shape], width, height) > 0
        grown = cv2.dilate(footprint.astype(np.uint8), np.ones((31, 31), np.uint8)) > 0
        if (grown & occupied).any() or not _inside(shape, width, height, 4.0):
            continue
        occupied |= grown
        placed.append(shape)
    image = render(placed, width, height, random_appearance(rng), int(rng.integers(1 << 30)))
    return image, placed


def _inside(shape: Shape, width: int, height: int, margin: float) -> bool:
    u, v = shape.outer[:, 0], shape.outer[:, 1]
    return bool(u.min() > margin and v.min() > margin and u.max() < width - 1 - margin
                and v.max() < height - 1 - margin)


def demo_scene() -> tuple[np.ndarray, list[Shape]]:
    """The built-in demo: a plate with an off-centre hole, a ring and a letter T."""
    library = shape_library()
    shapes = [library['plate_offset_hole'].moved(np.array([170.0, 140.0]), 0.2),
              library['ring'].moved(np.array([470.0, 300.0])),
              library['letter_t'].moved(np.array([190.0, 360.0]), -0.3)]
    return render(shapes, look=Appearance(), seed=7), shapes


def small_object(rng: np.random.Generator, size: float) -> Shape:
    """A random small object about ``size`` px across: a disk (a worn coin: its radius
    wobbles by up to 3 %), an ellipse, a rounded convex polygon or a letter."""
    kind = rng.choice(['coin', 'coin', 'ellipse', 'convex', 'letter'])
    if kind == 'coin':
        angles = np.linspace(0.0, 2.0 * np.pi, 256, endpoint=False)
        wobble = 1.0 + sum(rng.uniform(-0.01, 0.01) * np.cos(k * angles + rng.uniform(0, 6))
                           for k in (2, 3, 5))
        return Shape('coin', np.column_stack([np.cos(angles), np.sin(angles)])
                     * (size / 2 * wobble)[:, None])
    if kind == 'ellipse':
        return Shape('ellipse', circle(1.0) * np.array([size / 2, rng.uniform(0.6, 0.9)
                                                        * size / 2]))
    if kind == 'convex':
        count = int(rng.integers(4, 8))
        angles = np.linspace(0, 2 * np.pi, count, endpoint=False) + rng.normal(0, 0.12, count)
        return Shape('convex', np.column_stack([np.cos(angles), np.sin(angles)]) * size / 2)
    letter = letter_shape(str(rng.choice(['L', 'T', 'H', 'C'])), size, size * rng.uniform(0.3,
                                                                                     0.4))
    return Shape(letter.name, letter.outer)


def tabletop_photo(rng: np.random.Generator, count: int = 24, width: int = 640,
                   height: int = 480, size_range: tuple[float, float] = (40.0, 80.0),
                   touching: float = 0.25) -> tuple[np.ndarray, list[Shape]]:
    """A photograph-like frame of ``count`` small objects on cloth, and the true outlines.

    What a real photograph does and :func:`render` does not: light that falls off in a pool
    and darkens the cloth in patches beyond a quadratic's reach, vignetting, a woven cloth
    texture, objects with embossed relief (shading as dark as the cloth in places) inside a
    flat rim 2-5 px wide, specular highlights that clip, rims darkened where the edge rounds
    off, and neighbours that touch
    (a share ``touching`` of the objects is placed 0.5-2 px from one already placed, the
    others 6-40 px apart). Grey or colour at random; blur, noise and JPEG at quality 85.
    """
    placed: list[Shape] = []
    occupied = np.zeros((height, width), np.uint8)
    for _ in range(count * 60):
        if len(placed) == count:
            break
        base = small_object(rng, rng.uniform(*size_range)).moved(np.zeros(2),
                                                                 rng.uniform(0, 2 * np.pi))
        if placed and rng.random() < touching:
            other = placed[int(rng.integers(len(placed)))]
            direction = rng.uniform(0, 2 * np.pi)
            unit = np.array([np.cos(direction), np.sin(direction)])
            reach_other = float(np.max((other.outer - other.outer.mean(axis=0)) @ unit))
            reach_self = float(np.max(-(base.outer @ unit)))
            centre = other.outer.mean(axis=0) + unit * (reach_other + reach_self
                                                        + rng.uniform(0.5, 2.0))
            gap = 0
        else:
            centre = np.array([rng.uniform(50, width - 50), rng.uniform(50, height - 50)])
            gap = int(rng.integers(6, 40))
        shape = base.moved(centre)
        if not _inside(shape, width, height, 6.0):
            continue
        footprint = (coverage([shape], width, height) > 0).astype(np.uint8)
        grown = cv2.dilate(footprint, np.ones((2 * gap + 1, 2 * gap + 1), np.uint8)) \
            if gap else footprint
        if (grown & occupied).any():
            continue
        occupied |= cv2.dilate(footprint, np.ones((3, 3), np.uint8))
        placed.append(shape)
    grey = rng.random() < 0.5
    vv, uu = np.mgrid[0:height, 0:width].astype(np.float32)
    pool = np.exp(-(((uu - rng.uniform(0.2, 0.8) * width) ** 2
                     + (vv - rng.uniform(0.2, 0.8) * height) ** 2)
                    / (2 * (rng.uniform(0.3, 0.6) * width) ** 2)))
    patches = cv2.GaussianBlur(rng.normal(0, 1, (height, width)).astype(np.float32), (0, 0),
                               width / 10)
    patches /= max(float(np.abs(patches).max()), 1e-6)
    light = (0.45 + 0.55 * pool) * (1.0 + rng.uniform(0.2, 0.4) * patches)
    light *= 1.0 - rng.uniform(0.2, 0.4) * (((uu - width / 2) ** 2 + (vv - height / 2) ** 2)
                                            / (width / 2) ** 2)
    weave = (np.sin(uu * rng.uniform(1.2, 1.8)) * np.sin(vv * rng.uniform(1.2, 1.8))
             + cv2.GaussianBlur(rng.normal(0, 1, (height, width)).astype(np.float32), (0, 0),
                                1.2))
    cloth_rgb = np.asarray(rng.uniform(40, 90, 3) if not grey else [rng.uniform(40, 90)] * 3,
                           np.float32)
    cloth = cloth_rgb * (1.0 + 0.06 * weave[..., None])
    metal_rgb = np.asarray(rng.uniform(140, 220, 3) if not grey else [rng.uniform(140, 220)] * 3,
                           np.float32)
    relief = cv2.GaussianBlur(rng.normal(0, 1, (height, width)).astype(np.float32), (0, 0), 2.5)
    relief /= max(float(relief.std()), 1e-6)
    gy, gx = np.gradient(relief)
    angle = rng.uniform(0, 2 * np.pi)
    shading = np.clip(1.0 + 1.2 * (gx * np.cos(angle) + gy * np.sin(angle)), 0.25, 1.6)
    alpha = coverage(placed, width, height)
    inside = cv2.GaussianBlur(alpha, (0, 0), 2.0)  # < 1 near the edge: the rounded rim
    rim = 0.7 + 0.3 * np.clip((inside - 0.5) * 2.0, 0.0, 1.0)
    depth = cv2.distanceTransform((alpha > 0.5).astype(np.uint8), cv2.DIST_L2, 3)
    shading = 1.0 + (shading - 1.0) * np.clip((depth - 2.0) / 3.0, 0.0, 1.0)  # flat rim
    highlight = (cv2.GaussianBlur((rng.random((height, width)) > 0.9993).astype(np.float32),
                                  (0, 0), 1.5) * 400.0)
    metal = metal_rgb * (shading * rim)[..., None] + highlight[..., None]
    shadow = cv2.GaussianBlur(np.roll(alpha, (3, 4), axis=(0, 1)), (0, 0), 3.0)
    colour = ((1 - alpha)[..., None] * cloth * (1 - 0.35 * shadow)[..., None]
              + alpha[..., None] * metal) * light[..., None]
    colour = cv2.GaussianBlur(colour, (0, 0), 0.8)
    colour += rng.normal(0, 2.5, colour.shape).astype(np.float32)
    image = np.clip(colour, 0, 255).astype(np.uint8)
    _, encoded = cv2.imencode('.jpg', image, [cv2.IMWRITE_JPEG_QUALITY, 85])
    image = cv2.imdecode(encoded, cv2.IMREAD_COLOR)
    return (image[..., 0].copy() if grey else image), placed
