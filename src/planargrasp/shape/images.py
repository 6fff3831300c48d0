"""Silhouette images: read a file into a boolean mask, clean it, blur it (paper, Section IV-A).

The object is the *bright* part of the image. A mask is a boolean ``(H, W)`` array indexed
``[row, col]``; :func:`blur_mask` returns a :class:`Silhouette`, a padded float image whose
``offset`` maps its pixels back to the mask: ``original (row, col) = blurred (row, col) - offset``.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import numpy as np
from PIL import Image, UnidentifiedImageError
from scipy import ndimage

from planargrasp.errors import InputError, ShapeWarning

__all__ = ["Silhouette", "binomial_kernel", "blur_mask", "clean_mask", "read_mask"]

MIN_PIXELS = 16
"""Smallest object accepted by :func:`clean_mask`, in pixels."""
MIN_EXTENT = 4
"""Smallest height and width of the object's bounding box accepted by :func:`clean_mask`."""
_MARGIN = 2  # background rows/cols kept around the blurred object's support
_NATIVE_MODES = ("1", "L", "LA", "RGB", "RGBA", "I", "F")  # Pillow modes read without conversion


def read_mask(path: str | os.PathLike[str], *, threshold: float | None = None) -> np.ndarray:
    """Read an image file (PNG, GIF, BMP, TIFF, JPEG, ...) into a foreground mask.

    Parameters
    ----------
    path
        Image file readable by Pillow. Multi-frame files use their first frame.
    threshold
        Foreground is ``gray > threshold``. Default: midway between the smallest and largest gray
        value, so 0/1 and 0/255 masks both work and JPEG noise does not matter.

    Returns
    -------
    mask : (H, W) bool ndarray
        True on the object (the bright pixels).

    Notes
    -----
    The gray image is the palette colour's or pixel's luma (ITU-R 601). An image whose alpha
    (or palette transparency) varies is read from its alpha alone: the opaque part is the
    object, whatever its colour (e.g. a black shape on a transparent canvas).

    Raises
    ------
    InputError
        Missing, unreadable or truncated file, constant image, empty or full mask.
    """
    source = os.fspath(path)
    if not os.path.isfile(source):
        raise InputError("file not found (expected an image file)", source=source)
    try:
        with Image.open(source) as img:
            img.load()
            gray = _gray_from_image(img)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, EOFError) as exc:
        raise InputError(
            f"cannot read image (expected PNG, GIF, BMP, TIFF or JPEG; got a corrupted, truncated"
            f" or non-image file: {exc})",
            source=source,
        ) from None
    lo, hi = float(gray.min()), float(gray.max())
    if threshold is None:
        if lo == hi:
            raise InputError(f"image is constant (every pixel is {lo:g}); no object", source=source)
        threshold = (lo + hi) / 2
    elif not _is_finite_number(threshold):
        raise InputError(f"expected a finite number, got {threshold!r}", source="threshold")
    mask = gray > threshold
    n = int(np.count_nonzero(mask))
    if n == 0:
        raise InputError(
            f"empty mask: no pixel above threshold {threshold:g} (gray range {lo:g}..{hi:g});"
            " expected a bright object on a dark background",
            source=source,
        )
    if n == mask.size:
        raise InputError(
            f"mask fills the whole image: every pixel is above threshold {threshold:g} (gray range"
            f" {lo:g}..{hi:g}); expected a bright object on a dark background",
            source=source,
        )
    return mask


def _gray_from_image(img: Image.Image) -> np.ndarray:
    """Gray float image of a loaded Pillow image (alpha handled as in :func:`read_mask`)."""
    if img.mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif img.mode not in _NATIVE_MODES and not img.mode.startswith("I;"):
        img = img.convert("RGBA" if "A" in img.getbands() else "RGB")
    a = np.asarray(img, dtype=float)
    if a.ndim == 2:
        return a
    if img.mode in ("LA", "RGBA") and a[..., -1].min() < a[..., -1].max():
        return a[..., -1]
    return a[..., 0] if img.mode == "LA" else a[..., :3] @ np.array([0.299, 0.587, 0.114])


def clean_mask(
    mask: np.ndarray, *, allow_border: bool = False, source: str | None = None
) -> np.ndarray:
    """Keep the largest object of a mask and fill its holes.

    Parameters
    ----------
    mask : (H, W) array_like of bool or 0/1
        Foreground mask, e.g. from :func:`read_mask`.
    allow_border
        If False (default), an object touching the image border is an error, since its boundary
        would be cut there. If True the outside of the image counts as background (the boundary
        then runs along the image edge; :func:`blur_mask` pads the image).
    source
        Name used in messages (file name).

    Returns
    -------
    mask : (H, W) bool ndarray
        One 4-connected object without holes.

    Warns
    -----
    ShapeWarning
        When other components were dropped (pixels touching only at a corner are separate
        components) or holes were filled (a hole is a background region, 8-connected, that does
        not reach the border).

    Raises
    ------
    InputError
        Not a 2-D 0/1 mask, empty or full mask, object on the border, object too small (fewer
        than ``MIN_PIXELS`` pixels or a bounding box under ``MIN_EXTENT`` pixels).
    """
    mask = _check_mask(mask, source)
    labels, n_comp = ndimage.label(mask)
    sizes = np.bincount(labels.ravel())[1:]
    keep = labels == 1 + int(np.argmax(sizes))
    if n_comp > 1:
        warnings.warn(
            f"{_name(source)}dropped {n_comp - 1} extra component(s) ({mask.sum() - sizes.max()}"
            f" px); kept the largest ({sizes.max()} px)",
            ShapeWarning,
            stacklevel=2,
        )
    background, _ = ndimage.label(~keep, structure=np.ones((3, 3), bool))
    outside = np.unique(
        np.concatenate([background[[0, -1]].ravel(), background[:, [0, -1]].ravel()])
    )
    holes = (background > 0) & ~np.isin(background, outside)
    if holes.any():
        n_holes = np.unique(background[holes]).size
        keep |= holes
        warnings.warn(
            f"{_name(source)}filled {n_holes} hole(s) ({holes.sum()} px)",
            ShapeWarning,
            stacklevel=2,
        )
    rows, cols = np.nonzero(keep)
    height, width = int(np.ptp(rows)) + 1, int(np.ptp(cols)) + 1
    if rows.size < MIN_PIXELS or min(height, width) < MIN_EXTENT:
        raise InputError(
            f"object too small: {rows.size} pixels, bounding box {height} x {width}; expected at"
            f" least {MIN_PIXELS} pixels and {MIN_EXTENT} x {MIN_EXTENT}",
            source=source,
        )
    edges = {"top": keep[0], "bottom": keep[-1], "left": keep[:, 0], "right": keep[:, -1]}
    sides = [side for side, pixels in edges.items() if pixels.any()]
    if sides and not allow_border:
        raise InputError(
            f"object touches the image border ({', '.join(sides)}), so its boundary would be cut;"
            " expected background all around: pad the image, or pass allow_border=True"
            " (CLI: --allow-border) to treat the outside as background (a dark object on a"
            " bright background must be inverted)",
            source=source,
        )
    return keep


def binomial_kernel(order: int) -> np.ndarray:
    """Binomial smoothing kernel: row ``order`` of Pascal's triangle divided by ``2**order``.

    Parameters
    ----------
    order
        Non-negative integer; 0 gives ``[1.0]`` (no blur). The kernel's variance is ``order / 4``.

    Returns
    -------
    kernel : (order + 1,) float ndarray
        Sums to 1.

    Examples
    --------
    >>> binomial_kernel(4) * 16
    array([1., 4., 6., 4., 1.])
    """
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
        raise InputError(f"expected a non-negative integer, got {order!r}", source="order")
    kernel = np.ones(1)
    for _ in range(int(order)):
        kernel = np.convolve(kernel, [0.5, 0.5])
    return kernel


@dataclass(frozen=True, eq=False)
class Silhouette:
    """A blurred, padded silhouette image (returned by :func:`blur_mask`).

    Attributes
    ----------
    image : (H + 2 * 2 + order, W + 2 * 2 + order) float ndarray
        Blurred mask, values in [0, 1], zero on its outer two rows and columns. Read-only.
    offset : (2,) float ndarray
        (rows, cols) to subtract from a position in ``image`` to get the position in the original
        mask: ``2 + order / 2`` (a half-integer for odd orders, whose kernel centre lies between
        pixels).
    shape : tuple of int
        The original mask's (H, W).
    source : str or None
        Where the mask came from (file name), for messages.
    """

    image: np.ndarray
    offset: np.ndarray
    shape: tuple[int, int]
    source: str | None = None


def blur_mask(mask: np.ndarray, *, order: int = 4, source: str | None = None) -> Silhouette:
    """Blur a mask with a separable binomial filter, padding it with background.

    Parameters
    ----------
    mask : (H, W) array_like of bool or 0/1
        Object mask, e.g. from :func:`clean_mask`.
    order
        Binomial kernel order (see :func:`binomial_kernel`); 0 = no blur.
    source
        Name kept in the result for messages.

    Returns
    -------
    Silhouette
        The full convolution of the zero-padded mask: the blurred object never reaches the
        border, so its half-level boundary is a closed curve.

    Notes
    -----
    The kernel is symmetric, so straight edges stay in place at the half level; a curved edge
    moves inward by about ``sigma**2 * curvature / 2`` (``sigma**2 = order / 4`` px**2), so the
    half-level outline encloses about ``pixel count - pi * order / 4`` px**2.
    """
    mask = _check_mask(mask, source)
    kernel = binomial_kernel(order)
    pad = _MARGIN + order
    image = np.pad(mask.astype(float), pad)
    for axis in (0, 1):
        n = image.shape[axis] - order
        image = sum(w * image.take(np.arange(k, k + n), axis=axis) for k, w in enumerate(kernel))
    image.flags.writeable = False
    offset = np.full(2, _MARGIN + order / 2)
    offset.flags.writeable = False
    return Silhouette(image=image, offset=offset, shape=mask.shape, source=source)


def _check_mask(mask: np.ndarray, source: str | None) -> np.ndarray:
    """Validate a mask: 2-D, bool or only 0/1, some but not all pixels set."""
    a = np.asarray(mask)
    if a.ndim != 2 or a.dtype.kind not in "biuf":
        raise InputError(
            f"expected a 2-D boolean mask (H, W), got shape {a.shape} dtype {a.dtype}",
            source=source or "mask",
        )
    if a.dtype.kind != "b":
        if not np.isin(a, (0, 1)).all():
            raise InputError(
                f"expected a mask of 0/1 values, got values in {a.min()}..{a.max()}",
                source=source or "mask",
            )
        a = a.astype(bool)
    if not a.any():
        raise InputError("empty mask: expected some object pixels, got none", source=source)
    if a.all():
        raise InputError("mask fills the whole image: expected background around it", source=source)
    return a


def _is_finite_number(value: object) -> bool:
    number = isinstance(value, int | float | np.integer | np.floating)
    return number and not isinstance(value, bool) and bool(np.isfinite(value))


def _name(source: str | None) -> str:
    return f"{source}: " if source else ""
