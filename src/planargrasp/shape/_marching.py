"""Marching squares in one compiled pass: the chains of ``skimage.measure.find_contours``.

`chain_points` links, point for point, the chains that
``skimage.measure.find_contours(image, level)`` returns with its defaults
(``fully_connected="low"``, ``positive_orientation="low"``, no mask): the same segments per
2 x 2 cell (a pixel above ``level`` counts as high, NaN cells are skipped, the saddles 6 and 9
joined around the low pixels) linked in the same order, so each chain starts at the same point
and runs the same way. scikit-image links the segments in Python, which costs more than the
rest of the pipeline for an image chain; here the segment ends are integer keys (a grid edge,
or a pixel where the image is exactly ``level``) and the chains are linked lists of points.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["chain_points"]

_OPTS = {"cache": True, "nogil": True, "error_model": "numpy"}
# (from, to) edges of each case's segments (-1: none), edges 0 top, 1 bottom, 2 left, 3 right;
# a segment runs with the low pixels on its left, the saddles 6 and 9 joined around them.
_CASES = np.array(
    [
        [-1, -1, -1, -1],
        [0, 2, -1, -1],
        [3, 0, -1, -1],
        [3, 2, -1, -1],
        [2, 1, -1, -1],
        [0, 1, -1, -1],
        [3, 0, 2, 1],
        [3, 1, -1, -1],
        [1, 3, -1, -1],
        [0, 2, 1, 3],
        [1, 0, -1, -1],
        [1, 2, -1, -1],
        [2, 3, -1, -1],
        [0, 3, -1, -1],
        [2, 0, -1, -1],
        [-1, -1, -1, -1],
    ]
)


@njit(**_OPTS)
def _fraction(from_value: float, to_value: float, level: float) -> float:
    if to_value == from_value:
        return 0.0
    return (level - from_value) / (to_value - from_value)


@njit(**_OPTS)
def _cases(a: np.ndarray, level: float) -> np.ndarray:
    """Marching-squares case of each 2 x 2 cell ``(H - 1, W - 1)``; 0 where a pixel is NaN."""
    h, w = a.shape
    high = np.empty((h, w), np.uint8)  # 1 above the level, 0 at or below, 16 NaN
    for r in range(h):
        for c in range(w):
            v = a[r, c]
            high[r, c] = 1 if v > level else (16 if np.isnan(v) else 0)
    cases = np.empty((h - 1, w - 1), np.uint8)
    for r in range(h - 1):
        for c in range(w - 1):
            k = high[r, c] + 2 * high[r, c + 1] + 4 * high[r + 1, c] + 8 * high[r + 1, c + 1]
            cases[r, c] = k if k < 16 else 0
    return cases


@njit(**_OPTS)
def _segments(a: np.ndarray, level: float) -> np.ndarray:
    """Segments ``(S, 4)`` (from row, from col, to row, to col) in scikit-image's order."""
    cases = _cases(a, level)
    count = 0
    for r in range(cases.shape[0]):
        for c in range(cases.shape[1]):
            k = cases[r, c]
            count += 2 if (k == 6 or k == 9) else (0 if (k == 0 or k == 15) else 1)
    seg = np.empty((count, 4), np.float64)
    er = np.empty(4, np.float64)  # the four edge points of a cell: 0 top, 1 bottom, 2 left, 3 right
    ec = np.empty(4, np.float64)
    s = 0
    for r in range(cases.shape[0]):
        for c in range(cases.shape[1]):
            k = cases[r, c]
            if k == 0 or k == 15:
                continue
            ul, ur, ll, lr = a[r, c], a[r, c + 1], a[r + 1, c], a[r + 1, c + 1]
            er[0], ec[0] = r, c + _fraction(ul, ur, level)
            er[1], ec[1] = r + 1.0, c + _fraction(ll, lr, level)
            er[2], ec[2] = r + _fraction(ul, ll, level), c
            er[3], ec[3] = r + _fraction(ur, lr, level), c + 1.0
            for pair in range(2):  # the saddles 6 and 9 give two segments
                f, t = _CASES[k, 2 * pair], _CASES[k, 2 * pair + 1]
                if f >= 0:
                    seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3] = er[f], ec[f], er[t], ec[t]
                    s += 1
    return seg


@njit(**_OPTS)
def _key(row: float, col: float, h: int, w: int) -> int:
    """Integer key of a segment end: equal keys iff equal points (vertex, or edge by its cell)."""
    r, c = np.int64(np.floor(row)), np.int64(np.floor(col))
    if row == r and col == c:
        return r * w + c
    if col == c:  # on a vertical grid edge, strictly between rows r and r + 1
        return h * w + r * w + c
    return 2 * h * w + r * w + c  # on a horizontal grid edge


@njit(**_OPTS)
def _slot(table: np.ndarray, key: int) -> int:
    """Slot of ``key`` in an open-addressing table (size a power of 2, -1 free), inserted."""
    mask = table.shape[0] - 1
    i = (key * 40503) & mask
    while table[i] != key:
        if table[i] < 0:
            table[i] = key
            break
        i = (i + 1) & mask
    return i


@njit(**_OPTS)
def chain_points(a: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Link the segments into chains as scikit-image's ``_assemble_contours`` does.

    Returns all chain points ``(M, 2)`` and the chain bounds ``(K + 1,)`` into them, chains in
    order of creation (the first segment of each).
    """
    h, w = a.shape
    seg = _segments(a, level)
    n_seg = seg.shape[0]
    # Segment ends as slots of a small open-addressing table of their keys (a table over every
    # possible key would be touched sparsely: page faults cost more than the linking).
    size = 1
    while size < 4 * n_seg:
        size *= 2
    table = np.empty(size, np.int64)
    table[:] = -1
    slot_from = np.empty(n_seg, np.int64)
    slot_to = np.empty(n_seg, np.int64)
    for s in range(n_seg):
        slot_from[s] = _slot(table, _key(seg[s, 0], seg[s, 1], h, w))
        slot_to[s] = _slot(table, _key(seg[s, 2], seg[s, 3], h, w))
    starts = np.empty(size, np.int64)  # slot -> chain that starts there
    starts[:] = -1
    ends = np.empty(size, np.int64)  # slot -> chain that ends there
    ends[:] = -1
    node_pt = np.empty((2 * n_seg, 2), np.float64)
    node_key = np.empty(2 * n_seg, np.int64)
    node_next = np.empty(2 * n_seg, np.int64)
    node_next[:] = -1
    first = np.empty(n_seg, np.int64)
    last = np.empty(n_seg, np.int64)
    alive = np.empty(n_seg, np.bool_)
    alive[:] = False
    n_nodes = 0
    n_chains = 0
    for s in range(n_seg):
        fr, fc, tr, tc = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
        if fr == tr and fc == tc:  # degenerate: one vertex exactly at the level
            continue
        kf, kt = slot_from[s], slot_to[s]
        tail = starts[kt]
        starts[kt] = -1
        head = ends[kf]
        ends[kf] = -1
        if tail >= 0 and head >= 0:
            if tail == head:  # close the chain
                node_pt[n_nodes, 0], node_pt[n_nodes, 1], node_key[n_nodes] = tr, tc, kt
                node_next[last[head]] = n_nodes
                last[head] = n_nodes
                n_nodes += 1
            elif tail > head:  # append tail to head
                node_next[last[head]] = first[tail]
                last[head] = last[tail]
                alive[tail] = False
                starts[node_key[first[head]]] = head
                ends[node_key[last[head]]] = head
            else:  # prepend head to tail
                node_next[last[head]] = first[tail]
                first[tail] = first[head]
                alive[head] = False
                starts[node_key[first[tail]]] = tail
                ends[node_key[last[tail]]] = tail
        elif tail < 0 and head < 0:  # a new chain
            node_pt[n_nodes, 0], node_pt[n_nodes, 1], node_key[n_nodes] = fr, fc, kf
            node_pt[n_nodes + 1, 0], node_pt[n_nodes + 1, 1] = tr, tc
            node_key[n_nodes + 1] = kt
            node_next[n_nodes] = n_nodes + 1
            first[n_chains], last[n_chains], alive[n_chains] = n_nodes, n_nodes + 1, True
            starts[kf] = n_chains
            ends[kt] = n_chains
            n_nodes += 2
            n_chains += 1
        elif head < 0:  # prepend the from point to tail
            node_pt[n_nodes, 0], node_pt[n_nodes, 1], node_key[n_nodes] = fr, fc, kf
            node_next[n_nodes] = first[tail]
            first[tail] = n_nodes
            starts[kf] = tail
            n_nodes += 1
        else:  # append the to point to head
            node_pt[n_nodes, 0], node_pt[n_nodes, 1], node_key[n_nodes] = tr, tc, kt
            node_next[last[head]] = n_nodes
            last[head] = n_nodes
            ends[kt] = head
            n_nodes += 1
    points = np.empty((n_nodes, 2), np.float64)
    bounds = np.empty(n_chains + 1, np.int64)
    bounds[:] = 0
    m = 0
    k = 0
    for c in range(n_chains):
        if not alive[c]:
            continue
        node = first[c]
        while node >= 0:
            points[m, 0], points[m, 1] = node_pt[node, 0], node_pt[node, 1]
            m += 1
            node = node_next[node]
        k += 1
        bounds[k] = m
    return points[:m], bounds[: k + 1]
