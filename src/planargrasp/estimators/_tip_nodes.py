"""Grid contacts of fingertips of radius ``r >= 0`` and an opening range (for `grid`).

The fingertip version of `planargrasp.estimators._grid_nodes.grid_contacts`: at every grid
direction ``theta_k`` and at the nodes of the refined intervals, the first touch of the
fingertip (`planargrasp.grasp.contacts.contacts_from_rays` with ``radius=r``) gives the contact
on the object, its normal, the fingertip center ``x0 + lam u`` and ``lam``, its distance along
the ray (what the opening range and the jaw rule test).

The intervals refined are those of the point fingers (the normal's turning, ``TURN`` grid
steps per sub-interval) plus those where the first touch can jump:

* a ray tangent to the object dilated by ``r`` (its boundary is the offset curve
  ``P + r n_out``): the roots of ``(P - x0) x P' + r |P'|`` on each span (`offset_tangents`);
  for ``r = 0`` these are the point fingers' tangent rays;
* the corners of the dilated object, where the fingertip rests on two rims (a slot narrower
  than ``2 r``, a neck between two parts): there the contact jumps from one rim to the other
  without a tangent ray. Such an interval is found from its two grid contacts: the contact
  moves continuously along the curve, so the arc between them is close to their chord; an arc
  longer than ``ARC_RATIO`` times the chord (the skipped slot or neck) marks a jump, and so
  does a concave point of curvature radius below ``r / CUSP`` on that arc (the offset curve's
  cusp, which the fingertip cannot follow) (`arc_jumps`);
* a finger that starts to miss (a grid contact missing and its neighbour not).

Inside an interval without a jump the fingertip center moves continuously along the offset
curve from one grid contact to the next, crossing each node's ray once: the node is the root
of ``(Q(s) - x0) x u(theta)`` on that arc (`fill_tip_nodes`, a safeguarded Newton iteration
with ``dQ/ds = P' (1 + r kappa)``), far cheaper than a ray trace. The nodes of jump intervals,
of intervals where a span's curvature bound lets the offset curve loop back (``r kappa <= -1``,
a swallowtail: the ray could cross it three times) and any whose root is not bracketed are
traced with the fingertip. The grid directions themselves are found the same way between
every `coarse_step`-th one, traced.

The arc and cusp tests sample an interval only where the spline's rigorous bounds do not
decide them (`arc_jumps`: the Bezier control polygons bound the arc, `ClosedBSpline.span_bounds`
the curvature), with the flags of sampling every interval bit for bit.

Tolerance: the contacts and ``lam`` found along the curve are the traced first touches to
``1e-9`` in shape units (roots to ``1e-13`` in ``s``; docs/conventions.md, "Fingertips and
opening"; ``tests/test_fingertips_coarse.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planargrasp.estimators._grid_nodes import GridContacts, _unit, shape_profile
from planargrasp.estimators._node_kernels import (
    JUMP_SPLIT,
    MAX_SPLIT,
    TANGENT_BRACKETS,
    TURN,
    TURNING_SAMPLES,
    plan_nodes,
)
from planargrasp.grasp._fingertip_kernels import fingertip_hits
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.shape.spline import ClosedBSpline

__all__ = [
    "ARC_RATIO",
    "CUSP",
    "arc_jumps",
    "coarse_step",
    "offset_tangents",
    "tip_center_contacts",
    "tip_contacts",
]

ARC_RATIO = 1.05  # an interval whose contacts' arc exceeds this times their chord may jump
CUSP = 0.8  # ... as may one with a concave point of curvature radius below r / CUSP
COARSE = 6  # every COARSE-th grid direction traced, the others followed along the curve
_COARSE_FALLBACK = 4  # ... or every 4th where COARSE does not divide K (else all traced)
_ARC_PIECES = 8  # chords summed (and curvatures sampled) along the arc between two contacts


@njit(cache=True)
def coarse_step(k: int) -> int:
    """The step between the fully traced grid directions of `_grid_trace` (``r > 0``)."""
    if k % COARSE == 0:
        return COARSE
    if k % _COARSE_FALLBACK == 0:
        return _COARSE_FALLBACK
    return 1


@njit(cache=True)
def _offset_g(polys, i, t, cx, cy, r):
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    return (x - cx) * dy - (y - cy) * dx + r * np.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True)
def offset_tangents(polys: np.ndarray, cx: float, cy: float, r: float, samples: int) -> np.ndarray:
    """Directions (in [0, 2 pi)) of the rays from ``(cx, cy)`` tangent to the offset curve.

    The offset curve is ``Q = P + r n_out`` (``n_out`` the unit outward normal), whose tangent
    is that of ``P``: the ray through ``Q`` is tangent where ``g = (P - c) x P' + r |P'|``
    changes sign, bracketed on ``samples`` sub-intervals per span and bisected; the direction
    returned is that of ``Q - c``. ``r = 0``: the point fingers' tangent rays
    (`planargrasp.estimators._profiles.tangency_angles`).
    """
    n = polys.shape[0]
    out = np.empty(n * samples, np.float64)
    count = 0
    two_pi = 2.0 * np.pi
    for i in range(n):
        a = 0.0
        ga = _offset_g(polys, i, 0.0, cx, cy, r)
        for q in range(1, samples + 1):
            b = q / samples
            gb = _offset_g(polys, i, b, cx, cy, r)
            root = -1.0
            if ga == 0.0:
                root = a
            elif (ga < 0.0) != (gb < 0.0) and gb != 0.0:
                lo, hi, glo = a, b, ga
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    gm = _offset_g(polys, i, mid, cx, cy, r)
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
                dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
                dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
                speed = np.sqrt(dx * dx + dy * dy)
                if speed > 0.0:
                    x += r * dy / speed
                    y -= r * dx / speed
                ang = np.arctan2(y - cy, x - cx)
                out[count] = ang if ang >= 0.0 else ang + two_pi
                count += 1
            a = b
            ga = gb
    return out[:count]


@njit(cache=True)
def _sampled_jump(polys, n, spacing, period, s, point, i, i1, ratio, pieces, r):
    """The sampled test of `arc_jumps` on interval ``i`` (``i1`` the next grid direction)."""
    ds = s[i1] - s[i]
    if ds < 0.0:
        ds += period
    chord = np.hypot(point[i1, 0] - point[i, 0], point[i1, 1] - point[i, 1])
    px, py = point[i, 0], point[i, 1]
    arc = 0.0
    cusp = False
    for q in range(pieces + 1):
        v = (s[i] + ds * q / pieces) / spacing
        f = np.floor(v)
        span = np.int64(f) % n
        t = v - f
        c = polys[span]
        dx = c[1, 0] + t * (2.0 * c[2, 0] + 3.0 * t * c[3, 0])
        dy = c[1, 1] + t * (2.0 * c[2, 1] + 3.0 * t * c[3, 1])
        ddx = 2.0 * c[2, 0] + 6.0 * t * c[3, 0]
        ddy = 2.0 * c[2, 1] + 6.0 * t * c[3, 1]
        speed = np.sqrt(dx * dx + dy * dy)
        curvature = (dx * ddy - dy * ddx) / (speed * speed * speed)  # > 0 convex (CCW)
        cusp |= curvature * r <= -CUSP
        if q == 0:
            continue
        x = c[0, 0] + t * (c[1, 0] + t * (c[2, 0] + t * c[3, 0]))
        y = c[0, 1] + t * (c[1, 1] + t * (c[2, 1] + t * c[3, 1]))
        arc += np.hypot(x - px, y - py)
        px, py = x, y
    return cusp or arc > ratio * chord + 1e-12 * period


@njit(cache=True)
def _polygon_length(c, ta, tb):
    """The length of the cubic Bezier control polygon of span ``c`` (4, 2) on ``[ta, tb]``: at
    least the arc length there (the curve is the Bezier curve of these control points)."""
    dt = (tb - ta) / 3.0
    x0 = c[0, 0] + ta * (c[1, 0] + ta * (c[2, 0] + ta * c[3, 0]))
    y0 = c[0, 1] + ta * (c[1, 1] + ta * (c[2, 1] + ta * c[3, 1]))
    x3 = c[0, 0] + tb * (c[1, 0] + tb * (c[2, 0] + tb * c[3, 0]))
    y3 = c[0, 1] + tb * (c[1, 1] + tb * (c[2, 1] + tb * c[3, 1]))
    x1 = x0 + dt * (c[1, 0] + ta * (2.0 * c[2, 0] + 3.0 * ta * c[3, 0]))
    y1 = y0 + dt * (c[1, 1] + ta * (2.0 * c[2, 1] + 3.0 * ta * c[3, 1]))
    x2 = x3 - dt * (c[1, 0] + tb * (2.0 * c[2, 0] + 3.0 * tb * c[3, 0]))
    y2 = y3 - dt * (c[1, 1] + tb * (2.0 * c[2, 1] + 3.0 * tb * c[3, 1]))
    return np.hypot(x1 - x0, y1 - y0) + np.hypot(x2 - x1, y2 - y1) + np.hypot(x3 - x2, y3 - y2)


@njit(cache=True, nogil=True)
def arc_jumps(polys, bounds, period, s, point, ratio, pieces, r):
    """Intervals ``i`` where the fingertip contact may jump, shape (K,) bool: the forward arc
    ``s_i -> s_i+1`` between the two grid contacts is longer than ``ratio`` times their chord
    (summed over ``pieces`` chords), or it holds a concave point of curvature radius at most
    ``r / CUSP`` (where the offset curve has a cusp: the disc cannot follow the curve there).

    ``bounds``: the spline's `planargrasp.shape.spline.ClosedBSpline.span_bounds`. An interval
    is sampled only where a rigorous bound does not already decide both tests: its arc is at
    most the length of its cubic Bezier control polygons (one per span it crosses), and its
    curvature at least its spans' ``curvature_min``, both with a margin against rounding.
    An interval within both bounds could not be flagged by its samples either, so the result
    is that of sampling every interval, bit for bit (``tests/test_fingertips_arcjumps.py``).
    """
    k = s.size
    n = polys.shape[0]
    spacing = period / n
    out = np.zeros(k, np.bool_)
    for i in range(k):
        i1 = i + 1 if i + 1 < k else 0
        if not (np.isfinite(s[i]) and np.isfinite(s[i1])):
            continue
        ds = s[i1] - s[i]
        if ds < 0.0:
            ds += period
        # The samples' parameters run from v0 to v1 (the sampled test's own arithmetic).
        v0 = (s[i] + ds * 0 / pieces) / spacing
        v1 = (s[i] + ds * pieces / pieces) / spacing
        arc = 0.0
        curvature = 0.0
        size = 0.0
        j0 = np.int64(np.floor(v0))
        j1 = np.int64(np.floor(v1))
        for j in range(j0, j1 + 1):
            span = j % n
            ta = v0 - j if j == j0 else 0.0
            tb = v1 - j if j == j1 else 1.0
            arc += _polygon_length(polys[span], ta, tb)
            curvature = min(curvature, bounds[span, 0])
            size = max(size, bounds[span, 1])
        chord = np.hypot(point[i1, 0] - point[i, 0], point[i1, 1] - point[i, 1])
        margin = 1e-12 * (pieces + 4 * (j1 - j0) + 5) * size
        short = arc * (1.0 + 1e-9) + margin <= ratio * chord + 1e-12 * period
        if short and r * curvature * (1.0 + 1e-9) > -CUSP:
            continue
        out[i] = _sampled_jump(polys, n, spacing, period, s, point, i, i1, ratio, pieces, r)
    return out


@njit(cache=True)
def _offset_point(polys, n, spacing, s, r):
    """``P(s)``, its unit inward normal and ``Q(s) = P + r n_out`` at curve parameter ``s``."""
    v = s / spacing
    f = np.floor(v)
    i = np.int64(f) % n
    t = v - f
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    norm = np.sqrt(dx * dx + dy * dy)
    nx, ny = -dy / norm, dx / norm
    return x, y, nx, ny, x - r * nx, y - r * ny


@njit(cache=True, error_model="numpy")
def _offset_cross(polys, n, spacing, s, r, cx, cy, ux, uy):
    """``g = (Q(s) - c) x u`` (positive before the ray) and ``dg/ds``, with
    ``Q' = P' (1 + r kappa)`` (the offset curve's tangent; ``kappa`` the signed curvature)."""
    v = s / spacing
    f = np.floor(v)
    i = np.int64(f) % n
    t = v - f
    x = polys[i, 0, 0] + t * (polys[i, 1, 0] + t * (polys[i, 2, 0] + t * polys[i, 3, 0]))
    y = polys[i, 0, 1] + t * (polys[i, 1, 1] + t * (polys[i, 2, 1] + t * polys[i, 3, 1]))
    dx = polys[i, 1, 0] + t * (2.0 * polys[i, 2, 0] + 3.0 * t * polys[i, 3, 0])
    dy = polys[i, 1, 1] + t * (2.0 * polys[i, 2, 1] + 3.0 * t * polys[i, 3, 1])
    ddx = 2.0 * polys[i, 2, 0] + 6.0 * t * polys[i, 3, 0]
    ddy = 2.0 * polys[i, 2, 1] + 6.0 * t * polys[i, 3, 1]
    speed2 = dx * dx + dy * dy
    speed = np.sqrt(speed2)
    qx = x + r * dy / speed
    qy = y - r * dx / speed
    stretch = 1.0 + r * (dx * ddy - dy * ddx) / (speed2 * speed)
    return (qx - cx) * uy - (qy - cy) * ux, (dx * uy - dy * ux) * stretch / spacing


@njit(cache=True, error_model="numpy", nogil=True)
def fill_tip_nodes(
    polys, bounds, period, cx, cy, r, point, normal, tip, reach, s, nsub, jump, start, n
):
    """Node contacts, normals, fingertip centers, ``lam`` and curve parameters, and the rows
    left to trace.

    Parameters as `planargrasp.estimators._node_kernels.fill_nodes`, with the spline's
    `planargrasp.shape.spline.ClosedBSpline.span_bounds`, the grid's fingertip centers ``tip``
    (K, 2) and ``reach`` (K,) and the radius ``r``; ``n``: the node count.

    A node is followed along the offset curve only where its ray crosses the arc between the
    interval's two grid contacts once. The direction of ``Q - c`` turns one way along the
    arc unless ``Q`` turns back, where ``1 + r kappa < 0`` (a swallowtail of the offset
    curve, with three crossings) or at a tangent ray (a jump interval already): the nodes of
    an interval with a span of ``r curvature_min <= -1`` are left to the ray trace, so a root
    is never the crossing of an inner loop. Each root is a safeguarded Newton iteration
    (``dQ/ds = P' (1 + r kappa)``; a bisection step where Newton's leaves the bracket or
    does not halve the step before it), to ``1e-13`` in ``s``.
    """
    k = point.shape[0]
    n_spans = polys.shape[0]
    spacing = period / n_spans
    h = 2.0 * np.pi / k
    node_point = np.full((n, 2), np.nan)
    node_normal = np.full((n, 2), np.nan)
    node_tip = np.full((n, 2), np.nan)
    node_reach = np.full(n, np.nan)
    node_s = np.full(n, np.nan)
    pending = np.zeros(n, np.bool_)
    for i in range(k):
        row = start[i]
        if row < 0:
            continue
        m = nsub[i]
        i1 = i + 1 if i + 1 < k else 0
        for a, g in ((0, i), (m, i1)):
            for c in range(2):
                node_point[row + a, c] = point[g, c]
                node_normal[row + a, c] = normal[g, c]
                node_tip[row + a, c] = tip[g, c]
            node_reach[row + a] = reach[g]
            node_s[row + a] = s[g]
        if jump[i] or not (np.isfinite(s[i]) and np.isfinite(s[i1])):
            for a in range(1, m):
                pending[row + a] = True
            continue
        lo0 = s[i]
        hi0 = s[i1] if s[i1] >= s[i] else s[i1] + period
        loop = False
        for j in range(np.int64(np.floor(lo0 / spacing)), np.int64(np.floor(hi0 / spacing)) + 1):
            loop |= r * bounds[j % n_spans, 0] <= -1.0
        if loop:
            for a in range(1, m):
                pending[row + a] = True
            continue
        ax, ay = tip[i, 0] - cx, tip[i, 1] - cy
        bx, by = tip[i1, 0] - cx, tip[i1, 1] - cy
        for a in range(1, m):
            ang = h * (i + a / m)
            ux, uy = np.cos(ang), np.sin(ang)
            lo, hi = lo0, hi0
            glo = ax * uy - ay * ux
            ghi = bx * uy - by * ux
            if not (glo > 0.0 and ghi < 0.0):
                pending[row + a] = True
                continue
            # Safeguarded Newton from the chord's crossing: a bisection step where Newton's
            # leaves the bracket or does not halve the step before it.
            x = lo + (hi - lo) * glo / (glo - ghi)
            last = hi - lo
            for _ in range(100):
                g, dg = _offset_cross(polys, n_spans, spacing, x, r, cx, cy, ux, uy)
                if g == 0.0:
                    break
                if g > 0.0:
                    lo = x
                else:
                    hi = x
                tol = 1e-13 * (spacing + abs(x))
                step = g / dg
                nxt = x - step
                if abs(step) <= tol:  # converged (a root at the bracket's end included)
                    x = min(max(nxt, lo), hi)
                    break
                if not (lo < nxt < hi) or abs(2.0 * step) > abs(last):
                    nxt = 0.5 * (lo + hi)
                    step = x - nxt
                    if hi - lo <= tol:
                        x = nxt
                        break
                last = step
                x = nxt
            px, py, nx, ny, qx, qy = _offset_point(polys, n_spans, spacing, x, r)
            node_point[row + a, 0] = px
            node_point[row + a, 1] = py
            node_normal[row + a, 0] = nx
            node_normal[row + a, 1] = ny
            lam = (qx - cx) * ux + (qy - cy) * uy
            node_tip[row + a, 0] = cx + lam * ux
            node_tip[row + a, 1] = cy + lam * uy
            node_reach[row + a] = lam
            node_s[row + a] = x - period if x >= period else x
    return node_point, node_normal, node_tip, node_reach, node_s, pending


def _trace(spline: ClosedBSpline, center: np.ndarray, theta: np.ndarray, radius: float):
    """Contacts, unit normals, ``s``, fingertip centers and ``lam`` of rays from ``center``.

    The fingertip kernel runs on one thread, and below 20000 rays so does the point fingers'
    (`planargrasp.grasp.contacts`): no thread settings to change here.
    """
    hit = contacts_from_rays(spline, center, theta, radius=radius)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    tip = center + hit.distance[:, None] * u
    normal = hit.normal if radius > 0 else _unit(hit.normal)  # unit tangents turned already
    return hit.point, normal, hit.s, tip, hit.distance


def _grid_trace(
    spline: ClosedBSpline, center: np.ndarray, k: int, radius: float, tangents: np.ndarray
):
    """`_trace` at the ``k`` grid directions: every `coarse_step`-th traced, the others found
    along the offset curve (`fill_tip_nodes`) inside the coarse intervals without a jump (the
    tests of the module docstring), traced in the others. The contacts of tracing them all to
    ``1e-9`` (the module's tolerance)."""
    q = coarse_step(k) if radius > 0 else 1
    theta = (2 * np.pi / k) * np.arange(k)
    if q == 1:
        return _trace(spline, center, theta, radius)
    kc = k // q
    point, normal, s, tip, reach = _trace(spline, center, theta[::q], radius)
    jump = arc_jumps(
        spline.polys, spline.span_bounds, spline.period, s, point, ARC_RATIO, _ARC_PIECES, radius
    )
    hit = np.isfinite(s)
    jump |= hit != np.roll(hit, -1)
    for guard in (-1e-9, 0.0, 1e-9):
        jump[np.floor(tangents * kc / (2 * np.pi) + guard).astype(np.int64) % kc] = True
    nsub = np.full(kc, q, dtype=np.int64)
    start = np.arange(kc, dtype=np.int64) * (q + 1)
    filled = fill_tip_nodes(
        spline.polys,
        spline.span_bounds,
        spline.period,
        center[0],
        center[1],
        radius,
        point,
        normal,
        tip,
        reach,
        s,
        nsub,
        jump,
        start,
        kc * (q + 1),
    )
    rows = (start[:, None] + np.arange(q)[None, :]).reshape(-1)  # row of fine direction i
    fine_point, fine_normal, fine_tip, fine_reach, fine_s, pending = (a[rows] for a in filled)
    todo = np.flatnonzero(pending)
    if todo.size:
        more = _trace(spline, center, theta[todo], radius)
        fine_point[todo], fine_normal[todo], fine_s[todo] = more[0], more[1], more[2]
        fine_tip[todo], fine_reach[todo] = more[3], more[4]
    return fine_point, fine_normal, fine_s, fine_tip, fine_reach


def tip_contacts(
    spline: ClosedBSpline,
    center: np.ndarray,
    resolutions: tuple[int, ...],
    parallel: bool,
    radius: float,
    profile: np.ndarray | None = None,
) -> list[GridContacts]:
    """`GridContacts` with fingertip centers of one shape for each resolution.

    Parameters
    ----------
    spline : the shape.
    center : (2,) approach center.
    resolutions : numbers of directions ``K`` (even for a parallel jaw); the finest is traced,
        its divisors reuse its contacts.
    parallel : give antipodal intervals the same nodes (parallel-jaw maps).
    radius : the fingertip radius ``r >= 0`` in this shape's units.
    profile : the shape's turning profile (`shape_profile`), if known.
    """
    finest = max(resolutions)
    tangents = offset_tangents(spline.polys, center[0], center[1], radius, TANGENT_BRACKETS)
    traced = {finest: _grid_trace(spline, center, finest, radius, tangents)}
    if profile is None:
        profile = shape_profile(spline)
    out, pending = [], []
    for k in resolutions:
        if k not in traced:
            if finest % k == 0:
                step = finest // k
                traced[k] = tuple(np.ascontiguousarray(a[::step]) for a in traced[finest])
            else:
                traced[k] = _trace(spline, center, (2 * np.pi / k) * np.arange(k), radius)
        point, normal, s, tip, reach = traced[k]
        more = tangents
        if radius > 0:
            jumps = arc_jumps(
                spline.polys,
                spline.span_bounds,
                spline.period,
                s,
                point,
                ARC_RATIO,
                _ARC_PIECES,
                radius,
            )
            more = np.concatenate([tangents, (2 * np.pi / k) * (np.flatnonzero(jumps) + 0.5)])
        nsub, jump, start, n_nodes = plan_nodes(
            k,
            s,
            more,
            profile,
            TURNING_SAMPLES,
            spline.knot_spacing,
            parallel,
            TURN,
            MAX_SPLIT,
            JUMP_SPLIT,
        )
        node_point, node_normal, node_tip, node_reach, _, todo_rows = fill_tip_nodes(
            spline.polys,
            spline.span_bounds,
            spline.period,
            center[0],
            center[1],
            radius,
            point,
            normal,
            tip,
            reach,
            s,
            nsub,
            jump,
            start,
            n_nodes,
        )
        rows = np.flatnonzero(todo_rows)
        if rows.size:
            refined = np.flatnonzero(start >= 0)
            owner = refined[np.searchsorted(start[refined], rows, "right") - 1]
            a = rows - start[owner]
            angles = (2 * np.pi / k) * (owner + a / nsub[owner])
        else:
            angles = np.zeros(0)
        pending.append((len(out), rows, angles))
        out.append(
            GridContacts(
                point,
                normal,
                nsub,
                start,
                node_point,
                node_normal,
                tip,
                reach,
                node_tip,
                node_reach,
            )
        )
    todo = [p for p in pending if p[1].size]
    if todo:
        hit = _trace(spline, center, np.concatenate([p[2] for p in todo]), radius)
        used = 0
        for index, rows, _ in todo:
            part = out[index]
            for arr, src in zip(
                (part.node_point, part.node_normal, part.node_tip, part.node_reach),
                (hit[0], hit[1], hit[3], hit[4]),
                strict=True,
            ):
                arr[rows] = src[used : used + rows.size]
            used += rows.size
    return out


def stacked_tips(parts: list[GridContacts]) -> tuple[np.ndarray, ...]:
    """The fingertip arrays for ``M`` shapes: ``tc`` (M, K, 2), ``lm`` (M, K), ``qc`` (T, 2),
    ``ql`` (T,), in the order of `planargrasp.estimators._grid_nodes.stacked`."""
    return (
        np.stack([p.tip for p in parts]),
        np.stack([p.reach for p in parts]),
        np.ascontiguousarray(np.concatenate([p.node_tip for p in parts])),
        np.ascontiguousarray(np.concatenate([p.node_reach for p in parts])),
    )


@njit(cache=True, nogil=True, error_model="numpy")
def _trace_rays(polys, ctrl, circles, knot_spacing, cx, cy, theta, r):
    """`_trace` in one kernel (``r > 0``): contacts, unit normals, ``s``, fingertip centers
    and ``lam`` of the rays from ``(cx, cy)`` at ``theta``."""
    n = theta.size
    u = np.empty((n, 2))
    p = np.empty((n, 2))
    for j in range(n):
        u[j, 0] = np.cos(theta[j])
        u[j, 1] = np.sin(theta[j])
        p[j, 0] = cx
        p[j, 1] = cy
    lam, sp, point, tangent = fingertip_hits(polys, ctrl, circles, p, u, r)
    normal = np.empty((n, 2))
    tip = np.empty((n, 2))
    for j in range(n):
        normal[j, 0] = -tangent[j, 1]
        normal[j, 1] = tangent[j, 0]
        tip[j, 0] = cx + lam[j] * u[j, 0]
        tip[j, 1] = cy + lam[j] * u[j, 1]
    return point, normal, sp * knot_spacing, tip, lam


@njit(cache=True, nogil=True, error_model="numpy")
def _tip_grid_trace(polys, ctrl, circles, bounds, knot_spacing, period, cx, cy, k, r, tangents):
    """`_grid_trace` in one kernel (``r > 0``), the same arithmetic."""
    q = coarse_step(k)
    theta = (2.0 * np.pi / k) * np.arange(k)
    if q == 1:
        return _trace_rays(polys, ctrl, circles, knot_spacing, cx, cy, theta, r)
    kc = k // q
    point, normal, s, tip, reach = _trace_rays(
        polys, ctrl, circles, knot_spacing, cx, cy, theta[::q].copy(), r
    )
    jump = arc_jumps(polys, bounds, period, s, point, ARC_RATIO, _ARC_PIECES, r)
    for i in range(kc):
        i1 = i + 1 if i + 1 < kc else 0
        if np.isfinite(s[i]) != np.isfinite(s[i1]):
            jump[i] = True
    for guard in (-1e-9, 0.0, 1e-9):
        for t in tangents:
            jump[np.int64(np.floor(t * kc / (2.0 * np.pi) + guard)) % kc] = True
    nsub = np.full(kc, q, dtype=np.int64)
    start = np.arange(kc) * (q + 1)
    filled = fill_tip_nodes(
        polys,
        bounds,
        period,
        cx,
        cy,
        r,
        point,
        normal,
        tip,
        reach,
        s,
        nsub,
        jump,
        start,
        kc * (q + 1),
    )
    node_point, node_normal, node_tip, node_reach, node_s, pending = filled
    fine_point = np.empty((k, 2))
    fine_normal = np.empty((k, 2))
    fine_tip = np.empty((k, 2))
    fine_reach = np.empty(k)
    fine_s = np.empty(k)
    n_todo = 0
    for i in range(k):
        row = (i // q) * (q + 1) + i % q
        for c in range(2):
            fine_point[i, c] = node_point[row, c]
            fine_normal[i, c] = node_normal[row, c]
            fine_tip[i, c] = node_tip[row, c]
        fine_reach[i] = node_reach[row]
        fine_s[i] = node_s[row]
        if pending[row]:
            n_todo += 1
    if n_todo:
        todo = np.empty(n_todo, np.int64)
        n_todo = 0
        for i in range(k):
            if pending[(i // q) * (q + 1) + i % q]:
                todo[n_todo] = i
                n_todo += 1
        more = _trace_rays(polys, ctrl, circles, knot_spacing, cx, cy, theta[todo], r)
        for a in range(n_todo):
            i = todo[a]
            for c in range(2):
                fine_point[i, c] = more[0][a, c]
                fine_normal[i, c] = more[1][a, c]
                fine_tip[i, c] = more[3][a, c]
            fine_s[i] = more[2][a]
            fine_reach[i] = more[4][a]
    return fine_point, fine_normal, fine_s, fine_tip, fine_reach


@njit(cache=True, nogil=True, error_model="numpy")
def tip_center_contacts(
    polys, ctrl, circles, bounds, knot_spacing, period, profile, cx, cy, k, parallel, r
):
    """`tip_contacts` of one shape at one center and one resolution ``k``, in one kernel
    (``r > 0``; the planner's inner loop, `planargrasp.estimators.multicenter`).

    The same arithmetic as `tip_contacts` (the tests compare them bit for bit).

    Returns
    -------
    point, normal : (K, 2); nsub, start : (K,) int; node_point, node_normal : (T, 2);
    tip : (K, 2); reach : (K,); node_tip : (T, 2); node_reach : (T,) (`GridContacts`' order).
    """
    tangents = offset_tangents(polys, cx, cy, r, TANGENT_BRACKETS)
    point, normal, s, tip, reach = _tip_grid_trace(
        polys, ctrl, circles, bounds, knot_spacing, period, cx, cy, k, r, tangents
    )
    jumps = arc_jumps(polys, bounds, period, s, point, ARC_RATIO, _ARC_PIECES, r)
    n_jumps = 0
    for i in range(k):
        if jumps[i]:
            n_jumps += 1
    more = np.empty(tangents.size + n_jumps)
    more[: tangents.size] = tangents
    h = 2.0 * np.pi / k
    q = tangents.size
    for i in range(k):
        if jumps[i]:
            more[q] = h * (i + 0.5)
            q += 1
    nsub, jump, start, n_nodes = plan_nodes(
        k,
        s,
        more,
        profile,
        TURNING_SAMPLES,
        knot_spacing,
        parallel,
        TURN,
        MAX_SPLIT,
        JUMP_SPLIT,
    )
    node_point, node_normal, node_tip, node_reach, _, pending = fill_tip_nodes(
        polys, bounds, period, cx, cy, r, point, normal, tip, reach, s, nsub, jump, start, n_nodes
    )
    n_pending = 0
    for row in range(n_nodes):
        if pending[row]:
            n_pending += 1
    if n_pending:
        rows = np.empty(n_pending, np.int64)
        angles = np.empty(n_pending)
        q = 0
        for i in range(k):
            if start[i] < 0:
                continue
            for a in range(nsub[i] + 1):
                row = start[i] + a
                if pending[row]:
                    rows[q] = row
                    angles[q] = h * (i + a / nsub[i])
                    q += 1
        hit = _trace_rays(polys, ctrl, circles, knot_spacing, cx, cy, angles, r)
        for q in range(n_pending):
            row = rows[q]
            for c in range(2):
                node_point[row, c] = hit[0][q, c]
                node_normal[row, c] = hit[1][q, c]
                node_tip[row, c] = hit[3][q, c]
            node_reach[row] = hit[4][q]
    return point, normal, nsub, start, node_point, node_normal, tip, reach, node_tip, node_reach
