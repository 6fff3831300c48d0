"""Compiled passes over images and masks: code histograms and lookups, components, the blur.

:func:`code_counts` and :func:`lookup` read 8-bit coded images (palette or gray) through their
256 codes. :func:`clean_box` keeps the largest 4-connected component of a mask and fills its
8-connected holes, by union-find over the runs of each row (the components and holes of
``ndimage.label`` and ``ndimage.binary_fill_holes``). :func:`blur_box` pads a boolean box with
background and correlates it with a kernel along axis 0, then along axis 1, keeping the part the
kernel fully covers: what ``scipy.ndimage.correlate1d(..., mode="constant")`` along axis 0 then
axis 1 and a crop give. Each output value is computed with SciPy's operations in SciPy's order
(for an odd-length symmetric kernel the centre tap first, then each pair of mirrored taps summed
before weighting; otherwise the last tap first, then the others in order), so the result is
bitwise SciPy's, with the loop over the contiguous axis innermost.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["blur_box", "clean_box", "code_counts", "lookup"]

_OPTS = {"cache": True, "nogil": True, "error_model": "numpy"}


@njit(**_OPTS)
def code_counts(codes: np.ndarray) -> np.ndarray:
    """How often each value 0..255 occurs in a 2-D uint8 array, ``(256,)`` int64.

    Counted by runs of equal values (silhouettes are long runs), not one increment per pixel
    of a table entry that the next pixel increments again.
    """
    counts = np.empty(256, np.int64)
    counts[:] = 0
    for i in range(codes.shape[0]):
        prev = codes[i, 0]
        run = 0
        for j in range(codes.shape[1]):
            v = codes[i, j]
            if v == prev:
                run += 1
            else:
                counts[prev] += run
                prev = v
                run = 1
        counts[prev] += run
    return counts


@njit(**_OPTS)
def lookup(table: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``table[codes]`` for a ``(256,)`` bool table and a 2-D uint8 array of codes."""
    out = np.empty(codes.shape, np.bool_)
    for i in range(codes.shape[0]):
        for j in range(codes.shape[1]):
            out[i, j] = table[codes[i, j]]
    return out


@njit(**_OPTS)
def blur_box(box: np.ndarray, kernel: np.ndarray, pad: int) -> np.ndarray:
    """Correlate ``box`` padded by ``pad`` zeros with ``kernel`` along both axes, valid part.

    Parameters
    ----------
    box : (h, w) bool ndarray
        The object's bounding box.
    kernel : (K,) float ndarray
        A symmetric kernel (``K - 1 <= pad``).
    pad : int
        Background rows and columns added on each side.

    Returns
    -------
    (h + 2 pad - K + 1, w + 2 pad - K + 1) float ndarray
    """
    h, w = box.shape
    k = kernel.shape[0]
    reach = k - 1
    c = k // 2
    s2 = k - c - 1
    symmetric = k % 2 == 1
    rows, cols = h + 2 * pad, w + 2 * pad
    padded = np.empty((rows, cols), np.float64)
    padded[:] = 0.0
    for i in range(h):
        for j in range(w):
            if box[i, j]:
                padded[pad + i, pad + j] = 1.0
    n0, n1 = rows - reach, cols - reach
    first = np.empty((n0, cols), np.float64)  # along axis 0
    for i in range(n0):
        out = first[i]
        if symmetric:
            wc = kernel[c]
            src = padded[i + c]
            for j in range(cols):
                out[j] = src[j] * wc
            for jj in range(-c, 0):
                wk = kernel[c + jj]
                lo, hi = padded[i + c + jj], padded[i + c - jj]
                for j in range(cols):
                    out[j] += (lo[j] + hi[j]) * wk
        else:
            wl = kernel[c + s2]
            src = padded[i + c + s2]
            for j in range(cols):
                out[j] = src[j] * wl
            for jj in range(-c, s2):
                wk = kernel[c + jj]
                src = padded[i + c + jj]
                for j in range(cols):
                    out[j] += src[j] * wk
    second = np.empty((n0, n1), np.float64)  # along axis 1
    for i in range(n0):
        src = first[i]
        out = second[i]
        if symmetric:
            wc = kernel[c]
            for j in range(n1):
                out[j] = src[j + c] * wc
            for jj in range(-c, 0):
                wk = kernel[c + jj]
                for j in range(n1):
                    out[j] += (src[j + c + jj] + src[j + c - jj]) * wk
        else:
            wl = kernel[c + s2]
            for j in range(n1):
                out[j] = src[j + c + s2] * wl
            for jj in range(-c, s2):
                wk = kernel[c + jj]
                for j in range(n1):
                    out[j] += src[j + c + jj] * wk
    return second


@njit(**_OPTS)
def _row_runs(mask: np.ndarray, value: np.int64) -> np.ndarray:
    """Runs ``(R, 3)`` (row, start, stop) of ``value`` (1 or 0) in each row, in raster order.

    Flags are passed as ``np.int64`` values, not literals, so that one compiled version serves.
    """
    h, w = mask.shape
    n = 0
    for i in range(h):
        inside = False
        for j in range(w):
            v = mask[i, j] == value
            if v and not inside:
                n += 1
            inside = v
    runs = np.empty((n, 3), np.int64)
    k = 0
    for i in range(h):
        j = 0
        while j < w:
            if mask[i, j] == value:
                start = j
                while j < w and mask[i, j] == value:
                    j += 1
                runs[k, 0], runs[k, 1], runs[k, 2] = i, start, j
                k += 1
            else:
                j += 1
    return runs


@njit(**_OPTS)
def _root(parent: np.ndarray, k: int) -> int:
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


@njit(**_OPTS)
def _components(runs: np.ndarray, h: int, slack: np.int64) -> tuple[np.ndarray, int]:
    """Component of each run ``(R,)``, numbered in raster order of first pixels, and their count.

    Runs of consecutive rows connect when their columns overlap (``slack`` 0: 4-connectivity)
    or overlap or touch at a corner (``slack`` 1: 8-connectivity).
    """
    n = runs.shape[0]
    parent = np.empty(n, np.int64)
    for k in range(n):
        parent[k] = k
    first = np.empty(h + 1, np.int64)  # runs of row i: first[i] .. first[i + 1]
    first[:] = 0
    for k in range(n):
        first[runs[k, 0] + 1] += 1
    for i in range(h):
        first[i + 1] += first[i]
    for i in range(1, h):
        p, q = first[i - 1], first[i]
        while p < first[i] and q < first[i + 1]:
            if runs[p, 1] < runs[q, 2] + slack and runs[q, 1] < runs[p, 2] + slack:
                a, b = _root(parent, p), _root(parent, q)
                if a != b:  # the earlier run stays the root
                    parent[a if a > b else b] = b if a > b else a
            if runs[p, 2] < runs[q, 2]:
                p += 1
            elif runs[q, 2] < runs[p, 2]:
                q += 1
            else:
                p += 1
                q += 1
    comp = np.empty(n, np.int64)
    count = 0
    for k in range(n):
        r = _root(parent, k)
        if r == k:
            comp[k] = count
            count += 1
        else:
            comp[k] = comp[r]
    return comp, count


@njit(**_OPTS)
def clean_box(box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest 4-connected component of ``box`` (the first in raster order on ties), holes filled.

    Returns the filled component cropped to its bounding box, and ``(9,)`` int64 figures:
    ``top, bottom, left, right`` of that box in ``box`` (stops exclusive), the number of
    components, the pixels of the kept one and of all, the number of holes (8-connected
    background regions that do not reach the crop's edge) and their pixels.
    """
    runs = _row_runs(box, np.int64(1))
    comp, n_comp = _components(runs, box.shape[0], np.int64(0))
    sizes = np.empty(n_comp, np.int64)
    sizes[:] = 0
    for k in range(runs.shape[0]):
        sizes[comp[k]] += runs[k, 2] - runs[k, 1]
    best, total = 0, 0
    for c in range(n_comp):
        total += sizes[c]
        if sizes[c] > sizes[best]:
            best = c
    top, bottom, left, right = box.shape[0], 0, box.shape[1], 0
    for k in range(runs.shape[0]):
        if comp[k] == best:
            row, lo, hi = runs[k, 0], runs[k, 1], runs[k, 2]
            top = row if row < top else top
            bottom = row + 1 if row + 1 > bottom else bottom
            left = lo if lo < left else left
            right = hi if hi > right else right
    inner = np.empty((bottom - top, right - left), np.bool_)
    inner[:] = False
    for k in range(runs.shape[0]):
        if comp[k] == best:
            for j in range(runs[k, 1], runs[k, 2]):
                inner[runs[k, 0] - top, j - left] = True
    h, w = inner.shape
    gaps = _row_runs(inner, np.int64(0))
    gap_comp, n_gap = _components(gaps, h, np.int64(1))
    outside = np.empty(n_gap, np.bool_)
    outside[:] = False
    for k in range(gaps.shape[0]):
        if gaps[k, 0] == 0 or gaps[k, 0] == h - 1 or gaps[k, 1] == 0 or gaps[k, 2] == w:
            outside[gap_comp[k]] = True
    n_holes = 0
    for c in range(n_gap):
        n_holes += not outside[c]
    hole_px = 0
    for k in range(gaps.shape[0]):
        if not outside[gap_comp[k]]:
            for j in range(gaps[k, 1], gaps[k, 2]):
                inner[gaps[k, 0], j] = True
            hole_px += gaps[k, 2] - gaps[k, 1]
    figures = np.empty(9, np.int64)
    figures[0], figures[1], figures[2], figures[3] = top, bottom, left, right
    figures[4], figures[5], figures[6] = n_comp, sizes[best], total
    figures[7], figures[8] = n_holes, hole_px
    return inner, figures
