"""Grid contacts of one shape and the subdivision of the direction intervals (for `grid`).

For the directions ``theta_k = 2 pi k / K`` of a grid and an approach center the estimator needs
the exact contacts at every ``theta_k`` and, inside the intervals ``[theta_i, theta_i+1]`` where
the closure margin can vary fast, at ``S_i`` sub-intervals' end points ("nodes"):

* where the contacts jump: the outermost hit switches branch only at a ray tangent to the curve
  (found exactly: sign changes of ``(P - x0) x P'`` on each span, bisected), and a finger starts
  to miss only there too (also checked on the grid): ``S_i = JUMP_SPLIT``;
* where the contact normal turns fast: ``S_i = ceil(turning / (TURN h))`` (at most
  ``MAX_SPLIT``), ``turning`` being the total absolute turning of the curve's tangent between the
  two grid contacts (from a per-shape cumulative turning profile). Each sub-interval then turns
  the normal by at most ``TURN`` grid steps, so the margin is close to linear on it.

Several resolutions are prepared together (the map and its coarser check): the finest grid is
traced, a coarser one that divides it reuses every other contact, and the nodes of all of them are
traced in one call.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from planargrasp.estimators._profiles import tangency_angles, turning_profile
from planargrasp.grasp.contacts import Contacts, contacts_from_rays
from planargrasp.shape.spline import ClosedBSpline

__all__ = [
    "GridContacts",
    "grid_contacts",
    "shape_profile",
    "stacked",
    "tangency_angles",
    "turning_profile",
]

TURN = 3.0  # most turning of the contact normal across one sub-interval, in grid steps h
MAX_SPLIT = 64  # most sub-intervals per interval
JUMP_SPLIT = 16  # sub-intervals of an interval where the contacts may jump
_TANGENT_BRACKETS = 8  # brackets per span when locating tangent rays
_TURNING_SAMPLES = 8  # tangent samples per span for the turning profile
_THREADED_RAYS = 20_000  # rays per call from which contacts are traced on Numba's threads


@dataclass(frozen=True, eq=False)
class GridContacts:
    """Contacts of one shape on ``K`` directions, with the nodes of the refined intervals.

    Attributes
    ----------
    point, normal : (K, 2) contacts at ``theta_k`` (unit inward normals), NaN on a miss.
    nsub : (K,) int, sub-intervals ``S_i >= 1`` of ``[theta_i, theta_i+1]``.
    start : (K,) int, row of the first of the ``S_i + 1`` nodes ``theta_i + a h / S_i`` in
        ``node_point``, -1 where ``S_i == 1``.
    node_point, node_normal : (T, 2) contacts at the nodes.
    """

    point: np.ndarray
    normal: np.ndarray
    nsub: np.ndarray
    start: np.ndarray
    node_point: np.ndarray
    node_normal: np.ndarray


def _trace(spline: ClosedBSpline, center: np.ndarray, theta: np.ndarray) -> Contacts:
    """`contacts_from_rays`, on one Numba thread for small batches.

    A parallel launch for a few hundred rays costs more than it saves, and when another process
    holds a core it waits for a scheduler time slice: 8 ms instead of 0.12 ms for 360 rays on
    the 2-core development machine. The thread count is restored afterwards.
    """
    if theta.size >= _THREADED_RAYS:
        return contacts_from_rays(spline, center, theta)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return contacts_from_rays(spline, center, theta)
    finally:
        numba.set_num_threads(threads)


def _unit(normal: np.ndarray) -> np.ndarray:
    # Normalized exactly as force_closure does, so the decisions are bit-identical.
    with np.errstate(invalid="ignore", divide="ignore"):
        return normal / np.linalg.norm(normal, axis=-1, keepdims=True)


@njit(cache=True, error_model="numpy", nogil=True)
def _plan(k, s, tangents, profile, samples, knot_spacing, parallel, turn, max_split, jump_split):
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


@njit(cache=True, inline="always")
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
def _fill(polys, period, cx, cy, point, normal, s, nsub, jump, start, n_nodes):
    """Node contacts (T, 2), and the node rows a ray must still be traced for.

    Both ends of an interval are its grid contacts. Inside an interval without a jump the
    contact moves along the curve from ``s_i`` to ``s_i+1`` (forward), crossing each ray once:
    the node is the root of ``(P(s) - x0) x u(theta)`` on that arc (safeguarded Newton),
    far cheaper than a ray trace. Nodes of jump intervals are left to `contacts_from_rays`.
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


_PROFILES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def shape_profile(spline: ClosedBSpline) -> np.ndarray:
    """The `turning_profile` `grid_contacts` uses (it depends on the shape only).

    Kept (read-only) while the spline lives: the planner asks for it at every step.
    """
    profile = _PROFILES.get(spline)
    if profile is None:
        profile = turning_profile(spline.polys, _TURNING_SAMPLES)
        profile.flags.writeable = False
        _PROFILES[spline] = profile
    return profile


def grid_contacts(
    spline: ClosedBSpline,
    center: np.ndarray,
    resolutions: tuple[int, ...],
    parallel: bool,
    profile: np.ndarray | None = None,
) -> list[GridContacts]:
    """`GridContacts` of one shape for each resolution (finest traced, divisors reused).

    Parameters
    ----------
    spline : the shape.
    center : (2,) approach center.
    resolutions : numbers of directions ``K`` (even for a parallel jaw).
    parallel : give antipodal intervals the same nodes (parallel-jaw maps).
    profile : the shape's `turning_profile` (``_TURNING_SAMPLES`` per span), if known.
    """
    finest = max(resolutions)
    theta = (2 * np.pi / finest) * np.arange(finest)
    hit = _trace(spline, center, theta)
    traced = {finest: (hit.point, _unit(hit.normal), hit.s)}
    tangents = tangency_angles(spline.polys, center[0], center[1], _TANGENT_BRACKETS)
    if profile is None:
        profile = shape_profile(spline)
    out, pending_rows, pending_angles = [], [], []
    for k in resolutions:
        if k not in traced:
            if finest % k == 0:
                step = finest // k
                traced[k] = tuple(np.ascontiguousarray(a[::step]) for a in traced[finest])
            else:
                more = _trace(spline, center, (2 * np.pi / k) * np.arange(k))
                traced[k] = (more.point, _unit(more.normal), more.s)
        point, normal, s = traced[k]
        nsub, jump, start, n_nodes = _plan(
            k,
            s,
            tangents,
            profile,
            _TURNING_SAMPLES,
            spline.knot_spacing,
            parallel,
            TURN,
            MAX_SPLIT,
            JUMP_SPLIT,
        )
        node_point, node_normal, pending = _fill(
            spline.polys,
            spline.period,
            center[0],
            center[1],
            point,
            normal,
            s,
            nsub,
            jump,
            start,
            n_nodes,
        )
        rows = np.flatnonzero(pending)
        if rows.size:  # node angles: theta_i + a h / S_i for the row r = start[i] + a
            refined = np.flatnonzero(start >= 0)  # their node rows ascend with i
            owner = refined[np.searchsorted(start[refined], rows, "right") - 1]
            a = rows - start[owner]
            pending_angles.append((2 * np.pi / k) * (owner + a / nsub[owner]))
            pending_rows.append((len(out), rows))
        out.append(GridContacts(point, normal, nsub, start, node_point, node_normal))
    if pending_rows:
        # The contact normals are unit to rounding already (normalizing tangents).
        hit = _trace(spline, center, np.concatenate(pending_angles))
        used = 0
        for index, rows in pending_rows:
            out[index].node_point[rows] = hit.point[used : used + rows.size]
            out[index].node_normal[rows] = hit.normal[used : used + rows.size]
            used += rows.size
    return out


def stacked(parts: list[GridContacts]) -> tuple[np.ndarray, ...]:
    """The kernels' arrays for ``M`` shapes: ``pt, nr`` (M, K, 2), ``nsub, start`` (M, K) and
    ``qp, qn`` (T, 2), the node rows offset per shape."""
    sizes = np.array([p.node_point.shape[0] for p in parts])
    offsets = (np.cumsum(sizes) - sizes)[:, None]
    start = np.stack([p.start for p in parts])
    return (
        np.stack([p.point for p in parts]),
        np.stack([p.normal for p in parts]),
        np.stack([p.nsub for p in parts]),
        np.where(start >= 0, start + offsets, -1),
        np.ascontiguousarray(np.concatenate([p.node_point for p in parts])),
        np.ascontiguousarray(np.concatenate([p.node_normal for p in parts])),
    )
