"""Numba kernels of the exact-grid estimator (`planargrasp.estimators.grid`).

For one shape and approach center the finger contacts are known at ``K`` directions
``theta_k = 2 pi k / K`` (point ``p_k``, unit inward normal ``n_k``; NaN on a miss). The kernels
accumulate, weighted by the shape's weight ``w``:

* ``raw[i, j] += w F(theta_i, theta_j)``: the force-closure indicator at the grid points, with the
  same arithmetic as `planargrasp.grasp.closure.force_closure` (bit-identical decisions);
* ``cell[i, j] += w A_ij``: the area fraction of the cell ``[theta_i, theta_i+1] x
  [theta_j, theta_j+1]`` where the grasp closes.

``F`` is exactly symmetric (swapping the fingers negates ``d = p2 - p1``, which rounds the same),
so only cells with ``j >= i`` are computed; the caller mirrors the upper triangle.

Cell averages. Interval ``i`` (``[theta_i, theta_i+1]``) is split into ``S_i >= 1`` equal
sub-intervals, with exact contacts at their ends (the caller picks ``S_i`` from the turning of
the contact normal, and the largest ``S`` where the contacts jump). On each sub-cell the closure
margin ``m`` (`~planargrasp.grasp.closure.closure_margin`:
continuous where the contacts are, ``m >= 0``
iff closure, -1 for coincident contacts, its tangential limit) is interpolated linearly on the two
triangles of each diagonal split and the positive area taken exactly (mean of both splits): exact
for a linear margin. Only cells that are "mixed" are refined: their four corners disagree, or an
edge sub-point disagrees with them (`edge_flags`); an island of closure that touches no edge of a
cell is not seen.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from planargrasp.estimators._cell_area import (
    closes,
    margin,
    margin_sign,
    segment,
    square,
)

__all__ = [
    "accumulate_parallel",
    "accumulate_rows",
    "accumulate_rows_threaded",
    "edge_flags",
    "interval_nodes",
]


@njit(cache=True)
def _most_splits(nsub):
    """``max(1, nsub.max())`` of an ``(M, K)`` array (a loop compiles 1 s faster than ``max``)."""
    s_max = 1
    for m in range(nsub.shape[0]):
        for i in range(nsub.shape[1]):
            s_max = nsub[m, i] if nsub[m, i] > s_max else s_max
    return s_max


@njit(cache=True)
def interval_nodes(i, m, pt, nr, nsub, start, qp, qn, out):
    """Contacts at ``theta_i + a h / S_i``, ``a = 0 .. S_i``, of shape ``m`` into ``out``.

    ``out`` is one side ``nodes[side]`` of the callers' (2, S + 1, 4) node array: a view, not
    the side as an argument, whose constant 0 or 1 made Numba compile one specialisation each.
    """
    s = start[m, i]
    n = nsub[m, i]
    if s < 0:
        i1 = i + 1 if i + 1 < pt.shape[1] else 0
        out[0, 0] = pt[m, i, 0]
        out[0, 1] = pt[m, i, 1]
        out[0, 2] = nr[m, i, 0]
        out[0, 3] = nr[m, i, 1]
        out[1, 0] = pt[m, i1, 0]
        out[1, 1] = pt[m, i1, 1]
        out[1, 2] = nr[m, i1, 0]
        out[1, 3] = nr[m, i1, 1]
    else:
        for a in range(n + 1):
            out[a, 0] = qp[s + a, 0]
            out[a, 1] = qp[s + a, 1]
            out[a, 2] = qn[s + a, 0]
            out[a, 3] = qn[s + a, 1]


@njit(cache=True)
def _cell(i, j, m, pt, nr, nsub, start, qp, qn, mu, codes, nodes, corner):
    """Closing area fraction of the mixed cell (i, j) of shape ``m``.

    ``codes``: ((S + 1) * (S + 1),) uint8 sign codes; ``nodes``: (2, S + 1, 4) node contacts,
    whose row side (``nodes[0]``, interval ``i``) the caller has loaded (once per row).
    Each node pair gets a sign code from `margin_sign` (no square root, no division): 1 for
    a margin ``>= 0``, 2 for ``< 0``, 0 for NaN. A sub-cell whose corner codes AND to 1 closes,
    to 2 does not; only the others (mixed, or NaN) compute the margins at their corners and
    `square` (the same arithmetic as the margin grid it replaces: the same areas, bit for bit).
    """
    si = nsub[m, i]
    sj = nsub[m, j]
    interval_nodes(j, m, pt, nr, nsub, start, qp, qn, nodes[1])
    stride = sj + 1
    for a in range(si + 1):
        ax, ay, anx, any_ = nodes[0, a, 0], nodes[0, a, 1], nodes[0, a, 2], nodes[0, a, 3]
        for b in range(sj + 1):
            v = margin_sign(
                ax,
                ay,
                anx,
                any_,
                nodes[1, b, 0],
                nodes[1, b, 1],
                nodes[1, b, 2],
                nodes[1, b, 3],
                mu,
            )
            codes[a * stride + b] = np.uint8(v >= 0.0) | (np.uint8(v < 0.0) << np.uint8(1))
    total = 0.0
    for a in range(si):
        row = a * stride
        for b in range(sj):
            c = codes[row + b] & codes[row + b + 1] & codes[row + stride + b]
            c &= codes[row + stride + b + 1]
            total += 1.0 if c == 1 else 0.0
            if c == 0:  # mixed or NaN
                for q in range(4):  # corners (a, b), (a + 1, b), (a, b + 1), (a + 1, b + 1)
                    corner[q] = _node_margin(nodes, a + (q & 1), b + (q >> 1), mu)
                total += square(corner[0], corner[1], corner[2], corner[3])
    return total / (si * sj)


@njit(cache=True)
def _node_margin(nodes, a, b, mu):
    """`margin` of row node ``a`` and column node ``b``."""
    return margin(
        nodes[0, a, 0],
        nodes[0, a, 1],
        nodes[0, a, 2],
        nodes[0, a, 3],
        nodes[1, b, 0],
        nodes[1, b, 1],
        nodes[1, b, 2],
        nodes[1, b, 3],
        mu,
    )


@njit(cache=True, error_model="numpy", nogil=True)
def edge_flags(pt, nr, nsub, start, qp, qn, eidx, mu):
    """For each refined interval ``t``: does any / every interior node close with ``p_r``?

    Parameters
    ----------
    pt, nr : (M, K, 2) grid contacts.
    nsub, start : (M, K) sub-intervals per interval and row of its first node in ``qp``/``qn``
        (-1 when ``nsub == 1``).
    qp, qn : (T, 2) node contacts, ``nsub + 1`` rows per refined interval.
    eidx : (M, K) row of each refined interval in the outputs, ``R`` (the neutral last row)
        for the others.
    mu : friction coefficient.

    Returns
    -------
    e_any, e_all : (R + 1, K + 1) uint8
        OR and AND over the interior nodes ``a = 1 .. S - 1`` of ``F(node a, p_r)``; column
        ``K`` repeats column 0; the last row is 0 (``e_any``) and 1 (``e_all``).
    """
    n_shapes, k = pt.shape[0], pt.shape[1]
    n_rows = 0
    for m in range(n_shapes):
        for i in range(k):
            if nsub[m, i] > 1:
                n_rows += 1
    e_any = np.empty((n_rows + 1, k + 1), np.uint8)
    e_any[:] = 0
    e_all = np.empty((n_rows + 1, k + 1), np.uint8)
    e_all[:] = 1
    px = np.empty(k + 1, np.float64)
    py = np.empty(k + 1, np.float64)
    nx = np.empty(k + 1, np.float64)
    ny = np.empty(k + 1, np.float64)
    for m in range(n_shapes):
        for r in range(k + 1):
            px[r] = pt[m, r % k, 0]
            py[r] = pt[m, r % k, 1]
            nx[r] = nr[m, r % k, 0]
            ny[r] = nr[m, r % k, 1]
        for i in range(k):
            if nsub[m, i] == 1:
                continue
            s = start[m, i]
            some = e_any[eidx[m, i]]
            every = e_all[eidx[m, i]]
            for a in range(1, nsub[m, i]):
                ax, ay, anx, any_ = qp[s + a, 0], qp[s + a, 1], qn[s + a, 0], qn[s + a, 1]
                for r in range(k + 1):
                    f = closes(ax, ay, anx, any_, px[r], py[r], nx[r], ny[r], mu)
                    some[r] |= f
                    every[r] &= f
    return e_any, e_all


@njit(cache=True)
def _corners(px, py, nx, ny, i, j, mu, corner):
    """Closing area fraction of cell (i, j) from its four corner margins (indices < K + 1)."""
    for q in range(4):  # corners (i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)
        a = i + (q & 1)
        b = j + (q >> 1)
        corner[q] = margin(px[a], py[a], nx[a], ny[a], px[b], py[b], nx[b], ny[b], mu)
    return square(corner[0], corner[1], corner[2], corner[3])


@njit(cache=True, error_model="numpy", nogil=True)
def accumulate_rows(pt, nr, nsub, start, qp, qn, eidx, e_any, e_all, mu, weight, raw, cell, r0, r1):
    """Rows ``r0 <= i < r1`` of `_accumulation.accumulate_independent`, for all shapes."""
    n_shapes = pt.shape[0]
    k = pt.shape[1]
    rows = r1 - r0 + 1
    s_max = _most_splits(nsub)
    codes = np.empty((s_max + 1) * (s_max + 1), np.uint8)
    nodes = np.empty((2, s_max + 1, 4), np.float64)
    corner = np.empty(4, np.float64)
    f = np.empty((rows, k + 1), np.uint8)
    f[:] = 0
    # Edge flags of the refined column intervals j >= r0 against block row r (transposed).
    col_any = np.empty((rows, k), np.uint8)
    col_any[:] = 0
    col_all = np.empty((rows, k), np.uint8)
    col_all[:] = 1
    mixed = np.empty(k, np.uint8)
    mixed[:] = 0
    cols = np.empty(k, np.int64)
    px = np.empty(k + 1, np.float64)
    py = np.empty(k + 1, np.float64)
    nx = np.empty(k + 1, np.float64)
    ny = np.empty(k + 1, np.float64)
    neutral = e_any.shape[0] - 1
    for m in range(n_shapes):
        w = weight[m]
        if w == 0.0:
            continue
        for j in range(k + 1):
            px[j] = pt[m, j % k, 0]
            py[j] = pt[m, j % k, 1]
            nx[j] = nr[m, j % k, 0]
            ny[j] = nr[m, j % k, 1]
        # Indicator rows r0 .. r1 at columns r0 .. K (K: column 0 again), vectorized.
        qx = px[r0:]
        qy = py[r0:]
        mx = nx[r0:]
        my = ny[r0:]
        width = k + 1 - r0
        for r in range(r0, r1 + 1):
            ax, ay, anx, any_ = px[r], py[r], nx[r], ny[r]
            row = f[r - r0, r0:]
            for j in range(width):
                row[j] = closes(ax, ay, anx, any_, qx[j], qy[j], mx[j], my[j], mu)
        # Refined column intervals j >= r0 (the others keep the neutral flags 0 / 1).
        n_cols = 0
        for j in range(r0, k):
            if eidx[m, j] != neutral:
                cols[n_cols] = j
                n_cols += 1
        refined = n_cols > 0
        if refined:
            col_any[:, r0:] = 0
            col_all[:, r0:] = 1
            for r in range(rows):
                rk = (r0 + r) % k
                for c in range(n_cols):
                    j = cols[c]
                    col_any[r, j] = e_any[eidx[m, j], rk]
                    col_all[r, j] = e_all[eidx[m, j], rk]
        for i in range(r0, r1):
            n = k - i
            t0 = f[i - r0, i:k]
            t1 = f[i - r0, i + 1 :]
            b0 = f[i - r0 + 1, i:k]
            b1 = f[i - r0 + 1, i + 1 :]
            raw_row = raw[i, i:]
            cell_row = cell[i, i:]
            for j in range(n):
                raw_row[j] += w * t0[j]
                cell_row[j] += w * (t0[j] & t1[j] & b0[j] & b1[j])
            if refined:
                ri = eidx[m, i]
                ra0 = e_any[ri, i:k]
                ra1 = e_any[ri, i + 1 :]
                rl0 = e_all[ri, i:k]
                rl1 = e_all[ri, i + 1 :]
                ca0 = col_any[i - r0, i:k]
                ca1 = col_any[i - r0 + 1, i:k]
                cl0 = col_all[i - r0, i:k]
                cl1 = col_all[i - r0 + 1, i:k]
                for j in range(n):
                    some = t0[j] | t1[j] | b0[j] | b1[j] | ra0[j] | ra1[j] | ca0[j] | ca1[j]
                    every = t0[j] & t1[j] & b0[j] & b1[j] & rl0[j] & rl1[j] & cl0[j] & cl1[j]
                    mixed[j] = some ^ every
            else:
                for j in range(n):
                    mixed[j] = (t0[j] | t1[j] | b0[j] | b1[j]) ^ (t0[j] & t1[j] & b0[j] & b1[j])
            simple_row = nsub[m, i] == 1
            row_nodes = False  # interval i's nodes in nodes[0], loaded on first use
            for j in range(n):
                if mixed[j]:
                    jj = i + j
                    if simple_row and nsub[m, jj] == 1:
                        area = _corners(px, py, nx, ny, i, jj, mu, corner)
                    else:
                        if not row_nodes:
                            interval_nodes(i, m, pt, nr, nsub, start, qp, qn, nodes[0])
                            row_nodes = True
                        area = _cell(
                            i, jj, m, pt, nr, nsub, start, qp, qn, mu, codes, nodes, corner
                        )
                    cell_row[j] += w * (area - (t0[j] & t1[j] & b0[j] & b1[j]))


@njit(cache=True, parallel=True)
def accumulate_rows_threaded(
    pt, nr, nsub, start, qp, qn, eidx, e_any, e_all, mu, weight, raw, cell, block
):
    k = pt.shape[1]
    n_blocks = (k + block - 1) // block
    for q in prange(n_blocks):
        # Blocks 0, last, 1, last - 1, ...: contiguous chunks of q get equal triangular work.
        b = q // 2 if q % 2 == 0 else n_blocks - 1 - q // 2
        r0 = b * block
        r1 = r0 + block if r0 + block < k else k
        accumulate_rows(
            pt, nr, nsub, start, qp, qn, eidx, e_any, e_all, mu, weight, raw, cell, r0, r1
        )


@njit(cache=True, error_model="numpy", nogil=True)
def accumulate_parallel(pt, nr, nsub, start, qp, qn, mu, weight, raw, cell) -> None:
    """Parallel jaw: the same maps along ``theta2 = theta1 + pi`` (``K`` even), shape (K,).

    Arguments as in `planargrasp.estimators._accumulation.accumulate_independent`; ``nsub``
    must be equal on intervals ``k`` and ``k + K/2`` (antipodal nodes). ``cell[k]`` is the
    closing fraction of ``theta1`` in ``[theta_k, theta_k+1]``: linear margin interpolation
    between consecutive nodes.
    """
    n_shapes = pt.shape[0]
    k = pt.shape[1]
    half = k // 2
    s_max = _most_splits(nsub)
    nodes = np.empty((2, s_max + 1, 4), np.float64)
    for m in range(n_shapes):
        w = weight[m]
        if w == 0.0:
            continue
        for i in range(k):
            j = (i + half) % k
            s = nsub[m, i]
            interval_nodes(i, m, pt, nr, nsub, start, qp, qn, nodes[0])
            interval_nodes(j, m, pt, nr, nsub, start, qp, qn, nodes[1])
            a0 = nodes[0, 0]
            b0 = nodes[1, 0]
            raw[i] += w * closes(a0[0], a0[1], a0[2], a0[3], b0[0], b0[1], b0[2], b0[3], mu)
            m0 = margin(a0[0], a0[1], a0[2], a0[3], b0[0], b0[1], b0[2], b0[3], mu)
            total = 0.0
            for a in range(1, s + 1):
                p = nodes[0, a]
                q = nodes[1, a]
                m1 = margin(p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3], mu)
                total += segment(m0, m1)
                m0 = m1
            cell[i] += w * total / s
