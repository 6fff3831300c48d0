"""Masks: keep the object, fill its holes, check the border, blur (paper, Section IV-A).

A mask is a boolean ``(H, W)`` array indexed ``[row, col]`` (from
:func:`~planargrasp.shape.images.read_mask`). :func:`clean_mask` keeps its largest object
without holes; :func:`blur_mask` returns a :class:`Silhouette`, the blurred object cropped to its
bounding box and padded with background, whose ``offset`` maps its pixels back to the mask:
``original (row, col) = blurred (row, col) - offset``.

Blur and image size: :func:`blur_order_for_size` gives a binomial order whose width is a fixed
fraction of the object's size (``sigma = sqrt(pixel count) / BLUR_SIZE_RATIO`` px), so the same
silhouette at another resolution is blurred by the same fraction of itself; see
``docs/conventions.md``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.images import MaskInfo

__all__ = [
    "BLUR_SIZE_RATIO",
    "Silhouette",
    "binomial_kernel",
    "blur_mask",
    "blur_order_for_size",
    "border_sides",
    "clean_mask",
]

MIN_PIXELS = 16
"""Smallest object accepted by :func:`clean_mask`, in pixels."""
MIN_EXTENT = 4
"""Smallest height and width of the object's bounding box accepted by :func:`clean_mask`."""
BLUR_SIZE_RATIO = 150.0
"""``sqrt(object pixels) / sigma`` of the size-relative blur: sigma = 1 px (binomial order 4) for
a 150 x 150 px object, the median MPEG-7 silhouette (about 170 px); the smaller bottles (73 px)
get order 1. A stronger blur (ratio 75: order 4 on the bottles) bridges narrow gaps of large
shapes (the MPEG-7 cup handles)."""
_MARGIN = 2  # background rows/cols kept around the blurred object's support


def border_sides(mask: np.ndarray) -> tuple[str, ...]:
    """Sides of the image that a mask's object touches.

    Parameters
    ----------
    mask : (H, W) array_like of bool

    Returns
    -------
    tuple of str
        A subset of ``("top", "bottom", "left", "right")``, in that order.
    """
    m = np.asarray(mask, dtype=bool)
    edges = {"top": m[0], "bottom": m[-1], "left": m[:, 0], "right": m[:, -1]}
    return tuple(side for side, pixels in edges.items() if pixels.any())


def clean_mask(
    mask: np.ndarray, *, strict_border: bool = False, source: str | None = None
) -> np.ndarray:
    """Keep the largest object of a mask and fill its holes.

    Parameters
    ----------
    mask : (H, W) array_like of bool or 0/1
        Foreground mask, e.g. from :func:`read_mask`.
    strict_border
        If False (default), an object touching the image border is accepted with a warning: the
        outside of the image counts as background, so its boundary runs along the image edge
        there (:func:`blur_mask` pads the image). If True it is an error, since its boundary is
        cut there.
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
        components), holes were filled (a hole is a background region, 8-connected, that does
        not reach the border), or the object touches the border.

    Raises
    ------
    InputError
        Not a 2-D 0/1 mask, empty or full mask, object on the border with ``strict_border``,
        object too small (fewer than ``MIN_PIXELS`` pixels or a bounding box under
        ``MIN_EXTENT`` pixels).
    """
    from planargrasp.shape._image_ops import clean_box

    mask = _check_mask(mask, source)
    # Components and holes of the box around every object pixel (nothing outside it is a
    # component), by union-find over row runs: the components of ``ndimage.label`` and the
    # holes of ``ndimage.binary_fill_holes`` (8-connected background regions inside the kept
    # component's bounding box that do not reach its edge; outside the box, the background is
    # connected to the image border).
    rows, cols = _nonzero_range(mask.any(axis=1)), _nonzero_range(mask.any(axis=0))
    filled, figures = clean_box(np.ascontiguousarray(mask[rows[0] : rows[1], cols[0] : cols[1]]))
    top, bottom, left, right, n_comp, kept, total, n_holes, hole_px = (int(v) for v in figures)
    if n_comp > 1:
        warnings.warn(
            ShapeWarning(
                f"{_name(source)}dropped {n_comp - 1} extra component(s) ({total - kept}"
                f" px); kept the largest ({kept} px)",
                share=(total - kept) / kept,
            ),
            stacklevel=2,
        )
    if n_holes:
        warnings.warn(
            ShapeWarning(
                f"{_name(source)}filled {n_holes} hole(s) ({hole_px} px)",
                share=hole_px / (kept + hole_px),
            ),
            stacklevel=2,
        )
    rows, cols = rows[0] + np.array([top, bottom]), cols[0] + np.array([left, right])
    keep = np.zeros_like(mask)
    keep[rows[0] : rows[1], cols[0] : cols[1]] = filled
    n_pixels = kept + hole_px
    height, width = int(rows[1] - rows[0]), int(cols[1] - cols[0])
    if n_pixels < MIN_PIXELS or min(height, width) < MIN_EXTENT:
        raise InputError(
            f"object too small: {n_pixels} pixels, bounding box {height} x {width}; expected at"
            f" least {MIN_PIXELS} pixels and {MIN_EXTENT} x {MIN_EXTENT}",
            source=source,
        )
    sides = border_sides(keep)
    if sides and strict_border:
        raise InputError(
            f"object touches the image border ({', '.join(sides)}), so its boundary would be cut;"
            " expected background all around (strict_border=True, CLI: --strict-border): pad"
            " the image, or drop strict_border to treat the outside as background",
            source=source,
        )
    if sides:
        warnings.warn(
            f"{_name(source)}object touches the image border ({', '.join(sides)}): its outline"
            " there follows the image edge (outside taken as background); strict_border=True"
            " (CLI: --strict-border) refuses such images",
            ShapeWarning,
            stacklevel=2,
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


def blur_order_for_size(n_pixels: int | float) -> int:
    """Binomial blur order for an object of ``n_pixels`` pixels (size-relative blur).

    Parameters
    ----------
    n_pixels
        The object's pixel count (its area in px**2), positive.

    Returns
    -------
    int
        ``round(4 sigma**2)`` with ``sigma = sqrt(n_pixels) / BLUR_SIZE_RATIO`` px (the order's
        variance is ``order / 4`` px**2), at least 1. Doubling the resolution quadruples the
        order, so the blur stays the same fraction of the object.

    Examples
    --------
    >>> blur_order_for_size(150 * 150), blur_order_for_size(300 * 300)
    (4, 16)
    """
    if not (np.isfinite(n_pixels) and n_pixels > 0):
        raise InputError(f"expected a positive pixel count, got {n_pixels!r}", source="n_pixels")
    return max(1, round(4 * float(n_pixels) / BLUR_SIZE_RATIO**2))


@dataclass(frozen=True, eq=False)
class Silhouette:
    """A blurred, cropped and padded silhouette image (returned by :func:`blur_mask`).

    Attributes
    ----------
    image : (h + 2 * 2 + r, w + 2 * 2 + r) float ndarray
        The blurred object's bounding box (``h x w``), values in [0, 1], zero on its outer two
        rows and columns; ``r = order`` up to order 16, then the kernel's reach once cut at
        4 sigma. Read-only.
    offset : (2,) float ndarray
        (rows, cols) to subtract from a position in ``image`` to get the position in the original
        mask: ``2 + r / 2 - (top, left)`` of the bounding box (a half-integer for odd
        orders, whose kernel centre lies between pixels).
    shape : tuple of int
        The original mask's (H, W).
    source : str or None
        Where the mask came from (file name), for messages.
    order : int
        The binomial order used.
    info : MaskInfo or None
        How the mask was read from its image, when it was.
    """

    image: np.ndarray
    offset: np.ndarray
    shape: tuple[int, int]
    source: str | None = None
    order: int = 4
    info: MaskInfo | None = None


def blur_mask(
    mask: np.ndarray,
    *,
    order: int | None = 4,
    source: str | None = None,
    info: MaskInfo | None = None,
) -> Silhouette:
    """Blur a mask with a separable binomial filter, padding it with background.

    Parameters
    ----------
    mask : (H, W) array_like of bool or 0/1
        Object mask, e.g. from :func:`clean_mask`.
    order
        Binomial kernel order (see :func:`binomial_kernel`); 0 = no blur; None = relative to the
        object's size (:func:`blur_order_for_size` of its pixel count).
    source, info
        Kept in the result.

    Returns
    -------
    Silhouette
        The full convolution of the zero-padded mask, cropped to the object's bounding box: the
        blurred object never reaches the border, so its half-level boundary is a closed curve.

    Notes
    -----
    The kernel is symmetric, so straight edges stay in place at the half level; a curved edge
    moves inward by about ``sigma**2 * curvature / 2`` (``sigma**2 = order / 4`` px**2), so the
    half-level outline encloses about ``pixel count - pi * order / 4`` px**2.
    """
    from planargrasp.shape._image_ops import blur_box

    mask = _check_mask(mask, source)
    if order is None:
        order = blur_order_for_size(np.count_nonzero(mask))
    kernel = binomial_kernel(order)
    # Past 4 sigma (sigma**2 = order / 4) the binomial weights are below 1e-4 of the total:
    # drop them, so that wide blurs cost O(sigma) per pixel and pad only what they reach.
    cut = max(0, int((order - 4 * np.sqrt(order)) // 2))
    if cut:
        kernel = kernel[cut:-cut] / kernel[cut:-cut].sum()
    reach = kernel.size - 1
    rows, cols = _nonzero_range(mask.any(axis=1)), _nonzero_range(mask.any(axis=0))
    top, left = int(rows[0]), int(cols[0])
    # The correlation along axis 0, then axis 1, of the box padded by _MARGIN + reach, where the
    # kernel fully covers it (bitwise scipy.ndimage.correlate1d, mode="constant", and a crop).
    image = blur_box(
        np.ascontiguousarray(mask[top : rows[1], left : cols[1]]), kernel, _MARGIN + reach
    )
    image.flags.writeable = False
    offset = np.full(2, _MARGIN + reach / 2) - (top, left)
    offset.flags.writeable = False
    return Silhouette(image, offset, mask.shape, source, int(order), info)


def _nonzero_range(flags: np.ndarray) -> np.ndarray:
    """``[first, last + 1]`` of the True entries of a 1-D boolean array (some True), (2,) int."""
    idx = np.flatnonzero(flags)
    return np.array([idx[0], idx[-1] + 1])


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


def _name(source: str | None) -> str:
    return f"{source}: " if source else ""
