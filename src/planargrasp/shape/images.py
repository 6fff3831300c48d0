"""Silhouette images: read a file into a boolean mask, clean it, blur it (paper, Section IV-A).

Reading (:func:`mask_from_file`, :func:`mask_from_gray`) splits the gray image at a threshold
and decides which side is the object:

* **threshold**: an image with two gray levels (a mask: 0/1, 0/255, palette, 16-bit) is split
  midway between them; any other image (a gray or colour photo, a JPEG) at Otsu's threshold
  (:func:`skimage.filters.threshold_otsu`), unless that splits the table rather than an object
  (`planargrasp.shape.segment.implausible_object`: the object covers over half the image, runs
  along a quarter of its border or across it) with the polarity detected (``"auto"``): then
  the photo is segmented with its illumination corrected
  (`planargrasp.shape.segment.segment_photo`, ``method="background"``, with a
  `ShapeWarning`), which refuses an implausible result with a clear error;
  ``threshold=`` overrides all of these.
* **polarity**: ``"auto"`` takes the side that covers most of the image's border pixels as the
  background, so a dark object on a bright background is inverted (with a
  :class:`~planargrasp.errors.ShapeWarning`); ``"bright"`` or ``"dark"`` forces it.

What was done is kept in a :class:`MaskInfo` (polarity, threshold, method, sides of the border
the object touches), carried by :class:`Silhouette` and the contours and shapes built from it.
A mask is a boolean ``(H, W)`` array indexed ``[row, col]``; :func:`blur_mask` returns a
:class:`Silhouette`, the blurred object cropped to its bounding box and padded, whose
``offset`` maps its pixels back to the mask: ``original (row, col) = blurred (row, col) - offset``.

**Limits.** Every image this package reads goes through :func:`open_image`, which refuses,
before anything is decoded, a path that is not a regular file (a folder, a FIFO, a device,
checked with ``stat`` so that a FIFO never blocks), a file over ``max_image_bytes()`` bytes and
an image over ``max_image_pixels()`` pixels (from its header). The defaults,
:data:`MAX_IMAGE_PIXELS` (64 megapixels, 8000 x 8000) and :data:`MAX_IMAGE_BYTES` (1 GiB), are
raised by the environment variables ``PLANARGRASP_MAX_IMAGE_PIXELS`` and
``PLANARGRASP_MAX_IMAGE_BYTES`` (read at each call, so they reach the command line, ``reproduce
--data``, ``batch`` workers and the Python API alike) or per call by the readers' ``max_pixels``
keyword. Pillow's own decompression-bomb limit never surfaces: the size is checked by this one.
"""

from __future__ import annotations

import os
import stat
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from PIL import Image, UnidentifiedImageError

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.segment import POLARITIES

__all__ = [
    "MAX_IMAGE_BYTES",
    "MAX_IMAGE_PIXELS",
    "POLARITIES",
    "MaskInfo",
    "image_size",
    "mask_from_file",
    "mask_from_gray",
    "max_image_bytes",
    "max_image_pixels",
    "open_image",
    "read_mask",
]

MAX_IMAGE_PIXELS = 64_000_000
"""Default pixel limit of every image read (8000 x 8000; a silhouette needs far fewer)."""
MAX_IMAGE_BYTES = 2**30
"""Default file-size limit of every image read (1 GiB: an uncompressed 16-bit RGBA 8000 x 8000
TIFF is 512 MiB)."""
PIXELS_ENV = "PLANARGRASP_MAX_IMAGE_PIXELS"
BYTES_ENV = "PLANARGRASP_MAX_IMAGE_BYTES"
_NATIVE_MODES = ("1", "L", "LA", "RGB", "RGBA", "I", "F")  # Pillow modes read without conversion
_LUMA = np.array([0.299, 0.587, 0.114])


@dataclass(frozen=True)
class MaskInfo:
    """How an image was turned into a mask (for messages and outputs).

    Attributes
    ----------
    polarity : {"bright", "dark"}
        The object's tone in the image: ``"dark"`` means the image was inverted.
    polarity_from : {"auto", "given"}
        Detected from the border pixels, or given by the caller.
    threshold : float
        Gray level that splits object and background (in the file's gray units: 0..255 for
        8-bit, 0..65535 for 16-bit).
    method : {"two-level", "otsu", "background", "given"}
        Midway between the two gray levels of a mask, Otsu's threshold, the background-corrected
        cut of `planargrasp.shape.segment.segment_photo` (``threshold`` is then its cut on the
        residual from the table's fitted illumination, plus the residual's median), or given.
    channel : {"gray", "alpha"}
        The luma of the pixels, or their alpha when it varies.
    gray_range : tuple of float
        Smallest and largest gray value.
    image_shape : tuple of int
        The image's (H, W).
    border : tuple of str
        Sides of the image (``"top"``, ``"bottom"``, ``"left"``, ``"right"``) that the cleaned
        object touches; empty when it has background all around (set by
        :func:`~planargrasp.shape.contour.contour_from_file`).
    """

    polarity: Literal["bright", "dark"]
    polarity_from: Literal["auto", "given"]
    threshold: float
    method: Literal["two-level", "otsu", "background", "given"]
    channel: Literal["gray", "alpha"]
    gray_range: tuple[float, float]
    image_shape: tuple[int, int]
    border: tuple[str, ...] = ()

    @property
    def inverted(self) -> bool:
        """True when the object is the dark part of the image."""
        return self.polarity == "dark"

    def as_dict(self) -> dict[str, object]:
        """The fields as plain JSON-ready values (lists for tuples, ``inverted`` added)."""
        return {
            "polarity": self.polarity,
            "polarity_from": self.polarity_from,
            "inverted": self.inverted,
            "threshold": self.threshold,
            "threshold_method": self.method,
            "channel": self.channel,
            "gray_range": list(self.gray_range),
            "image_shape": list(self.image_shape),
            "border": list(self.border),
        }


def max_image_pixels() -> int:
    """The pixel limit of image reads: ``PLANARGRASP_MAX_IMAGE_PIXELS``, else `MAX_IMAGE_PIXELS`.

    Returns
    -------
    int
        The largest image accepted, in pixels (width x height).

    Raises
    ------
    InputError
        The variable is set but not a positive whole number.
    """
    return _env_limit(PIXELS_ENV, MAX_IMAGE_PIXELS)


def max_image_bytes() -> int:
    """The file-size limit of image reads: ``PLANARGRASP_MAX_IMAGE_BYTES``, else `MAX_IMAGE_BYTES`.

    Returns
    -------
    int
        The largest image accepted, in bytes.

    Raises
    ------
    InputError
        The variable is set but not a positive whole number.
    """
    return _env_limit(BYTES_ENV, MAX_IMAGE_BYTES)


def _check_file(path: str | os.PathLike[str]) -> os.stat_result:
    """Refuse a path that is not a regular file within `max_image_bytes`, without opening it.

    Parameters
    ----------
    path
        The image file.

    Returns
    -------
    os.stat_result
        Its ``os.stat`` (symlinks followed).

    Raises
    ------
    InputError
        Naming the file: missing, not a regular file (a folder, a FIFO, a device, a socket: a
        FIFO is never opened, so this never blocks), unreadable, or larger than the limit.
    """
    source = os.fspath(path)
    try:
        info = os.stat(source)
    except FileNotFoundError:
        raise InputError("file not found (expected an image file)", source=source) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        reason = getattr(exc, "strerror", None) or exc
        raise InputError(f"cannot read image ({reason})", source=source) from None
    _check_stat(info, source)
    return info


@contextmanager
def open_image(
    path: str | os.PathLike[str], *, max_pixels: int | None = None
) -> Iterator[Image.Image]:
    """Open an image lazily (header read, pixels not decoded) after checking it against the limits.

    Parameters
    ----------
    path
        Image file readable by Pillow.
    max_pixels
        Largest width x height accepted; default `max_image_pixels` (the environment variable
        ``PLANARGRASP_MAX_IMAGE_PIXELS``, else `MAX_IMAGE_PIXELS`).

    Yields
    ------
    PIL.Image.Image
        The opened image; ``load()``, ``convert()`` or ``np.asarray`` decode it. It is closed
        on leaving the block.

    Raises
    ------
    InputError
        Naming the file: missing, not a regular file (a folder, a FIFO, a device: checked
        with ``stat``, so a FIFO is never opened), over the byte limit, a file that is not an
        image, or an image over the pixel limit (from its header, nothing decoded). Pillow's
        ``DecompressionBombError`` is never raised: below the limit it is turned off for the
        header, and where a decoder still raises it (a ``max_pixels`` above Pillow's
        ``Image.MAX_IMAGE_PIXELS``) it becomes this error.
    """
    source = os.fspath(path)
    limit = _pixel_limit(max_pixels)
    _check_file(source)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(source, flags)  # non-blocking: a FIFO swapped in after the stat returns
    except OSError as exc:
        raise InputError(f"cannot read image ({exc.strerror or exc})", source=source) from None
    with os.fdopen(fd, "rb") as f:
        _check_stat(os.fstat(f.fileno()), source)  # the file opened is the file checked
        try:
            img = _open_header(f)
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError, EOFError) as exc:
            raise InputError(_unreadable(exc), source=source) from None
        with img:
            width, height = img.size
            if width * height > limit:
                raise InputError(
                    f"expected an image of at most {limit / 1e6:g} megapixels ({limit} pixels),"
                    f" got {width} x {height} = {width * height / 1e6:g} megapixels (nothing"
                    f" decoded; downsample it first, or raise the limit with the environment"
                    f" variable {PIXELS_ENV} or max_pixels=)",
                    source=source,
                )
            try:
                yield img
            except Image.DecompressionBombError as exc:
                raise InputError(
                    f"Pillow refused to decode the image ({exc}); raise PIL.Image.MAX_IMAGE_PIXELS"
                    " as well as this package's limit",
                    source=source,
                ) from None


def image_size(path: str | os.PathLike[str], *, max_pixels: int | None = None) -> tuple[int, int]:
    """The ``(rows, cols)`` of an image file, from its header (see `open_image`).

    Parameters
    ----------
    path, max_pixels
        See `open_image`.

    Returns
    -------
    tuple of int
        Height and width in pixels.
    """
    with open_image(path, max_pixels=max_pixels) as img:
        return int(img.height), int(img.width)


def mask_from_file(
    path: str | os.PathLike[str],
    *,
    threshold: float | None = None,
    polarity: Literal["auto", "bright", "dark"] = "auto",
    max_pixels: int | None = None,
) -> tuple[np.ndarray, MaskInfo]:
    """Read an image file (PNG, GIF, BMP, TIFF, JPEG, ...) into an object mask.

    Parameters
    ----------
    path
        Image file readable by Pillow (multi-frame files use their first frame), or a ``.npy``
        mask from any segmenter: 2-D, bool or 0/1 integers, True on the object (read as it is:
        no threshold, no polarity).
    threshold
        Gray level splitting object and background. Default: midway for two-level images,
        Otsu's threshold otherwise (see the module docstring).
    polarity
        ``"auto"`` (the background is the side covering most of the border), ``"bright"``
        (object brighter than the threshold) or ``"dark"``.
    max_pixels
        Largest image accepted (see `open_image`; default `max_image_pixels`).

    Returns
    -------
    mask : (H, W) bool ndarray
        True on the object.
    info : MaskInfo
        Polarity, threshold and method used.

    Notes
    -----
    The gray image is the palette colour's or pixel's luma (ITU-R 601). An image whose alpha
    (or palette transparency) varies is read from its alpha alone: the opaque part is the
    object, whatever its colour (e.g. a black shape on a transparent canvas).

    Warns
    -----
    ShapeWarning
        When ``polarity="auto"`` inverted the image (a dark object on a bright background).

    Raises
    ------
    InputError
        Missing, unreadable or truncated file, not a regular file (a folder, a FIFO, a device),
        over the size limits (checked before decoding), constant image, a threshold that leaves
        no object or no background, a bad ``polarity``.
    """
    source = os.fspath(path)
    if source.lower().endswith(".npy"):
        _check_polarity(polarity)
        mask = _mask_from_npy(source)
        shape = (int(mask.shape[0]), int(mask.shape[1]))
        return mask, MaskInfo("bright", "given", 0.5, "two-level", "gray", (0.0, 1.0), shape)
    with open_image(source, max_pixels=max_pixels) as img:
        try:
            img.load()
            coded = _coded_gray(img)
            gray, channel = _gray_from_image(img) if coded is None else (None, "gray")
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError, EOFError) as exc:
            raise InputError(_unreadable(exc), source=source) from None
    if coded is not None:
        _check_polarity(polarity)
        codes, levels, counts = coded
        split = _split_levels(levels, counts, threshold, source)
        if split is not None:
            return _mask_from_split(codes, levels, *split, polarity, source)
        gray = levels[codes]  # a photo: Otsu's threshold of the gray image
    mask, info = mask_from_gray(gray, threshold=threshold, polarity=polarity, source=source)
    return mask, replace(info, channel=channel)


def read_mask(
    path: str | os.PathLike[str],
    *,
    threshold: float | None = None,
    polarity: Literal["auto", "bright", "dark"] = "auto",
    max_pixels: int | None = None,
) -> np.ndarray:
    """The mask of :func:`mask_from_file`, without its :class:`MaskInfo`.

    Parameters
    ----------
    path, threshold, polarity, max_pixels
        See :func:`mask_from_file`.

    Returns
    -------
    mask : (H, W) bool ndarray
        True on the object.
    """
    return mask_from_file(path, threshold=threshold, polarity=polarity, max_pixels=max_pixels)[0]


def mask_from_gray(
    gray: np.ndarray,
    *,
    threshold: float | None = None,
    polarity: Literal["auto", "bright", "dark"] = "auto",
    source: str | None = None,
) -> tuple[np.ndarray, MaskInfo]:
    """Split a gray image into object and background (see the module docstring).

    Parameters
    ----------
    gray : (H, W) array_like of float
        Gray values (any range), finite.
    threshold, polarity
        See :func:`mask_from_file`.
    source
        Name used in messages.

    Returns
    -------
    mask : (H, W) bool ndarray
        True on the object.
    info : MaskInfo
        With ``channel="gray"``.
    """
    _check_polarity(polarity)
    gray = np.asarray(gray, dtype=float)
    if gray.ndim != 2 or not np.isfinite(gray).all():
        raise InputError(
            f"expected a finite 2-D gray image (H, W), got shape {gray.shape}",
            source=source or "gray",
        )
    lo, hi = float(gray.min()), float(gray.max())
    if threshold is not None:
        _check_threshold(threshold)
        method = "given"
    elif lo == hi:
        raise InputError(f"image is constant (every pixel is {lo:g}); no object", source=source)
    elif np.count_nonzero((gray != lo) & (gray != hi)) == 0:
        threshold, method = (lo + hi) / 2, "two-level"
    else:
        from skimage.filters import threshold_otsu

        threshold, method = float(threshold_otsu(gray)), "otsu"
    above = gray > threshold
    if method == "otsu" and polarity == "auto":
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ShapeWarning)
            mask, info = _mask_from_above(above, threshold, method, (lo, hi), polarity, source, 3)
        from planargrasp.shape.segment import implausible_object, segment_photo

        why = implausible_object(mask)
        if why is None:
            for w in caught:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            return mask, info
        seg = segment_photo(gray, polarity=polarity, source=source)  # refuses, or corrects
        warnings.warn(
            f"{_name(source)}Otsu's global threshold {threshold:g} split the table, not an object"
            f" ({why}); used the background-corrected segmentation instead",
            ShapeWarning,
            stacklevel=2,
        )
        info = replace(
            info,
            polarity=seg.polarity,
            polarity_from=seg.polarity_from,
            threshold=seg.threshold,
            method="background",
        )
        return seg.mask(), info
    return _mask_from_above(above, float(threshold), method, (lo, hi), polarity, source, 3)


def _mask_from_npy(source: str) -> np.ndarray:
    """A mask saved by any segmenter as ``.npy``: 2-D, bool or 0/1 integers (True: object)."""
    _check_file(source)
    try:
        a = np.load(source, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise InputError(f"cannot read .npy mask ({exc})", source=source) from None
    if a.ndim != 2 or a.dtype.kind not in "biu":
        raise InputError(
            f"expected a 2-D boolean (or 0/1 integer) mask, got shape {a.shape} dtype {a.dtype}",
            source=source,
        )
    if a.dtype.kind != "b" and not np.isin(a, (0, 1)).all():
        raise InputError(
            f"expected a mask of 0/1 values, got values in {a.min()}..{a.max()}", source=source
        )
    if a.size > max_image_pixels():
        raise InputError(
            f"expected at most {max_image_pixels()} pixels, got {a.size}", source=source
        )
    return a.astype(bool)


def _check_polarity(polarity: str) -> None:
    if polarity not in POLARITIES:
        raise InputError(f"expected one of {POLARITIES}, got {polarity!r}", source="polarity")


def _check_threshold(threshold: object) -> None:
    if not _is_finite_number(threshold):
        raise InputError(f"expected a finite number, got {threshold!r}", source="threshold")


def _coded_gray(img: Image.Image) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """8-bit gray or opaque palette image as codes ``(H, W)`` uint8, their gray levels ``(256,)``
    and how often each code occurs ``(256,)``; None for any other image.

    Masks and silhouettes are such images: reading them through their codes replaces passes
    over a float image by passes over 256 levels (the same gray values as `_gray_from_image`).
    """
    if img.mode == "P" and "transparency" not in img.info:
        palette = np.asarray(img.getpalette("RGB"), dtype=float).reshape(-1, 3)
        levels = np.zeros(256)
        levels[: len(palette)] = palette @ _LUMA
    elif img.mode == "L":
        levels = np.arange(256.0)
    else:
        return None
    from planargrasp.shape._image_ops import code_counts

    codes = np.asarray(img)
    return codes, levels, code_counts(codes)


def _split_levels(
    levels: np.ndarray, counts: np.ndarray, threshold: float | None, source: str | None
) -> tuple[float, str, tuple[float, float]] | None:
    """Threshold, method and gray range of a coded image; None where Otsu's threshold applies."""
    used = levels[counts > 0]
    lo, hi = float(used.min()), float(used.max())
    if threshold is not None:
        _check_threshold(threshold)
        return float(threshold), "given", (lo, hi)
    if lo == hi:
        raise InputError(f"image is constant (every pixel is {lo:g}); no object", source=source)
    if np.all((used == lo) | (used == hi)):
        return (lo + hi) / 2, "two-level", (lo, hi)
    return None


def _mask_from_split(
    codes: np.ndarray,
    levels: np.ndarray,
    threshold: float,
    method: str,
    gray_range: tuple[float, float],
    polarity: str,
    source: str | None,
) -> tuple[np.ndarray, MaskInfo]:
    """`_mask_from_above` of a coded image, the comparison done once per level."""
    from planargrasp.shape._image_ops import lookup

    above = lookup(levels > threshold, codes)
    return _mask_from_above(above, threshold, method, gray_range, polarity, source, 4)


def _mask_from_above(
    above: np.ndarray,
    threshold: float,
    method: str,
    gray_range: tuple[float, float],
    polarity: str,
    source: str | None,
    stacklevel: int,
) -> tuple[np.ndarray, MaskInfo]:
    """Object mask and `MaskInfo` from the pixels above the threshold (polarity applied).

    ``stacklevel`` of the inversion warning: the public function's caller.
    """
    lo, hi = gray_range
    n = int(np.count_nonzero(above))
    if n == 0 or n == above.size:
        side = "no pixel is" if n == 0 else "every pixel is"
        raise InputError(
            f"threshold {threshold:g} leaves no {'object' if n == 0 else 'background'}:"
            f" {side} above it (gray range {lo:g}..{hi:g}); expected an object and a"
            " background on either side of it",
            source=source,
        )
    polarity_from = "given" if polarity != "auto" else "auto"
    if polarity == "auto":
        ring = np.concatenate([above[0], above[-1], above[1:-1, 0], above[1:-1, -1]])
        bright_border = float(ring.mean())
        polarity = "dark" if bright_border > 0.5 else "bright"
        if polarity == "dark":
            warnings.warn(
                f"{_name(source)}dark object on a bright background ({bright_border:.0%} of the"
                f" border pixels are above threshold {threshold:g}): inverted; pass"
                " polarity='bright' (CLI: --polarity bright) to keep the bright part",
                ShapeWarning,
                stacklevel=stacklevel,
            )
    mask = ~above if polarity == "dark" else above
    info = MaskInfo(
        polarity=polarity,
        polarity_from=polarity_from,
        threshold=threshold,
        method=method,
        channel="gray",
        gray_range=(lo, hi),
        image_shape=(int(above.shape[0]), int(above.shape[1])),
    )
    return mask, info


def _gray_from_image(img: Image.Image) -> tuple[np.ndarray, Literal["gray", "alpha"]]:
    """Gray float image of a loaded Pillow image and its channel (alpha as in `mask_from_file`).

    Opaque palette and 8-bit gray images are read by `_coded_gray` instead.
    """
    if img.mode == "P":
        img = img.convert("RGBA")
    elif img.mode not in _NATIVE_MODES and not img.mode.startswith("I;"):
        img = img.convert("RGBA" if "A" in img.getbands() else "RGB")
    a = np.asarray(img, dtype=float)
    if a.ndim == 2:
        return a, "gray"
    if img.mode in ("LA", "RGBA") and a[..., -1].min() < a[..., -1].max():
        return a[..., -1], "alpha"
    return (a[..., 0] if img.mode == "LA" else a[..., :3] @ _LUMA), "gray"


_PIL_LIMIT_LOCK = threading.Lock()


def _open_header(f: object) -> Image.Image:
    """``Image.open`` with Pillow's own pixel limit off (the caller checks the size itself).

    The limit is a Pillow global: it is restored at once, under a lock, so that concurrent
    reads of this module never see each other's setting.
    """
    with _PIL_LIMIT_LOCK:
        saved = Image.MAX_IMAGE_PIXELS
        Image.MAX_IMAGE_PIXELS = None
        try:
            return Image.open(f)
        finally:
            Image.MAX_IMAGE_PIXELS = saved


def _unreadable(exc: BaseException) -> str:
    if isinstance(exc, UnidentifiedImageError):  # its text names the file object, not the file
        exc = "cannot identify image file"
    return (
        "cannot read image (expected PNG, GIF, BMP, TIFF or JPEG; got a corrupted, truncated"
        f" or non-image file: {exc})"
    )


_FILE_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _check_stat(info: os.stat_result, source: str) -> None:
    """Refuse what is not a regular file, or a file over `max_image_bytes`."""
    if not stat.S_ISREG(info.st_mode):
        kind = next((name for test, name in _FILE_KINDS if test(info.st_mode)), "a special file")
        raise InputError(
            f"expected an image file, got {kind}: not a regular file (nothing was read)",
            source=source,
        )
    limit = max_image_bytes()
    if info.st_size > limit:
        raise InputError(
            f"expected an image file of at most {limit / 2**20:g} MiB, got"
            f" {info.st_size / 2**20:.1f} MiB (nothing read; raise the limit with the"
            f" environment variable {BYTES_ENV})",
            source=source,
        )


def _pixel_limit(max_pixels: object) -> int:
    if max_pixels is None:
        return max_image_pixels()
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, int | np.integer):
        raise InputError(
            f"expected a positive whole number of pixels, got {max_pixels!r}", source="max_pixels"
        )
    if max_pixels < 1:
        raise InputError(
            f"expected a positive whole number of pixels, got {max_pixels}", source="max_pixels"
        )
    return int(max_pixels)


def _env_limit(name: str, default: int) -> int:
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)  # "64000000", "64_000_000" or "6.4e7"
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value >= 1 and value == int(value)):
        raise InputError(f"expected a positive whole number, got {text!r}", source=name)
    return int(value)


def _is_finite_number(value: object) -> bool:
    number = isinstance(value, int | float | np.integer | np.floating)
    return number and not isinstance(value, bool) and bool(np.isfinite(value))


def _name(source: str | None) -> str:
    return f"{source}: " if source else ""
