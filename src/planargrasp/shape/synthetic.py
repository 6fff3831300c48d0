"""Seeded synthetic shape classes like the MPEG-7 bottles and keys of the paper, and guitars.

Shapes are polygons in an object frame (length 1 along +x, thin end -- bottle neck, key teeth,
guitar neck -- at +x), rotated, scaled and translated into a square image, rasterized by
`skimage.draw.polygon`.
Every cross-section perpendicular to the axis is an interval containing the axis, so the union
of the parts is one component without holes.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from PIL import Image
from scipy import ndimage
from skimage.draw import polygon as _fill_polygon

from planargrasp.errors import InputError

if TYPE_CHECKING:
    from planargrasp.shape.classes import AlignedShape

__all__ = [
    "CLASS_NAMES",
    "bottle_mask",
    "guitar_mask",
    "key_mask",
    "shape_class",
    "synthetic_class",
    "write_class",
]

CLASS_NAMES: tuple[str, ...] = ("bottle", "key", "guitar")


def _superellipse(center: tuple[float, float], a: float, b: float, p: float) -> np.ndarray:
    """Closed outline `|x/a|**p + |y/b|**p = 1` around `center`, shape (128, 2)."""
    t = np.linspace(0.0, 2.0 * np.pi, 128, endpoint=False)
    cs = np.column_stack([np.cos(t), np.sin(t)])
    return np.asarray(center) + np.array([a, b]) * np.sign(cs) * np.abs(cs) ** (2.0 / p)


def _wobble(rng: np.random.Generator, x: np.ndarray, amplitude: float) -> np.ndarray:
    """Smooth random relative outline perturbation `1 + sum of 3 low-frequency sines`."""
    k = np.arange(1, 4)[:, None]
    waves = rng.uniform(0.0, amplitude / k) * np.sin(k * np.pi * x + rng.uniform(0, 7, (3, 1)))
    return 1.0 + waves.sum(axis=0)


def _render(
    build: Callable[[np.random.Generator], tuple[list[np.ndarray], list[np.ndarray]]],
    rng: ArrayLike | np.random.Generator | None,
    size: int,
    margin: int,
    max_rotation: float,
) -> np.ndarray:
    """Build object-frame polygons, rotate, scale, translate and rasterize them."""
    size, margin = operator.index(size), operator.index(margin)
    if margin < 1:
        raise InputError(f"expected an integer >= 1, got {margin}", source="margin")
    if size - 2 * margin < 48:
        raise InputError(f"expected an integer >= 2 * margin + 48, got {size}", source="size")
    max_rotation = float(max_rotation)
    if not 0.0 <= max_rotation <= np.pi:
        raise InputError(f"expected a value in [0, pi], got {max_rotation}", source="max_rotation")
    rng = np.random.default_rng(rng)
    parts, cuts = build(rng)
    theta = rng.uniform(-max_rotation, max_rotation)
    c, s = np.cos(theta), np.sin(theta)
    # y is flipped so that the object's y axis points up in the image (rows grow downwards).
    rot = np.array([[c, -s], [s, c]]) @ np.diag([1.0, -1.0])
    parts, cuts = [p @ rot.T for p in parts], [p @ rot.T for p in cuts]
    points = np.concatenate(parts)
    lo, hi = points.min(axis=0), points.max(axis=0)
    first, last = margin + 1.0, size - margin - 2.0  # pixel centres allowed for the object
    scale = rng.uniform(0.6, 0.95) * (last - first) / np.max(hi - lo)  # of the room available
    offset = rng.uniform(first - scale * lo, last - scale * hi)
    mask = np.zeros((size, size), dtype=bool)
    for q in (part * scale + offset for part in parts):
        mask[_fill_polygon(q[:, 1], q[:, 0], shape=mask.shape)] = True
    # Safety net against rasterization slivers: keep the largest 8-connected piece, fill it.
    labels = ndimage.label(mask, structure=np.ones((3, 3)))[0]
    mask = labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1
    mask = ndimage.binary_fill_holes(mask)
    for q in (cut * scale + offset for cut in cuts):
        mask[_fill_polygon(q[:, 1], q[:, 0], shape=mask.shape)] = False
    return mask


def _bottle_parts(rng: np.random.Generator) -> tuple[list[np.ndarray], list[np.ndarray]]:
    body, shoulder = rng.uniform(0.42, 0.62), rng.uniform(0.08, 0.2)
    wb = rng.uniform(0.11, 0.17)  # body half-width
    wn = wb * rng.uniform(0.3, 0.5)  # neck half-width
    corner, taper = wb * rng.uniform(0.1, 0.6), rng.uniform(-0.08, 0.08)  # taper > 0: wide base
    s_curve, p = rng.uniform(), rng.uniform(1.0, 2.5)  # shoulder: S-curve vs round/conical
    neck_taper = rng.uniform(0.0, 0.15)
    lip_len, lip_width = rng.uniform(0.02, 0.06) * (rng.random() < 0.7), rng.uniform(1.1, 1.35)
    x = np.linspace(0.0, 1.0, 512)
    r = wb * (1.0 + taper * (1.0 - 2.0 * np.clip(x / body, 0.0, 1.0)))
    r -= corner - np.sqrt(corner**2 - np.clip(corner - x, 0.0, None) ** 2)  # rounded corners
    t = np.clip((x - body) / shoulder, 0.0, 1.0)
    f = s_curve * t * t * (3 - 2 * t) + (1 - s_curve) * (1 - (1 - t**p) ** (1 / p))
    r = np.where(x > body, wb * (1.0 - taper) * (1.0 - f) + wn * f, r)
    tn = (x - body - shoulder) / (1.0 - body - shoulder)
    r = np.where(tn > 0, wn * (1.0 - neck_taper * tn), r)
    r = np.where(x > 1.0 - lip_len, wn * (1.0 - neck_taper) * lip_width, r)
    upper = np.column_stack([x, r * _wobble(rng, x, 0.02)])
    lower = np.column_stack([x, -r * _wobble(rng, x, 0.02)])[::-1]
    return [np.concatenate([upper, lower])], []


def _key_parts(rng: np.random.Generator, holes: bool) -> tuple[list[np.ndarray], list[np.ndarray]]:
    a = rng.uniform(0.15, 0.22)  # head half-length along the axis
    b = min(a * rng.uniform(0.85, 1.3), 0.25)  # head half-width
    p = 2.0 if rng.random() < 0.5 else rng.uniform(3.0, 6.0)  # disc or rounded rectangle
    parts = [_superellipse((a, 0.0), a, b, p)]
    ws = rng.uniform(0.04, 0.06)  # blade half-width
    if rng.random() < 0.5:  # collar between head and blade
        cw, cl = ws * rng.uniform(1.25, 1.7), 2 * a + rng.uniform(0.02, 0.08)
        parts.append(np.array([[1.5 * a, -cw], [cl, -cw], [cl, cw], [1.5 * a, cw]]))
    tip = rng.uniform(0.03, 0.07)
    n_teeth, depth = int(rng.integers(3, 7)), rng.uniform(0.03, 0.055)
    start = 2 * a + (1 - 2 * a - tip) * rng.uniform(0.05, 0.4)
    edges = np.linspace(start, 1.0 - tip * rng.uniform(1.0, 1.5), n_teeth + 1)
    blade = [(1.4 * a, ws), (1.0 - tip, ws), (1.0, ws * rng.uniform(-0.2, 0.5))]
    blade.append((1.0, -ws * rng.uniform(0.3, 1.0)))
    for left, right in zip(edges[-2::-1], edges[:0:-1], strict=True):
        d, e = -ws - depth * rng.uniform(0.35, 1.0), (right - left) * rng.uniform(0.05, 0.45)
        blade += [(right, -ws), (right - e, d), (left + e, d), (left, -ws)]
    blade.append((1.4 * a, -ws))
    parts.append(np.array(blade))
    # Drawn with or without `holes`, so that a holed key is the solid key of the same seed.
    radius, center = min(a, b) * rng.uniform(0.25, 0.42), a * rng.uniform(0.75, 1.0)
    return parts, [_superellipse((center, 0.0), radius, radius, 2.0)] if holes else []


def _guitar_parts(rng: np.random.Generator) -> tuple[list[np.ndarray], list[np.ndarray]]:
    lower = rng.uniform(0.15, 0.19)  # lower bout half-width (and half-length)
    upper = lower * rng.uniform(0.65, 0.85)  # upper bout
    gap = rng.uniform(0.75, 0.95)  # bout centers apart, in bout radii: the waist's depth
    x1 = lower * rng.uniform(0.95, 1.05)
    x2 = x1 + gap * (lower + upper)
    p = rng.uniform(2.0, 2.6)  # round (2) to slightly squarer bouts
    parts = [_superellipse((x1, 0.0), x1, lower, p), _superellipse((x2, 0.0), upper, upper, p)]
    neck = rng.uniform(0.022, 0.032)  # neck half-width
    head = neck * rng.uniform(1.3, 1.8)  # headstock half-width
    start = 1.0 - rng.uniform(0.08, 0.13)  # the head (the bouts end before 0.7)
    parts.append(np.array([[x2, -neck], [start, -neck], [start, neck], [x2, neck]]))
    parts.append(np.array([[start, -head], [1.0, -head * 0.9], [1.0, head * 0.9], [start, head]]))
    return parts, []


def bottle_mask(
    rng: ArrayLike | np.random.Generator | None = None,
    *,
    size: int = 256,
    margin: int = 12,
    max_rotation: float = np.pi,
) -> np.ndarray:
    """Random bottle silhouette: body, shoulder, neck and (in 70% of samples) a lip.

    Parameters
    ----------
    rng
        Seed or generator, passed to `numpy.random.default_rng`.
    size
        Side of the square image in pixels.
    margin
        Least number of background pixels between the object and the image border.
    max_rotation
        The in-plane rotation is uniform in `[-max_rotation, max_rotation]` radians.

    Returns
    -------
    mask : (size, size) bool ndarray
        One 8-connected component without holes; the neck is the thin end.

    Examples
    --------
    >>> bottle_mask(0, size=128).shape
    (128, 128)
    """
    return _render(_bottle_parts, rng, size, margin, max_rotation)


def key_mask(
    rng: ArrayLike | np.random.Generator | None = None,
    *,
    size: int = 256,
    margin: int = 12,
    max_rotation: float = np.pi,
    holes: bool = False,
) -> np.ndarray:
    """Random key silhouette: a disc or rounded-rectangle head, a blade and 3-6 teeth.

    Parameters
    ----------
    rng, size, margin, max_rotation
        As in `bottle_mask`.
    holes
        If True, the head has a round hole (ring-like head, as in some real keys); the mask
        then has exactly one hole. By default masks are hole-free.

    Returns
    -------
    mask : (size, size) bool ndarray
        One 8-connected component; the teeth are the thin end.
    """
    return _render(partial(_key_parts, holes=bool(holes)), rng, size, margin, max_rotation)


def guitar_mask(
    rng: ArrayLike | np.random.Generator | None = None,
    *,
    size: int = 256,
    margin: int = 12,
    max_rotation: float = np.pi,
) -> np.ndarray:
    """Random guitar silhouette: a lower and an upper bout with a waist, a neck and a head.

    Parameters
    ----------
    rng, size, margin, max_rotation
        As in `bottle_mask`.

    Returns
    -------
    mask : (size, size) bool ndarray
        One 8-connected component without holes; the neck is the thin end.
    """
    return _render(_guitar_parts, rng, size, margin, max_rotation)


def shape_class(
    name: str,
    *,
    n: int = 20,
    rng: ArrayLike | np.random.Generator | None = None,
    size: int = 256,
) -> list[np.ndarray]:
    """`n` random silhouettes of class `name` ("bottle", "key" or "guitar"), from one generator.

    Parameters
    ----------
    name
        One of `CLASS_NAMES`.
    n, rng, size
        Number of masks (the first `k` do not depend on `n`), seed or generator, image side.

    Returns
    -------
    masks : list of (size, size) bool ndarray
    """
    if name not in CLASS_NAMES:
        valid = ", ".join(repr(c) for c in CLASS_NAMES)
        raise InputError(f"expected one of {valid}, got {name!r}", source="name")
    if (n := operator.index(n)) < 0:
        raise InputError(f"expected an integer >= 0, got {n}", source="n")
    rng = np.random.default_rng(rng)
    draw = {"bottle": bottle_mask, "key": key_mask, "guitar": guitar_mask}[name]
    return [draw(rng, size=size) for _ in range(n)]


def write_class(
    directory: str | Path,
    name: str,
    *,
    n: int = 20,
    rng: ArrayLike | np.random.Generator | None = None,
    size: int = 256,
) -> list[Path]:
    """Write `shape_class(name, ...)` as 0/255 grayscale PNGs with MPEG-7 file names.

    Names as in MPEG-7 CE-Shape-1: `bottle-01.png`, `bottle-02.png`, ...; `key-1.png`, ...;
    `guitar-1.png`, ...

    Parameters
    ----------
    directory
        Folder to write to; created if needed.
    name, n, rng, size
        As in `shape_class`.

    Returns
    -------
    paths : list of Path
        The files written, in order.
    """
    masks = shape_class(name, n=n, rng=rng, size=size)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, mask in enumerate(masks, start=1):
        paths.append(directory / (f"bottle-{i:02d}.png" if name == "bottle" else f"{name}-{i}.png"))
        Image.fromarray(mask.astype(np.uint8) * 255).save(paths[-1])
    return paths


def synthetic_class(
    name: str,
    *,
    n: int = 20,
    rng: ArrayLike | np.random.Generator | None = None,
    size: int = 256,
    blur_order: int | None = None,
    smoothing: float = 1e-3,
) -> list[AlignedShape]:
    """The built-in class `name`, fitted and aligned like `~planargrasp.shape.classes.load_class`.

    The masks of `shape_class` go through the same pipeline as image files (clean, blur,
    boundary, spline fit, alignment) without touching the disk.

    Parameters
    ----------
    name : str
        One of `CLASS_NAMES` ("bottle", "key" or "guitar").
    n : int
        Number of shapes.
    rng : None, int or numpy.random.Generator
        Seed or generator (SPEC 7).
    size : int
        Side of the square images in pixels.
    blur_order : int, optional
        Binomial blur order before tracing the boundary; default relative to the object's size,
        as for image files.
    smoothing : float
        Spline smoothing (see `~planargrasp.shape.fit.fit_closed_spline`).

    Returns
    -------
    list of AlignedShape
        ``source`` is ``"synthetic <name> <i>"`` (1-based; no file exists), ``image_shape``
        is ``(size, size)``.

    Examples
    --------
    >>> import planargrasp as pg
    >>> keys = pg.synthetic_class("key", n=3, rng=0, size=128)
    >>> len(keys), keys[0].source
    (3, 'synthetic key 1')
    """
    from planargrasp.shape.classes import AlignedShape, align_spline, fit_contour
    from planargrasp.shape.contour import contour_from_image
    from planargrasp.shape.masks import blur_mask, clean_mask

    shapes = []
    for i, mask in enumerate(shape_class(name, n=n, rng=rng, size=size), start=1):
        source = f"synthetic {name} {i}"
        silhouette = blur_mask(clean_mask(mask, source=source), order=blur_order, source=source)
        contour = contour_from_image(silhouette, source=source)
        spline, report = fit_contour(contour, smoothing=smoothing, max_error=1.0)
        aligned, inv, inv_offset = align_spline(spline)
        shapes.append(AlignedShape(aligned, inv, inv_offset, report, source, mask.shape, 1.0))
    return shapes
