"""Compiled passes over images and masks: code histograms and lookups, the separable blur.

:func:`code_counts` and :func:`lookup` read 8-bit coded images (palette or gray) through their
256 codes. :func:`blur_box` pads a boolean box with background and correlates it with a kernel
along axis 0, then along axis 1, keeping the part the kernel fully covers: what
``scipy.ndimage.correlate1d(..., mode="constant")`` along axis 0 then axis 1 and a crop give. Each
output value is computed with SciPy's operations in SciPy's order (for an odd-length symmetric
kernel the centre tap first, then each pair of mirrored taps summed before weighting; otherwise
the last tap first, then the others in order), so the result is bitwise SciPy's, with the loop
over the contiguous axis innermost.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["blur_box", "code_counts", "lookup"]

_OPTS = {"cache": True, "nogil": True, "error_model": "numpy"}


@njit(**_OPTS)
def code_counts(codes: np.ndarray) -> np.ndarray:
    """How often each value 0..255 occurs in a 2-D uint8 array, ``(256,)`` int64.

    Counted by runs of equal values (silhouettes are long runs), not one increment per pixel
    of a table entry that the next pixel increments again.
    """
    counts = np.zeros(256, np.int64)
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
    padded = np.zeros((rows, cols))
    for i in range(h):
        for j in range(w):
            if box[i, j]:
                padded[pad + i, pad + j] = 1.0
    n0, n1 = rows - reach, cols - reach
    first = np.empty((n0, cols))  # along axis 0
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
    second = np.empty((n0, n1))  # along axis 1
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
