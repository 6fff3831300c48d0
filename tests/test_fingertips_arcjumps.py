"""The arc and cusp tests of the fingertip grid contacts (issue 21, speed): `arc_jumps` skips
the intervals that the spline's rigorous per-span bounds (`ClosedBSpline.span_bounds`, the
Bezier control polygons) already decide, and gives the flags of sampling every interval bit
for bit, and so are the jaw maps of the planner's fused kernel. The contacts followed along
the offset curve (a safeguarded Newton root per node) are the traced first touches to 1e-9 on
several classes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numba import njit

import planargrasp as pg
from planargrasp.estimators._grid_maps import _accumulate, opening_bounds
from planargrasp.estimators._grid_nodes import GridContacts, shape_profile
from planargrasp.estimators._tip_kernels import tip_center_jaw_map
from planargrasp.estimators._tip_nodes import (
    ARC_RATIO,
    CUSP,
    _trace,
    arc_jumps,
    tip_center_contacts,
)
from planargrasp.estimators.multicenter import center_maps
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.fit import fit_closed_spline

PIECES = 8  # the module's `_ARC_PIECES`
TOL = 1e-9  # the stated tolerance of the followed contacts (docs/conventions.md)
CLASSES = ("bottle", "deer", "fork", "device3", "key", "octopus")


@njit(cache=True)
def sampled_arc_jumps(polys, period, s, point, ratio, pieces, r):
    """The sampled test of every interval: `arc_jumps` as it was before the bounds."""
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
        out[i] = cusp or arc > ratio * chord + 1e-12 * period
    return out


@pytest.fixture(scope="module")
def splines(mpeg7_dir):
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in CLASSES:
            out[name] = [a.spline for a in pg.load_class(mpeg7_dir, name)[:2]]
    return out


def _box(spline: pg.ClosedBSpline) -> tuple[np.ndarray, np.ndarray]:
    pts = spline.evaluate(np.linspace(0, spline.period, 400, endpoint=False))
    return pts.min(0), pts.max(0)


@pytest.mark.parametrize("name", CLASSES)
def test_the_bounded_arc_tests_are_the_sampled_ones_bit_for_bit(splines, name):
    rng = np.random.default_rng(21)
    flagged = 0
    for spline in splines[name]:
        lo, hi = _box(spline)
        size = float(np.max(hi - lo))
        for _ in range(6):
            center = lo + rng.uniform(-0.2, 1.2, size=2) * (hi - lo)
            k = int(rng.choice([30, 60, 180, 360]))
            theta = (2 * np.pi / k) * np.arange(k)
            for radius in size * np.exp(rng.uniform(np.log(1e-3), np.log(0.2), size=2)):
                point, _, s, _, _ = _trace(spline, center, theta, radius)
                args = (spline.period, s, point, ARC_RATIO, PIECES, radius)
                want = sampled_arc_jumps(spline.polys, *args)
                got = arc_jumps(spline.polys, spline.span_bounds, *args)
                np.testing.assert_array_equal(got, want)
                flagged += want.sum()
    assert flagged > 0  # some intervals flagged: the comparison can fail


def test_random_arcs_and_large_radii_flag_the_same_intervals(splines):
    # Arcs of any length between points on the curve (wrapping past the period included),
    # and radii up to the size of the object, where most spans cannot pass the cusp bound.
    rng = np.random.default_rng(7)
    flagged = 0
    for name in CLASSES:
        for spline in splines[name]:
            lo, hi = _box(spline)
            size = float(np.max(hi - lo))
            for _ in range(20):
                k = int(rng.integers(3, 200))
                s = np.sort(rng.uniform(0, spline.period, k))
                s[rng.uniform(size=k) < 0.1] = np.nan
                point = spline.evaluate(np.nan_to_num(s))
                for radius in (0.0, 1e-3 * size, 0.05 * size, size):
                    args = (spline.period, s, point, ARC_RATIO, PIECES, radius)
                    want = sampled_arc_jumps(spline.polys, *args)
                    got = arc_jumps(spline.polys, spline.span_bounds, *args)
                    np.testing.assert_array_equal(got, want)
                    flagged += want.sum()
    assert flagged > 0


@pytest.mark.parametrize("name", CLASSES)
def test_the_span_bounds_hold_on_dense_samples(splines, name):
    t = np.linspace(0.0, 1.0, 257)
    for spline in splines[name]:
        c = spline.polys  # (n, 4, 2)
        bounds = spline.span_bounds
        assert bounds.shape == (spline.n_ctrl, 2)
        p = c[:, None, 0] + t[:, None] * (
            c[:, None, 1] + t[:, None] * (c[:, None, 2] + t[:, None] * c[:, None, 3])
        )
        d = c[:, None, 1] + t[:, None] * (2 * c[:, None, 2] + 3 * t[:, None] * c[:, None, 3])
        dd = 2 * c[:, None, 2] + 6 * t[:, None] * c[:, None, 3]
        cross = d[..., 0] * dd[..., 1] - d[..., 1] * dd[..., 0]
        curvature = cross / np.linalg.norm(d, axis=-1) ** 3
        assert np.all(curvature >= bounds[:, :1])
        assert np.all(np.linalg.norm(p, axis=-1) <= bounds[:, 1:])
        assert np.mean(np.isfinite(bounds[:, 0])) > 0.9  # most spans have a curvature bound


def test_the_curvature_bound_of_a_circle_is_tight():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    spline, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=40)
    bounds = spline.span_bounds
    assert np.all(bounds[:, 0] == 0.0)  # convex everywhere: no negative curvature
    # reversed orientation: every span concave, curvature -1 bounded from below close to it
    flipped = pg.ClosedBSpline(spline.coef[::-1].copy(), spline.period)
    low = flipped.span_bounds[:, 0]
    assert np.all(low <= -1.0 + 1e-3) and np.all(low > -1.2)


@pytest.mark.parametrize("name", CLASSES)
@pytest.mark.parametrize("parallel", [True, False])
def test_the_followed_contacts_are_the_traced_first_touches(splines, name, parallel):
    # The grid directions and nodes found along the offset curve (safeguarded Newton in
    # `fill_tip_nodes`) against a ray trace of each, to the stated 1e-9 in shape units.
    rng = np.random.default_rng(5)
    compared = 0
    for spline in splines[name]:
        profile = shape_profile(spline)
        lo, hi = _box(spline)
        size = float(np.max(hi - lo))
        for center in lo + rng.uniform(0.25, 0.75, size=(3, 2)) * (hi - lo):
            k = 180 if parallel else 120
            radius = size * float(rng.uniform(0.01, 0.08))
            got = tip_center_contacts(
                spline.polys,
                spline.coef,
                spline.span_circles,
                spline.span_bounds,
                spline.knot_spacing,
                spline.period,
                profile,
                center[0],
                center[1],
                k,
                parallel,
                radius,
            )
            point, _, nsub, start, node_point, _, _, reach, _, node_reach = got
            grid = contacts_from_rays(spline, center, 2 * np.pi * np.arange(k) / k, radius=radius)
            np.testing.assert_allclose(point, grid.point, rtol=0, atol=TOL)
            np.testing.assert_allclose(reach, grid.distance, rtol=0, atol=TOL)
            refined = np.flatnonzero(start >= 0)
            rows = np.concatenate([start[i] + np.arange(nsub[i] + 1) for i in refined])
            angles = np.concatenate([(i + np.arange(nsub[i] + 1) / nsub[i]) for i in refined])
            hit = contacts_from_rays(spline, center, 2 * np.pi / k * angles, radius=radius)
            np.testing.assert_allclose(node_point[rows], hit.point, rtol=0, atol=TOL)
            np.testing.assert_allclose(node_reach[rows], hit.distance, rtol=0, atol=TOL)
            compared += np.isfinite(reach).sum() + np.isfinite(node_reach[rows]).sum()
    assert compared > 1000


def test_the_fused_jaw_map_is_the_per_shape_path_bit_for_bit(splines):
    # `tip_center_jaw_map` (all shapes in one call, the planner's jaw with fingertips) against
    # the per-shape contacts accumulated in chunks, as `multicenter._tip_maps` did before.
    shapes = splines["bottle"] + splines["deer"] + splines["key"]
    profiles = [shape_profile(s) for s in shapes]
    weights = np.full(len(shapes), 1.0 / len(shapes))
    scales = np.linspace(0.8, 1.2, len(shapes))
    gripper = Gripper("parallel", 0.05, 0.02, (0.1, 1.5))
    ob = opening_bounds(gripper, scales)

    def offsets(sizes):
        return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)

    k, mu = 90, 0.8
    for center in ([0.0, 0.0], [0.2, -0.1], [-0.3, 0.25]):
        raw, cell = np.zeros(k), np.zeros(k)
        tip_center_jaw_map(
            np.concatenate([s.polys for s in shapes]),
            offsets([s.n_ctrl for s in shapes]),
            np.concatenate([s.coef for s in shapes]),
            offsets([s.n_ctrl for s in shapes]),
            np.concatenate([s.span_circles for s in shapes]),
            np.concatenate([s.span_bounds for s in shapes]),
            np.array([s.knot_spacing for s in shapes]),
            np.array([s.period for s in shapes]),
            np.concatenate(profiles),
            offsets([p.size for p in profiles]),
            gripper.finger_radius * scales,
            ob,
            weights,
            center[0],
            center[1],
            k,
            mu,
            raw,
            cell,
        )
        want_raw, want_cell = np.zeros(k), np.zeros(k)
        parts = [
            GridContacts(
                *tip_center_contacts(
                    s.polys,
                    s.coef,
                    s.span_circles,
                    s.span_bounds,
                    s.knot_spacing,
                    s.period,
                    p,
                    center[0],
                    center[1],
                    k,
                    True,
                    gripper.finger_radius * float(sc),
                )
            )
            for s, p, sc in zip(shapes, profiles, scales, strict=True)
        ]
        for lo in (0, 4):  # two chunks
            sl = slice(lo, lo + 4)
            _accumulate(parts[sl], weights[sl], mu, want_raw, want_cell, None, ob[sl])
        np.testing.assert_array_equal(raw, want_raw)
        np.testing.assert_array_equal(cell, want_cell)
        assert np.ptp(cell) > 0.1  # a map with something to compare


def test_the_fused_jaw_maps_do_not_depend_on_the_threads(splines):
    # The kernel holds no Python lock; centers on two threads give the maps of one thread.
    shapes = splines["bottle"] + splines["fork"]
    weights = np.full(len(shapes), 1.0 / len(shapes))
    gripper = Gripper("parallel", 0.05, 0.02, (0.0, 1.5))
    centers = np.array([[0.0, 0.0], [0.1, -0.2], [-0.3, 0.15], [0.05, 0.4]])
    maps = [
        center_maps(
            shapes,
            weights,
            centers,
            resolution=72,
            mu=1.0,
            gripper=gripper,
            keep_maps=True,
            threads=threads,
        ).maps
        for threads in (1, 2)
    ]
    np.testing.assert_array_equal(maps[0], maps[1])
    assert np.ptp(maps[0]) > 0.1
