"""Candidate approach centers: a square lattice over a class's region.

The region of a class is the set of points inside at least half of its shapes (by weight). The
lattice is ``{(i d, j d)}`` for integers ``i, j`` in the class frame, so it always contains the
center of mass and the principal axis (``j = 0``) of an aligned class. Its spacing ``d`` is the
largest of ``d_0 0.9**n`` (``n = 0, 1, ...``) that puts at least ``n_centers`` lattice points in
the region, with ``d_0 = sqrt(area / n_centers)`` and ``area`` the region's area (estimated on a
fine raster): about ``n_centers`` to ``n_centers / 0.81`` candidates.

Inside tests use each shape's outline sampled as a polygon of 512 vertices: ray crossing
(`skimage.measure.points_in_poly`) for the lattice points, scan lines (even-odd rule, all rows
at once in NumPy) for the area raster.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

import numpy as np
from numpy.typing import NDArray
from skimage.measure import points_in_poly

from planargrasp.errors import InputError
from planargrasp.shape.spline import ClosedBSpline

__all__ = ["Lattice", "class_lattice", "inside_fraction"]

_OUTLINE_POINTS = 512  # polygon vertices per shape for the inside test
_RASTER = 256  # raster points per side for the region's area


@dataclass(frozen=True, eq=False)
class Lattice:
    """Lattice centers inside a class's region.

    Attributes
    ----------
    centers : (C, 2) lattice points inside the region, class frame, ordered by (y, x).
    spacing : the lattice spacing ``d`` (class units).
    index : (C, 2) int, ``(i, j)`` with ``center = (i d, j d)``.
    """

    centers: NDArray[np.float64]
    spacing: float
    index: NDArray[np.int64]


def inside_fraction(
    splines: list[ClosedBSpline], weights: np.ndarray, points: np.ndarray
) -> NDArray[np.float64]:
    """Weighted fraction of the shapes that contain each point, shape ``points.shape[:-1]``.

    Parameters
    ----------
    splines : list of ClosedBSpline
    weights : (M,) weights summing to 1.
    points : (..., 2) points.

    Returns
    -------
    ndarray
        In [0, 1].
    """
    pts = np.asarray(points, dtype=np.float64)
    flat = pts.reshape(-1, 2)
    frac = np.zeros(len(flat))
    for spline, w in zip(splines, weights, strict=True):
        if w > 0:
            frac += w * points_in_poly(flat, spline.sample(_OUTLINE_POINTS))
    return frac.reshape(pts.shape[:-1])


def _raster_fraction(
    splines: list[ClosedBSpline], weights: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> NDArray[np.float64]:
    """`inside_fraction` at the ``_RASTER x _RASTER`` grid spanning ``[lo, hi]`` (rows: y).

    Scan lines, even-odd rule: a grid point is inside a polygon when an odd number of its
    edges cross the point's row to the left of it (an edge crosses row ``y`` when exactly one
    of its ends has ``y_end <= y``).
    """
    n = _RASTER
    step = (hi - lo) / (n - 1)
    ys = lo[1] + step[1] * np.arange(n)
    frac = np.zeros((n, n))
    for spline, w in zip(splines, weights, strict=True):
        if w <= 0:
            continue
        a = spline.sample(_OUTLINE_POINTS)
        b = np.roll(a, -1, axis=0)
        # edge e crosses the rows y with min(y_a, y_b) <= y < max(y_a, y_b): r0[e] to r1[e]
        r0 = np.searchsorted(ys, np.minimum(a[:, 1], b[:, 1]), side="left")
        r1 = np.searchsorted(ys, np.maximum(a[:, 1], b[:, 1]), side="left")
        edge = np.repeat(np.arange(len(a)), r1 - r0)
        row = np.arange(len(edge)) + np.repeat(r0 - (np.cumsum(r1 - r0) - (r1 - r0)), r1 - r0)
        a, b = a[edge], b[edge]  # no edge that crosses a row is horizontal
        x = a[:, 0] + (ys[row] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        # A crossing at x counts for every grid point strictly to its right.
        first = np.clip(np.floor((x - lo[0]) / step[0]) + 1, 0, n).astype(np.int64)
        counts = np.bincount(row * (n + 1) + first, minlength=n * (n + 1)).reshape(n, n + 1)
        frac += w * (np.cumsum(counts[:, :n], axis=1) % 2)
    return frac


def class_lattice(
    splines: list[ClosedBSpline], weights: np.ndarray, *, n_centers: int = 200
) -> Lattice:
    """The default candidate centers of a class (see the module docstring).

    Parameters
    ----------
    splines : list of ClosedBSpline
        The class's shapes (or draws of a shape model) in the class frame.
    weights : (M,) array
        Their weights, summing to 1.
    n_centers : int
        Least number of lattice points in the region.

    Returns
    -------
    Lattice
    """
    if isinstance(n_centers, bool) or not isinstance(n_centers, Integral) or n_centers < 1:
        raise InputError(f"expected an integer >= 1, got {n_centers!r}", source="n_centers")
    outline = np.concatenate([s.sample(_OUTLINE_POINTS) for s in splines])
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    inside = _raster_fraction(splines, weights, lo, hi) >= 0.5
    area = inside.mean() * float(np.prod(hi - lo))
    if area <= 0:
        raise InputError("the shapes have no common region (no point inside half of them)")
    spacing = float(np.sqrt(area / n_centers))
    for _ in range(200):
        i = np.arange(np.floor(lo[0] / spacing), np.ceil(hi[0] / spacing) + 1)
        j = np.arange(np.floor(lo[1] / spacing), np.ceil(hi[1] / spacing) + 1)
        jj, ii = np.meshgrid(j, i, indexing="ij")
        idx = np.stack([ii.reshape(-1), jj.reshape(-1)], axis=-1).astype(np.int64)
        pts = idx * spacing
        keep = inside_fraction(splines, weights, pts) >= 0.5
        if keep.sum() >= n_centers:
            return Lattice(pts[keep], spacing, idx[keep])
        spacing *= 0.9
    raise InputError(  # pragma: no cover - a region of positive area always gets there
        f"expected a lattice of at least {n_centers} centers, could not build one"
    )
