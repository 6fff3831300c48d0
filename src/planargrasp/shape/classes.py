"""Shape classes: load a folder of silhouettes with MPEG-7 names, fit splines and align them.

Alignment (paper Figs. 3 and 9): the area centroid goes to the origin; the principal axis of the
area second moment goes along +x, its sign chosen so that the third central moment along x is
positive (the thin end - bottle neck, key teeth - points to +x); the y axis follows by a proper
rotation (``allow_reflection=False``, the default) or is chosen so that the third central moment
along y is positive too (``allow_reflection=True``). Each shape is then scaled: by default so that
its largest second-moment eigenvalue is 1 (``scale="eigen"``); ``"area"`` gives unit area and
``"none"`` keeps the input units. Each aligned shape keeps the affine map back to its image.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError, SkippedFileWarning
from planargrasp.shape.contour import Contour, contour_from_file, image_coords_from_points
from planargrasp.shape.fit import FitReport, fit_closed_spline
from planargrasp.shape.images import MaskInfo
from planargrasp.shape.spline import ClosedBSpline

POINT_SUFFIXES = (".csv", ".npy", ".json")  # closed point lists, read by `outlines`

__all__ = [
    "AlignedShape",
    "SCALES",
    "align_transform",
    "align_spline",
    "class_files",
    "fit_contour",
    "load_class",
    "n_ctrl_for_contour",
]

SCALES = ("eigen", "area", "none")
KNOTS_PER_SIZE = 20.0
"""``sqrt(area) / knot spacing`` of the default fit, where that spacing exceeds 4 chain points."""
IMAGE_SUFFIXES = (".png", ".gif", ".bmp", ".tif", ".tiff", ".jpg", ".jpeg")


@dataclass(frozen=True, eq=False)
class AlignedShape:
    """A shape of a class in the class's aligned frame.

    Attributes
    ----------
    spline : ClosedBSpline
        The aligned contour.
    matrix : (2, 2) array
        Linear part of the map from the aligned frame back to the source frame.
    offset : (2,) array
        Translation of that map: ``source = matrix @ aligned + offset``.
    fit : FitReport
        Spline fit error in the source units (pixels for images).
    source : str or None
        File the shape came from.
    image_shape : (H, W) or None
        Shape of the source image, to map points back to (row, col).
    pixel_size : float
        Length of one pixel in source units.
    info : MaskInfo or None
        How the image was read: polarity (inverted or not), threshold and method, sides of the
        border the object touches.
    """

    spline: ClosedBSpline
    matrix: np.ndarray
    offset: np.ndarray
    fit: FitReport
    source: str | None = None
    image_shape: tuple[int, int] | None = None
    pixel_size: float = 1.0
    info: MaskInfo | None = None

    def __repr__(self) -> str:
        where = "" if self.source is None else f" from {self.source}"
        return f"AlignedShape({self.spline.n_ctrl} control points{where})"

    def to_source(self, points: ArrayLike) -> np.ndarray:
        """Map aligned-frame points ``(..., 2)`` back to the source (x, y) frame."""
        return np.asarray(points, dtype=float) @ self.matrix.T + self.offset

    def to_image(self, points: ArrayLike) -> np.ndarray:
        """Map aligned-frame points ``(..., 2)`` to (row, col) positions in the source image."""
        if self.image_shape is None:
            raise InputError("this shape did not come from an image", source=self.source)
        return image_coords_from_points(
            self.to_source(points), image_shape=self.image_shape, pixel_size=self.pixel_size
        )


def align_transform(
    spline: ClosedBSpline,
    *,
    scale: Literal["eigen", "area", "none"] = "eigen",
    allow_reflection: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Affine map ``x -> matrix @ x + offset`` that aligns ``spline`` (see module docstring).

    Parameters
    ----------
    spline : ClosedBSpline
        Shape in its source frame.
    scale : {"eigen", "area", "none"}
        Scale to a unit largest second-moment eigenvalue, to unit area, or not at all.
    allow_reflection : bool
        Allow an improper map (a mirror image) so that the third moment along y is positive too.

    Returns
    -------
    matrix : (2, 2) array
    offset : (2,) array
    """
    if scale not in SCALES:
        raise InputError(f"expected one of {SCALES}, got {scale!r}", source="scale")
    c = spline.centroid
    evals, evecs = np.linalg.eigh(spline.second_moment)
    e1 = evecs[:, 1]
    if spline.central_moment_along(e1, 3) < 0:
        e1 = -e1
    e2 = np.array([-e1[1], e1[0]])
    if allow_reflection and spline.central_moment_along(e2, 3) < 0:
        e2 = -e2
    rot = np.array([e1, e2])
    if scale == "eigen":
        factor = 1.0 / np.sqrt(evals[1])
    elif scale == "area":
        factor = 1.0 / np.sqrt(spline.area)
    else:
        factor = 1.0
    matrix = factor * rot
    return matrix, -matrix @ c


def align_spline(
    spline: ClosedBSpline,
    *,
    scale: Literal["eigen", "area", "none"] = "eigen",
    allow_reflection: bool = False,
) -> tuple[ClosedBSpline, np.ndarray, np.ndarray]:
    """Aligned copy of ``spline`` and the map back: ``source = inv @ aligned + inv_offset``.

    Parameters
    ----------
    spline : ClosedBSpline
        Shape in its source frame.
    scale, allow_reflection
        As in :func:`align_transform`.

    Returns
    -------
    aligned : ClosedBSpline
        The aligned shape.
    inv : (2, 2) array
        Linear part of the map back to the source frame.
    inv_offset : (2,) array
        Its translation.
    """
    matrix, offset = align_transform(spline, scale=scale, allow_reflection=allow_reflection)
    aligned = spline.transformed(matrix, offset)
    inv = np.linalg.inv(matrix)
    return aligned, inv, -inv @ offset


def n_ctrl_for_contour(contour: Contour) -> int:
    """Default number of control points of a contour's spline (size-relative knot spacing).

    Parameters
    ----------
    contour : Contour
        A closed chain.

    Returns
    -------
    int
        ``perimeter / h`` with knot spacing ``h = max(sqrt(area) / KNOTS_PER_SIZE, 4 points)``
        (4 chain points are about 4 px on image chains), between 8 and 2000. Past the 4-point
        floor the spacing is a fixed fraction of the object's size, so the same silhouette at
        twice the resolution gets the same spline (see ``docs/conventions.md``).
    """
    by_size = KNOTS_PER_SIZE * contour.length / np.sqrt(contour.area)
    return int(np.clip(round(min(contour.n_points / 4, by_size)), 8, 2000))


def fit_contour(
    contour: Contour,
    *,
    n_ctrl: int | None = None,
    smoothing: float = 1e-3,
    max_error: float | None = None,
) -> tuple[ClosedBSpline, FitReport]:
    """Fit the closed spline of a contour (see `~planargrasp.shape.fit.fit_closed_spline`).

    Parameters
    ----------
    contour : Contour
        A closed counter-clockwise chain, e.g. from `~planargrasp.shape.contour.contour_from_file`
        or `~planargrasp.shape.outlines.contour_from_points`.
    n_ctrl : int, optional
        Control points; default `n_ctrl_for_contour`.
    smoothing : float
        Penalty weight (see `~planargrasp.shape.fit.fit_closed_spline`).
    max_error : float, optional
        With the default ``n_ctrl``: while the fit's largest error exceeds this (in the
        contour's units; `load_class` uses one pixel), refit with twice the control points, up
        to one per 4 chain points. Thin parts (legs, antlers) need knots finer than the
        size-relative default; smooth shapes keep it.

    Returns
    -------
    spline : ClosedBSpline
        The fitted spline, in the contour's units.
    report : FitReport
        Orthogonal fit errors.
    """
    refine = n_ctrl is None and max_error is not None
    if n_ctrl is None:
        n_ctrl = n_ctrl_for_contour(contour)
    finest = int(np.clip(round(contour.n_points / 4), 8, 2000))
    while True:
        spline, report = fit_closed_spline(
            contour.points, n_ctrl=n_ctrl, smoothing=smoothing, source=contour.source
        )
        if not refine or report.max_error <= max_error or n_ctrl >= finest:
            return spline, report
        n_ctrl = min(2 * n_ctrl, finest)


def _natural_key(path: Path) -> list[object]:
    return [int(tok) if tok.isdigit() else tok.lower() for tok in re.split(r"(\d+)", path.name)]


def class_files(directory: str | os.PathLike[str], name: str) -> list[Path]:
    """Image files of class ``name`` in ``directory`` (``name-<number>.<ext>``), natural order.

    The class name is matched case-insensitively (MPEG-7 has ``Bone-1.png``).

    Parameters
    ----------
    directory : path
        Folder to search.
    name : str
        Class name.

    Returns
    -------
    list of Path
        The files, in natural order (``key-2`` before ``key-10``).
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise InputError(
            f"expected a folder of images, got {folder!s} (not a folder)", source="data"
        )
    suffixes = "|".join(re.escape(suffix) for suffix in IMAGE_SUFFIXES)
    pattern = re.compile(rf"{re.escape(name)}-(\d+)({suffixes})\Z", re.IGNORECASE)
    with os.scandir(folder) as entries:  # one match per name; a Path only for the class's files
        files = [folder / entry.name for entry in entries if pattern.match(entry.name)]
    if not files:
        found = sorted({p.stem.rsplit("-", 1)[0] for p in folder.iterdir() if "-" in p.stem})
        raise InputError(
            f"expected images named {name}-<number>.png in {folder!s}, found none"
            f" (classes present: {', '.join(found) or 'none'})",
            source="class",
        )
    return sorted(files, key=_natural_key)


def load_class(
    directory: str | os.PathLike[str],
    name: str,
    *,
    blur_order: int | None = None,
    n_ctrl: int | None = None,
    smoothing: float = 1e-3,
    scale: Literal["eigen", "area", "none"] = "eigen",
    pixel_size: float = 1.0,
    threshold: float | None = None,
    polarity: Literal["auto", "bright", "dark"] = "auto",
    strict_border: bool = False,
    files: Sequence[str | os.PathLike[str]] | None = None,
    on_error: Literal["raise", "skip"] = "raise",
) -> list[AlignedShape]:
    """Load, fit and align every image of class ``name`` in ``directory``.

    Every image is checked from its header before it is decoded
    (`~planargrasp.shape.images.open_image`): a regular file of at most
    ``PLANARGRASP_MAX_IMAGE_BYTES`` (1 GiB) and ``PLANARGRASP_MAX_IMAGE_PIXELS`` (64
    megapixels), the environment variables that raise the limits.

    Parameters
    ----------
    directory : path
        Folder of silhouettes with MPEG-7 names (``bottle-01.png``, ``key-7.png``).
    name : str
        Class name.
    blur_order : int, optional
        Binomial blur order before tracing the boundary; default relative to each object's
        size (see `~planargrasp.shape.contour.contour_from_file`).
    n_ctrl, smoothing
        Spline fit options (see :func:`fit_contour`; with the default ``n_ctrl`` the fit is
        refined until its largest error is at most one pixel).
    scale
        How the aligned shapes are scaled (see :func:`align_transform`). A class is aligned by
        rotation only, never reflected: a mirrored silhouette is another object to grasp
        (`align_transform` itself offers ``allow_reflection``).
    pixel_size : float
        Length of one pixel in user units.
    threshold, polarity
        How images are split into object and background (see
        `~planargrasp.shape.images.mask_from_file`; default: automatic).
    strict_border : bool
        Refuse objects touching the image border. Default: accept them (all MPEG-7 ``Bone``
        images do), the outside taken as background, with a warning and ``info.border`` set.
    files : sequence of paths, optional
        Explicit files instead of searching ``directory``: silhouette images, or closed point
        lists (``.csv``, ``.npy``, ``.json``; see `~planargrasp.shape.outlines.read_points`),
        which are fitted in their own units with no image (``image_shape`` None, no `MaskInfo`).
    on_error : {"raise", "skip"}
        ``"raise"``: the first file that cannot be used raises its `InputError` (naming it).
        ``"skip"``: such files are left out, each with a `~planargrasp.errors.SkippedFileWarning`
        (its ``path`` and ``reason``; `~planargrasp.errors.collect_shape_warnings` records them
        with the other shape warnings).

    Returns
    -------
    list of AlignedShape
        The usable shapes in file order (natural order when searching ``directory``), each with
        its `MaskInfo`; with ``on_error="skip"`` possibly empty. The same type in both modes.

    Warns
    -----
    ShapeWarning
        For each change that made a silhouette usable (components dropped, holes filled, an
        object at the border) and, with ``on_error="skip"``, a `SkippedFileWarning` for each
        file left out.

    Examples
    --------
    >>> import tempfile
    >>> from planargrasp.errors import SkippedFileWarning, collect_shape_warnings
    >>> from planargrasp.shape.synthetic import write_class
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = write_class(folder, "bottle", n=2, rng=0, size=96)
    >>> _ = (folder / "bottle-3.png").write_text("not an image")
    >>> shapes, caught = collect_shape_warnings(
    ...     lambda: load_class(folder, "bottle", on_error="skip")
    ... )
    >>> len(shapes), [Path(w.path).name for w in caught if isinstance(w, SkippedFileWarning)]
    (2, ['bottle-3.png'])
    """
    if on_error not in ("raise", "skip"):
        raise InputError(f"expected 'raise' or 'skip', got {on_error!r}", source="on_error")
    paths = [Path(f) for f in files] if files is not None else class_files(directory, name)
    if on_error == "skip":
        shapes = []
        for path in paths:
            try:
                shapes += load_class(
                    None,
                    name,
                    blur_order=blur_order,
                    n_ctrl=n_ctrl,
                    smoothing=smoothing,
                    scale=scale,
                    pixel_size=pixel_size,
                    threshold=threshold,
                    polarity=polarity,
                    strict_border=strict_border,
                    files=[path],
                )
            except (InputError, OSError) as exc:
                reason = str(exc).removeprefix(f"{path}: ")
                warnings.warn(SkippedFileWarning(str(path), reason), stacklevel=2)
        return shapes
    shapes = []
    for path in paths:
        if Path(path).suffix.lower() in POINT_SUFFIXES:  # a closed point list, in its own units
            from planargrasp.shape.outlines import contour_from_points, read_points

            contour = contour_from_points(read_points(path), source=str(path))
            spline, report = fit_contour(contour, n_ctrl=n_ctrl, smoothing=smoothing)
        else:
            contour = contour_from_file(
                path,
                blur_order=blur_order,
                threshold=threshold,
                polarity=polarity,
                pixel_size=pixel_size,
                strict_border=strict_border,
            )
            spline, report = fit_contour(
                contour, n_ctrl=n_ctrl, smoothing=smoothing, max_error=pixel_size
            )
        aligned, inv, inv_offset = align_spline(spline, scale=scale)
        shapes.append(
            AlignedShape(
                aligned,
                inv,
                inv_offset,
                report,
                str(path),
                None if contour.info is None else contour.info.image_shape,
                pixel_size if contour.info is not None else 1.0,
                contour.info,
            )
        )
    return shapes
