"""Numba kernels for exact line-spline intersection (the hot loop of every estimator).

Each span of a uniform periodic cubic B-spline is a cubic polynomial ``P(t)``, ``t`` in [0, 1],
held in power form ``polys[span, k, :]`` (coefficient of ``t**k``). A line through ``p`` with
unit direction ``u`` meets the span where ``f(t) = u x (P(t) - p) = 0``, a cubic in ``t``. The
roots on [0, 1] are found by splitting the interval at the critical points of ``f`` (roots of
``f'``) into monotone pieces and bisecting each piece that changes sign, to machine precision. A
critical point where ``|f|`` is within rounding of zero is a tangent (grazing) hit. Spans whose
four control points lie strictly on one side of the line are skipped: by the convex-hull property
of B-splines they cannot meet it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numba
import numpy as np
from numba import njit, prange

__all__ = ["outermost_hits", "outermost_hits_from_center", "all_hits"]

_TANGENT_RTOL = 1e-11


@njit(cache=True, inline="always")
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
def _span_roots(c0: float, c1: float, c2: float, c3: float, tol: float):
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


@njit(cache=True, inline="always")
def _line_coeffs(polys: np.ndarray, i: int, px: float, py: float, ux: float, uy: float):
    c0 = ux * (polys[i, 0, 1] - py) - uy * (polys[i, 0, 0] - px)
    c1 = ux * polys[i, 1, 1] - uy * polys[i, 1, 0]
    c2 = ux * polys[i, 2, 1] - uy * polys[i, 2, 0]
    c3 = ux * polys[i, 3, 1] - uy * polys[i, 3, 0]
    return c0, c1, c2, c3


@njit(cache=True, inline="always")
def _span_may_cross(ctrl: np.ndarray, i: int, px: float, py: float, ux: float, uy: float):
    n = ctrl.shape[0]
    lo = np.inf
    hi = -np.inf
    scale = 0.0
    for k in range(4):
        j = (i + k) % n
        dx = ctrl[j, 0] - px
        dy = ctrl[j, 1] - py
        d = ux * dy - uy * dx
        lo = min(lo, d)
        hi = max(hi, d)
        scale = max(scale, abs(dx) + abs(dy))
    tol = _TANGENT_RTOL * scale
    return lo <= tol and hi >= -tol, tol


@njit(cache=True, inline="always")
def _point(polys: np.ndarray, i: int, t: float) -> tuple[float, float]:
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    return x, y


@njit(cache=True, inline="always")
def _farthest_on_span(polys, ctrl, i, px, py, ux, uy) -> tuple[float, float]:
    """Largest ``lam`` of the hits of the line on span ``i`` (-inf if none) and its ``t``."""
    best = -np.inf
    best_t = 0.0
    ok, tol = _span_may_cross(ctrl, i, px, py, ux, uy)
    if ok:
        c0, c1, c2, c3 = _line_coeffs(polys, i, px, py, ux, uy)
        m, r0, r1, r2 = _span_roots(c0, c1, c2, c3, tol)
        for k in range(m):
            t = r0 if k == 0 else (r1 if k == 1 else r2)
            x, y = _point(polys, i, t)
            lam = ux * (x - px) + uy * (y - py)
            if lam > best:
                best = lam
                best_t = t
    return best, best_t


@njit(cache=True, inline="always")
def _write_contact(polys, i, t, j, pt_out, tan_out):
    pt_out[j, 0], pt_out[j, 1] = _point(polys, i, t)
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    norm = np.sqrt(dx * dx + dy * dy)
    tan_out[j, 0] = dx / norm
    tan_out[j, 1] = dy / norm


def outermost_hits(
    polys: np.ndarray, ctrl: np.ndarray, circles: np.ndarray, p: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Largest positive ``lam`` with ``p + lam u`` on the curve, per ray.

    Parameters
    ----------
    polys : (n, 4, 2) power-form span polynomials.
    ctrl : (n, 2) control points (span ``i`` uses ``ctrl[i:i+4]`` cyclically).
    circles : (n, 3) a circle (x, y, radius) holding each span's control points.
    p : (R, 2) ray origins.
    u : (R, 2) unit ray directions.

    Returns
    -------
    lam : (R,) distance of the outermost hit along the ray, NaN on a miss.
    s_span : (R,) span index plus local parameter of the hit, NaN on a miss.
    point : (R, 2) contact points, NaN on a miss.
    tangent : (R, 2) unit tangents at the contacts, NaN on a miss.
    """
    with _threads_for(p.shape[0]):
        return _general_loop(polys, ctrl, circles, p, u)


@njit(cache=True, inline="always")
def _general_ray(polys, ctrl, circles, px, py, ux, uy):
    best = 0.0
    best_i = 0
    best_t = 0.0
    for i in range(polys.shape[0]):
        dx = circles[i, 0] - px
        dy = circles[i, 1] - py
        rad = circles[i, 2] * (1.0 + 1e-9) + 1e-300
        if abs(ux * dy - uy * dx) > rad or ux * dx + uy * dy + rad <= best:
            continue
        lam, t = _farthest_on_span(polys, ctrl, i, px, py, ux, uy)
        if lam > best:
            best = lam
            best_i = i
            best_t = t
    return best, best_i, best_t


@njit(cache=True, parallel=True)
def _general_loop(polys, ctrl, circles, p, u):
    r = p.shape[0]
    lam_out = np.full(r, np.nan)
    s_out = np.full(r, np.nan)
    pt_out = np.full((r, 2), np.nan)
    tan_out = np.full((r, 2), np.nan)
    for j in prange(r):
        best, i, t = _general_ray(polys, ctrl, circles, p[j, 0], p[j, 1], u[j, 0], u[j, 1])
        if best > 0.0:
            lam_out[j] = best
            s_out[j] = i + t
            _write_contact(polys, i, t, j, pt_out, tan_out)
    return lam_out, s_out, pt_out, tan_out


@njit(cache=True)
def all_hits(
    polys: np.ndarray, ctrl: np.ndarray, p: np.ndarray, u: np.ndarray, cap: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every intersection of each full line ``p + lam u`` (any sign of ``lam``).

    Returns ``lam`` (R, cap), ``s_span`` (R, cap) padded with NaN and ``count`` (R,). Hits at
    span boundaries may appear twice (once per span); callers de-duplicate.
    """
    n = polys.shape[0]
    r = p.shape[0]
    lam_out = np.full((r, cap), np.nan)
    s_out = np.full((r, cap), np.nan)
    count = np.zeros(r, dtype=np.int64)
    for j in range(r):
        px = p[j, 0]
        py = p[j, 1]
        ux = u[j, 0]
        uy = u[j, 1]
        for i in range(n):
            ok, tol = _span_may_cross(ctrl, i, px, py, ux, uy)
            if not ok:
                continue
            c0, c1, c2, c3 = _line_coeffs(polys, i, px, py, ux, uy)
            m, r0, r1, r2 = _span_roots(c0, c1, c2, c3, tol)
            for k in range(m):
                if count[j] >= cap:
                    break
                t = r0 if k == 0 else (r1 if k == 1 else r2)
                x, y = _point(polys, i, t)
                lam_out[j, count[j]] = ux * (x - px) + uy * (y - py)
                s_out[j, count[j]] = i + t
                count[j] += 1
    return lam_out, s_out, count


@njit(cache=True)
def _span_bins(ctrl: np.ndarray, cx: float, cy: float, n_bins: int):
    """CSR lists of the spans whose control hull may be seen from (cx, cy) in each angle bin."""
    n = ctrl.shape[0]
    two_pi = 2.0 * np.pi
    lo_bin = np.empty(n, dtype=np.int64)
    width = np.empty(n, dtype=np.int64)
    ang = np.empty(4)
    for i in range(n):
        for k in range(4):
            j = (i + k) % n
            a = np.arctan2(ctrl[j, 1] - cy, ctrl[j, 0] - cx)
            ang[k] = a if a >= 0.0 else a + two_pi
        ang.sort()
        # The hull's angular extent is the circle minus the largest gap between the angles.
        gap = ang[0] + two_pi - ang[3]
        start = ang[0]
        for k in range(3):
            g = ang[k + 1] - ang[k]
            if g > gap:
                gap = g
                start = ang[k + 1]
        if gap <= np.pi:  # the centre may lie inside the hull: every direction
            lo_bin[i] = 0
            width[i] = n_bins
        else:
            extent = two_pi - gap
            b0 = int(np.floor(start / two_pi * n_bins)) - 1
            b1 = int(np.floor((start + extent) / two_pi * n_bins)) + 1
            lo_bin[i] = b0
            width[i] = min(b1 - b0 + 1, n_bins)
    counts = np.zeros(n_bins + 1, dtype=np.int64)
    for i in range(n):
        for w in range(width[i]):
            counts[(lo_bin[i] + w) % n_bins + 1] += 1
    for b in range(n_bins):
        counts[b + 1] += counts[b]
    # Farthest control point of each span from the centre bounds the distance of any hit on it.
    reach = np.zeros(n)
    for i in range(n):
        for k in range(4):
            j = (i + k) % n
            reach[i] = max(reach[i], np.hypot(ctrl[j, 0] - cx, ctrl[j, 1] - cy))
    # Fill the bins in order of decreasing reach, so the kernel can stop early.
    order = np.argsort(-reach)
    fill = counts[:-1].copy()
    spans = np.empty(counts[-1], dtype=np.int64)
    for q in range(n):
        i = order[q]
        for w in range(width[i]):
            b = (lo_bin[i] + w) % n_bins
            spans[fill[b]] = i
            fill[b] += 1
    return counts, spans, reach


def outermost_hits_from_center(
    polys: np.ndarray, ctrl: np.ndarray, center: np.ndarray, theta: np.ndarray, n_bins: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`outermost_hits` for rays that share one origin, with spans binned by viewing angle.

    Parameters
    ----------
    polys, ctrl : as in `outermost_hits`.
    center : (2,) common ray origin.
    theta : (R,) ray directions in radians.
    n_bins : number of angle bins.
    """
    counts, spans, reach = _span_bins(ctrl, center[0], center[1], n_bins)
    with _threads_for(theta.shape[0]):
        return _center_loop(polys, ctrl, counts, spans, reach, center[0], center[1], theta, n_bins)


@njit(cache=True, inline="always")
def _center_ray(polys, ctrl, counts, spans, reach, cx, cy, ux, uy, b):
    best = 0.0
    best_i = 0
    best_t = 0.0
    for q in range(counts[b], counts[b + 1]):
        i = spans[q]
        if reach[i] * (1.0 + 1e-12) < best:
            break  # spans are sorted by reach: none further on can be hit farther out
        lam, t = _farthest_on_span(polys, ctrl, i, cx, cy, ux, uy)
        if lam > best:
            best = lam
            best_i = i
            best_t = t
    return best, best_i, best_t


@njit(cache=True, parallel=True)
def _center_loop(polys, ctrl, counts, spans, reach, cx, cy, theta, n_bins):
    r = theta.shape[0]
    lam_out = np.full(r, np.nan)
    s_out = np.full(r, np.nan)
    pt_out = np.full((r, 2), np.nan)
    tan_out = np.full((r, 2), np.nan)
    two_pi = 2.0 * np.pi
    for j in prange(r):
        th = theta[j]
        w = th - two_pi * np.floor(th / two_pi)
        b = int(w / two_pi * n_bins) % n_bins
        best, i, t = _center_ray(
            polys, ctrl, counts, spans, reach, cx, cy, np.cos(th), np.sin(th), b
        )
        if best > 0.0:
            lam_out[j] = best
            s_out[j] = i + t
            _write_contact(polys, i, t, j, pt_out, tan_out)
    return lam_out, s_out, pt_out, tan_out


# Below this many rays one thread does the work: launching threads costs more than it saves,
# and on a 2-core machine a launch stalls while the other core is busy.
PARALLEL_MIN_RAYS = 20_000


@contextlib.contextmanager
def _threads_for(n_rays: int) -> Iterator[None]:
    if n_rays >= PARALLEL_MIN_RAYS:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)
