"""Numba kernels of the grid estimator for metrics other than closure at a fixed ``mu``.

A metric is a per-pair function ``f(contact 1, contact 2)`` of one of two modes:

* value mode (continuous ``f``): ``KIND_LAW``, the survival ``S(mu*)`` of a friction law at the
  critical friction (tabulated, `_accumulation.law_table`), and ``KIND_EPSILON``, the
  Ferrari-Canny ``epsilon`` (`planargrasp.grasp.quality`, torque origin `Quality.origin`, by
  default the coordinate origin: the center of mass of an aligned class);
* margin mode: ``KIND_EPSILON_AT``, the indicator of ``epsilon >= epsilon0`` through the margin
  ``epsilon - epsilon0`` (cell fractions by linear interpolation, as `_grid_kernels` does for
  the closure margin).

Cell averages (the discretization). With the same sub-intervals ``S_i`` and nodes as the
fixed-``mu`` path (`_grid_nodes`), the average over cell ``(i, j)`` is the combination
("sparse-grid") rule ``A_row + A_col - A_corner``: ``A_corner`` the 2-D rule on the four
corners (value mode: their mean, the cell average of the bilinear interpolant; margin mode:
the exact area of the linearly interpolated margin), ``A_row`` the mean of the 1-D rules along
``[theta_i, theta_i+1]`` on its ``S_i + 1`` nodes at the columns ``theta_j`` and
``theta_j+1`` (trapezoid, or the positive length fraction of the linear margin), ``A_col`` the
same across. For ``f = g(theta1) h(theta2)`` the error is the product of the two 1-D errors;
a jump of the contacts inside interval ``i`` is resolved to ``h / S_i`` along ``theta1``. The
1-D rules of every refined interval against every grid column are computed once per shape
(``L``), so the cost is that of the fixed path's edge flags plus one value per grid pair.

The law table. ``S(mu*)`` is tabulated on ``u = mu* / (1 + mu*)`` in ``[0, 1]`` (``u = 1``:
``mu* = inf``, ``S = 0``) at ``TABLE_SIZE + 1`` equal steps and interpolated linearly (error
below 1e-6 for smooth laws such as Dex-Net's, below 1e-4 at the kinks of a uniform law;
tested); ``u_i = |t_i . d| /
(n_i . d + |t_i . d|)`` needs one division per contact.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from planargrasp.estimators._cell_area import segment, square
from planargrasp.estimators._grid_kernels import interval_nodes

__all__ = [
    "KIND_EPSILON",
    "KIND_EPSILON_AT",
    "KIND_LAW",
    "TABLE_SIZE",
    "accumulate_metric_parallel",
    "pair_values",
    "shape_metric_serial",
    "shape_metric_threaded",
]

KIND_LAW = 0
KIND_EPSILON = 1
KIND_EPSILON_AT = 2
TABLE_SIZE = 1 << 14


@njit(cache=True, error_model="numpy")
def _law(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, table):
    """``S(mu*)`` from the table, branch-free (vectorizable): 0 where ``n_i . d_i <= 0``,
    for NaN (a miss) and coincident contacts."""
    dx = p2x - p1x
    dy = p2y - p1y
    normal1 = n1x * dx + n1y * dy
    tangent1 = abs(n1y * dx - n1x * dy)
    normal2 = -(n2x * dx + n2y * dy)
    tangent2 = abs(n2y * dx - n2x * dy)
    top = table.size - 1
    u1 = tangent1 / (normal1 + tangent1)
    u2 = tangent2 / (normal2 + tangent2)
    x = (u1 if u1 > u2 else u2) * top
    x = x if (normal1 > 0.0) & (normal2 > 0.0) & (x < top) else float(top)
    k = min(int(x), top - 1)
    return table[k] + (x - k) * (table[k + 1] - table[k])


# The epsilon arithmetic (`_wrench` to `_f`) is inlined by Numba into its callers: the epsilon
# maps then run 2x faster warm, for about 17 s more compilation on a first run
# (benchmarks/bench_inline.py). The other kernels are compiled once each (Numba's default).
@njit(cache=True, inline="always", error_model="numpy")
def _wrench(px, py, nx, ny, mu, rho, sign):
    fx = nx + sign * mu * ny
    fy = ny - sign * mu * nx
    return fx, fy, (px * fy - py * fx) / rho


@njit(cache=True, inline="always", error_model="numpy")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, inline="always", error_model="numpy")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always", error_model="numpy")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, inline="always", error_model="numpy")
def _facet(a, b, c):
    """Distance from the origin to the plane through ``a, b, c`` (inf if they are collinear)."""
    u = _cross(_sub(b, a), _sub(c, a))
    length = np.sqrt(_dot(u, u))
    return abs(_dot(u, a)) / length if length > 0.0 else np.inf


@njit(cache=True, inline="always", error_model="numpy")
def _sum(u, a1, b1, a2, b2):
    """``min(h(u), h(-u)) / |u|`` for ``conv{0, a1, b1} + conv{0, a2, b2}`` (inf if u = 0)."""
    s1, t1, s2, t2 = _dot(u, a1), _dot(u, b1), _dot(u, a2), _dot(u, b2)
    hp = max(0.0, max(s1, t1)) + max(0.0, max(s2, t2))
    hm = max(0.0, -min(s1, t1)) + max(0.0, -min(s2, t2))
    length = np.sqrt(_dot(u, u))
    h = min(hp, hm) / length
    return h if length > 0.0 else np.inf


@njit(cache=True, inline="always", error_model="numpy")
def _epsilon(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu, rho, linf):
    """Ferrari-Canny epsilon, as `planargrasp.grasp.quality.epsilon_unit` (origin 0)."""
    dx = p2x - p1x
    dy = p2y - p1y
    if not (mu * (n1x * dx + n1y * dy) > abs(n1y * dx - n1x * dy)):
        return 0.0
    if not (mu * -(n2x * dx + n2y * dy) > abs(n2y * dx - n2x * dy)):
        return 0.0
    # Inside (open-cone) force closure the origin is interior: for L1 the distance to each
    # facet plane of the tetrahedron is |det| / |normal|, the nearest one is epsilon.
    a1 = _wrench(p1x, p1y, n1x, n1y, mu, rho, 1.0)
    b1 = _wrench(p1x, p1y, n1x, n1y, mu, rho, -1.0)
    a2 = _wrench(p2x, p2y, n2x, n2y, mu, rho, 1.0)
    b2 = _wrench(p2x, p2y, n2x, n2y, mu, rho, -1.0)
    if not linf:
        best = min(
            min(_facet(a1, b1, a2), _facet(a1, b1, b2)), min(_facet(a1, a2, b2), _facet(b1, a2, b2))
        )
    else:
        e1, e2 = _sub(b1, a1), _sub(b2, a2)
        best = min(_sum(_cross(a1, b1), a1, b1, a2, b2), _sum(_cross(a2, b2), a1, b1, a2, b2))
        best = min(
            best, min(_sum(_cross(a1, a2), a1, b1, a2, b2), _sum(_cross(a1, b2), a1, b1, a2, b2))
        )
        best = min(
            best, min(_sum(_cross(a1, e2), a1, b1, a2, b2), _sum(_cross(b1, a2), a1, b1, a2, b2))
        )
        best = min(
            best, min(_sum(_cross(b1, b2), a1, b1, a2, b2), _sum(_cross(b1, e2), a1, b1, a2, b2))
        )
        best = min(
            best, min(_sum(_cross(e1, a2), a1, b1, a2, b2), _sum(_cross(e1, b2), a1, b1, a2, b2))
        )
        best = min(best, _sum(_cross(e1, e2), a1, b1, a2, b2))
    return best if (best > 0.0) & (best < np.inf) else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _f(kind, p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, params, table):
    """The metric of one pair: value (law, epsilon) or margin (epsilon - epsilon0)."""
    if kind == KIND_LAW:
        return _law(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, table)
    ox, oy = params[5], params[6]  # the torque origin
    e = _epsilon(
        p1x - ox,
        p1y - oy,
        n1x,
        n1y,
        p2x - ox,
        p2y - oy,
        n2x,
        n2y,
        params[0],
        params[1],
        params[2] > 0,
    )
    return e / params[4] if kind == KIND_EPSILON else e - params[3]


@njit(cache=True, error_model="numpy")
def pair_values(kind, p1, n1, p2, n2, params, table):
    """The metric of ``N`` pairs, ``p1 .. n2`` of shape (N, 2): (N,) (for tests and MC)."""
    out = np.empty(p1.shape[0])
    for q in range(p1.shape[0]):
        out[q] = _f(
            kind,
            p1[q, 0],
            p1[q, 1],
            n1[q, 0],
            n1[q, 1],
            p2[q, 0],
            p2[q, 1],
            n2[q, 0],
            n2[q, 1],
            params,
            table,
        )
    return out


@njit(cache=True, error_model="numpy")
def _line(kind, values, n):
    """1-D rule over ``n`` sub-intervals with end-inclusive node values ``values[0..n]``."""
    if kind == KIND_EPSILON_AT:
        total = 0.0
        for a in range(n):
            total += segment(values[a], values[a + 1])
        return total / n
    total = 0.5 * (values[0] + values[n])
    for a in range(1, n):
        total += values[a]
    return total / n


@njit(cache=True, error_model="numpy")
def _row(kind, ax, ay, anx, any_, grid, lo, hi, params, table, out):
    """``out[r] = f(a, grid r)`` for ``lo <= r < hi``; ``grid``: (4, K + 1) point, normal."""
    if kind == KIND_LAW:
        # `_law` in two loops: the arithmetic (contiguous, vectorizes), then the table lookup.
        px, py, qx, qy = grid[0], grid[1], grid[2], grid[3]
        top = table.size - 1
        for r in range(lo, hi):
            dx = px[r] - ax
            dy = py[r] - ay
            normal1 = anx * dx + any_ * dy
            tangent1 = abs(any_ * dx - anx * dy)
            normal2 = -(qx[r] * dx + qy[r] * dy)
            tangent2 = abs(qy[r] * dx - qx[r] * dy)
            u1 = tangent1 / (normal1 + tangent1)
            u2 = tangent2 / (normal2 + tangent2)
            x = (u1 if u1 > u2 else u2) * top
            out[r] = x if (normal1 > 0.0) & (normal2 > 0.0) & (x < top) else float(top)
        for r in range(lo, hi):
            x = out[r]
            q = np.uint64(min(int(x), top - 1))  # unsigned: no negative-index wraparound
            out[r] = table[q] + (x - q) * (table[q + np.uint64(1)] - table[q])
    else:
        for r in range(lo, hi):
            out[r] = _f(
                kind,
                ax,
                ay,
                anx,
                any_,
                grid[0, r],
                grid[1, r],
                grid[2, r],
                grid[3, r],
                params,
                table,
            )


def _shape_kernel(kind, params, table, m, pt, nr, nsub, start, qp, qn, w, raw, cell, g, lines):
    """Add shape ``m``'s weighted maps (upper triangle) to ``raw`` and ``cell``: the source
    of the kernels `shape_metric_serial` and `shape_metric_threaded` (compiled both ways).

    ``g``: (K + 1, K + 1) scratch for the grid values (upper triangle; index ``K`` is direction
    0 again), ``lines``: (K, K + 1) scratch for the 1-D rules ``L[i, r]`` along interval ``i``
    at grid column ``r``.
    """
    k = pt.shape[1]
    grid = np.empty((4, k + 1))
    for r in range(k + 1):
        for c in range(2):
            grid[c, r] = pt[m, r % k, c]
            grid[2 + c, r] = nr[m, r % k, c]
    for i in prange(k + 1):
        _row(
            kind,
            grid[0, i],
            grid[1, i],
            grid[2, i],
            grid[3, i],
            grid,
            i,
            k + 1,
            params,
            table,
            g[i],
        )
    margin = kind == KIND_EPSILON_AT
    for i in prange(k):
        n = nsub[m, i]
        if n == 1:
            continue
        s = start[m, i]
        vals = np.empty((n + 1, k + 1))
        for r in range(k + 1):  # the ends are grid values: g is symmetric
            vals[0, r] = g[i, r] if r >= i else g[r, i]
            vals[n, r] = g[i + 1, r] if r >= i + 1 else g[r, i + 1]
        for a in range(1, n):
            _row(
                kind,
                qp[s + a, 0],
                qp[s + a, 1],
                qn[s + a, 0],
                qn[s + a, 1],
                grid,
                0,
                k + 1,
                params,
                table,
                vals[a],
            )
        line = lines[i]
        if margin:
            for r in range(k + 1):
                total = 0.0
                for a in range(n):
                    total += segment(vals[a, r], vals[a + 1, r])
                line[r] = total / n
        else:
            for r in range(k + 1):
                line[r] = 0.5 * (vals[0, r] + vals[n, r])
            for a in range(1, n):
                va = vals[a]
                for r in range(k + 1):
                    line[r] += va[r]
            for r in range(k + 1):
                line[r] /= n
    # Cell (i, j): the corner rule, plus for a refined row (column) interval its 1-D rule
    # minus the corner rule. Rows first (contiguous, vectorizes), then the refined columns.
    for i in prange(k):
        g0 = g[i]
        g1 = g[i + 1]
        raw_row = raw[i]
        cell_row = cell[i]
        row_line = lines[i]
        refined_row = nsub[m, i] > 1
        for j in range(i, k):
            f00 = g0[j]
            f01 = g0[j + 1]
            # F(theta_i+1, theta_i) = F(theta_i, theta_i+1) on the diagonal (finger symmetry).
            f10 = g1[j] if j > i else g0[i + 1]
            f11 = g1[j + 1]
            if margin:
                raw_row[j] += w * (1.0 if f00 >= 0.0 else 0.0)
                corner = square(f00, f10, f01, f11)
            else:
                raw_row[j] += w * f00
                corner = 0.25 * (f00 + f10 + f01 + f11)
            if refined_row:
                corner = 0.5 * (row_line[j] + row_line[j + 1])
            cell_row[j] += w * corner
    for j in range(k):
        if nsub[m, j] == 1:
            continue
        line = lines[j]
        for i in range(j + 1):
            f00 = g[i, j]
            f01 = g[i, j + 1]
            f10 = g[i + 1, j] if j > i else g[i, i + 1]
            f11 = g[i + 1, j + 1]
            corner = square(f00, f10, f01, f11) if margin else 0.25 * (f00 + f10 + f01 + f11)
            cell[i, j] += w * (0.5 * (line[i] + line[i + 1]) - corner)


shape_metric_serial = njit(cache=True, error_model="numpy")(_shape_kernel)
shape_metric_threaded = njit(cache=True, parallel=True, error_model="numpy")(_shape_kernel)


@njit(cache=True, error_model="numpy")
def accumulate_metric_parallel(kind, params, table, pt, nr, nsub, start, qp, qn, weight, raw, cell):
    """Parallel jaw (``theta2 = theta1 + pi``): the metric maps of shape (K,), as
    `_grid_kernels.accumulate_parallel` (antipodal nodes paired, the 1-D rule of `_line`)."""
    n_shapes = pt.shape[0]
    k = pt.shape[1]
    half = k // 2
    s_max = max(1, nsub.max())
    nodes = np.empty((2, s_max + 1, 4))
    values = np.empty(s_max + 1)
    for m in range(n_shapes):
        w = weight[m]
        if w == 0.0:
            continue
        for i in range(k):
            j = (i + half) % k
            s = nsub[m, i]
            interval_nodes(i, m, pt, nr, nsub, start, qp, qn, nodes[0])
            interval_nodes(j, m, pt, nr, nsub, start, qp, qn, nodes[1])
            for a in range(s + 1):
                p = nodes[0, a]
                q = nodes[1, a]
                values[a] = _f(kind, p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3], params, table)
            first = values[0]
            if kind == KIND_EPSILON_AT:
                first = 1.0 if first >= 0.0 else 0.0
            raw[i] += w * first
            cell[i] += w * _line(kind, values, s)
