"""Tangent directions and normal-turning profiles of a spline's spans (for `_grid_nodes`)."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["tangency_angles", "turning_profile"]


@njit(cache=True)
def _tangency(polys, i, t, cx, cy):
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    return (x - cx) * dy - (y - cy) * dx


@njit(cache=True, nogil=True)
def tangency_angles(polys: np.ndarray, cx: float, cy: float, samples: int) -> np.ndarray:
    """Directions (in [0, 2 pi)) of the rays from ``(cx, cy)`` tangent to the curve.

    The tangent points are the sign changes of ``g = (P - c) x P'`` (a quartic on each span),
    bracketed on ``samples`` sub-intervals per span and bisected to machine precision. The
    outermost hit of a ray can only jump (switch branch, or start missing) at such a direction.

    Parameters
    ----------
    polys : (n, 4, 2) power-form span polynomials.
    cx, cy : the rays' common origin.
    samples : sub-intervals per span.
    """
    n = polys.shape[0]
    out = np.empty(n * samples, np.float64)
    count = 0
    two_pi = 2.0 * np.pi
    for i in range(n):
        a = 0.0
        ga = _tangency(polys, i, 0.0, cx, cy)
        for s in range(1, samples + 1):
            b = s / samples
            gb = _tangency(polys, i, b, cx, cy)
            root = -1.0
            if ga == 0.0:
                root = a
            elif (ga < 0.0) != (gb < 0.0) and gb != 0.0:
                lo, hi, glo = a, b, ga
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    gm = _tangency(polys, i, mid, cx, cy)
                    if (gm < 0.0) == (glo < 0.0):
                        lo, glo = mid, gm
                    else:
                        hi = mid
                root = 0.5 * (lo + hi)
            if root >= 0.0:
                t = root
                x = polys[i, 0, 0] + t * (
                    polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0])
                )
                y = polys[i, 0, 1] + t * (
                    polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1])
                )
                ang = np.arctan2(y - cy, x - cx)
                out[count] = ang if ang >= 0.0 else ang + two_pi
                count += 1
            a = b
            ga = gb
    return out[:count]


@njit(cache=True, nogil=True)
def turning_profile(polys: np.ndarray, samples: int) -> np.ndarray:
    """Cumulative absolute turning of the tangent along the curve, shape (n * samples + 1,).

    Entry ``q`` is the total ``|d angle|`` from the start to local parameter ``q / samples``
    (in span units), from tangent angles at ``samples`` points per span; the last entry is the
    total absolute turning of the closed curve (``2 pi`` for a convex one).
    """
    n = polys.shape[0]
    out = np.empty(n * samples + 1, np.float64)
    out[:] = 0.0
    prev = 0.0
    total = 0.0
    for q in range(n * samples + 1):
        i = (q // samples) % n
        t = (q % samples) / samples
        dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
        dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
        ang = np.arctan2(dy, dx)
        if q > 0:
            step = ang - prev
            step -= 2.0 * np.pi * np.floor((step + np.pi) / (2.0 * np.pi))
            total += abs(step)
        out[q] = total
        prev = ang
    return out
