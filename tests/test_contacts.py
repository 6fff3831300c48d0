"""Outermost finger contacts against an independent brute-force polyline intersection."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planargrasp.grasp.contacts import contacts_from_rays, outermost_hit
from planargrasp.shape.fit import fit_closed_spline


def wobbly(n: int = 3000) -> np.ndarray:
    """A non-convex star-ish contour: rays from inside can cross it several times."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1.0 + 0.35 * np.cos(5 * t) + 0.1 * np.sin(11 * t)
    return np.c_[2.0 * r * np.cos(t), r * np.sin(t)]


@pytest.fixture(scope="module")
def spline():
    return fit_closed_spline(wobbly(), n_ctrl=150)[0]


def brute_outermost(poly: np.ndarray, origin: np.ndarray, theta: np.ndarray):
    """In chunks of rays; see `_brute_chunk`."""
    out = [
        _brute_chunk(poly, origin[i : i + 100], theta[i : i + 100])
        for i in range(0, len(theta), 100)
    ]
    return np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out])


def _brute_chunk(poly: np.ndarray, origin: np.ndarray, theta: np.ndarray):
    """Largest lam > 0 of ray-segment crossings of a dense closed polyline; also the distance
    from the line to the nearest polyline vertex (to recognise grazing rays)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    u = np.stack([np.cos(theta), np.sin(theta)], -1)[:, None, :]
    o = origin[:, None, :] if origin.ndim == 2 else origin
    e = b - a
    w = a - o
    den = u[..., 0] * e[..., 1] - u[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / den
        mu = (w[..., 0] * u[..., 1] - w[..., 1] * u[..., 0]) / den
    ok = (mu >= 0) & (mu < 1) & (lam > 0)
    best = np.where(ok, lam, -np.inf).max(axis=1)
    line_dist = np.abs(w[..., 0] * u[..., 1] - w[..., 1] * u[..., 0])
    return np.where(np.isfinite(best), best, np.nan), line_dist


def test_contacts_match_brute_force_on_random_rays(spline):
    rng = np.random.default_rng(7)
    poly = spline.evaluate(np.linspace(0, spline.period, 30_000, endpoint=False))
    n = 3000
    origin = rng.uniform([-3.0, -1.8], [3.0, 1.8], size=(n, 2))
    theta = rng.uniform(-np.pi, 3 * np.pi, size=n)
    lam, s = outermost_hit(spline, origin, theta)
    ref, line_dist = brute_outermost(poly, origin, theta)
    both = np.isfinite(lam) & np.isfinite(ref)
    # Polyline chord error at this density is ~1e-7; the distances agree to that.
    assert np.all(np.abs(lam[both] - ref[both]) < 1e-5)
    # Hit/miss disagreements only for rays grazing the contour.
    disagree = np.isfinite(lam) != np.isfinite(ref)
    assert np.all(line_dist[disagree].min(axis=1) < 1e-4)
    assert both.sum() > 1000 and (~np.isfinite(lam)).sum() > 100


def test_shared_center_path_matches_general_path(spline):
    rng = np.random.default_rng(3)
    theta = rng.uniform(0, 2 * np.pi, 20_000)
    for center in ([0.0, 0.0], [1.2, 0.3], [5.0, 5.0]):
        fast = contacts_from_rays(spline, np.array(center), theta)
        slow = contacts_from_rays(spline, np.broadcast_to(center, (theta.size, 2)), theta)
        np.testing.assert_array_equal(fast.hit, slow.hit)
        np.testing.assert_allclose(fast.distance, slow.distance, atol=1e-12)


def test_rays_through_knots_and_from_center(spline):
    center = np.zeros(2)
    knots = spline.evaluate(spline.knots)
    # Rays aimed exactly at knot points from the origin (a star-shaped case near the axes).
    theta = np.arctan2(knots[:, 1], knots[:, 0])
    lam, s = outermost_hit(spline, center, theta)
    # Polyline vertices half a step off the knots: a ray through a vertex can miss both edges.
    step = spline.period / 30_000
    poly = spline.evaluate(np.arange(30_000) * step + step / 2)
    ref, _ = brute_outermost(poly, np.broadcast_to(center, (theta.size, 2)), theta)
    np.testing.assert_allclose(lam, ref, atol=1e-5)


def test_contact_geometry_on_circle():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    spline, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=60)
    theta = np.linspace(0, 2 * np.pi, 37)
    c = contacts_from_rays(spline, np.zeros(2), theta)
    u = np.stack([np.cos(theta), np.sin(theta)], -1)
    np.testing.assert_allclose(c.point, u, atol=1e-5)
    np.testing.assert_allclose(c.normal, -u, atol=1e-4)
    np.testing.assert_allclose(c.distance, 1.0, atol=1e-5)
    assert c.hit.all()
    # From outside, pointing away: no contact, NaN geometry, no exception.
    miss = contacts_from_rays(spline, np.array([3.0, 0.0]), np.array([0.0, np.pi / 2]))
    assert not miss.hit[0] and np.isnan(miss.point[0]).all()
    # From outside pointing past the circle at distance 2 along +y: misses.
    assert not miss.hit[1]
    # From outside pointing at it: contact at the far side (finger comes from beyond).
    far = contacts_from_rays(spline, np.array([3.0, 0.0]), np.array([np.pi]))
    np.testing.assert_allclose(far.point[0], [-1.0, 0.0], atol=1e-5)


@settings(max_examples=30, deadline=None)
@given(
    angle=st.floats(-np.pi, np.pi),
    scale=st.floats(0.05, 20),
    dx=st.floats(-50, 50),
    dy=st.floats(-50, 50),
    shape=st.sampled_from([(3,), (2, 5), (1, 4, 2)]),
)
def test_contacts_follow_rigid_motion_and_scale(spline, angle, scale, dx, dy, shape):
    rng = np.random.default_rng(0)
    theta = rng.uniform(0, 2 * np.pi, size=shape)
    center = rng.uniform(-0.3, 0.3, size=(*shape, 2))
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    moved = spline.transformed(scale * rot, (dx, dy))
    a = contacts_from_rays(spline, center, theta)
    b = contacts_from_rays(moved, center @ (scale * rot).T + (dx, dy), theta + angle)
    assert a.point.shape == (*shape, 2)
    np.testing.assert_array_equal(a.hit, b.hit)
    np.testing.assert_allclose(
        b.point, a.point @ (scale * rot).T + (dx, dy), atol=1e-8 * (1 + scale + abs(dx) + abs(dy))
    )
    np.testing.assert_allclose(b.normal, a.normal @ rot.T, atol=1e-8)


@settings(max_examples=20, deadline=None)
@given(
    coeffs=st.lists(st.floats(-0.12, 0.12), min_size=6, max_size=6),
    aspect=st.floats(0.3, 1.0),
    n_ctrl=st.integers(12, 120),
    seed=st.integers(0, 2**32 - 1),
)
def test_outermost_hits_match_brute_force_on_random_shapes(coeffs, aspect, n_ctrl, seed):
    """Property: on random star-shaped, non-convex contours (r > 0.28), for random rays from inside
    and outside, the exact hits equal a dense polyline brute force (away from grazing)."""
    t = np.linspace(0, 2 * np.pi, 1500, endpoint=False)
    r = 1.0 + sum(c * np.cos((k + 2) * t + k) for k, c in enumerate(coeffs))
    spline = fit_closed_spline(np.c_[r * np.cos(t), aspect * r * np.sin(t)], n_ctrl=n_ctrl)[0]
    rng = np.random.default_rng(seed)
    origin = rng.uniform(-2.0, 2.0, size=(300, 2))
    theta = rng.uniform(0, 2 * np.pi, size=300)
    poly = spline.evaluate(np.linspace(0, spline.period, 20_000, endpoint=False))
    lam, _ = outermost_hit(spline, origin, theta)
    ref, line_dist = brute_outermost(poly, origin, theta)
    both = np.isfinite(lam) & np.isfinite(ref)
    assert np.all(np.abs(lam[both] - ref[both]) < 1e-4)
    disagree = np.isfinite(lam) != np.isfinite(ref)
    assert np.all(line_dist[disagree].min(axis=1) < 1e-3)
