"""Numba kernels of the spline fit: normal equations, cyclic-banded solve, closest-point Newton.

Each kernel is one pass over its arrays, single-threaded (``nogil``, no BLAS), so the fit's speed
depends neither on BLAS threads nor on other processes competing for them. They compute the same
formulas as the NumPy reference (`tests/test_fit_kernels.py` checks them against it): the
uniform cubic B-spline weights, ``bands[d, j] = (A^T A)[j, (j + d) % n]``, and Newton steps
on ``|B(u) - p|^2`` in the power form of each span.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["distances", "normal_equations", "power_form", "project", "solve_cyclic"]

_OPTS = {"cache": True, "nogil": True, "error_model": "numpy"}


@njit(**_OPTS)
def normal_equations(x: np.ndarray, pts: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Bands ``(4, n)`` and right-hand side ``(n, 2)`` of ``A^T A a = A^T P``, ``x`` in knots."""
    bands = np.empty((4, n), np.float64)
    bands[:] = 0.0
    rhs = np.empty((n, 2), np.float64)
    rhs[:] = 0.0
    w = np.empty(4, np.float64)
    for p in range(x.shape[0]):
        i = np.int64(x[p])
        i = i if i < n - 1 else n - 1
        t = x[p] - i
        s = 1.0 - t
        t2 = t * t
        t3 = t2 * t
        w[0] = s * s * s / 6
        w[1] = (3 * t3 - 6 * t2 + 4) / 6
        w[2] = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6
        w[3] = t3 / 6
        for a in range(4):
            col = (i + a) % n
            rhs[col, 0] += w[a] * pts[p, 0]
            rhs[col, 1] += w[a] * pts[p, 1]
            for d in range(4 - a):
                bands[d, col] += w[a] * w[a + d]
    return bands, rhs


@njit(**_OPTS)
def _entry(bands: np.ndarray, r: int, c: int) -> float:
    """``M[r, c]`` of the symmetric cyclic-banded matrix with bands ``(4, n)``."""
    n = bands.shape[1]
    ahead = (c - r) % n
    if ahead <= 3:
        return bands[ahead, r]
    if n - ahead <= 3:
        return bands[n - ahead, c]
    return 0.0


@njit(**_OPTS)
def solve_cyclic(bands: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, bool]:
    """Solve the SPD cyclic-banded system ``M a = rhs`` (``n >= 7``); ``ok`` False if singular.

    The first ``m = n - 3`` unknowns form a banded SPD block (bandwidth 3), factored in place by
    Cholesky (``L L^T``); the last three (every wrap-around coupling involves them) follow from
    their 3 x 3 Schur complement, also by Cholesky.
    """
    n = bands.shape[1]
    m = n - 3
    coef = np.empty((n, 2), np.float64)
    coef[:] = 0.0  # what a singular system returns
    # lo[k, j] = L[j + k, j] of the banded block, k = 0..3.
    lo = np.empty((4, m), np.float64)
    lo[:] = 0.0
    for j in range(m):
        diag = bands[0, j]
        for k in range(1, 4):
            if j - k >= 0:
                diag -= lo[k, j - k] * lo[k, j - k]
        if not diag > 0:
            return coef, False
        ljj = np.sqrt(diag)
        lo[0, j] = ljj
        for k in range(1, 4):
            if j + k >= m:
                break
            v = bands[k, j]
            # subtract sum over l < j of L[j+k, l] L[j, l]
            for q in range(1, 4 - k):
                if j - q >= 0:
                    v -= lo[k + q, j - q] * lo[q, j - q]
            lo[k, j] = v / ljj
    # Right-hand sides: the 3 border columns M[:m, m:] and the 2 data columns.
    y = np.empty((m, 5), np.float64)
    for j in range(m):
        for c in range(3):
            y[j, c] = _entry(bands, j, m + c)
        y[j, 3] = rhs[j, 0]
        y[j, 4] = rhs[j, 1]
    border = y[:, :3].copy()
    for j in range(m):  # forward: L y = b
        for k in range(1, 4):
            if j - k >= 0:
                for c in range(5):
                    y[j, c] -= lo[k, j - k] * y[j - k, c]
        for c in range(5):
            y[j, c] /= lo[0, j]
    for j in range(m - 1, -1, -1):  # backward: L^T y = y
        for k in range(1, 4):
            if j + k < m:
                for c in range(5):
                    y[j, c] -= lo[k, j] * y[j + k, c]
        for c in range(5):
            y[j, c] /= lo[0, j]
    schur = np.empty((3, 3), np.float64)
    b = np.empty((3, 2), np.float64)
    for r in range(3):
        for c in range(3):
            v = _entry(bands, m + r, m + c)
            for j in range(m):
                v -= border[j, r] * y[j, c]
            schur[r, c] = v
        for k in range(2):
            v = rhs[m + r, k]
            for j in range(m):
                v -= border[j, r] * y[j, 3 + k]
            b[r, k] = v
    # 3 x 3 Cholesky of the (SPD) Schur complement, then the two solves.
    ls = np.empty((3, 3), np.float64)
    ls[:] = 0.0
    for j in range(3):
        diag = schur[j, j]
        for q in range(j):
            diag -= ls[j, q] * ls[j, q]
        if not diag > 0:
            return coef, False
        ls[j, j] = np.sqrt(diag)
        for r in range(j + 1, 3):
            v = schur[r, j]
            for q in range(j):
                v -= ls[r, q] * ls[j, q]
            ls[r, j] = v / ls[j, j]
    for k in range(2):
        for r in range(3):
            v = b[r, k]
            for q in range(r):
                v -= ls[r, q] * b[q, k]
            b[r, k] = v / ls[r, r]
        for r in range(2, -1, -1):
            v = b[r, k]
            for q in range(r + 1, 3):
                v -= ls[q, r] * b[q, k]
            b[r, k] = v / ls[r, r]
    for j in range(m):
        for k in range(2):
            coef[j, k] = y[j, 3 + k] - (y[j, 0] * b[0, k] + y[j, 1] * b[1, k] + y[j, 2] * b[2, k])
    for r in range(3):
        coef[m + r, 0] = b[r, 0]
        coef[m + r, 1] = b[r, 1]
    return coef, True


@njit(**_OPTS)
def project(
    polys: np.ndarray, pts: np.ndarray, u: np.ndarray, period: float, steps: int
) -> np.ndarray:
    """``steps`` Newton steps per point toward its closest curve point; parameters mod period.

    ``polys`` is the spline's power form ``(n, 4, 2)``; each step is clipped to one knot
    spacing and skipped where the second derivative of the squared distance is not positive.
    The loop over points is inside the loop over steps, so that the points' independent steps
    overlap in the processor (each step of one point waits for the previous one).
    """
    n = polys.shape[0]
    h = period / n
    hh = h * h
    out = u.copy()
    for _ in range(steps):
        for p in range(out.shape[0]):
            up = out[p]
            x = (up if 0.0 <= up < period else up % period) / h
            i = np.int64(x)
            i = i if i < n - 1 else n - 1
            t = x - i
            c00, c01, c10, c11 = polys[i, 0, 0], polys[i, 0, 1], polys[i, 1, 0], polys[i, 1, 1]
            c20, c21, c30, c31 = polys[i, 2, 0], polys[i, 2, 1], polys[i, 3, 0], polys[i, 3, 1]
            rx = c00 + t * (c10 + t * (c20 + t * c30)) - pts[p, 0]
            ry = c01 + t * (c11 + t * (c21 + t * c31)) - pts[p, 1]
            d1x = (c10 + t * (2 * c20 + 3 * t * c30)) / h
            d1y = (c11 + t * (2 * c21 + 3 * t * c31)) / h
            d2x = (2 * c20 + 6 * t * c30) / hh
            d2y = (2 * c21 + 6 * t * c31) / hh
            g = rx * d1x + ry * d1y
            hess = (d1x * d1x + d1y * d1y) + (rx * d2x + ry * d2y)
            step = g / hess if hess > 0 else 0.0
            step = -h if -h > step else step
            out[p] = up - (h if h < step else step)
    for p in range(out.shape[0]):
        if not 0.0 <= out[p] < period:
            out[p] = out[p] % period
    return out


@njit(**_OPTS)
def power_form(coef: np.ndarray) -> np.ndarray:
    """Power-form span polynomials ``(n, 4, 2)`` of control points ``(n, 2)``.

    The same as ``ClosedBSpline.polys``: ``P_i(t) = [1 t t^2 t^3] M c[i:i+4]`` (indices mod n).
    """
    n = coef.shape[0]
    out = np.empty((n, 4, 2), np.float64)
    for i in range(n):
        i1, i2, i3 = (i + 1) % n, (i + 2) % n, (i + 3) % n
        for d in range(2):
            a0, a1, a2, a3 = coef[i, d], coef[i1, d], coef[i2, d], coef[i3, d]
            out[i, 0, d] = (a0 + 4.0 * a1 + a2) / 6.0
            out[i, 1, d] = (-3.0 * a0 + 3.0 * a2) / 6.0
            out[i, 2, d] = (3.0 * a0 - 6.0 * a1 + 3.0 * a2) / 6.0
            out[i, 3, d] = (-a0 + 3.0 * a1 - 3.0 * a2 + a3) / 6.0
    return out


@njit(**_OPTS)
def distances(polys: np.ndarray, pts: np.ndarray, u: np.ndarray, period: float) -> np.ndarray:
    """Distance ``(N,)`` from each point to the curve point at its parameter ``u`` (mod period)."""
    n = polys.shape[0]
    h = period / n
    out = np.empty(u.shape[0], np.float64)
    for p in range(u.shape[0]):
        x = (u[p] % period) / h
        i = np.int64(x)
        i = i if i < n - 1 else n - 1
        t = x - i
        dx = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
        dy = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
        out[p] = np.hypot(dx - pts[p, 0], dy - pts[p, 1])
    return out
