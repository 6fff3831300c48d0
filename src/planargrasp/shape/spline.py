"""Closed cubic B-spline contours with exact geometry (paper Section IV-B, Eqs. 1-3).

A contour is a uniform periodic cubic B-spline on the parameter ``s`` in ``[0, period)``, fitted
to a boundary chain parametrized by arc length, so ``s`` is (approximately) arc length and
``period`` the chain's perimeter. With ``n`` control points ``a`` (shape ``(n, 2)``) and knots
``s_k = k h``, ``h = period / n``:

* a point is ``B(s) a`` (:meth:`ClosedBSpline.basis` gives the row ``B(s)``, shape ``(n,)``; the
  paper's block matrix of Eq. 1 is ``kron(I_2, B(s))`` acting on ``[a_x; a_y]``),
* the tangent is ``D(s) a`` with ``D = dB/ds`` (Eq. 2),
* the inward normal is ``N(s) a = R90 D(s) a``, ``R90 = [[0, -1], [1, 0]]`` (Eq. 3): for the
  counter-clockwise contours we build it points into the object.

All are linear in ``a``. Area and moments are integrated exactly from the spline pieces (Green's
theorem on polynomials, Gauss-Legendre of sufficient order), not from a polygon.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError

__all__ = ["ClosedBSpline", "FitReport", "fit_closed_spline"]

# Power-form matrix of the uniform cubic B-spline: P(t) = [1 t t^2 t^3] @ _M @ c[i:i+4].
_M = (
    np.array(
        [
            [1.0, 4.0, 1.0, 0.0],
            [-3.0, 0.0, 3.0, 0.0],
            [3.0, -6.0, 3.0, 0.0],
            [-1.0, 3.0, -3.0, 1.0],
        ]
    )
    / 6.0
)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)  # exact for degree <= 15 on each span
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W
_GL16_X, _GL16_W = np.polynomial.legendre.leggauss(16)
_GL16_X = 0.5 * (_GL16_X + 1.0)
_GL16_W = 0.5 * _GL16_W


def _local_basis(t: np.ndarray, derivative: int) -> np.ndarray:
    """Weights of the 4 active control points at local parameter t, shape (..., 4)."""
    powers = np.zeros((*t.shape, 4))
    for k in range(derivative, 4):
        coef = np.prod(np.arange(k - derivative + 1, k + 1)) if derivative else 1.0
        powers[..., k] = coef * t ** (k - derivative)
    return powers @ _M


@dataclass(frozen=True, eq=False)
class ClosedBSpline:
    """A closed uniform periodic cubic B-spline curve in the plane.

    Parameters
    ----------
    coef : (n, 2) array
        Control points ``a`` (``n >= 4``).
    period : float
        Parameter length; knots are ``k * period / n``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> spline, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=40)
    >>> round(spline.area, 4)
    3.1416
    """

    coef: np.ndarray
    period: float

    def __post_init__(self) -> None:
        coef = np.array(self.coef, dtype=float)
        if coef.ndim != 2 or coef.shape[1] != 2 or coef.shape[0] < 4:
            raise InputError(f"expected shape (n >= 4, 2), got {coef.shape}", source="coef")
        if not np.all(np.isfinite(coef)):
            raise InputError("control points must be finite", source="coef")
        if not (np.isfinite(self.period) and self.period > 0):
            raise InputError(f"expected a finite period > 0, got {self.period}", source="period")
        coef.setflags(write=False)
        object.__setattr__(self, "coef", coef)
        object.__setattr__(self, "period", float(self.period))

    def __repr__(self) -> str:
        return f"ClosedBSpline({self.n_ctrl} control points, period {self.period:.4g})"

    # ------------------------------------------------------------------ structure
    @property
    def n_ctrl(self) -> int:
        """Number of control points ``n``."""
        return self.coef.shape[0]

    @property
    def knot_spacing(self) -> float:
        """Knot spacing ``h = period / n``."""
        return self.period / self.n_ctrl

    @property
    def knots(self) -> np.ndarray:
        """Knot positions, shape (n,)."""
        return np.arange(self.n_ctrl) * self.knot_spacing

    @cached_property
    def polys(self) -> np.ndarray:
        """Power-form span polynomials in local ``t`` in [0, 1], shape (n, 4, 2)."""
        idx = (np.arange(self.n_ctrl)[:, None] + np.arange(4)) % self.n_ctrl
        return np.einsum("kj,ijd->ikd", _M, self.coef[idx])

    @cached_property
    def span_circles(self) -> np.ndarray:
        """Per span, a circle ``(x, y, radius)`` holding its 4 control points, shape (n, 3)."""
        idx = (np.arange(self.n_ctrl)[:, None] + np.arange(4)) % self.n_ctrl
        pts = self.coef[idx]
        mid = 0.5 * (pts.min(axis=1) + pts.max(axis=1))
        rad = np.linalg.norm(pts - mid[:, None], axis=-1).max(axis=1)
        return np.concatenate([mid, rad[:, None]], axis=1)

    def _span(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        u = np.mod(np.asarray(s, dtype=float), self.period) / self.knot_spacing
        i = np.minimum(np.floor(u).astype(np.intp), self.n_ctrl - 1)
        return i, u - i

    # ------------------------------------------------------------------ linear operators
    def basis(self, s: ArrayLike, *, derivative: int = 0) -> np.ndarray:
        """Row vectors ``B(s)`` (or ``d^k B / ds^k``) so that ``basis(s) @ coef`` is the point.

        Parameters
        ----------
        s : (...) array
            Curve parameters (taken modulo the period).
        derivative : int
            Order of the derivative with respect to ``s`` (0 to 3).

        Returns
        -------
        (..., n) array
        """
        i, t = self._span(s)
        w = _local_basis(t, derivative) / self.knot_spacing**derivative
        out = np.zeros((*i.shape, self.n_ctrl))
        cols = (i[..., None] + np.arange(4)) % self.n_ctrl
        np.put_along_axis(out, cols, w, axis=-1)
        return out

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, s: ArrayLike, *, derivative: int = 0) -> np.ndarray:
        """Point (or derivative with respect to ``s``) at ``s``, shape (..., 2)."""
        i, t = self._span(s)
        w = _local_basis(t, derivative) / self.knot_spacing**derivative
        cols = (i[..., None] + np.arange(4)) % self.n_ctrl
        return np.einsum("...k,...kd->...d", w, self.coef[cols])

    def evaluate_span(self, span: np.ndarray, t: np.ndarray, *, derivative: int = 0) -> np.ndarray:
        """Evaluate at span index ``span`` (int, (...)) and local parameter ``t`` in [0, 1]."""
        w = _local_basis(np.asarray(t, dtype=float), derivative) / self.knot_spacing**derivative
        cols = (np.asarray(span)[..., None] + np.arange(4)) % self.n_ctrl
        return np.einsum("...k,...kd->...d", w, self.coef[cols])

    def tangent(self, s: ArrayLike) -> np.ndarray:
        """Unit tangent (direction of increasing ``s``), shape (..., 2)."""
        d = self.evaluate(s, derivative=1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def normal(self, s: ArrayLike) -> np.ndarray:
        """Unit normal ``R90 t`` (Eq. 3): inward for a counter-clockwise curve, (..., 2)."""
        t = self.tangent(s)
        return np.stack([-t[..., 1], t[..., 0]], axis=-1)

    def curvature(self, s: ArrayLike) -> np.ndarray:
        """Signed curvature (positive where a counter-clockwise curve turns left), (...)."""
        d1 = self.evaluate(s, derivative=1)
        d2 = self.evaluate(s, derivative=2)
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        return cross / np.linalg.norm(d1, axis=-1) ** 3

    # ------------------------------------------------------------------ integrals
    def _quadrature(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, d/dt derivatives and weights of an 8-point Gauss rule per span."""
        t = np.broadcast_to(_GL_X, (self.n_ctrl, _GL_X.size))
        span = np.broadcast_to(np.arange(self.n_ctrl)[:, None], t.shape)
        p = self.evaluate_span(span, t)
        dp = self.evaluate_span(span, t, derivative=1) * self.knot_spacing
        return p, dp, np.broadcast_to(_GL_W, t.shape)

    @cached_property
    def length(self) -> float:
        """Arc length of the closed curve (16-point Gauss-Legendre per span)."""
        t = np.broadcast_to(_GL16_X, (self.n_ctrl, _GL16_X.size))
        span = np.broadcast_to(np.arange(self.n_ctrl)[:, None], t.shape)
        dp = self.evaluate_span(span, t, derivative=1) * self.knot_spacing
        return float(np.sum(np.linalg.norm(dp, axis=-1) * _GL16_W))

    def moment(self, p: int, q: int) -> float:
        """Exact area moment ``M_pq = integral of x^p y^q dA`` over the enclosed region.

        Green's theorem: ``M_pq = oint x^(p+1) y^q / (p+1) dy``; the integrand is a polynomial of
        degree ``3 (p + q + 2) - 1`` per span, integrated exactly for ``p + q <= 3``. Positive for
        counter-clockwise curves.
        """
        if p + q > 3:
            raise InputError(f"expected p + q <= 3, got p={p}, q={q}", source="moment")
        pts, dp, w = self._quadrature()
        x, y = pts[..., 0], pts[..., 1]
        return float(np.sum(x ** (p + 1) * y**q / (p + 1) * dp[..., 1] * w))

    @property
    def area(self) -> float:
        """Signed enclosed area (positive for counter-clockwise)."""
        return self.moment(0, 0)

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid, shape (2,)."""
        a = self.area
        return np.array([self.moment(1, 0), self.moment(0, 1)]) / a

    @property
    def second_moment(self) -> np.ndarray:
        """Central second moment of area divided by area (covariance of the region), (2, 2)."""
        centred = ClosedBSpline(self.coef - self.centroid, self.period)
        a = centred.area
        m20, m02, m11 = (centred.moment(*pq) / a for pq in ((2, 0), (0, 2), (1, 1)))
        return np.array([[m20, m11], [m11, m02]])

    def central_moment_along(self, direction: ArrayLike, order: int = 3) -> float:
        """Central area moment ``integral ((x - c) . u)^order dA / area`` along unit ``u``."""
        u = np.asarray(direction, dtype=float)
        u = u / np.linalg.norm(u)
        frame = np.array([u, [-u[1], u[0]]])
        shifted = ClosedBSpline((self.coef - self.centroid) @ frame.T, self.period)
        a = shifted.area
        if order == 3:
            return shifted.moment(3, 0) / a
        if order == 2:
            return shifted.moment(2, 0) / a
        raise InputError(f"expected order 2 or 3, got {order}", source="order")

    # ------------------------------------------------------------------ transforms
    def transformed(self, matrix: ArrayLike, offset: ArrayLike = (0.0, 0.0)) -> ClosedBSpline:
        """The curve mapped by ``x -> matrix @ x + offset`` (exact: B-splines are affine).

        A reflection (negative determinant) reverses the orientation; the control points are
        then reversed so that the result stays counter-clockwise. The parameter length is
        scaled by ``sqrt(|det matrix|)`` so ``s`` stays close to arc length under similarities.
        """
        m = np.asarray(matrix, dtype=float)
        b = np.asarray(offset, dtype=float)
        coef = self.coef @ m.T + b
        det = float(np.linalg.det(m))
        if det == 0:
            raise InputError("expected an invertible matrix, got determinant 0", source="matrix")
        if det < 0:
            coef = coef[::-1]
        return ClosedBSpline(coef, self.period * np.sqrt(abs(det)))

    # ------------------------------------------------------------------ intersections
    def line_intersections(
        self, point: ArrayLike, direction: ArrayLike, *, max_hits: int = 64
    ) -> tuple[np.ndarray, np.ndarray]:
        """All intersections of lines ``point + lam * direction`` with the curve.

        Exact per span: the roots of the cubic ``direction x (P(t) - point)``; tangent
        (grazing) hits count once; hits at a knot are reported once.

        Parameters
        ----------
        point : (..., 2) array
        direction : (..., 2) array
            Need not be unit; ``lam`` is in units of ``|direction|``.
        max_hits : int
            Capacity per line.

        Returns
        -------
        lam : (..., max_hits) array
            Line parameters of the hits, ascending, NaN-padded.
        s : (..., max_hits) array
            Curve parameters of the hits, NaN-padded.
        """
        from planargrasp.shape._kernels import all_hits

        p, d = np.broadcast_arrays(np.asarray(point, float), np.asarray(direction, float))
        shape = p.shape[:-1]
        p = np.ascontiguousarray(p.reshape(-1, 2))
        d = d.reshape(-1, 2)
        norm = np.linalg.norm(d, axis=-1, keepdims=True)
        u = np.ascontiguousarray(d / np.where(norm > 0, norm, np.nan))
        lam, sp, count = all_hits(self.polys, self.coef, p, u, 2 * max_hits)
        s = sp * self.knot_spacing
        # De-duplicate hits reported by two neighbouring spans (at a knot).
        order = np.argsort(lam, axis=1)
        lam = np.take_along_axis(lam, order, axis=1) / norm
        s = np.take_along_axis(s, order, axis=1)
        tol = 1e-9 * max(1.0, float(np.abs(self.coef).max()))
        gap = np.abs(np.diff(lam, axis=1)) * norm
        ds = np.abs(np.diff(s, axis=1))
        ds = np.minimum(ds, self.period - ds)
        dup = np.concatenate(
            [np.zeros((len(lam), 1), bool), (gap <= tol) & (ds <= 1e-7 * self.period)], axis=1
        )
        lam = np.where(dup, np.nan, lam)
        order = np.argsort(lam, axis=1)  # NaN last
        lam = np.take_along_axis(lam, order, axis=1)[:, :max_hits]
        s = np.take_along_axis(np.where(dup, np.nan, s), order, axis=1)[:, :max_hits]
        return lam.reshape(*shape, max_hits), s.reshape(*shape, max_hits)

    # ------------------------------------------------------------------ sampling
    def sample(self, n: int = 1000) -> np.ndarray:
        """``n`` points at equal parameter steps, shape (n, 2)."""
        return self.evaluate(np.arange(n) * (self.period / n))


@dataclass(frozen=True)
class FitReport:
    """How well a spline fits its chain: orthogonal distances in the chain's units.

    Attributes
    ----------
    max_error, rms_error : float
        Largest and root-mean-square distance of the chain's points from the spline.
    n_ctrl : int
        Number of control points.
    n_points : int
        Number of chain points fitted.
    """

    max_error: float
    rms_error: float
    n_ctrl: int
    n_points: int


def _periodic_design(u: np.ndarray, n: int, h: float) -> np.ndarray:
    i = np.minimum(np.floor(u / h).astype(np.intp), n - 1)
    w = _local_basis(u / h - i, 0)
    a = np.zeros((u.size, n))
    np.add.at(a, (np.arange(u.size)[:, None], (i[:, None] + np.arange(4)) % n), w)
    return a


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
    least squares problem ``min |A a - P|^2 + smoothing * n_pts/n * |D2 a|^2`` (a periodic
    P-spline with a second-difference penalty), then ``n_iter`` rounds of parameter correction
    move each point's parameter to its closest point on the curve and refit.

    Parameters
    ----------
    points : (N, 2) array
        The closed chain (last point not repeated), counter-clockwise.
    n_ctrl : int, optional
        Number of control points. Default: one per 4 chain points (about 4 px on image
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
    report : FitReport
        Max and RMS orthogonal distance from the chain points to the spline.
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
    d2 = (
        np.roll(np.eye(n_ctrl), -1, axis=1)
        - 2 * np.eye(n_ctrl)
        + np.roll(np.eye(n_ctrl), 1, axis=1)
    )
    penalty = smoothing * (n_pts / n_ctrl) * (d2.T @ d2)
    spline = None
    for _ in range(n_iter + 1):
        a = _periodic_design(u, n_ctrl, h)
        coef = np.linalg.solve(a.T @ a + penalty, a.T @ pts)
        spline = ClosedBSpline(coef, length)
        u = _project(spline, pts, u)
    if spline.area < 0:
        raise InputError(
            "expected a counter-clockwise chain (positive signed area), got a clockwise one",
            source=source,
        )
    dist = np.linalg.norm(spline.evaluate(u) - pts, axis=1)
    report = FitReport(float(dist.max()), float(np.sqrt(np.mean(dist**2))), n_ctrl, n_pts)
    return spline, report


def _project(spline: ClosedBSpline, pts: np.ndarray, u: np.ndarray, steps: int = 4) -> np.ndarray:
    """Newton steps toward the closest curve point for each chain point."""
    for _ in range(steps):
        r = spline.evaluate(u) - pts
        d1 = spline.evaluate(u, derivative=1)
        d2 = spline.evaluate(u, derivative=2)
        g = np.sum(r * d1, axis=1)
        hess = np.sum(d1 * d1, axis=1) + np.sum(r * d2, axis=1)
        step = np.where(hess > 0, g / np.where(hess > 0, hess, 1.0), 0.0)
        u = u - np.clip(step, -spline.knot_spacing, spline.knot_spacing)
    return np.mod(u, spline.period)
