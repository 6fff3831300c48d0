"""Tests for planargrasp.grasp.quality: epsilon against scipy's ConvexHull, closure, invariances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull, QhullError

from planargrasp.errors import InputError
from planargrasp.estimators import _metric_kernels as mk
from planargrasp.grasp.closure import force_closure
from planargrasp.grasp.friction import critical_friction
from planargrasp.grasp.quality import epsilon_quality, primitive_wrenches


def _grasps(n, rng):
    """Random grasps: contacts at radius 0.5..2, normals near the segment (about half close)."""
    rng = np.random.default_rng(rng)
    a = rng.uniform(0, 2 * np.pi, (n, 2))
    r = rng.uniform(0.5, 2.0, (n, 2))
    p1 = r[:, :1] * np.c_[np.cos(a[:, 0]), np.sin(a[:, 0])]
    p2 = r[:, 1:] * np.c_[np.cos(a[:, 1]), np.sin(a[:, 1])]
    d = p2 - p1
    ang = np.arctan2(d[:, 1], d[:, 0])
    phi = rng.normal(0, 0.6, (n, 2))
    n1 = np.c_[np.cos(ang + phi[:, 0]), np.sin(ang + phi[:, 0])]
    n2 = -np.c_[np.cos(ang + phi[:, 1]), np.sin(ang + phi[:, 1])]
    mu = rng.uniform(0.1, 1.5, n)
    return p1, n1, p2, n2, mu


def _hull_epsilon(points):
    """Independent epsilon: min over the hull's facets of -offset (unit outward normals)."""
    try:
        hull = ConvexHull(points)
    except QhullError:  # flat: no interior
        return 0.0
    return max(0.0, float(np.min(-hull.equations[:, 3])))


@pytest.mark.parametrize("norm", ["l1", "linf"])
def test_epsilon_matches_convex_hull(norm):
    """1e5 grasps in closed form (one vectorized call), each against its own ConvexHull
    (about 0.1 ms per hull); relative error < 1e-9 where epsilon > 1e-12, absolute < 1e-12
    elsewhere."""
    n = 100_000
    p1, n1, p2, n2, mu = _grasps(n, 0)
    rho = 0.8
    eps = epsilon_quality(p1, n1, p2, n2, mu=mu, rho=rho, norm=norm)
    a1, b1 = primitive_wrenches(p1, n1, mu, rho, np.zeros(2))
    a2, b2 = primitive_wrenches(p2, n2, mu, rho, np.zeros(2))
    if norm == "l1":
        points = np.stack([a1, b1, a2, b2], axis=1)
    else:
        zero = np.zeros_like(a1)
        points = np.stack([x + y for x in (zero, a1, b1) for y in (zero, a2, b2)], axis=1)
    ref = np.array([_hull_epsilon(pts) for pts in points])
    big = ref > 1e-12
    assert 0.3 < big.mean() < 0.7
    np.testing.assert_allclose(eps[big], ref[big], rtol=1e-9)
    assert np.all(np.abs(eps[~big] - ref[~big]) <= 1e-12)


@pytest.mark.parametrize("norm", ["l1", "linf"])
def test_epsilon_positive_exactly_in_force_closure(norm):
    """epsilon > 0 iff mu > mu* (open cones); force_closure (closed cones) agrees off the
    boundary, and at mu = mu* exactly it says True while epsilon = 0."""
    p1, n1, p2, n2, mu = _grasps(50_000, 1)
    eps = epsilon_quality(p1, n1, p2, n2, mu=mu, norm=norm)
    mu_star = critical_friction(p1, n1, p2, n2)
    np.testing.assert_array_equal(eps > 0, mu > mu_star)
    np.testing.assert_array_equal(eps > 0, force_closure(p1, n1, p2, n2, mu=mu))
    # On the boundary: the 45-degree grasp at mu = 1.
    args = ([-1, 0], [1, 0], [0, 1], [0, -1])
    assert force_closure(*args, mu=1.0) and epsilon_quality(*args, mu=1.0, norm=norm) == 0
    assert epsilon_quality(*args, mu=1.0 + 1e-6, norm=norm) > 0


def test_worked_example():
    """docs/conventions.md: antipodal unit-circle contacts, mu = 0.5, rho = 1."""
    args = ([-1, 0], [1, 0], [1, 0], [-1, 0])
    # L1: w1+- = (1, -+1/2, +-1/2), w2+- = (-1, +-1/2, +-1/2); the facet through w1+, w1-, w2+
    # has normal (1, 2, 2) / 3 and offset 1/3, as have the others by symmetry.
    assert float(epsilon_quality(*args, mu=0.5)) == pytest.approx(1 / 3, rel=1e-12)
    assert float(epsilon_quality(*args, mu=0.5, norm="linf")) == pytest.approx(
        1 / np.sqrt(3), rel=1e-12
    )
    # rho = 2 halves the torque coordinate: normal (1/2, 1, 2), offset 1/2: 1 / sqrt(21).
    assert float(epsilon_quality(*args, mu=0.5, rho=2.0)) == pytest.approx(
        1 / np.sqrt(21), rel=1e-12
    )


@pytest.mark.parametrize("norm", ["l1", "linf"])
def test_rigid_motion_invariance(norm):
    p1, n1, p2, n2, mu = _grasps(5000, 2)
    eps = epsilon_quality(p1, n1, p2, n2, mu=mu, norm=norm)
    c, s = np.cos(1.1), np.sin(1.1)
    rot = np.array([[c, -s], [s, c]])
    shift = np.array([0.7, -2.0])
    moved = epsilon_quality(
        p1 @ rot.T + shift,
        n1 @ rot.T,
        p2 @ rot.T + shift,
        n2 @ rot.T,
        mu=mu,
        norm=norm,
        origin=shift,
    )
    np.testing.assert_allclose(moved, eps, rtol=1e-9, atol=1e-12)
    # Finger swap.
    np.testing.assert_allclose(
        epsilon_quality(p2, n2, p1, n1, mu=mu, norm=norm), eps, rtol=1e-9, atol=1e-14
    )


@pytest.mark.parametrize("norm", ["l1", "linf"])
def test_scaling(norm):
    """Scaling the contacts by s with rho scaled too: unchanged. With rho fixed the torques grow
    by s: epsilon is non-decreasing for s > 1 and bounded by the force bound sqrt(1 + mu^2)."""
    p1, n1, p2, n2, mu = _grasps(5000, 3)
    eps = epsilon_quality(p1, n1, p2, n2, mu=mu, norm=norm, rho=0.5)
    for s in (0.25, 3.0):
        same = epsilon_quality(s * p1, n1, s * p2, n2, mu=mu, norm=norm, rho=0.5 * s)
        np.testing.assert_allclose(same, eps, rtol=1e-9, atol=1e-14)
    big = epsilon_quality(3.0 * p1, n1, 3.0 * p2, n2, mu=mu, norm=norm, rho=0.5)
    assert np.all(big >= eps - 1e-12)
    assert np.any(big > eps * (1 + 1e-3))
    bound = np.sqrt(1 + mu**2) * (2 if norm == "linf" else 1)
    assert np.all(big <= bound + 1e-12)


def test_missing_and_coincident_contacts_are_zero():
    assert epsilon_quality([0, 0], [1, 0], [np.nan, 0], [-1, 0], mu=1.0) == 0
    assert epsilon_quality([0, 0], [1, 0], [0, 0], [-1, 0], mu=1.0) == 0


@pytest.mark.parametrize("norm", ["l1", "linf"])
def test_numba_kernel_matches(norm):
    p1, n1, p2, n2, mu = _grasps(20_000, 4)
    ref = epsilon_quality(p1, n1, p2, n2, mu=0.6, rho=0.7, norm=norm)
    params = np.array([0.6, 0.7, float(norm == "linf"), 0.0, 1.0, 0.0, 0.0])
    got = mk.pair_values(mk.KIND_EPSILON, p1, n1, p2, n2, params, np.zeros(2))
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-14)
    # A torque origin elsewhere, as Quality.origin passes it.
    ref = epsilon_quality(p1, n1, p2, n2, mu=0.6, rho=0.7, norm=norm, origin=(0.3, -0.2))
    params[5:] = 0.3, -0.2
    got = mk.pair_values(mk.KIND_EPSILON, p1, n1, p2, n2, params, np.zeros(2))
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mu": 0.0}, "mu"),
        ({"rho": 0.0}, "rho"),
        ({"rho": np.inf}, "rho"),
        ({"norm": "l2"}, "norm"),
        ({"origin": [0, 0, 0]}, "origin"),
    ],
)
def test_bad_options_raise(kwargs, match):
    with pytest.raises(InputError, match=match):
        epsilon_quality([0, 0], [1, 0], [1, 0], [-1, 0], **{"mu": 1.0, **kwargs})
