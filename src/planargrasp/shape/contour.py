"""Boundary chains: the closed outline of a silhouette as points with an arc-length parameter.

Frame (paper, Section IV-A): right-handed, ``x = col * pixel_size``,
``y = ((H - 1) - row) * pixel_size`` for an image of ``H`` rows; pixel centres sit at integer
(row, col). A :class:`Contour` is closed implicitly (the last point is not repeated) and runs
counter-clockwise (positive signed area), so the object is on the left of the direction of travel.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Literal

import numpy as np

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.images import MaskInfo, mask_from_file
from planargrasp.shape.masks import Silhouette, blur_mask, border_sides, clean_mask

__all__ = [
    "Contour",
    "contour_from_file",
    "contour_from_image",
    "image_coords_from_points",
    "points_from_image_coords",
]


@dataclass(frozen=True, eq=False)
class Contour:
    """A closed, counter-clockwise chain of boundary points.

    Parameters
    ----------
    points : (N, 2) array_like of float
        (x, y) vertices, N >= 3, finite, counter-clockwise, last point not equal to the first.
        Stored as a read-only float copy. Use :func:`planargrasp.shape.outlines.contour_from_points`
        to validate and orient arbitrary polygons.
    source : str or None
        Where the points came from (file name), for messages.
    info : MaskInfo or None
        How the image was read (polarity, threshold, border), for contours traced from one.
    """

    points: np.ndarray
    source: str | None = None
    info: MaskInfo | None = None

    def __post_init__(self) -> None:
        p = np.array(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
            raise InputError(
                f"expected points of shape (N, 2), N >= 3, got {p.shape}", source="points"
            )
        if not np.isfinite(p).all():
            row = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
            raise InputError(f"expected finite points, got {p[row]} at row {row}", source="points")
        if _signed_area(p) <= 0:
            raise InputError(
                f"expected counter-clockwise points (positive signed area), got signed area"
                f" {_signed_area(p):g}; use outlines.contour_from_points() to orient them",
                source="points",
            )
        p.flags.writeable = False
        object.__setattr__(self, "points", p)

    @property
    def n_points(self) -> int:
        """Number of points N."""
        return self.points.shape[0]

    @cached_property
    def arclength(self) -> np.ndarray:
        """(N,) cumulative distance along the chain from point 0 (``arclength[0] == 0``)."""
        s = np.concatenate([[0.0], np.cumsum(self._edge_lengths[:-1])])
        s.flags.writeable = False
        return s

    @cached_property
    def length(self) -> float:
        """Perimeter of the closed chain, including the segment from the last point to the first."""
        return float(self._edge_lengths.sum())

    @cached_property
    def area(self) -> float:
        """Enclosed (signed, hence positive) polygon area."""
        return _signed_area(self.points)

    @cached_property
    def centroid(self) -> np.ndarray:
        """(2,) centroid of the enclosed polygon."""
        p, q = self.points, _shifted(self.points, 1)
        cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        c = ((p + q) * cross[:, None]).sum(axis=0) / (6 * self.area)
        c.flags.writeable = False
        return c

    @cached_property
    def _edge_lengths(self) -> np.ndarray:
        return np.linalg.norm(_shifted(self.points, 1) - self.points, axis=1)


def points_from_image_coords(
    coords: np.ndarray, *, image_shape: tuple[int, ...], pixel_size: float = 1.0
) -> np.ndarray:
    """Map image ``(..., 2)`` (row, col) positions to shape-frame (x, y) points.

    ``x = col * pixel_size``, ``y = ((H - 1) - row) * pixel_size`` with ``H = image_shape[0]``.

    Parameters
    ----------
    coords : (..., 2) array
        Positions (row, col) in the image.
    image_shape : tuple
        Shape of the image, ``(H, W, ...)``.
    pixel_size : float
        Length of one pixel in shape units.

    Returns
    -------
    (..., 2) array
        Points (x, y) in the shape frame.
    """
    rc = np.asarray(coords, dtype=float)
    return np.stack([rc[..., 1], (image_shape[0] - 1) - rc[..., 0]], axis=-1) * pixel_size


def image_coords_from_points(
    points: np.ndarray, *, image_shape: tuple[int, ...], pixel_size: float = 1.0
) -> np.ndarray:
    """Map shape-frame ``(..., 2)`` (x, y) points back to image (row, col) positions.

    The inverse of :func:`points_from_image_coords`: ``row = (H - 1) - y / pixel_size``,
    ``col = x / pixel_size``.

    Parameters
    ----------
    points : (..., 2) array
        Points (x, y) in the shape frame.
    image_shape : tuple
        Shape of the image, ``(H, W, ...)``.
    pixel_size : float
        Length of one pixel in shape units.

    Returns
    -------
    (..., 2) array
        Positions (row, col), not rounded.

    Examples
    --------
    >>> image_coords_from_points([[2.0, 0.0]], image_shape=(10, 20))
    array([[9., 2.]])
    """
    xy = np.asarray(points, dtype=float) / pixel_size
    return np.stack([(image_shape[0] - 1) - xy[..., 1], xy[..., 0]], axis=-1)


def contour_from_image(
    image: Silhouette | np.ndarray,
    *,
    level: float = 0.5,
    pixel_size: float = 1.0,
    source: str | None = None,
) -> Contour:
    """Sub-pixel outer boundary of a blurred silhouette at ``level``.

    Parameters
    ----------
    image : Silhouette or (H, W) array_like of float
        A :class:`~planargrasp.shape.masks.Silhouette` from
        :func:`~planargrasp.shape.masks.blur_mask`
        (points come out in the frame of the original, unpadded mask), or a plain gray image
        that is below ``level`` all along its border.
    level
        Iso-level of the boundary (0.5: half way between background 0 and object 1).
    pixel_size
        Length of one pixel in user units; points are in those units.
    source
        Name for messages and for the result (default: the silhouette's source).

    Returns
    -------
    Contour
        The closed chain (marching squares: the chains of :func:`skimage.measure.find_contours`,
        point for point, traced in compiled code) enclosing the largest area: the outer
        boundary. Repeated consecutive points removed, counter-clockwise.

    Warns
    -----
    ShapeWarning
        When the level set has other pieces outside holes (blur split the object); they are
        dropped.
    """
    info = None
    if isinstance(image, Silhouette):
        arr, offset, shape, info = image.image, image.offset, image.shape, image.info
        source = source if source is not None else image.source
    else:
        arr = np.asarray(image, dtype=float)
        if arr.ndim != 2:
            raise InputError(f"expected a 2-D image (H, W), got shape {arr.shape}", source="image")
        offset, shape = np.zeros(2), arr.shape
    _check_positive(pixel_size, "pixel_size")
    lo, hi = float(np.nanmin(arr)), float(np.nanmax(arr))
    if not (np.isfinite(level) and lo < level < hi):
        raise InputError(
            f"expected a level strictly between the image's min {lo:g} and max {hi:g},"
            f" got {level!r}",
            source="level",
        )
    chains = [c for c in _level_chains(arr, level) if len(c) > 3]
    closed = [c[:-1] for c in chains if np.array_equal(c[0], c[-1])]
    if not closed:
        raise InputError(
            f"no closed boundary at level {level:g}: the object reaches the image border;"
            " expected background all around (pad the image, or use masks.blur_mask())",
            source=source,
        )
    areas = np.array([_signed_area(c) for c in closed])
    best = int(np.argmax(np.abs(areas)))
    pieces = np.sign(areas) == np.sign(areas[best])
    if pieces.sum() > 1:
        dropped = float(np.abs(areas[pieces]).sum() - abs(areas[best]))
        warnings.warn(
            f"{source + ': ' if source else ''}boundary at level {level:g} has"
            f" {pieces.sum() - 1} extra piece(s) (area {dropped:.3g} px^2); kept the largest",
            ShapeWarning,
            stacklevel=2,
        )
    rc = closed[best] - offset
    rc = rc[np.linalg.norm(rc - _shifted(rc, -1), axis=1) > 1e-9]
    points = points_from_image_coords(rc, image_shape=shape, pixel_size=pixel_size)
    if _signed_area(points) < 0:
        points = _shifted(points[::-1], -1)
    return Contour(points, source=source, info=info)


def contour_from_file(
    path: str | os.PathLike[str],
    *,
    blur_order: int | None = None,
    threshold: float | None = None,
    polarity: Literal["auto", "bright", "dark"] = "auto",
    level: float = 0.5,
    pixel_size: float = 1.0,
    strict_border: bool = False,
    max_pixels: int | None = None,
) -> Contour:
    """Outer boundary of the object in an image file: read, clean, blur, trace.

    Parameters
    ----------
    path
        Image file (see :func:`~planargrasp.shape.images.mask_from_file`).
    blur_order
        Binomial blur order (see :func:`~planargrasp.shape.masks.binomial_kernel`). Default:
        relative to the object's size (:func:`~planargrasp.shape.masks.blur_order_for_size`),
        so the result does not depend on the image's resolution.
    threshold, polarity, max_pixels
        Passed to :func:`~planargrasp.shape.images.mask_from_file` (``max_pixels``: the
        largest image read, checked before decoding; default from the environment variable
        ``PLANARGRASP_MAX_IMAGE_PIXELS``, else 64 megapixels).
    strict_border
        Passed to :func:`~planargrasp.shape.masks.clean_mask`: refuse objects touching the
        image border (default: accept them, with a warning and ``info.border`` set).
    level, pixel_size
        Passed to :func:`contour_from_image`.

    Returns
    -------
    Contour
        With ``source == str(path)``, points in the original image's frame, and ``info`` saying
        how the image was read (its ``border`` lists the sides the object touches).
    """
    source = os.fspath(path)
    mask, info = mask_from_file(path, threshold=threshold, polarity=polarity, max_pixels=max_pixels)
    mask = clean_mask(mask, strict_border=strict_border, source=source)
    info = replace(info, border=border_sides(mask))
    silhouette = blur_mask(mask, order=blur_order, source=source, info=info)
    return contour_from_image(silhouette, level=level, pixel_size=pixel_size, source=source)


def _level_chains(image: np.ndarray, level: float) -> list[np.ndarray]:
    """Iso-level chains of an image, as ``skimage.measure.find_contours(image, level)``.

    Parameters
    ----------
    image : (H, W) array_like of float
        The image; NaN pixels are missing data.
    level : float
        The iso-level.

    Returns
    -------
    list of (M, 2) float ndarray
        (row, col) points of each chain, in scikit-image's order; a closed chain repeats its
        first point at the end.
    """
    from planargrasp.shape._image_ops import level_chains

    arr = np.ascontiguousarray(image, dtype=np.float64)
    if arr.shape[0] < 2 or arr.shape[1] < 2:
        return []
    return level_chains(arr, level)  # compiled, or scikit-image's on a cold cache


def _signed_area(p: np.ndarray) -> float:
    """Shoelace signed area of a closed polygon ``(N, 2)``; positive when counter-clockwise."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, _shifted(y, 1)) - np.dot(_shifted(x, 1), y))


def _shifted(a: np.ndarray, k: int) -> np.ndarray:
    """``np.roll(a, -k, axis=0)`` without its overhead: element ``i`` is ``a[(i + k) % len(a)]``."""
    k %= len(a)
    return np.concatenate((a[k:], a[:k]))


def _check_positive(value: float, name: str) -> None:
    if isinstance(value, bool) or not (np.isscalar(value) and np.isfinite(value) and value > 0):
        raise InputError(f"expected a finite positive number, got {value!r}", source=name)
