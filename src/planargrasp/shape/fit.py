"""Fit a closed cubic B-spline to a boundary chain (paper Section IV-B).

The fit is a periodic P-spline: penalized least squares with a second-difference penalty on the
control points, then a few rounds of parameter correction (each chain point's parameter moves to
its closest point on the curve). The normal equations of a periodic cubic B-spline are
*cyclic-banded* (each control point couples with its three neighbours on either side), so they
are assembled in O(N) from the chain and solved in O(n) by a banded Cholesky factorization of the
non-wrapping part bordered by the three wrapping unknowns (a Schur complement of size 3). The
assembly, the solve and the closest-point Newton steps are compiled single-threaded loops
(`planargrasp.shape._fit_kernels`): nothing forms a dense ``N x n`` matrix or calls BLAS, so the
fit's speed does not depend on BLAS threads or on other processes competing for them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.shape.spline import ClosedBSpline

__all__ = ["FitReport", "fit_closed_spline"]

_BAND = 3  # cubic: a control point couples with 3 neighbours on each side
_DENSE_BELOW = 16  # fewer control points: assemble and solve densely (tiny)
_NEWTON_STEPS = 4  # closest-point Newton steps per parameter correction
# Second-difference penalty D2^T D2 (circulant, stencil 1 -4 6 -4 1): diagonals 0, 1, 2.
_PENALTY = np.array([6.0, -4.0, 1.0, 0.0])


@dataclass(frozen=True)
class FitReport:
    """How well a spline fits its chain: orthogonal distances in the chain's units.

    Attributes
    ----------
    max_error, rms_error : float
        Largest and root-mean-square distance from a chain point to its closest curve point.
    n_ctrl, n_points : int
        Control points of the spline and points of the chain.
    """

    max_error: float
    rms_error: float
    n_ctrl: int
    n_points: int


def fit_closed_spline(
    points: ArrayLike,
    *,
    n_ctrl: int | None = None,
    smoothing: float = 1e-3,
    n_iter: int = 2,
    source: str | None = None,
) -> tuple[ClosedBSpline, FitReport]:
    """Fit a smoothing periodic cubic B-spline to a closed chain of points.

    The chain is parametrized by cumulative arc length; the control points solve the penalized
    least squares problem ``min |A a - P|^2 + smoothing * N/n * |D2 a|^2`` (a periodic
    P-spline with a second-difference penalty), then ``n_iter`` rounds of parameter correction
    move each point's parameter to its closest point on the curve and refit. The penalty weight
    ``smoothing * N / n`` makes the result independent of the chain's scale and sampling
    density for a given ``n``.

    Parameters
    ----------
    points : (N, 2) array_like of float, or Contour
        The closed chain (last point not repeated), counter-clockwise; a
        `planargrasp.shape.contour.Contour` gives its ``points`` (and its ``source``).
    n_ctrl : int, optional
        Number of control points ``n``. Default: one per 4 chain points (about 4 px on image
        chains), between 8 and 2000.
    smoothing : float
        Weight of the second-difference penalty relative to the data term.
    n_iter : int
        Parameter-correction rounds.
    source : str, optional
        Name used in error messages.

    Returns
    -------
    spline : ClosedBSpline
        ``period`` is the chain's perimeter, so ``s`` is approximately arc length.
    report : FitReport
        Max and RMS orthogonal distance from the chain points to the spline.

    Raises
    ------
    InputError
        Points not ``(N, 2)`` or not finite, too few points, zero length, a clockwise chain, or
        a singular system (``smoothing=0`` with control points that no chain point reaches).

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> spline, report = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=40)
    >>> round(spline.area, 4), report.max_error < 1e-4
    (3.1416, True)
    """
    if hasattr(points, "points"):  # a Contour (image chain or analytic shape)
        source = source if source is not None else getattr(points, "source", None)
        points = points.points
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"expected numeric points of shape (N, 2) or a Contour, got {type(points).__name__}",
            source=source,
        ) from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InputError(f"expected points of shape (N, 2), got {pts.shape}", source=source)
    if not np.all(np.isfinite(pts)):
        raise InputError("points must be finite", source=source)
    if np.allclose(pts[0], pts[-1]) and len(pts) > 1:
        pts = pts[:-1]
    seg = np.linalg.norm(np.diff(pts, axis=0, append=pts[:1]), axis=1)
    length = float(seg.sum())
    n_pts = len(pts)
    if n_ctrl is None:
        n_ctrl = int(np.clip(round(n_pts / 4), 8, 2000))
    if n_ctrl < 4:
        raise InputError(f"expected n_ctrl >= 4, got {n_ctrl}", source="n_ctrl")
    if n_pts < max(8, n_ctrl):
        raise InputError(
            f"too few points to fit: {n_pts} points for {n_ctrl} control points "
            f"(need at least {max(8, n_ctrl)})",
            source=source,
        )
    if length <= 0:
        raise InputError("the chain has zero length", source=source)
    u = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    h = length / n_ctrl
    penalty = smoothing * (n_pts / n_ctrl) * _PENALTY
    from planargrasp.shape import _fit_kernels as kernels

    pts = np.ascontiguousarray(pts)
    for _ in range(n_iter + 1):
        bands, rhs = kernels.normal_equations(u / h, pts, n_ctrl)
        bands += penalty[:, None]
        coef = _solve_cyclic(bands, rhs, source)
        u = kernels.project(kernels.power_form(coef), pts, u, length, _NEWTON_STEPS)
    spline = ClosedBSpline(coef, length)
    if spline.area < 0:
        raise InputError(
            "expected a counter-clockwise chain (positive signed area), got a clockwise one",
            source=source,
        )
    dist = kernels.distances(spline.polys, pts, u, length)
    report = FitReport(float(dist.max()), float(np.sqrt(np.mean(dist**2))), n_ctrl, n_pts)
    return spline, report


def _solve_cyclic(bands: np.ndarray, rhs: np.ndarray, source: str | None) -> np.ndarray:
    """Solve the SPD cyclic-banded system ``M a = rhs``, bands ``(4, n)`` as in the kernels.

    From ``_DENSE_BELOW`` control points on, a banded Cholesky factorization of the first
    ``n - 3`` unknowns and the 3 x 3 Schur complement of the last three (compiled); below, a
    dense solve of the tiny system.
    """
    n = bands.shape[1]
    if n < _DENSE_BELOW:
        try:
            return np.linalg.solve(_dense(bands), rhs)
        except np.linalg.LinAlgError:
            raise _singular(source) from None
    from planargrasp.shape._fit_kernels import solve_cyclic

    coef, ok = solve_cyclic(bands, rhs)
    if not ok:
        raise _singular(source)
    return coef


def _dense(bands: np.ndarray) -> np.ndarray:
    """Dense matrix of a small cyclic-banded matrix (for n <= 6 its offsets alias: summed)."""
    n = bands.shape[1]
    dense = np.zeros((n, n))
    j = np.arange(n)
    np.add.at(dense, (j, j), bands[0])
    for d in range(1, _BAND + 1):
        np.add.at(dense, (j, (j + d) % n), bands[d])
        np.add.at(dense, ((j + d) % n, j), bands[d])
    return dense


def _singular(source: str | None) -> InputError:
    return InputError(
        "the spline fit is singular: some control points have no chain points near them;"
        " use fewer control points or smoothing > 0",
        source=source,
    )
