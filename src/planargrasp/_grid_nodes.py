"""Grid contacts of one shape and the subdivision of the direction intervals (`planargrasp.grid`).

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

from dataclasses import dataclass

import numba
import numpy as np
from numba import njit

from planargrasp.contacts import Contacts, contacts_from_rays
from planargrasp.spline import ClosedBSpline

__all__ = [
    "GridContacts",
    "grid_contacts",
    "shape_profile",
    "stacked",
    "tangency_angles",
    "turning_profile",
]

TURN = 2.0  # most turning of the contact normal across one sub-interval, in grid steps h
MAX_SPLIT = 64  # most sub-intervals per interval
JUMP_SPLIT = 16  # sub-intervals of an interval where the contacts may jump
_TANGENT_BRACKETS = 8  # brackets per span when locating tangent rays
_TURNING_SAMPLES = 16  # tangent samples per span for the turning profile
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


@njit(cache=True, inline="always")
def _tangency(polys, i, t, cx, cy):
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    return (x - cx) * dy - (y - cy) * dx


@njit(cache=True)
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
    out = np.empty(n * samples)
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


@njit(cache=True)
def turning_profile(polys: np.ndarray, samples: int) -> np.ndarray:
    """Cumulative absolute turning of the tangent along the curve, shape (n * samples + 1,).

    Entry ``q`` is the total ``|d angle|`` from the start to local parameter ``q / samples``
    (in span units), from tangent angles at ``samples`` points per span; the last entry is the
    total absolute turning of the closed curve (``2 pi`` for a convex one).
    """
    n = polys.shape[0]
    out = np.zeros(n * samples + 1)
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


@njit(cache=True)
def _plan(k, s, tangents, profile, samples, knot_spacing, parallel, turn, max_split, jump_split):
    """Sub-intervals ``nsub`` (K,), node rows ``start`` (K,) and the inner node angles (T',)."""
    two_pi = 2.0 * np.pi
    n_profile = profile.size - 1
    total = profile[-1]
    at = np.zeros(k)
    for i in range(k):
        if np.isfinite(s[i]):
            x = s[i] / knot_spacing * samples
            q = min(int(x), n_profile - 1)
            at[i] = profile[q] + (x - q) * (profile[q + 1] - profile[q])
    nsub = np.ones(k, dtype=np.int64)
    for i in range(k):
        i1 = i + 1 if i + 1 < k else 0
        hit0 = np.isfinite(s[i])
        hit1 = np.isfinite(s[i1])
        if hit0 and hit1:
            # Absolute turning of the tangent from contact i to contact i + 1, forward along s.
            turning = at[i1] - at[i] + (total if s[i1] < s[i] else 0.0)
            nsub[i] = min(max(int(np.ceil(turning * k / (two_pi * turn))), 1), max_split)
        elif hit0 != hit1:
            nsub[i] = max(nsub[i], jump_split)
    for t in range(tangents.size):
        x = tangents[t] * k / two_pi
        for guard in (-1e-9, 0.0, 1e-9):
            i = int(np.floor(x + guard)) % k
            nsub[i] = max(nsub[i], jump_split)
    if parallel:
        half = k // 2
        for i in range(half):
            both = max(nsub[i], nsub[i + half])
            nsub[i] = both
            nsub[i + half] = both
    start = np.full(k, -1, dtype=np.int64)
    n_nodes = 0
    n_inner = 0
    for i in range(k):
        if nsub[i] > 1:
            start[i] = n_nodes
            n_nodes += nsub[i] + 1
            n_inner += nsub[i] - 1
    angles = np.empty(n_inner)
    q = 0
    h = two_pi / k
    for i in range(k):
        for a in range(1, nsub[i]):
            angles[q] = h * (i + a / nsub[i])
            q += 1
    return nsub, start, angles, n_nodes


@njit(cache=True)
def _fill(point, normal, nsub, start, n_nodes, inner_point, inner_normal, offset):
    """Node contacts (T, 2): grid contacts at both ends, the traced inner ones between."""
    k = point.shape[0]
    node_point = np.empty((n_nodes, 2))
    node_normal = np.empty((n_nodes, 2))
    q = offset
    for i in range(k):
        r = start[i]
        if r < 0:
            continue
        n = nsub[i]
        i1 = i + 1 if i + 1 < k else 0
        for c in range(2):
            node_point[r, c] = point[i, c]
            node_normal[r, c] = normal[i, c]
            node_point[r + n, c] = point[i1, c]
            node_normal[r + n, c] = normal[i1, c]
        for a in range(1, n):
            for c in range(2):
                node_point[r + a, c] = inner_point[q, c]
                node_normal[r + a, c] = inner_normal[q, c]
            q += 1
    return node_point, node_normal


def shape_profile(spline: ClosedBSpline) -> np.ndarray:
    """The `turning_profile` `grid_contacts` uses (it depends on the shape only)."""
    return turning_profile(spline.polys, _TURNING_SAMPLES)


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
    plans, angles = [], []
    for k in resolutions:
        if k not in traced:
            if finest % k == 0:
                step = finest // k
                traced[k] = tuple(a[::step] for a in traced[finest])
            else:
                more = _trace(spline, center, (2 * np.pi / k) * np.arange(k))
                traced[k] = (more.point, _unit(more.normal), more.s)
        plan = _plan(
            k, traced[k][2], tangents, profile, _TURNING_SAMPLES, spline.knot_spacing, parallel,
            TURN, MAX_SPLIT, JUMP_SPLIT,
        )  # fmt: skip
        plans.append(plan)
        angles.append(plan[2])
    angles = np.concatenate(angles)
    inner_point = inner_normal = np.empty((0, 2))
    if angles.size:
        # The contact normals are unit to rounding already (normalizing tangents).
        inner = _trace(spline, center, angles)
        inner_point, inner_normal = inner.point, inner.normal
    out, offset = [], 0
    for k, (nsub, start, inner_angles, n_nodes) in zip(resolutions, plans, strict=True):
        point, normal, _ = traced[k]
        node_point, node_normal = _fill(
            point, normal, nsub, start, n_nodes, inner_point, inner_normal, offset
        )
        offset += inner_angles.size
        out.append(GridContacts(point, normal, nsub, start, node_point, node_normal))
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
