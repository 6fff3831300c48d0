"""Numba kernels for exact line-spline intersection (the hot loop of every estimator).

The roots of one line on one span come from `planargrasp.shape._roots` (monotone pieces between
the critical points, bisected to machine precision; convex-hull skip of spans that cannot meet
the line). This module runs them over rays: the outermost hit of each ray (`general_hits`), of
rays from one center with spans binned by viewing angle (`span_bins`, then `center_hits` or
`center_hits_serial`), and every hit (`all_hits`). A critical point where ``|f|`` is within
rounding of zero is a tangent (grazing) hit. The Python side (thread count, the choice of
kernel) is `planargrasp.grasp.contacts`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from planargrasp.shape._roots import line_coeffs, span_may_cross, span_point, span_roots

__all__ = [
    "all_hits",
    "center_hits",
    "center_hits_serial",
    "center_ray_dir",
    "general_hits",
    "general_hits_serial",
    "span_bins",
    "write_contact",
]


@njit(cache=True)
def _clear_of_line(c0, c1, c2, c3, tol) -> bool:
    """Whether the span keeps off the line: its distance cubic's Bernstein coefficients (the
    span's own Bezier hull, much tighter than the B-spline hull of four control points) are
    all above ``2 tol`` or all below ``-2 tol``, so the cubic has no root, not even a tangent
    one within ``tol``, on [0, 1] (`span_roots` would find none: the same hits, sooner)."""
    b1 = c0 + c1 / 3.0
    b2 = c0 + (2.0 * c1 + c2) / 3.0
    b3 = c0 + c1 + c2 + c3
    lim = 2.0 * tol
    above = c0 > lim and b1 > lim and b2 > lim and b3 > lim
    return above or (c0 < -lim and b1 < -lim and b2 < -lim and b3 < -lim)


@njit(cache=True)
def _farthest_on_span(polys, ctrl, i, px, py, ux, uy) -> tuple[float, float]:
    """Largest ``lam`` of the hits of the line on span ``i`` (-inf if none) and its ``t``."""
    best = -np.inf
    best_t = 0.0
    ok, tol = span_may_cross(ctrl, i, px, py, ux, uy)
    if ok:
        c0, c1, c2, c3 = line_coeffs(polys, i, px, py, ux, uy)
        if _clear_of_line(c0, c1, c2, c3, tol):
            return best, best_t
        m, r0, r1, r2 = span_roots(c0, c1, c2, c3, tol)
        for k in range(m):
            t = r0 if k == 0 else (r1 if k == 1 else r2)
            x, y = span_point(polys, i, t)
            lam = ux * (x - px) + uy * (y - py)
            if lam > best:
                best = lam
                best_t = t
    return best, best_t


@njit(cache=True)
def write_contact(polys, i, t, j, pt_out, tan_out):
    pt_out[j, 0], pt_out[j, 1] = span_point(polys, i, t)
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    norm = np.sqrt(dx * dx + dy * dy)
    tan_out[j, 0] = dx / norm
    tan_out[j, 1] = dy / norm


@njit(cache=True)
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
def general_hits(polys, ctrl, circles, p, u):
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
    out = _center_outputs(p.shape[0])
    for j in prange(p.shape[0]):
        # prange's index is unsigned: as int64, the one specialisation of the other callers
        _general_hit(polys, ctrl, circles, p, u, np.int64(j), out)
    return out


@njit(cache=True, nogil=True)
def general_hits_serial(polys, ctrl, circles, p, u):
    """`general_hits` on one thread, for small batches (the planner's Monte Carlo check: a
    loop, not a parallel one, compiles in a third of the time)."""
    out = _center_outputs(p.shape[0])
    for j in range(p.shape[0]):
        _general_hit(polys, ctrl, circles, p, u, j, out)
    return out


@njit(cache=True)
def _general_hit(polys, ctrl, circles, p, u, j, out):
    """Trace ray ``j`` of ``p, u`` and write its hit, if any, into ``out`` (`_center_outputs`)."""
    best, i, t = _general_ray(polys, ctrl, circles, p[j, 0], p[j, 1], u[j, 0], u[j, 1])
    if best > 0.0:
        out[0][j] = best
        out[1][j] = i + t
        write_contact(polys, i, t, j, out[2], out[3])


@njit(cache=True, nogil=True)
def all_hits(
    polys: np.ndarray, ctrl: np.ndarray, p: np.ndarray, u: np.ndarray, cap: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every intersection of each full line ``p + lam u`` (any sign of ``lam``).

    Returns ``lam`` (R, cap), ``s_span`` (R, cap) padded with NaN and ``count`` (R,). Hits at
    span boundaries may appear twice (once per span); callers de-duplicate.
    """
    n = polys.shape[0]
    r = p.shape[0]
    lam_out = np.empty((r, cap), np.float64)
    lam_out[:] = np.nan
    s_out = np.empty((r, cap), np.float64)
    s_out[:] = np.nan
    count = np.empty(r, np.int64)
    count[:] = 0
    for j in range(r):
        px = p[j, 0]
        py = p[j, 1]
        ux = u[j, 0]
        uy = u[j, 1]
        for i in range(n):
            ok, tol = span_may_cross(ctrl, i, px, py, ux, uy)
            if not ok:
                continue
            c0, c1, c2, c3 = line_coeffs(polys, i, px, py, ux, uy)
            m, r0, r1, r2 = span_roots(c0, c1, c2, c3, tol)
            for k in range(m):
                if count[j] >= cap:
                    break
                t = r0 if k == 0 else (r1 if k == 1 else r2)
                x, y = span_point(polys, i, t)
                lam_out[j, count[j]] = ux * (x - px) + uy * (y - py)
                s_out[j, count[j]] = i + t
                count[j] += 1
    return lam_out, s_out, count


@njit(cache=True)
def _by_decreasing(x: np.ndarray) -> np.ndarray:
    """Indices that sort ``x`` by decreasing value, ties by index (a Shell sort: about 1 s less
    to compile than ``np.argsort``, for the few hundred spans of a shape)."""
    n = x.shape[0]
    idx = np.empty(n, np.int64)
    for i in range(n):
        idx[i] = i
    gap = 1
    while gap < n // 3:
        gap = 3 * gap + 1
    while gap > 0:
        for i in range(gap, n):
            v = idx[i]
            j = i
            while j >= gap and (
                x[idx[j - gap]] < x[v] or (x[idx[j - gap]] == x[v] and idx[j - gap] > v)
            ):
                idx[j] = idx[j - gap]
                j -= gap
            idx[j] = v
        gap //= 3
    return idx


@njit(cache=True, nogil=True)
def span_bins(ctrl: np.ndarray, cx: float, cy: float, n_bins: int):
    """CSR lists of the spans whose control hull may be seen from (cx, cy) in each angle bin."""
    n = ctrl.shape[0]
    two_pi = 2.0 * np.pi
    lo_bin = np.empty(n, np.int64)
    width = np.empty(n, np.int64)
    # Viewing angle and distance of each control point, once (a span uses 4 consecutive ones).
    point_angle = np.empty(n, np.float64)
    point_reach = np.empty(n, np.float64)
    for j in range(n):
        a = np.arctan2(ctrl[j, 1] - cy, ctrl[j, 0] - cx)
        point_angle[j] = a if a >= 0.0 else a + two_pi
        point_reach[j] = np.hypot(ctrl[j, 0] - cx, ctrl[j, 1] - cy)
    ang = np.empty(4, np.float64)
    for i in range(n):
        for k in range(4):
            ang[k] = point_angle[(i + k) % n]
        # Sorting network for four values.
        for x, y in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):
            if ang[y] < ang[x]:
                ang[x], ang[y] = ang[y], ang[x]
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
            b0 = np.int64(np.floor(start / two_pi * n_bins)) - 1
            b1 = np.int64(np.floor((start + extent) / two_pi * n_bins)) + 1
            lo_bin[i] = b0
            width[i] = b1 - b0 + 1 if b1 - b0 + 1 < n_bins else n_bins
    counts = np.empty(n_bins + 1, np.int64)
    counts[:] = 0
    for i in range(n):
        for w in range(width[i]):
            counts[(lo_bin[i] + w) % n_bins + 1] += 1
    for b in range(n_bins):
        counts[b + 1] += counts[b]
    # Farthest control point of each span from the centre bounds the distance of any hit on it.
    reach = np.empty(n, np.float64)
    reach[:] = 0.0
    for i in range(n):
        for k in range(4):
            v = point_reach[(i + k) % n]
            reach[i] = v if v > reach[i] else reach[i]
    # Fill the bins in order of decreasing reach, so the kernel can stop early.
    order = _by_decreasing(reach)
    fill = counts[:-1].copy()
    spans = np.empty(counts[-1], np.int64)
    for q in range(n):
        i = order[q]
        for w in range(width[i]):
            b = (lo_bin[i] + w) % n_bins
            spans[fill[b]] = i
            fill[b] += 1
    return counts, spans, reach


@njit(cache=True)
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


@njit(cache=True)
def _angle_bin(th, n_bins):
    """Span bin of the ray at angle ``th`` (`span_bins` with ``n_bins`` bins)."""
    two_pi = 2.0 * np.pi
    w = th - two_pi * np.floor(th / two_pi)
    return np.int64(w / two_pi * n_bins) % n_bins


@njit(cache=True)
def center_ray_dir(polys, ctrl, counts, spans, reach, cx, cy, th, ux, uy, n_bins):
    """`_center_ray` for the ray at angle ``th``, direction ``(ux, uy) = (cos th, sin th)``."""
    b = _angle_bin(th, n_bins)
    return _center_ray(polys, ctrl, counts, spans, reach, cx, cy, ux, uy, b)


@njit(cache=True)
def _center_outputs(r):
    """``lam, s, point, tangent`` for ``r`` rays, NaN (a miss) until written."""
    lam = np.empty(r, np.float64)
    lam[:] = np.nan
    s = np.empty(r, np.float64)
    s[:] = np.nan
    point = np.empty((r, 2), np.float64)
    point[:] = np.nan
    tangent = np.empty((r, 2), np.float64)
    tangent[:] = np.nan
    return lam, s, point, tangent


@njit(cache=True)
def _center_hit(polys, ctrl, counts, spans, reach, cx, cy, theta, n_bins, j, out):
    """Trace ray ``j`` of ``theta`` and write its hit, if any, into ``out`` (`_center_outputs`)."""
    th = theta[j]
    b = _angle_bin(th, n_bins)
    best, i, t = _center_ray(polys, ctrl, counts, spans, reach, cx, cy, np.cos(th), np.sin(th), b)
    if best > 0.0:
        out[0][j] = best
        out[1][j] = i + t
        write_contact(polys, i, t, j, out[2], out[3])


@njit(cache=True, parallel=True, error_model="numpy")
def center_hits(polys, ctrl, counts, spans, reach, cx, cy, theta, n_bins):
    """`general_hits` for the rays from ``(cx, cy)`` at angles ``theta`` (R,), over the span
    bins ``counts, spans, reach`` of `span_bins` with ``n_bins`` bins; on Numba's threads."""
    out = _center_outputs(theta.shape[0])
    for j in prange(theta.shape[0]):
        _center_hit(polys, ctrl, counts, spans, reach, cx, cy, theta, n_bins, j, out)
    return out


@njit(cache=True, error_model="numpy", nogil=True)
def center_hits_serial(polys, ctrl, counts, spans, reach, cx, cy, theta, n_bins):
    """`center_hits` on one thread, for small batches (no parallel launch to compile or pay)."""
    out = _center_outputs(theta.shape[0])
    for j in range(theta.shape[0]):
        _center_hit(polys, ctrl, counts, spans, reach, cx, cy, theta, n_bins, j, out)
    return out
