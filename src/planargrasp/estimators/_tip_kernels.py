"""Numba kernels of the grid estimator with fingertips and an opening range.

The kernels of `planargrasp.estimators._grid_kernels` with one more factor in the closure
table: a pair of directions closes only if its contacts are in force closure *and* the
opening fits. Each grid direction and node carries the contact (point, unit inward normal)
and the fingertip center ``c`` at first touch; the opening is ``w = |c1 - c2|``.

* Indicator (``raw``, and the corner tests): ``F = closes(contacts) and w_min <= w <= w_max``,
  and for the parallel jaw also ``lam1, lam2 <= w_max / 2`` (the jaw opens around the object;
  ``lam`` is the fingertip center's distance along its ray). Exact and cheap: ``w**2``
  against ``w_min**2`` and ``w_max**2``, no square root.
* Cell averages: the margin interpolated over each (sub-)cell is
  ``min(closure margin, opening margin)`` with the opening margin
  ``min(w - w_min, w_max - w) / L`` (and ``(w_max / 2 - lam) / L`` per finger for the jaw),
  ``L`` a fixed length (1: the class frame's unit, the size of the object's second moment), so
  that the margins, and the cell averages, never increase as ``w_max`` shrinks. Where one of
  the two factors decides (everywhere but at the points where both boundaries cross) the
  minimum is that factor's smooth margin, so its zero line is interpolated to ``O(h**2)`` as
  for closure alone; the opening's boundary also marks a cell "mixed" (its corners or edge
  nodes disagree), so it is refined where the contacts are. ``L`` changes the
  interpolation only where both factors are near zero.

``ob`` holds per shape ``(w_min, w_max, L)`` in that shape's units (the gripper's lengths
times the shape's length scale).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from planargrasp.estimators._cell_area import closes, margin, segment, square
from planargrasp.estimators._grid_kernels import _most_splits
from planargrasp.estimators._tip_nodes import tip_center_contacts

__all__ = [
    "tip_accumulate_parallel",
    "tip_accumulate_rows",
    "tip_center_jaw_map",
    "tip_edge_flags",
    "tip_rows_threaded",
]


@njit(cache=True)
def tip_closes(p1x, p1y, n1x, n1y, c1x, c1y, p2x, p2y, n2x, n2y, c2x, c2y, mu, lo, hi):
    """Force closure and an opening ``w = |c1 - c2|`` in ``[lo, hi]`` (squares compared)."""
    ex = c2x - c1x
    ey = c2y - c1y
    w2 = ex * ex + ey * ey
    return closes(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu) & (w2 >= lo * lo) & (w2 <= hi * hi)


@njit(cache=True)
def _opening_margin(w, lo, hi, scale):
    a = w - lo if lo > 0.0 else np.inf  # w >= 0 always: no lower bound at w_min = 0
    b = hi - w
    return (a if a < b else b) / scale


@njit(cache=True)
def tip_margin(p1x, p1y, n1x, n1y, c1x, c1y, p2x, p2y, n2x, n2y, c2x, c2y, mu, lo, hi, scale):
    """``min(closure margin, opening margin)`` (NaN for a missing contact)."""
    m = margin(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu)
    if m != m:
        return m
    ex = c2x - c1x
    ey = c2y - c1y
    o = _opening_margin(np.sqrt(ex * ex + ey * ey), lo, hi, scale)
    return m if m < o else o


@njit(cache=True)
def _nodes(i, m, pt, nr, tc, nsub, start, qp, qn, qc, out, side):
    """Contacts and fingertip centers at the nodes of interval ``i`` into ``out[side]``."""
    s = start[m, i]
    n = nsub[m, i]
    if s < 0:
        i1 = i + 1 if i + 1 < pt.shape[1] else 0
        for a, g in ((0, i), (1, i1)):
            out[side, a, 0] = pt[m, g, 0]
            out[side, a, 1] = pt[m, g, 1]
            out[side, a, 2] = nr[m, g, 0]
            out[side, a, 3] = nr[m, g, 1]
            out[side, a, 4] = tc[m, g, 0]
            out[side, a, 5] = tc[m, g, 1]
    else:
        for a in range(n + 1):
            out[side, a, 0] = qp[s + a, 0]
            out[side, a, 1] = qp[s + a, 1]
            out[side, a, 2] = qn[s + a, 0]
            out[side, a, 3] = qn[s + a, 1]
            out[side, a, 4] = qc[s + a, 0]
            out[side, a, 5] = qc[s + a, 1]


@njit(cache=True)
def _node_margin(nodes, a, b, mu, lo, hi, scale):
    p = nodes[0, a]
    q = nodes[1, b]
    return tip_margin(
        p[0], p[1], p[2], p[3], p[4], p[5], q[0], q[1], q[2], q[3], q[4], q[5], mu, lo, hi, scale
    )


@njit(cache=True)
def _cell(i, j, m, pt, nr, tc, nsub, start, qp, qn, qc, mu, lo, hi, scale, codes, nodes, values):
    """Closing area fraction of the mixed cell (i, j) (row nodes loaded by the caller);
    ``values``: room for its node margins, each computed once."""
    si = nsub[m, i]
    sj = nsub[m, j]
    _nodes(j, m, pt, nr, tc, nsub, start, qp, qn, qc, nodes, 1)
    stride = sj + 1
    for a in range(si + 1):
        for b in range(sj + 1):
            v = _node_margin(nodes, a, b, mu, lo, hi, scale)
            values[a * stride + b] = v
            codes[a * stride + b] = np.uint8(v >= 0.0) | (np.uint8(v < 0.0) << np.uint8(1))
    total = 0.0
    for a in range(si):
        row = a * stride
        for b in range(sj):
            c = codes[row + b] & codes[row + b + 1] & codes[row + stride + b]
            c &= codes[row + stride + b + 1]
            total += 1.0 if c == 1 else 0.0
            if c == 0:
                total += square(  # corners (a, b), (a + 1, b), (a, b + 1), (a + 1, b + 1)
                    values[row + b],
                    values[row + stride + b],
                    values[row + b + 1],
                    values[row + stride + b + 1],
                )
    return total / (si * sj)


@njit(cache=True)
def _corners(px, py, nx, ny, cx, cy, i, j, mu, lo, hi, scale, corner):
    """Closing area fraction of an unrefined cell (i, j) from its four corner margins."""
    for q in range(4):
        a = i + (q & 1)
        b = j + (q >> 1)
        corner[q] = tip_margin(
            px[a],
            py[a],
            nx[a],
            ny[a],
            cx[a],
            cy[a],
            px[b],
            py[b],
            nx[b],
            ny[b],
            cx[b],
            cy[b],
            mu,
            lo,
            hi,
            scale,
        )
    return square(corner[0], corner[1], corner[2], corner[3])


@njit(cache=True, error_model="numpy", nogil=True)
def tip_edge_flags(pt, nr, tc, nsub, start, qp, qn, qc, eidx, mu, ob):
    """`planargrasp.estimators._grid_kernels.edge_flags` with the opening factor."""
    n_shapes, k = pt.shape[0], pt.shape[1]
    n_rows = 0
    for m in range(n_shapes):
        for i in range(k):
            if nsub[m, i] > 1:
                n_rows += 1
    e_any = np.zeros((n_rows + 1, k + 1), np.uint8)
    e_all = np.ones((n_rows + 1, k + 1), np.uint8)
    px = np.empty(k + 1, np.float64)
    py = np.empty(k + 1, np.float64)
    nx = np.empty(k + 1, np.float64)
    ny = np.empty(k + 1, np.float64)
    cx = np.empty(k + 1, np.float64)
    cy = np.empty(k + 1, np.float64)
    for m in range(n_shapes):
        lo, hi = ob[m, 0], ob[m, 1]
        for r in range(k + 1):
            px[r], py[r] = pt[m, r % k, 0], pt[m, r % k, 1]
            nx[r], ny[r] = nr[m, r % k, 0], nr[m, r % k, 1]
            cx[r], cy[r] = tc[m, r % k, 0], tc[m, r % k, 1]
        for i in range(k):
            if nsub[m, i] == 1:
                continue
            s = start[m, i]
            some = e_any[eidx[m, i]]
            every = e_all[eidx[m, i]]
            for a in range(1, nsub[m, i]):
                ax, ay, anx, any_ = qp[s + a, 0], qp[s + a, 1], qn[s + a, 0], qn[s + a, 1]
                acx, acy = qc[s + a, 0], qc[s + a, 1]
                for r in range(k + 1):
                    f = tip_closes(
                        ax,
                        ay,
                        anx,
                        any_,
                        acx,
                        acy,
                        px[r],
                        py[r],
                        nx[r],
                        ny[r],
                        cx[r],
                        cy[r],
                        mu,
                        lo,
                        hi,
                    )
                    some[r] |= f
                    every[r] &= f
    return e_any, e_all


@njit(cache=True, error_model="numpy", nogil=True)
def tip_accumulate_rows(
    pt, nr, tc, nsub, start, qp, qn, qc, eidx, e_any, e_all, mu, ob, weight, raw, cell, r0, r1
):
    """Rows ``r0 <= i < r1`` of the independent-finger maps, for all shapes (upper triangle)."""
    n_shapes = pt.shape[0]
    k = pt.shape[1]
    rows = r1 - r0 + 1
    s_max = _most_splits(nsub)
    codes = np.empty((s_max + 1) * (s_max + 1), np.uint8)
    values = np.empty((s_max + 1) * (s_max + 1), np.float64)
    nodes = np.empty((2, s_max + 1, 6), np.float64)
    corner = np.empty(4, np.float64)
    f = np.zeros((rows, k + 1), np.uint8)
    col_any = np.zeros((rows, k), np.uint8)
    col_all = np.ones((rows, k), np.uint8)
    mixed = np.zeros(k, np.uint8)
    cols = np.empty(k, np.int64)
    px = np.empty(k + 1, np.float64)
    py = np.empty(k + 1, np.float64)
    nx = np.empty(k + 1, np.float64)
    ny = np.empty(k + 1, np.float64)
    cx = np.empty(k + 1, np.float64)
    cy = np.empty(k + 1, np.float64)
    neutral = e_any.shape[0] - 1
    for m in range(n_shapes):
        w = weight[m]
        if w == 0.0:
            continue
        lo, hi, scale = ob[m, 0], ob[m, 1], ob[m, 2]
        for j in range(k + 1):
            px[j] = pt[m, j % k, 0]
            py[j] = pt[m, j % k, 1]
            nx[j] = nr[m, j % k, 0]
            ny[j] = nr[m, j % k, 1]
            cx[j] = tc[m, j % k, 0]
            cy[j] = tc[m, j % k, 1]
        qx = px[r0:]
        qy = py[r0:]
        mx = nx[r0:]
        my = ny[r0:]
        ux = cx[r0:]
        uy = cy[r0:]
        width = k + 1 - r0
        for r in range(r0, r1 + 1):
            ax, ay, anx, any_, acx, acy = px[r], py[r], nx[r], ny[r], cx[r], cy[r]
            row = f[r - r0, r0:]
            for j in range(width):
                row[j] = tip_closes(
                    ax,
                    ay,
                    anx,
                    any_,
                    acx,
                    acy,
                    qx[j],
                    qy[j],
                    mx[j],
                    my[j],
                    ux[j],
                    uy[j],
                    mu,
                    lo,
                    hi,
                )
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
            row_nodes = False
            for j in range(n):
                if mixed[j]:
                    jj = i + j
                    if simple_row and nsub[m, jj] == 1:
                        area = _corners(px, py, nx, ny, cx, cy, i, jj, mu, lo, hi, scale, corner)
                    else:
                        if not row_nodes:
                            _nodes(i, m, pt, nr, tc, nsub, start, qp, qn, qc, nodes, 0)
                            row_nodes = True
                        area = _cell(
                            i,
                            jj,
                            m,
                            pt,
                            nr,
                            tc,
                            nsub,
                            start,
                            qp,
                            qn,
                            qc,
                            mu,
                            lo,
                            hi,
                            scale,
                            codes,
                            nodes,
                            values,
                        )
                    cell_row[j] += w * (area - (t0[j] & t1[j] & b0[j] & b1[j]))


@njit(cache=True, parallel=True)
def tip_rows_threaded(
    pt, nr, tc, nsub, start, qp, qn, qc, eidx, e_any, e_all, mu, ob, weight, raw, cell, block
):
    k = pt.shape[1]
    n_blocks = (k + block - 1) // block
    for q in prange(n_blocks):
        b = q // 2 if q % 2 == 0 else n_blocks - 1 - q // 2
        r0 = b * block
        r1 = r0 + block if r0 + block < k else k
        tip_accumulate_rows(
            pt,
            nr,
            tc,
            nsub,
            start,
            qp,
            qn,
            qc,
            eidx,
            e_any,
            e_all,
            mu,
            ob,
            weight,
            raw,
            cell,
            r0,
            r1,
        )


@njit(cache=True)
def _jaw_margin(p, q, mu, lo, hi, scale):
    """`tip_margin` of two nodes (``[px, py, nx, ny, cx, cy, lam]``) with the jaw rule."""
    v = tip_margin(
        p[0], p[1], p[2], p[3], p[4], p[5], q[0], q[1], q[2], q[3], q[4], q[5], mu, lo, hi, scale
    )
    half = 0.5 * hi
    for lam in (p[6], q[6]):
        o = (half - lam) / scale
        v = o if o < v else v
    return v


@njit(cache=True, error_model="numpy", nogil=True)
def tip_accumulate_parallel(pt, nr, tc, lm, nsub, start, qp, qn, qc, ql, mu, ob, weight, raw, cell):
    """Parallel jaw: the maps along ``theta2 = theta1 + pi`` (``K`` even), shape (K,).

    As `planargrasp.estimators._grid_kernels.accumulate_parallel`, with the opening range and
    the jaw rule (each ``lam <= w_max / 2``) in the indicator and in the margin.
    """
    n_shapes = pt.shape[0]
    k = pt.shape[1]
    half = k // 2
    s_max = _most_splits(nsub)
    nodes = np.empty((2, s_max + 1, 7), np.float64)
    for m in range(n_shapes):
        w = weight[m]
        if w == 0.0:
            continue
        lo, hi, scale = ob[m, 0], ob[m, 1], ob[m, 2]
        for i in range(k):
            j = (i + half) % k
            s = nsub[m, i]
            for side, g in ((0, i), (1, j)):
                st = start[m, g]
                if st < 0:
                    g1 = g + 1 if g + 1 < k else 0
                    for a, e in ((0, g), (1, g1)):
                        nodes[side, a, 0], nodes[side, a, 1] = pt[m, e, 0], pt[m, e, 1]
                        nodes[side, a, 2], nodes[side, a, 3] = nr[m, e, 0], nr[m, e, 1]
                        nodes[side, a, 4], nodes[side, a, 5] = tc[m, e, 0], tc[m, e, 1]
                        nodes[side, a, 6] = lm[m, e]
                else:
                    for a in range(s + 1):
                        nodes[side, a, 0], nodes[side, a, 1] = qp[st + a, 0], qp[st + a, 1]
                        nodes[side, a, 2], nodes[side, a, 3] = qn[st + a, 0], qn[st + a, 1]
                        nodes[side, a, 4], nodes[side, a, 5] = qc[st + a, 0], qc[st + a, 1]
                        nodes[side, a, 6] = ql[st + a]
            p = nodes[0, 0]
            q = nodes[1, 0]
            ok = tip_closes(
                p[0], p[1], p[2], p[3], p[4], p[5], q[0], q[1], q[2], q[3], q[4], q[5], mu, lo, hi
            )
            ok = ok & (p[6] <= 0.5 * hi) & (q[6] <= 0.5 * hi)
            raw[i] += w * (1.0 if ok else 0.0)
            m0 = _jaw_margin(p, q, mu, lo, hi, scale)
            total = 0.0
            for a in range(1, s + 1):
                m1 = _jaw_margin(nodes[0, a], nodes[1, a], mu, lo, hi, scale)
                total += segment(m0, m1)
                m0 = m1
            cell[i] += w * total / s


@njit(cache=True, error_model="numpy", nogil=True)
def tip_center_jaw_map(
    polys,
    poff,
    ctrl,
    coff,
    circles,
    bounds,
    knot_spacing,
    period,
    profile,
    proff,
    radius,
    ob,
    weight,
    cx,
    cy,
    k,
    mu,
    raw,
    cell,
):
    """The parallel jaw's ``raw`` and ``cell`` (K,) at one center with fingertips, all shapes in
    one call (the planner's inner loop, `planargrasp.estimators.multicenter`).

    Each shape's contacts are `planargrasp.estimators._tip_nodes.tip_center_contacts`
    (``radius[m] > 0`` in its units) and are accumulated by `tip_accumulate_parallel`, shape
    by shape in order: the maps of calling the two per shape, bit for bit. The shapes are
    packed: spans ``polys[poff[m]:poff[m + 1]]`` (with their ``circles`` and ``bounds``),
    control points ``ctrl[coff[m]:coff[m + 1]]``, turning profiles
    ``profile[proff[m]:proff[m + 1]]``; ``ob`` (M, 3) and ``weight`` (M,) as in
    `tip_accumulate_parallel`.
    """
    for m in range(weight.shape[0]):
        a, b = poff[m], poff[m + 1]
        out = tip_center_contacts(
            polys[a:b],
            ctrl[coff[m] : coff[m + 1]],
            circles[a:b],
            bounds[a:b],
            knot_spacing[m],
            period[m],
            profile[proff[m] : proff[m + 1]],
            cx,
            cy,
            k,
            True,
            radius[m],
        )
        point, normal, nsub, start, node_point, node_normal, tip, reach, node_tip, node_reach = out
        tip_accumulate_parallel(
            point.reshape((1, k, 2)),
            normal.reshape((1, k, 2)),
            tip.reshape((1, k, 2)),
            reach.reshape((1, k)),
            nsub.reshape((1, k)),
            start.reshape((1, k)),
            node_point,
            node_normal,
            node_tip,
            node_reach,
            mu,
            ob[m : m + 1],
            weight[m : m + 1],
            raw,
            cell,
        )
