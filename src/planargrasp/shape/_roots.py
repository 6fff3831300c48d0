"""Numba primitives: the roots of a line-span intersection cubic on [0, 1].

Each span of a uniform periodic cubic B-spline is a cubic polynomial ``P(t)``, ``t`` in [0, 1],
held in power form ``polys[span, k, :]`` (coefficient of ``t**k``). A line through ``p`` with
unit direction ``u`` meets the span where ``f(t) = u x (P(t) - p) = 0``. `span_roots` splits
[0, 1] at the critical points of ``f`` into monotone pieces and bisects each sign change to
machine precision; `span_may_cross` is the convex-hull test that skips most spans.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["line_coeffs", "span_may_cross", "span_point", "span_roots"]

_TANGENT_RTOL = 1e-11


@njit(cache=True)
def _f(c0: float, c1: float, c2: float, c3: float, t: float) -> float:
    return c0 + t * (c1 + t * (c2 + t * c3))


@njit(cache=True)
def _bisect(c0: float, c1: float, c2: float, c3: float, a: float, b: float, fa: float) -> float:
    # f(a), f(b) have opposite signs and f is monotone on [a, b]: Newton steps kept inside the
    # bracket, falling back to bisection, to machine precision.
    x = 0.5 * (a + b)
    for _ in range(60):
        fx = _f(c0, c1, c2, c3, x)
        if fx == 0.0:
            return x
        if (fx < 0.0) == (fa < 0.0):
            a = x
            fa = fx
        else:
            b = x
        d = c1 + x * (2.0 * c2 + 3.0 * c3 * x)
        xn = x - fx / d if d != 0.0 else 0.5 * (a + b)
        if not (a < xn < b):
            xn = 0.5 * (a + b)
        if abs(xn - x) <= 1e-15 or b - a <= 1e-15:
            return xn
        x = xn
    return x


@njit(cache=True)
def span_roots(c0: float, c1: float, c2: float, c3: float, tol: float):
    """Roots of c0 + c1 t + c2 t^2 + c3 t^3 on [0, 1]: (count, r0, r1, r2), ascending."""
    # Critical points: 3 c3 t^2 + 2 c2 t + c1 = 0, those strictly inside (0, 1), sorted.
    e0 = 2.0
    e1 = 2.0
    qa = 3.0 * c3
    qb = 2.0 * c2
    qc = c1
    if qa != 0.0:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            sq = np.sqrt(disc)
            q = -0.5 * (qb + sq) if qb >= 0.0 else -0.5 * (qb - sq)
            r1 = q / qa
            r2 = qc / q if q != 0.0 else r1
            if r1 > r2:
                r1, r2 = r2, r1
            if 0.0 < r1 < 1.0:
                e0 = r1
                if 0.0 < r2 < 1.0 and r2 != r1:
                    e1 = r2
            elif 0.0 < r2 < 1.0:
                e0 = r2
    elif qb != 0.0:
        r = -qc / qb
        if 0.0 < r < 1.0:
            e0 = r
    n = 0
    out0 = np.nan
    out1 = np.nan
    out2 = np.nan
    a = 0.0
    fa = _f(c0, c1, c2, c3, 0.0)
    if abs(fa) <= tol:
        # A hit within rounding of the knot at t = 0 (rays through knots must not slip
        # between two spans).
        out0 = 0.0
        n = 1
        fa = 0.0
    last = 0.0 if n else -1.0
    for k in range(3):
        if k == 0:
            b = e0 if e0 < 1.0 else 1.0
        elif k == 1:
            if a >= 1.0:
                break
            b = e1 if e1 < 1.0 else 1.0
        else:
            if a >= 1.0:
                break
            b = 1.0
        fb = _f(c0, c1, c2, c3, b)
        if b == 1.0 and abs(fb) <= tol:
            fb = 0.0
        root = -1.0
        if fb == 0.0:
            if b != last:
                root = b
        elif fa != 0.0 and (fa < 0.0) != (fb < 0.0):
            root = _bisect(c0, c1, c2, c3, a, b, fa)
        elif b < 1.0 and abs(fb) <= tol:
            # Tangent contact: f touches zero at a critical point without changing sign.
            root = b
        if root >= 0.0:
            if n == 0:
                out0 = root
            elif n == 1:
                out1 = root
            else:
                out2 = root
            n += 1
            last = root
        a = b
        fa = fb
        if n >= 3:
            break
    return n, out0, out1, out2


@njit(cache=True)
def line_coeffs(polys: np.ndarray, i: int, px: float, py: float, ux: float, uy: float):
    c0 = ux * (polys[i, 0, 1] - py) - uy * (polys[i, 0, 0] - px)
    c1 = ux * polys[i, 1, 1] - uy * polys[i, 1, 0]
    c2 = ux * polys[i, 2, 1] - uy * polys[i, 2, 0]
    c3 = ux * polys[i, 3, 1] - uy * polys[i, 3, 0]
    return c0, c1, c2, c3


@njit(cache=True)
def span_may_cross(ctrl: np.ndarray, i: int, px: float, py: float, ux: float, uy: float):
    n = ctrl.shape[0]
    lo = np.inf
    hi = -np.inf
    scale = 0.0
    for k in range(4):
        j = (i + k) % n
        dx = ctrl[j, 0] - px
        dy = ctrl[j, 1] - py
        d = ux * dy - uy * dx
        lo = d if d < lo else lo
        hi = d if d > hi else hi
        size = abs(dx) + abs(dy)
        scale = size if size > scale else scale
    tol = _TANGENT_RTOL * scale
    return lo <= tol and hi >= -tol, tol


@njit(cache=True)
def span_point(polys: np.ndarray, i: int, t: float) -> tuple[float, float]:
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    return x, y
