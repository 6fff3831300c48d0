"""Fit a closed cubic B-spline to a boundary chain (paper Section IV-B).

The fit is a periodic P-spline: penalized least squares with a second-difference penalty on the
control points, then a few rounds of parameter correction (each chain point's parameter moves to
its closest point on the curve). The normal equations of a periodic cubic B-spline are
*cyclic-banded* (each control point couples with its three neighbours on either side), so they
are assembled in O(N) from the chain and solved in O(n) by a banded Cholesky factorization of the
non-wrapping part bordered by the three wrapping unknowns (a Schur complement of size 3). Nothing
forms a dense ``N x n`` matrix or calls a multithreaded BLAS routine on a large operand, so the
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
    points : (N, 2) array_like of float
        The closed chain (last point not repeated), counter-clockwise.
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
    pts = np.asarray(points, dtype=float)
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
    spline = None
    from planargrasp.shape import _fit_kernels

    pts = np.ascontiguousarray(pts)
    for _ in range(n_iter + 1):
        bands, rhs = _fit_kernels.normal_equations(u / h, pts, n_ctrl)
        bands += penalty[:, None]
        coef = _solve_cyclic(bands, rhs, source)
        spline = ClosedBSpline(coef, length)
        u = _project_fast(spline, pts, u)
    if spline.area < 0:
        raise InputError(
            "expected a counter-clockwise chain (positive signed area), got a clockwise one",
            source=source,
        )
    dist = np.linalg.norm(_evaluate(spline, u) - pts, axis=1)
    report = FitReport(float(dist.max()), float(np.sqrt(np.mean(dist**2))), n_ctrl, n_pts)
    return spline, report


def _weights(t: np.ndarray) -> np.ndarray:
    """Uniform cubic B-spline weights of the 4 active control points at local ``t``, (N, 4)."""
    s, t2 = 1.0 - t, t * t
    t3 = t2 * t
    return np.stack([s * s * s, 3 * t3 - 6 * t2 + 4, -3 * t3 + 3 * t2 + 3 * t + 1, t3], 1) / 6


def _span(spline: ClosedBSpline, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Span index and local parameter in [0, 1) of parameters ``u`` (taken modulo the period)."""
    x = np.mod(u, spline.period) / spline.knot_spacing
    i = np.minimum(x.astype(np.intp), spline.n_ctrl - 1)
    return i, x - i


def _evaluate(spline: ClosedBSpline, u: np.ndarray) -> np.ndarray:
    """Points at parameters ``u``, (N, 2)."""
    i, t = _span(spline, u)
    c0, c1, c2, c3 = spline.polys[i].transpose(1, 0, 2)
    t = t[:, None]
    return c0 + t * (c1 + t * (c2 + t * c3))


def _normal_equations(x: np.ndarray, pts: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Cyclic bands and right-hand side of ``A^T A a = A^T P`` for parameters ``x`` in knots.

    Returns ``bands`` of shape (4, n), ``bands[d, j] = (A^T A)[j, (j + d) % n]``, and ``rhs``
    of shape (n, 2), without forming ``A``.
    """
    i = np.minimum(x.astype(np.intp), n - 1)
    w = _weights(x - i)
    cols = (i[:, None] + np.arange(4)) % n
    bands = np.zeros((4, n))
    for d in range(4):
        for a in range(4 - d):
            bands[d] += np.bincount(cols[:, a], w[:, a] * w[:, a + d], minlength=n)
    flat = cols.ravel()
    rhs = np.stack(
        [np.bincount(flat, (w * pts[:, k, None]).ravel(), minlength=n) for k in (0, 1)], 1
    )
    return bands, rhs


def _cyclic_entries(bands: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Entries ``M[rows, cols]`` (broadcast) of the symmetric cyclic-banded matrix ``bands``."""
    n = bands.shape[1]
    ahead = (cols - rows) % n
    behind = n - ahead
    return np.where(
        ahead <= _BAND,
        bands[np.minimum(ahead, _BAND), rows],
        np.where(behind <= _BAND, bands[np.minimum(behind, _BAND), cols], 0.0),
    )


def _solve_cyclic(bands: np.ndarray, rhs: np.ndarray, source: str | None) -> np.ndarray:
    """Solve the SPD cyclic-banded system ``M a = rhs`` (bands as in `_normal_equations`).

    The first ``n - 3`` unknowns form a banded SPD block (the wrap-around couplings all involve
    the last three), factored by LAPACK's banded Cholesky; the last three follow from their
    3 x 3 Schur complement.
    """
    from scipy.linalg import LinAlgError, cho_solve_banded, cholesky_banded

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
    m = n - _BAND
    upper = np.zeros((_BAND + 1, m))
    for d in range(_BAND + 1):
        upper[_BAND - d, d:] = bands[d, : m - d]
    rows = np.arange(m)[:, None]
    border = np.arange(m, n)[None, :]
    m_ib = _cyclic_entries(bands, rows, border)
    m_bb = _cyclic_entries(bands, border.T, border)
    try:
        factor = cholesky_banded(upper, lower=False, check_finite=False)
    except LinAlgError:
        raise _singular(source) from None
    y = cho_solve_banded((factor, False), np.hstack([m_ib, rhs[:m]]), check_finite=False)
    w, z = y[:, :_BAND], y[:, _BAND:]
    schur = m_bb - m_ib.T @ w
    try:
        x_b = np.linalg.solve(schur, rhs[m:] - m_ib.T @ z)
    except np.linalg.LinAlgError:
        raise _singular(source) from None
    return np.vstack([z - w @ x_b, x_b])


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


def _project(spline: ClosedBSpline, pts: np.ndarray, u: np.ndarray, steps: int = 4) -> np.ndarray:
    """Newton steps toward the closest curve point for each chain point (power form per span)."""
    h = spline.knot_spacing
    polys = spline.polys
    for _ in range(steps):
        i, t = _span(spline, u)
        c0, c1, c2, c3 = polys[i].transpose(1, 0, 2)
        t = t[:, None]
        r = c0 + t * (c1 + t * (c2 + t * c3)) - pts
        d1 = (c1 + t * (2 * c2 + 3 * t * c3)) / h
        d2 = (2 * c2 + 6 * t * c3) / (h * h)
        g = np.einsum("nd,nd->n", r, d1)
        hess = np.einsum("nd,nd->n", d1, d1) + np.einsum("nd,nd->n", r, d2)
        step = np.where(hess > 0, g / np.where(hess > 0, hess, 1.0), 0.0)
        u = u - np.clip(step, -h, h)
    return np.mod(u, spline.period)


def _project_fast(spline: ClosedBSpline, pts: np.ndarray, u: np.ndarray, steps: int = 4) -> np.ndarray:
    from planargrasp.shape._fit_kernels import project

    return project(spline.polys, np.ascontiguousarray(pts), np.ascontiguousarray(u, dtype=float), spline.period, steps)
