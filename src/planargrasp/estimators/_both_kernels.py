"""Numba kernel of both grippers' maps at one center from one set of contacts (issue 24).

The independent-finger map (`planargrasp.estimators._multi_kernels.center_map`) and the
parallel-jaw map (`center_jaw_map`) of a center trace the same ``K`` grid rays from the same
point: the jaw map is the anti-diagonal ``theta2 = theta1 + pi`` of the same closure tables.
`center_both_map` traces them once per shape (with the span bins and the tangent rays), then
plans the nodes for each gripper (the jaw's plan refines interval ``i`` and ``i + K/2``
alike, so it can have more sub-intervals); the nodes of the intervals whose plans agree are
computed once and copied, the others computed as `shape_center_contacts` computes them. Both
maps are then those of the two separate kernels bit for bit: the same arithmetic on the same
values, in the same order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planargrasp.estimators._grid_kernels import accumulate_parallel
from planargrasp.estimators._multi_kernels import _trace, accumulate_center, grid_directions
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
from planargrasp.shape._kernels import span_bins

__all__ = ["both_center_contacts", "center_both_map"]


@njit(cache=True, nogil=True, error_model="numpy")
def _trace_pending(
    polys,
    ctrl,
    counts,
    spans,
    reach,
    cx,
    cy,
    k,
    n_bins,
    knot_spacing,
    nsub,
    start,
    pending,
    node_point,
    node_normal,
):
    """Trace the node rays ``fill_nodes`` left (``pending``) of the intervals with
    ``start >= 0``, as `shape_center_contacts` does."""
    n_pending = 0
    for r in range(pending.shape[0]):
        if pending[r]:
            n_pending += 1
    if n_pending == 0:
        return
    rows = np.empty(n_pending, dtype=np.int64)
    angles = np.empty(n_pending)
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


@njit(cache=True, nogil=True, error_model="numpy")
def both_center_contacts(polys, ctrl, knot_spacing, period, profile, cx, cy, k, n_bins, directions):
    """Grid contacts of one shape at one center and the node contacts of both grippers.

    Returns
    -------
    point, normal : (K, 2), shared (as `shape_center_contacts` returns them).
    nsub, start, node_point, node_normal : the independent fingers' nodes, (K,), (K,),
        (T, 2), (T, 2).
    jaw_nsub, jaw_start, jaw_point, jaw_normal : the parallel jaw's.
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
    # int64 and bool, not literals: the grid path's specialisations (`shape_center_contacts`)
    samples, max_split, jump_split = (
        np.int64(TURNING_SAMPLES),
        np.int64(MAX_SPLIT),
        np.int64(JUMP_SPLIT),
    )
    tangents = tangency_angles(polys, cx, cy, np.int64(TANGENT_BRACKETS))
    nsub, jump, start, n_nodes = plan_nodes(
        k, s, tangents, profile, samples, knot_spacing, np.bool_(False), TURN, max_split, jump_split
    )
    jaw_nsub, _, jaw_start, jaw_nodes = plan_nodes(  # the same jumps: they do not depend on it
        k, s, tangents, profile, samples, knot_spacing, np.bool_(True), TURN, max_split, jump_split
    )
    qp, qn, pending = fill_nodes(
        polys, period, cx, cy, point, normal, s, nsub, jump, start, n_nodes
    )
    _trace_pending(
        polys,
        ctrl,
        counts,
        spans,
        reach,
        cx,
        cy,
        k,
        n_bins,
        knot_spacing,
        nsub,
        start,
        pending,
        qp,
        qn,
    )
    # The jaw: only the intervals whose plan differs are computed; the others are copied.
    todo = jaw_start.copy()
    for i in range(k):
        if jaw_nsub[i] == nsub[i]:
            todo[i] = -1
    jp, jn, jaw_pending = fill_nodes(
        polys, period, cx, cy, point, normal, s, jaw_nsub, jump, todo, jaw_nodes
    )
    _trace_pending(
        polys,
        ctrl,
        counts,
        spans,
        reach,
        cx,
        cy,
        k,
        n_bins,
        knot_spacing,
        jaw_nsub,
        todo,
        jaw_pending,
        jp,
        jn,
    )
    for i in range(k):
        if jaw_start[i] >= 0 and todo[i] < 0:
            for a in range(nsub[i] + 1):
                for c in range(2):
                    jp[jaw_start[i] + a, c] = qp[start[i] + a, c]
                    jn[jaw_start[i] + a, c] = qn[start[i] + a, c]
    return point, normal, nsub, start, qp, qn, jaw_nsub, jaw_start, jp, jn


@njit(cache=True, nogil=True)
def center_both_map(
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
    jaw_raw,
    jaw_cell,
    block,
):
    """`center_map` (``raw``, ``cell``: (K, K), upper triangle) and `center_jaw_map`
    (``jaw_raw``, ``jaw_cell``: (K,)) of the same packed shapes at one center, in one call;
    ``K`` even."""
    n = weight.shape[0]
    directions = grid_directions(k)  # once for all shapes
    pt = np.empty((n, k, 2))
    nr = np.empty((n, k, 2))
    nsub = np.empty((n, k), dtype=np.int64)
    start = np.empty((n, k), dtype=np.int64)
    node_points = []
    node_normals = []
    total = 0
    one = np.empty(1)
    for m in range(n):
        p, q, ns, st, a, b, jaw_ns, jaw_st, ja, jb = both_center_contacts(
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
            n_bins[m],
            directions,
        )
        one[0] = weight[m]
        accumulate_parallel(
            p.reshape((1, k, 2)),
            q.reshape((1, k, 2)),
            jaw_ns.reshape((1, k)),
            jaw_st.reshape((1, k)),
            ja,
            jb,
            mu,
            one,
            jaw_raw,
            jaw_cell,
        )
        pt[m] = p
        nr[m] = q
        nsub[m] = ns
        for i in range(k):
            start[m, i] = st[i] + total if st[i] >= 0 else -1
        node_points.append(a)
        node_normals.append(b)
        total += a.shape[0]
    qp = np.empty((total, 2))
    qn = np.empty((total, 2))
    row = 0
    for m in range(n):
        size = node_points[m].shape[0]
        qp[row : row + size] = node_points[m]
        qn[row : row + size] = node_normals[m]
        row += size
    accumulate_center(pt, nr, nsub, start, qp, qn, mu, weight, raw, cell, block)
