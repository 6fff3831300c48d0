"""Closure margin and exact positive areas of linearly interpolated margins (`_grid_kernels`).

``margin`` is the continuous closure margin of two contacts (``>= 0`` iff force closure);
``_triangle``, ``square`` and ``segment`` integrate the positive part of a margin interpolated
linearly over a triangle, a square cell (mean of both diagonal splits) and a segment.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["closes", "margin", "margin_sign", "segment", "square"]


@njit(cache=True)
def closes(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu):
    # Same operations, in the same order, as planargrasp.grasp.closure.force_closure.
    dx = p2x - p1x
    dy = p2y - p1y
    normal1 = n1x * dx + n1y * dy
    tangent1 = abs(n1y * dx - n1x * dy)
    normal2 = -(n2x * dx + n2y * dy)
    tangent2 = abs(n2y * dx - n2x * dy)
    return (mu * normal1 >= tangent1) & (mu * normal2 >= tangent2) & (normal1 > 0) & (normal2 > 0)


@njit(cache=True)
def _one(flag):
    return 1.0 if flag else 0.0


@njit(cache=True)
def _unscaled(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu):
    """The closure margin before its division by the contact distance, and ``d = p2 - p1``."""
    dx = p2x - p1x
    dy = p2y - p1y
    if mu > 1.0:
        a = (n1x * dx + n1y * dy) - abs(n1y * dx - n1x * dy) / mu
        b = (-(n2x * dx + n2y * dy)) - abs(n2y * dx - n2x * dy) / mu
    else:
        a = mu * (n1x * dx + n1y * dy) - abs(n1y * dx - n1x * dy)
        b = mu * (-(n2x * dx + n2y * dy)) - abs(n2y * dx - n2x * dy)
    return (a if a < b else b), dx, dy


@njit(cache=True)
def margin(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu):
    """Scale-free closure margin; -1 (its tangential limit) for coincident contacts, NaN for
    missing ones (a miss makes every coordinate NaN). For ``mu > 1`` it is divided by ``mu``
    (``normal - tangent / mu``): the same sign and zero crossings, and finite for any finite
    ``mu`` (``mu = 1e300`` is a half-plane cone, not an overflow)."""
    lo, dx, dy = _unscaled(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu)
    length = np.sqrt(dx * dx + dy * dy)
    limit = -1.0 if mu <= 1.0 else -1.0 / mu
    return lo / length if length > 0.0 else (limit if length == 0.0 else np.nan)


@njit(cache=True)
def margin_sign(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu):
    """A value with the sign of `margin` (``>= 0``, ``< 0`` or NaN alike), without its square
    root and division: the unscaled margin, the tangential limit for coincident contacts."""
    lo, dx, dy = _unscaled(p1x, p1y, n1x, n1y, p2x, p2y, n2x, n2y, mu)
    return -1.0 if dx * dx + dy * dy == 0.0 else lo


@njit(cache=True)
def _triangle(a, b, c):
    """Area fraction of a triangle where the linear interpolant of its vertex values is >= 0."""
    pa = a >= 0.0
    pb = b >= 0.0
    pc = c >= 0.0
    n = (1 if pa else 0) + (1 if pb else 0) + (1 if pc else 0)
    if n == 3:
        return 1.0
    if n == 0:
        return 0.0
    if n == 1:
        if pa:
            return a * a / ((a - b) * (a - c))
        if pb:
            return b * b / ((b - a) * (b - c))
        return c * c / ((c - a) * (c - b))
    if not pa:
        return 1.0 - a * a / ((a - b) * (a - c))
    if not pb:
        return 1.0 - b * b / ((b - a) * (b - c))
    return 1.0 - c * c / ((c - a) * (c - b))


@njit(cache=True)
def square(m00, m10, m01, m11):
    """Positive area fraction of a cell from its corner margins (NaN: mean corner indicator)."""
    if not (np.isfinite(m00) and np.isfinite(m10) and np.isfinite(m01) and np.isfinite(m11)):
        return 0.25 * (_one(m00 >= 0) + _one(m10 >= 0) + _one(m01 >= 0) + _one(m11 >= 0))
    if m00 >= 0.0 and m10 >= 0.0 and m01 >= 0.0 and m11 >= 0.0:
        return 1.0
    if m00 < 0.0 and m10 < 0.0 and m01 < 0.0 and m11 < 0.0:
        return 0.0
    return 0.25 * (
        _triangle(m00, m10, m11)
        + _triangle(m00, m01, m11)
        + _triangle(m00, m10, m01)
        + _triangle(m10, m01, m11)
    )


@njit(cache=True)
def segment(m0, m1):
    """Positive length fraction of a segment from its end margins (linear interpolation)."""
    if not (np.isfinite(m0) and np.isfinite(m1)):
        return 0.5 * (_one(m0 >= 0.0) + _one(m1 >= 0.0))
    if m0 >= 0.0 and m1 >= 0.0:
        return 1.0
    if m0 < 0.0 and m1 < 0.0:
        return 0.0
    if m0 >= 0.0:
        return m0 / (m0 - m1)
    return m1 / (m1 - m0)
