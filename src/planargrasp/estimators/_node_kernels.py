"""Numba kernels of the grid contacts: the subdivision plan and the node contacts.

The Python side, and what the constants mean, is `planargrasp.estimators._grid_nodes`
(`grid_contacts`); the multi-center kernels (`_multi_kernels`) call these directly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "JUMP_SPLIT",
    "MAX_SPLIT",
    "TANGENT_BRACKETS",
    "TURN",
    "TURNING_SAMPLES",
    "fill_nodes",
    "plan_nodes",
]

TURN = 3.0  # most turning of the contact normal across one sub-interval, in grid steps h
MAX_SPLIT = 64  # most sub-intervals per interval
JUMP_SPLIT = 16  # sub-intervals of an interval where the contacts may jump
TANGENT_BRACKETS = 8  # brackets per span when locating tangent rays
TURNING_SAMPLES = 8  # tangent samples per span for the turning profile


@njit(cache=True, error_model="numpy", nogil=True)
def plan_nodes(
    k, s, tangents, profile, samples, knot_spacing, parallel, turn, max_split, jump_split
):
    """Sub-intervals ``nsub`` (K,), jumps (K,), node rows ``start`` (K,), node count."""
    two_pi = 2.0 * np.pi
    n_profile = profile.size - 1
    total = profile[-1]
    at = np.empty(k, np.float64)
    at[:] = 0.0
    for i in range(k):
        if np.isfinite(s[i]):
            x = s[i] / knot_spacing * samples
            q = np.int64(x)
            q = q if q < n_profile - 1 else n_profile - 1
            at[i] = profile[q] + (x - q) * (profile[q + 1] - profile[q])
    nsub = np.empty(k, np.int64)
    nsub[:] = 1
    jump = np.empty(k, np.bool_)
    jump[:] = False
    for i in range(k):
        i1 = i + 1 if i + 1 < k else 0
        hit0 = np.isfinite(s[i])
        hit1 = np.isfinite(s[i1])
        if hit0 and hit1:
            # Absolute turning of the tangent from contact i to contact i + 1, forward along s.
            turning = at[i1] - at[i] + (total if s[i1] < s[i] else 0.0)
            q = np.int64(np.ceil(turning * k / (two_pi * turn)))
            q = q if q > 1 else 1
            nsub[i] = q if q < max_split else max_split
        elif hit0 != hit1:
            jump[i] = True
    for t in range(tangents.size):
        x = tangents[t] * k / two_pi
        for guard in (-1e-9, 0.0, 1e-9):
            jump[np.int64(np.floor(x + guard)) % k] = True
    for i in range(k):
        if jump[i]:
            nsub[i] = jump_split if jump_split > nsub[i] else nsub[i]
    if parallel:
        half = k // 2
        for i in range(half):
            both = nsub[i + half] if nsub[i + half] > nsub[i] else nsub[i]
            nsub[i] = both
            nsub[i + half] = both
    start = np.empty(k, np.int64)
    start[:] = -1
    n_nodes = 0
    n_inner = 0
    for i in range(k):
        if nsub[i] > 1:
            start[i] = n_nodes
            n_nodes += nsub[i] + 1
            n_inner += nsub[i] - 1
    return nsub, jump, start, n_nodes


@njit(cache=True)
def _ray_offset(polys, n, knot_spacing, s, cx, cy, ux, uy):
    """``g = (P(s) - c) x u`` (positive before the ray) and ``dg/ds``."""
    v = s / knot_spacing
    f = np.floor(v)
    i = np.int64(f) % n
    t = v - f
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    return (x - cx) * uy - (y - cy) * ux, (dx * uy - dy * ux) / knot_spacing


@njit(cache=True, error_model="numpy", nogil=True)
def fill_nodes(polys, period, cx, cy, point, normal, s, nsub, jump, start, n_nodes):
    """Node contacts (T, 2), and the node rows a ray must still be traced for.

    Both ends of an interval are its grid contacts. Inside an interval without a jump the
    contact moves along the curve from ``s_i`` to ``s_i+1`` (forward), crossing each ray once:
    the node is the root of ``(P(s) - x0) x u(theta)`` on that arc (safeguarded Newton),
    far cheaper than a ray trace. Nodes of jump intervals are left to the ray trace
    (`planargrasp.grasp.contacts.contacts_from_rays`).
    """
    k = point.shape[0]
    n = polys.shape[0]
    knot_spacing = period / n
    h = 2.0 * np.pi / k
    node_point = np.empty((n_nodes, 2), np.float64)
    node_point[:] = np.nan
    node_normal = np.empty((n_nodes, 2), np.float64)
    node_normal[:] = np.nan
    pending = np.empty(n_nodes, np.bool_)
    pending[:] = False
    for i in range(k):
        r = start[i]
        if r < 0:
            continue
        m = nsub[i]
        i1 = i + 1 if i + 1 < k else 0
        for c in range(2):
            node_point[r, c] = point[i, c]
            node_normal[r, c] = normal[i, c]
            node_point[r + m, c] = point[i1, c]
            node_normal[r + m, c] = normal[i1, c]
        if jump[i] or not (np.isfinite(s[i]) and np.isfinite(s[i1])):
            for a in range(1, m):
                pending[r + a] = True
            continue
        lo0 = s[i]
        hi0 = s[i1] if s[i1] >= s[i] else s[i1] + period
        ax, ay = point[i, 0] - cx, point[i, 1] - cy
        bx, by = point[i1, 0] - cx, point[i1, 1] - cy
        step_c, step_s = np.cos(h / m), np.sin(h / m)
        ux, uy = np.cos(h * i), np.sin(h * i)
        for a in range(1, m):
            ux, uy = ux * step_c - uy * step_s, ux * step_s + uy * step_c  # theta_i + a h / m
            lo, hi = lo0, hi0
            glo = ax * uy - ay * ux
            ghi = bx * uy - by * ux
            if not (glo > 0.0 and ghi < 0.0):
                pending[r + a] = True
                continue
            # Newton from the secant point, kept inside the bracket (bisection otherwise).
            x = lo + (hi - lo) * glo / (glo - ghi)
            tol = 1e-13 * (knot_spacing + abs(x))
            for _ in range(60):
                g, dg = _ray_offset(polys, n, knot_spacing, x, cx, cy, ux, uy)
                if g > 0.0:
                    lo = x
                elif g < 0.0:
                    hi = x
                else:
                    break
                new = x - g / dg if dg != 0.0 else 0.5 * (lo + hi)
                if not (lo <= new <= hi):
                    new = 0.5 * (lo + hi)
                done = abs(new - x) <= tol or hi - lo <= tol
                x = new
                if done:
                    break
            v = x / knot_spacing
            f = np.floor(v)
            span = np.int64(f) % n
            t = v - f
            px = polys[span, 0, 0] + t * (
                polys[span, 1, 0] + t * (polys[span, 2, 0] + t * polys[span, 3, 0])
            )
            py = polys[span, 0, 1] + t * (
                polys[span, 1, 1] + t * (polys[span, 2, 1] + t * polys[span, 3, 1])
            )
            dx = polys[span, 1, 0] + t * (2.0 * polys[span, 2, 0] + 3.0 * t * polys[span, 3, 0])
            dy = polys[span, 1, 1] + t * (2.0 * polys[span, 2, 1] + 3.0 * t * polys[span, 3, 1])
            norm = np.sqrt(dx * dx + dy * dy)
            node_point[r + a, 0] = px
            node_point[r + a, 1] = py
            node_normal[r + a, 0] = -dy / norm
            node_normal[r + a, 1] = dx / norm
    return node_point, node_normal, pending
