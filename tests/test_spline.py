"""ClosedBSpline: fit, evaluation, exact integrals and line intersections on known shapes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planargrasp.errors import InputError
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.spline import ClosedBSpline


def ellipse(a: float, b: float, n: int = 2000, angle: float = 0.0, center=(0.0, 0.0)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.c_[a * np.cos(t), b * np.sin(t)]
    c, s = np.cos(angle), np.sin(angle)
    return p @ np.array([[c, -s], [s, c]]).T + np.asarray(center)


def test_circle_fit_area_length_moments():
    spline, report = fit_closed_spline(ellipse(2.0, 2.0), n_ctrl=64)
    assert report.max_error < 1e-5
    assert spline.area == pytest.approx(np.pi * 4, rel=1e-6)
    assert spline.length == pytest.approx(4 * np.pi, rel=1e-6)
    np.testing.assert_allclose(spline.centroid, 0, atol=1e-9)
    np.testing.assert_allclose(spline.second_moment, np.eye(2), rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 0.4, 2.0])
def test_rotated_ellipse_second_moment(angle):
    a, b, c0 = 3.0, 1.2, np.array([5.0, -2.0])
    spline, _ = fit_closed_spline(ellipse(a, b, angle=angle, center=c0), n_ctrl=120)
    assert spline.area == pytest.approx(np.pi * a * b, rel=1e-6)
    np.testing.assert_allclose(spline.centroid, c0, atol=1e-6)
    r = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    expected = r @ np.diag([a * a / 4, b * b / 4]) @ r.T
    np.testing.assert_allclose(spline.second_moment, expected, atol=1e-5)
    # A symmetric shape has no third central moment.
    assert abs(spline.central_moment_along(r[:, 0], 3)) < 1e-5


def test_third_moment_sign_points_to_thin_end():
    # A bottle-like polygon: a square body at -x, a thin neck toward +x.
    corners = np.array(
        [[-1, -1], [1, -1], [1, -0.2], [3, -0.2], [3, 0.2], [1, 0.2], [1, 1], [-1, 1]]
    )
    edges = [
        np.linspace(p, q, 100, endpoint=False)
        for p, q in zip(corners, np.roll(corners, -1, 0), strict=True)
    ]
    spline, _ = fit_closed_spline(np.concatenate(edges), n_ctrl=200)
    area = 4 + 0.8
    assert spline.area == pytest.approx(area, rel=2e-3)
    assert spline.central_moment_along([1.0, 0.0], 3) > 0
    assert spline.central_moment_along([-1.0, 0.0], 3) < 0


def test_tangent_normal_curvature_on_circle():
    radius = 1.5
    spline, _ = fit_closed_spline(ellipse(radius, radius), n_ctrl=80)
    s = np.linspace(0, spline.period, 333, endpoint=False)
    p = spline.evaluate(s)
    n = spline.normal(s)
    # Inward normal points to the center; tangent is counter-clockwise.
    np.testing.assert_allclose(n, -p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-5)
    t = spline.tangent(s)
    assert np.all(p[:, 0] * t[:, 1] - p[:, 1] * t[:, 0] > 0)
    np.testing.assert_allclose(spline.curvature(s), 1 / radius, rtol=2e-3)


def test_basis_is_linear_operator():
    spline, _ = fit_closed_spline(ellipse(2.0, 1.0), n_ctrl=30)
    s = np.random.default_rng(1).uniform(-10, 30, size=(4, 5))
    for k in range(3):
        b = spline.basis(s, derivative=k)
        assert b.shape == (4, 5, 30)
        np.testing.assert_allclose(b @ spline.coef, spline.evaluate(s, derivative=k), atol=1e-10)
    # Partition of unity.
    np.testing.assert_allclose(spline.basis(s).sum(-1), 1.0, atol=1e-12)
    # Normal operator N = R90 D is linear in a too (Eq. 3).
    d = spline.basis(s, derivative=1) @ spline.coef
    n = np.stack([-d[..., 1], d[..., 0]], -1)
    np.testing.assert_allclose(
        n / np.linalg.norm(n, axis=-1, keepdims=True), spline.normal(s), atol=1e-12
    )


@settings(max_examples=25, deadline=None)
@given(
    angle=st.floats(-np.pi, np.pi),
    scale=st.floats(0.1, 50),
    dx=st.floats(-100, 100),
    dy=st.floats(-100, 100),
    reflect=st.booleans(),
)
def test_transformed_moments_follow_the_map(angle, scale, dx, dy, reflect):
    spline, _ = fit_closed_spline(ellipse(2.0, 1.0, center=(0.3, -0.2)), n_ctrl=40)
    c, s = np.cos(angle), np.sin(angle)
    m = scale * np.array([[c, -s], [s, c]])
    if reflect:
        m = m @ np.diag([1.0, -1.0])
    moved = spline.transformed(m, (dx, dy))
    assert moved.area == pytest.approx(spline.area * scale**2, rel=1e-9)
    np.testing.assert_allclose(moved.centroid, m @ spline.centroid + (dx, dy), atol=1e-7 * scale)
    np.testing.assert_allclose(
        moved.second_moment, m @ spline.second_moment @ m.T, atol=1e-9 * scale**2
    )


def test_fit_error_is_reported_for_noisy_chain():
    rng = np.random.default_rng(0)
    pts = ellipse(50, 30, n=800) + rng.normal(scale=0.2, size=(800, 2))
    spline, report = fit_closed_spline(pts)
    assert report.n_ctrl == 200
    assert 0.1 < report.rms_error < 0.4
    assert report.max_error < 1.2


def test_fit_rejects_bad_input():
    with pytest.raises(InputError, match="shape"):
        fit_closed_spline(np.zeros((10, 3)))
    with pytest.raises(InputError, match="finite"):
        fit_closed_spline(np.full((10, 2), np.nan))
    with pytest.raises(InputError, match="too few points"):
        fit_closed_spline(ellipse(1, 1, n=5))
    with pytest.raises(InputError, match="clockwise"):
        fit_closed_spline(ellipse(1, 1)[::-1])
    with pytest.raises(InputError, match="n >= 4"):
        ClosedBSpline(np.zeros((3, 2)), 1.0)


def test_line_intersections_of_ellipse_are_exact():
    a, b = 3.0, 1.5
    spline, _ = fit_closed_spline(ellipse(a, b, n=4000), n_ctrl=200)
    lam, s = spline.line_intersections([[0.0, 0.0], [0.0, 0.5]], [[1.0, 0.0], [1.0, 0.0]])
    x = a * np.sqrt(1 - 0.25 / b**2)
    np.testing.assert_allclose(lam[0, :2], [-a, a], atol=1e-6)
    np.testing.assert_allclose(lam[1, :2], [-x, x], atol=1e-6)
    assert np.all(np.isnan(lam[:, 2:]))
    # The horizontal tangent at the top of the fitted curve touches once; y = 2 b misses.
    from scipy.optimize import minimize_scalar

    top = minimize_scalar(
        lambda s: -spline.evaluate(s)[1],
        bounds=(0.1 * spline.period, 0.4 * spline.period),
        method="bounded",
        options={"xatol": 1e-12},
    )
    y_top = spline.evaluate(top.x)[1]
    lam, _ = spline.line_intersections([[0.0, y_top], [0.0, 2 * b]], [1.0, 0.0])
    assert np.sum(np.isfinite(lam[0])) in (1, 2)
    assert np.all(np.abs(lam[0][np.isfinite(lam[0])]) < 1e-2)
    assert np.all(np.isnan(lam[1]))


def test_line_through_knot_reported_once():
    spline, _ = fit_closed_spline(ellipse(2.0, 1.0, n=1000), n_ctrl=50)
    knot_pts = spline.evaluate(spline.knots)
    lam, s = spline.line_intersections(np.zeros((50, 2)), knot_pts)
    assert np.all(np.sum(np.isfinite(lam), axis=1) == 2)
    np.testing.assert_allclose(lam[:, 1], 1.0, atol=1e-9)


def test_fit_takes_a_contour_and_refuses_non_numbers_clearly():
    from planargrasp.shape.analytic import ellipse_points

    contour = ellipse_points(2.0, 1.0, n=400)
    a, _ = fit_closed_spline(contour)
    b, _ = fit_closed_spline(contour.points)
    np.testing.assert_array_equal(a.coef, b.coef)
    with pytest.raises(InputError, match="pts.csv: expected numeric points of shape"):
        fit_closed_spline([["x", "y"], ["1", "a"]], source="pts.csv")
