"""Numba kernels of the multi-center grid estimator (`planargrasp.estimators.multicenter`).

The same arithmetic as `planargrasp.estimators._grid_nodes.grid_contacts` and the kernels of
`planargrasp.estimators._grid_kernels`, packed so that one center is one call over all the
shapes that holds no Python lock (``nogil``, `center_map`): per shape, the contacts on the
``K`` grid directions (the angle-binned ray trace of `planargrasp.shape._kernels`, its span bins
built once and reused for the nodes), the tangent rays, the subdivision plan, the node contacts,
and the remaining node rays, then the accumulation. Centers then run on several threads at once.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planargrasp.estimators._grid_kernels import accumulate_parallel, accumulate_rows, edge_flags
from planargrasp.estimators._node_kernels import (
    JUMP_SPLIT,
    MAX_SPLIT,
    TANGENT_BRACKETS,
    TURN,
    TURNING_SAMPLES,
    fill_nodes,
    plan_nodes,
)
from planargrasp.estimators._profiles import tangency_angles
from planargrasp.shape._kernels import center_ray_dir, span_bins, write_contact

__all__ = [
    "accumulate_center",
    "center_jaw_map",
    "center_map",
    "grid_directions",
    "local_maxima",
    "shape_center_contacts",
]


@njit(cache=True, nogil=True, error_model="numpy")
def grid_directions(k):
    """The grid directions ``2 pi i / K`` and their cosines and sines, (K,) each."""
    theta = np.empty(k, np.float64)
    for i in range(k):
        theta[i] = (2.0 * np.pi / k) * np.float64(i)
    return theta, np.cos(theta), np.sin(theta)


@njit(cache=True, nogil=True, error_model="numpy")
def _trace(polys, ctrl, counts, spans, reach, cx, cy, theta, cos_t, sin_t, n_bins, knot_spacing):
    """Outermost hits of the rays from ``(cx, cy)`` at ``theta`` (directions ``cos_t, sin_t``):
    s, point, normal (``(-t_y, t_x)``)."""
    r = theta.shape[0]
    s_out = np.empty(r, np.float64)
    s_out[:] = np.nan
    pt_out = np.empty((r, 2), np.float64)
    pt_out[:] = np.nan
    tan_out = np.empty((r, 2), np.float64)
    tan_out[:] = np.nan
    for j in range(r):
        best, i, t = center_ray_dir(
            polys, ctrl, counts, spans, reach, cx, cy, theta[j], cos_t[j], sin_t[j], n_bins
        )
        if best > 0.0:
            s_out[j] = (i + t) * knot_spacing
            write_contact(polys, i, t, j, pt_out, tan_out)
    normal = np.empty((r, 2), np.float64)
    for j in range(r):
        normal[j, 0] = -tan_out[j, 1]
        normal[j, 1] = tan_out[j, 0]
    return s_out, pt_out, normal


@njit(cache=True, nogil=True, error_model="numpy")
def shape_center_contacts(
    polys, ctrl, knot_spacing, period, profile, cx, cy, k, parallel, n_bins, directions
):
    """Grid contacts and node contacts of one shape at one center.

    ``directions``: `grid_directions` of ``k`` (shared by the shapes of a center).

    Returns
    -------
    point, normal : (K, 2), unit normals (normalized as `grid_contacts` does), NaN on a miss.
    nsub, start : (K,) int.
    node_point, node_normal : (T, 2).
    """
    counts, spans, reach = span_bins(ctrl, cx, cy, n_bins)
    theta, cos_t, sin_t = directions
    s, point, normal = _trace(
        polys, ctrl, counts, spans, reach, cx, cy, theta, cos_t, sin_t, n_bins, knot_spacing
    )
    for i in range(k):
        norm = np.sqrt(normal[i, 0] * normal[i, 0] + normal[i, 1] * normal[i, 1])
        normal[i, 0] /= norm
        normal[i, 1] /= norm
    # The settings as int64, not literals (a global is a literal in a kernel): the
    # specialisations the grid path compiles from Python (`_grid_nodes.grid_contacts`) serve.
    tangents = tangency_angles(polys, cx, cy, np.int64(TANGENT_BRACKETS))
    nsub, jump, start, n_nodes = plan_nodes(
        k,
        s,
        tangents,
        profile,
        np.int64(TURNING_SAMPLES),
        knot_spacing,
        parallel,
        TURN,
        np.int64(MAX_SPLIT),
        np.int64(JUMP_SPLIT),
    )
    node_point, node_normal, pending = fill_nodes(
        polys, period, cx, cy, point, normal, s, nsub, jump, start, n_nodes
    )
    n_pending = 0
    for r in range(n_nodes):
        if pending[r]:
            n_pending += 1
    if n_pending:
        rows = np.empty(n_pending, np.int64)
        angles = np.empty(n_pending, np.float64)
        q = 0
        h = 2.0 * np.pi / k
        for i in range(k):
            if start[i] < 0:
                continue
            for a in range(nsub[i] + 1):
                r = start[i] + a
                if pending[r]:
                    rows[q] = r
                    angles[q] = h * (i + a / nsub[i])
                    q += 1
        _, pp, pn = _trace(
            polys,
            ctrl,
            counts,
            spans,
            reach,
            cx,
            cy,
            angles,
            np.cos(angles),
            np.sin(angles),
            n_bins,
            knot_spacing,
        )
        for q in range(n_pending):
            node_point[rows[q], 0] = pp[q, 0]
            node_point[rows[q], 1] = pp[q, 1]
            node_normal[rows[q], 0] = pn[q, 0]
            node_normal[rows[q], 1] = pn[q, 1]
    return point, normal, nsub, start, node_point, node_normal


@njit(cache=True, nogil=True)
def accumulate_center(pt, nr, nsub, start, qp, qn, mu, weight, raw, cell, block):
    """Add the independent-finger maps of ``M`` shapes at one center (upper triangle).

    Arguments as in `planargrasp.estimators._accumulation.accumulate_independent`.
    """
    n_refined = 0
    for m in range(nsub.shape[0]):
        for i in range(nsub.shape[1]):
            if nsub[m, i] > 1:
                n_refined += 1
    eidx = np.empty(nsub.shape, np.int64)
    eidx[:] = n_refined
    q = 0
    for m in range(nsub.shape[0]):
        for i in range(nsub.shape[1]):
            if nsub[m, i] > 1:
                eidx[m, i] = q
                q += 1
    e_any, e_all = edge_flags(pt, nr, nsub, start, qp, qn, eidx, mu)
    k = pt.shape[1]
    for r0 in range(0, k, block):
        r1 = r0 + block if r0 + block < k else k
        accumulate_rows(
            pt, nr, nsub, start, qp, qn, eidx, e_any, e_all, mu, weight, raw, cell, r0, r1
        )


@njit(cache=True)
def _shape_at(
    m,
    polys,
    poff,
    ctrl,
    coff,
    knot_spacing,
    period,
    profile,
    proff,
    n_bins,
    cx,
    cy,
    k,
    parallel,
    directions,
):
    """`shape_center_contacts` of packed shape ``m``."""
    return shape_center_contacts(
        # Rows of C arrays: C-contiguous slices (as Numba types them), read-only where the
        # packed arrays are (`np.ascontiguousarray` would type them writable, a second
        # specialisation of the ray and node kernels beside the grid path's).
        polys[poff[m] : poff[m + 1]],
        ctrl[coff[m] : coff[m + 1]],
        knot_spacing[m],
        period[m],
        profile[proff[m] : proff[m + 1]],
        cx,
        cy,
        k,
        parallel,
        n_bins[m],
        directions,
    )


@njit(cache=True, nogil=True)
def center_map(
    polys,
    poff,
    ctrl,
    coff,
    knot_spacing,
    period,
    profile,
    proff,
    n_bins,
    weight,
    cx,
    cy,
    k,
    mu,
    raw,
    cell,
    block,
):
    """Add the weighted independent-finger maps of ``M`` shapes at one center, in one call.

    Shape ``m`` is rows ``poff[m]:poff[m + 1]`` of ``polys`` (its (n, 4, 2) span polynomials),
    ``coff[m]:coff[m + 1]`` of ``ctrl`` and ``proff[m]:proff[m + 1]`` of ``profile``. The
    contacts of all shapes are stacked (as `planargrasp.estimators._grid_nodes.stacked` does)
    and accumulated together by `accumulate_center`, block by block of rows, so each block of
    the maps stays in cache over the shapes. ``raw``, ``cell``: (K, K), upper triangle.
    """
    n = weight.shape[0]
    directions = grid_directions(k)  # once for all shapes
    pt = np.empty((n, k, 2), np.float64)
    nr = np.empty((n, k, 2), np.float64)
    nsub = np.empty((n, k), np.int64)
    start = np.empty((n, k), np.int64)
    node_points = []
    node_normals = []
    total = 0
    for m in range(n):
        p, q, ns, st, a, b = _shape_at(
            m,
            polys,
            poff,
            ctrl,
            coff,
            knot_spacing,
            period,
            profile,
            proff,
            n_bins,
            cx,
            cy,
            k,
            np.bool_(False),  # not a literal: one specialisation for both grippers
            directions,
        )
        for i in range(k):  # element by element: no slice assignment from an array, whose
            # shape-mismatch error message costs seconds of compilation (string formatting)
            pt[m, i, 0], pt[m, i, 1] = p[i, 0], p[i, 1]
            nr[m, i, 0], nr[m, i, 1] = q[i, 0], q[i, 1]
            nsub[m, i] = ns[i]
            start[m, i] = st[i] + total if st[i] >= 0 else -1
        node_points.append(a)
        node_normals.append(b)
        total += a.shape[0]
    qp = np.empty((total, 2), np.float64)
    qn = np.empty((total, 2), np.float64)
    row = 0
    for m in range(n):
        a, b = node_points[m], node_normals[m]
        for t in range(a.shape[0]):
            qp[row + t, 0], qp[row + t, 1] = a[t, 0], a[t, 1]
            qn[row + t, 0], qn[row + t, 1] = b[t, 0], b[t, 1]
        row += a.shape[0]
    accumulate_center(pt, nr, nsub, start, qp, qn, mu, weight, raw, cell, block)


@njit(cache=True, nogil=True)
def center_jaw_map(
    polys,
    poff,
    ctrl,
    coff,
    knot_spacing,
    period,
    profile,
    proff,
    n_bins,
    weight,
    cx,
    cy,
    k,
    mu,
    raw,
    cell,
):
    """`center_map` for the parallel jaw: ``raw``, ``cell`` of shape (K,)."""
    directions = grid_directions(k)  # once for all shapes
    one = np.empty(1, np.float64)
    for m in range(weight.shape[0]):
        one[0] = weight[m]
        pt, nr, nsub, start, qp, qn = _shape_at(
            m,
            polys,
            poff,
            ctrl,
            coff,
            knot_spacing,
            period,
            profile,
            proff,
            n_bins,
            cx,
            cy,
            k,
            np.bool_(True),  # not a literal, as in `center_map`
            directions,
        )
        accumulate_parallel(
            pt.reshape((1, k, 2)),
            nr.reshape((1, k, 2)),
            nsub.reshape((1, k)),
            start.reshape((1, k)),
            qp,
            qn,
            mu,
            one,
            raw,
            cell,
        )


@njit(cache=True)
def _insert(values, cells, count, v, cell):
    """Insert ``(v, cell)`` into the descending ``values[:count]`` (after equal values)."""
    n = values.shape[0]
    q = count if count < n else n - 1
    while q > 0 and values[q - 1] < v:
        if q < n:
            values[q] = values[q - 1]
            cells[q] = cells[q - 1]
        q -= 1
    values[q] = v
    cells[q] = cell
    return count + 1 if count < n else n


@njit(cache=True, nogil=True)
def local_maxima(p, upper, n):
    """Flat indices of the ``n`` largest finite local maxima of a periodic map, best first.

    A cell is a local maximum when it is ``>=`` each of its periodic neighbours (the 3 x 3
    block of a (K, K) map, the 2 neighbours of a (K,) map). ``upper`` (2-D only): only cells
    with ``j >= i`` count, and cells with ``j < i`` are no neighbours (the lower triangle is the
    same grasps with the fingers swapped). 1-D: only the first half (the jaw at ``theta + pi``
    is the same grasp). Ties go to the lower flat index. A cell no higher than the ``n``-th
    maximum found so far is not examined (it could not enter), so most cells cost one compare.
    """
    values = np.empty(n, np.float64)
    values[:] = -np.inf
    cells = np.empty(n, np.int64)
    cells[:] = 0
    count = np.int64(0)  # not a literal 0: `_insert` then compiles once, for int64
    if p.ndim == 1:
        k = p.shape[0]
        for i in range(k // 2):
            v = p.flat[i]
            if not np.isfinite(v) or (count == n and v <= values[n - 1]):
                continue
            if v >= p.flat[(i - 1) % k] and v >= p.flat[(i + 1) % k]:
                count = _insert(values, cells, count, v, i)
        return cells[:count]
    k = p.shape[0]
    q = p.reshape((k, k))
    for i in range(k):
        for j in range(i if upper else 0, k):
            v = q[i, j]
            if not np.isfinite(v) or (count == n and v <= values[n - 1]):
                continue
            ok = True
            for di in (-1, 0, 1):
                a = (i + di) % k
                for dj in (-1, 0, 1):
                    b = (j + dj) % k
                    if (upper and b < a) or (di == 0 and dj == 0):
                        continue
                    if q[a, b] > v:
                        ok = False
                        break
                if not ok:
                    break
            if ok:
                count = _insert(values, cells, count, v, i * k + j)
    return cells[:count]
