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

__all__ = ["ClosedBSpline"]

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
# Powers t^k of the Gauss nodes, and weighted d/dt t^k, to integrate span polynomials directly.
_GL_POW = _GL_X[:, None] ** np.arange(4)
_GL_DPOW = _GL_W[:, None] * np.arange(4) * _GL_X[:, None] ** np.maximum(np.arange(4) - 1, 0)
_GL16_DPOW = _GL16_W[:, None] * np.arange(4) * _GL16_X[:, None] ** np.maximum(np.arange(4) - 1, 0)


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
    >>> from planargrasp.shape.fit import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> spline, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=40)
    >>> round(spline.area, 4)
    3.1416
    """

    coef: np.ndarray
    period: float

    def __post_init__(self) -> None:
        # C order always: the Numba kernels then compile (and cache) one signature only.
        coef = np.array(self.coef, dtype=float, order="C")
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
        return np.ascontiguousarray(np.einsum("kj,ijd->ikd", _M, self.coef[idx]))

    @cached_property
    def span_circles(self) -> np.ndarray:
        """Per span, a circle ``(x, y, radius)`` holding its 4 control points, shape (n, 3)."""
        idx = (np.arange(self.n_ctrl)[:, None] + np.arange(4)) % self.n_ctrl
        pts = self.coef[idx]
        mid = 0.5 * (pts.min(axis=1) + pts.max(axis=1))
        rad = np.linalg.norm(pts - mid[:, None], axis=-1).max(axis=1)
        return np.concatenate([mid, rad[:, None]], axis=1)

    @cached_property
    def span_bounds(self) -> np.ndarray:
        """Per span, rigorous bounds over its local ``t`` in [0, 1], shape (n, 2).

        The columns, each widened against rounding (relative ``1e-12`` of the coefficients'
        norms):

        * ``curvature_min <=`` the least signed curvature ``(P' x P'') / |P'|^3`` (positive
          convex on the counter-clockwise contours): the exact minimum of the numerator (a
          quadratic in ``t``) over the cube of a lower bound on ``|P'|``, the distance from 0
          to the hodograph's Bernstein control triangle (the convex hull property); 0 where
          the numerator is never negative, ``-inf`` where the triangle holds 0 (no bound);
        * ``size >= max |P|``: the sum of the power-form coefficients' norms, the scale of the
          rounding errors of evaluating the span.

        They let a test along the curve (`planargrasp.estimators._tip_nodes.arc_jumps`) skip
        an arc that cannot pass it without sampling it.
        """
        c = self.polys  # (n, 4, 2): P = c0 + c1 t + c2 t^2 + c3 t^3
        c1, c2, c3 = c[:, 1], c[:, 2], c[:, 3]
        hull = np.stack([c1, c1 + c2, c1 + 2.0 * c2 + 3.0 * c3], axis=1)  # (n, 3, 2)
        norm = np.linalg.norm(c, axis=-1)  # (n, 4)
        d_size = norm[:, 1] + 2.0 * norm[:, 2] + 3.0 * norm[:, 3]  # bounds |P'| and its error
        dd_size = 2.0 * norm[:, 2] + 6.0 * norm[:, 3]

        def cross(a, b):
            return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

        # P' x P'' = a0 + a1 t + a2 t^2, its exact minimum on [0, 1]
        a0, a1, a2 = 2.0 * cross(c1, c2), 6.0 * cross(c1, c3), 6.0 * cross(c2, c3)
        low = np.minimum(a0, a0 + a1 + a2)
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = -a1 / (2.0 * a2)
            inside = (a2 > 0) & (vertex > 0) & (vertex < 1)
            low = np.where(inside, np.minimum(low, a0 - a1 * a1 / (4.0 * a2)), low)
        low = low - 1e-12 * d_size * dd_size
        # The distance from 0 to the control triangle (0 where the triangle holds it).
        dist = np.full(len(c), np.inf)
        sides = []
        for e in range(3):
            p, q = hull[:, e], hull[:, (e + 1) % 3]
            edge = q - p
            length2 = np.einsum("nd,nd->n", edge, edge)
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.clip(
                    np.where(length2 > 0, -np.einsum("nd,nd->n", p, edge) / length2, 0), 0, 1
                )
            dist = np.minimum(dist, np.linalg.norm(p + f[:, None] * edge, axis=-1))
            sides.append(cross(edge, -p))
        sides = np.stack(sides, axis=1)
        holds = np.all(sides >= 0, axis=1) | np.all(sides <= 0, axis=1)
        speed_min = np.where(holds, 0.0, dist) - 1e-12 * d_size
        with np.errstate(divide="ignore", invalid="ignore"):
            curvature_min = np.where(
                low >= 0,
                0.0,
                np.where(
                    speed_min > 0, low / np.where(speed_min > 0, speed_min, 1.0) ** 3, -np.inf
                ),
            )
        size = norm.sum(axis=1)
        return np.ascontiguousarray(np.stack([curvature_min, size], axis=1))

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
    @cached_property
    def _gauss(self) -> tuple[np.ndarray, np.ndarray]:
        """8-point Gauss rule per span: points (n * 8, 2) and weighted d/dt derivatives."""
        p = np.einsum("qk,nkd->nqd", _GL_POW, self.polys).reshape(-1, 2)
        dpw = np.einsum("qk,nkd->nqd", _GL_DPOW, self.polys).reshape(-1, 2)
        p.flags.writeable = dpw.flags.writeable = False
        return p, dpw

    @cached_property
    def length(self) -> float:
        """Arc length of the closed curve (16-point Gauss-Legendre per span)."""
        dp = np.einsum("qk,nkd->nqd", _GL16_DPOW, self.polys)
        return float(np.sum(np.linalg.norm(dp, axis=-1)))

    def moment(self, p: int, q: int) -> float:
        """Exact area moment ``M_pq = integral of x^p y^q dA`` over the enclosed region.

        Green's theorem: ``M_pq = oint x^(p+1) y^q / (p+1) dy``; the integrand is a polynomial of
        degree ``3 (p + q + 2) - 1`` per span, integrated exactly for ``p + q <= 3``. Positive for
        counter-clockwise curves.
        """
        if p + q > 3:
            raise InputError(f"expected p + q <= 3, got p={p}, q={q}", source="moment")
        pts, dpw = self._gauss
        x, y = pts[:, 0], pts[:, 1]
        return float(np.dot(x ** (p + 1) * y**q, dpw[:, 1]) / (p + 1))

    @cached_property
    def area(self) -> float:
        """Signed enclosed area (positive for counter-clockwise)."""
        return self.moment(0, 0)

    @cached_property
    def centroid(self) -> np.ndarray:
        """Area centroid, shape (2,)."""
        pts, dpw = self._gauss
        x, y = pts[:, 0], pts[:, 1]
        c = np.array([np.dot(x * x, dpw[:, 1]) / 2, np.dot(x * y, dpw[:, 1])]) / self.area
        c.flags.writeable = False
        return c

    @cached_property
    def second_moment(self) -> np.ndarray:
        """Central second moment of area divided by area (covariance of the region), (2, 2)."""
        pts, dpw = self._gauss
        x, y = (pts - self.centroid).T
        dy = dpw[:, 1]
        m20, m02, m11 = np.array([x**3 / 3, x * y * y, x * x * y / 2]) @ dy / self.area
        m = np.array([[m20, m11], [m11, m02]])
        m.flags.writeable = False
        return m

    def central_moment_along(self, direction: ArrayLike, order: int = 3) -> float:
        """Central area moment ``integral ((x - c) . u)^order dA / area`` along unit ``u``."""
        if order not in (2, 3):
            raise InputError(f"expected order 2 or 3, got {order}", source="order")
        u = np.asarray(direction, dtype=float)
        u = u / np.linalg.norm(u)
        v = np.array([-u[1], u[0]])
        pts, dpw = self._gauss
        along = (pts - self.centroid) @ u
        return float(np.dot(along ** (order + 1), dpw @ v) / (order + 1) / self.area)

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
