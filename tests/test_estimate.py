"""Monte Carlo estimator against closed forms, its interval coverage, invariances and errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planargrasp.estimators.mc as estimate_module
from planargrasp.errors import InputError
from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.gripper import Gripper, wrapped_normal_cdf
from planargrasp.grasp.metric import Metric
from planargrasp.shape.classes import load_class
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.affine_space import IDENTITY_Q, AffineShapeSpace
from planargrasp.uncertainty.pose import PoseNoise
from planargrasp.uncertainty.shapes import ShapeSet

SIGMA2 = 0.05


def circle_spline(radius: float = 1.0) -> ClosedBSpline:
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    return fit_closed_spline(radius * np.c_[np.cos(t), np.sin(t)], n_ctrl=64)[0]


def wobbly_spline() -> ClosedBSpline:
    """A non-convex, non-symmetric contour holding the unit disk around the origin."""
    t = np.linspace(0, 2 * np.pi, 1500, endpoint=False)
    r = 1.5 + 0.3 * np.cos(3 * t) + 0.15 * np.sin(5 * t + 0.4)
    return fit_closed_spline(np.c_[1.3 * r * np.cos(t), r * np.sin(t)], n_ctrl=80)[0]


def rounded_rectangle(width: float, height: float, radius: float, n: int) -> np.ndarray:
    """``n`` points at equal arc-length steps, counter-clockwise, from the right side's bottom."""
    hw, hh = width / 2 - radius, height / 2 - radius
    pieces = np.array([2 * hh, np.pi * radius / 2, 2 * hw, np.pi * radius / 2] * 2)
    ends = np.cumsum(pieces)
    s = np.arange(n) * ends[-1] / n
    k = np.searchsorted(ends, s, side="right")
    u = s - (ends - pieces)[k]
    out = np.empty((n, 2))
    corners = np.array([[hw, hh], [-hw, hh], [-hw, -hh], [hw, -hh]])
    for q in range(4):
        c, sn = np.cos(q * np.pi / 2), np.sin(q * np.pi / 2)
        side, arc = k == 2 * q, k == 2 * q + 1
        half, dist = (hh, hw) if q % 2 == 0 else (hw, hh)
        out[side] = np.c_[np.full(side.sum(), dist + radius), u[side] - half] @ [[c, sn], [-sn, c]]
        phi = q * np.pi / 2 + u[arc] / radius
        out[arc] = corners[q] + radius * np.c_[np.cos(phi), np.sin(phi)]
    return out


WOBBLY = wobbly_spline()


@pytest.fixture(scope="module")
def circle() -> ClosedBSpline:
    return circle_spline()


@pytest.fixture(scope="module")
def wobbly() -> ClosedBSpline:
    return WOBBLY


@pytest.fixture(scope="module")
def rectangle() -> ClosedBSpline:
    return fit_closed_spline(rounded_rectangle(4.0, 2.0, 0.05, 4000), n_ctrl=240)[0]


def arc_probability(lo, hi, sigma):
    """P(e mod 2 pi in the arc [lo, hi]) for e ~ N(0, sigma^2), arc length < 2 pi."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, float), np.asarray(hi, float))
    start = np.mod(lo + np.pi, 2 * np.pi) - np.pi
    stop = start + (hi - lo)
    cdf = lambda x: wrapped_normal_cdf(x, sigma=sigma)  # noqa: E731
    inside = cdf(np.minimum(stop, np.pi)) - cdf(start)
    return inside + np.where(stop > np.pi, cdf(stop - 2 * np.pi), 0.0)


def circle_independent_p(delta, mu, sigma2):
    """Centered circle, free fingers: closes iff |wrap(delta + e1 - e2)| >= pi - 2 atan(mu)."""
    c = np.pi - 2 * np.arctan(mu)
    return 1 - arc_probability(-c - delta, c - delta, np.sqrt(2 * sigma2))


def circle_parallel_p(phi, offset, mu, sigma2):
    """Parallel jaw from x0 = (offset, 0) on the unit circle: the chord through x0 at angle phi
    is at distance h = offset |sin phi| from the center and makes the angle asin(h) with both
    normals, so it closes iff offset |sin(phi + e)| <= sin(atan mu)."""
    k = np.sin(np.arctan(mu)) / offset
    if k >= 1:
        return np.ones_like(phi)
    b = np.arcsin(k)
    sigma = np.sqrt(sigma2)
    return arc_probability(-b - phi, b - phi, sigma) + arc_probability(
        np.pi - b - phi, np.pi + b - phi, sigma
    )


def assert_matches(est, p, *, min_covered=0.9):
    """Most Wilson intervals cover ``p``; every estimate within 4 standard errors of it."""
    covered = (est.lower <= p) & (p <= est.upper)
    assert covered.mean() >= min_covered, (est.probability, p)
    se = np.sqrt(np.clip(p * (1 - p), 1e-12, None) / est.n_samples)
    assert np.all(np.abs(est.probability - p) <= 4 * se + 1e-9), (est.probability, p)


# ---------------------------------------------------------------- closed forms
def test_centered_circle_independent_fingers(circle):
    delta = np.linspace(0.6, np.pi, 12)
    theta1 = 0.3 + delta
    est = estimate_mc(
        circle, [0.0, 0.0], theta1, 0.3, metric=Metric.closure(1.0), n_samples=4000, rng=1
    )
    assert_matches(est, circle_independent_p(delta, 1.0, SIGMA2), min_covered=10 / 12)


def test_centered_circle_other_friction(circle):
    delta = np.linspace(1.5, np.pi, 8)
    gripper = Gripper.independent(variance=0.1)
    est = estimate_mc(
        circle,
        [0.0, 0.0],
        -delta,
        0.0,
        gripper=gripper,
        metric=Metric.closure(0.3),
        n_samples=3000,
        rng=2,
    )
    assert_matches(est, circle_independent_p(delta, 0.3, 0.1), min_covered=7 / 8)


def test_parallel_jaw_on_a_centered_circle_always_closes(circle):
    gripper = Gripper.parallel(variance=0.5)
    theta = np.linspace(0, 2 * np.pi, 7)
    est = estimate_mc(
        circle, [0.0, 0.0], theta, theta[::-1], gripper=gripper, metric=Metric.closure(0.2), rng=3
    )
    np.testing.assert_array_equal(est.probability, 1.0)


def test_parallel_jaw_on_an_off_center_circle(circle):
    phi = np.linspace(0, np.pi, 10)
    gripper = Gripper.parallel(variance=SIGMA2)
    est = estimate_mc(
        circle,
        [0.6, 0.0],
        phi,
        0.0,
        gripper=gripper,
        metric=Metric.closure(0.5),
        n_samples=4000,
        rng=4,
    )
    assert_matches(est, circle_parallel_p(phi, 0.6, 0.5, SIGMA2), min_covered=0.9)


def test_scaled_circles_from_a_continuous_affine_space():
    # Random isotropic scale and rotation about the center: the closed form is unchanged.
    def sampler(n, rng):
        q = np.tile(IDENTITY_Q, (n, 1))
        scale, angle = rng.uniform(0.5, 2.0, n), rng.uniform(-1, 1, n)
        q[:, 2] = q[:, 3] = scale * np.cos(angle)
        q[:, 4], q[:, 5] = scale * np.sin(angle), -scale * np.sin(angle)
        return q

    space = AffineShapeSpace(circle_spline(), cov=sampler)
    delta = np.linspace(1.0, np.pi, 6)
    est = estimate_mc(space, [0.0, 0.0], delta, 0.0, n_shapes=40, n_samples=100, rng=5)
    assert est.n_samples == 4000 and est.extra["n_shapes"] == 40
    assert_matches(est, circle_independent_p(delta, 1.0, SIGMA2), min_covered=5 / 6)


def test_weighted_set_uses_the_effective_sample_size():
    shapes = ShapeSet([circle_spline(1.0), circle_spline(3.0)], weights=[0.9, 0.1])
    delta = np.linspace(1.0, np.pi, 6)
    est = estimate_mc(shapes, [0.0, 0.0], delta, 0.0, n_samples=2000, rng=6)
    np.testing.assert_allclose(est.n_samples, 2000 / (0.81 + 0.01))
    assert_matches(est, circle_independent_p(delta, 1.0, SIGMA2), min_covered=5 / 6)


# ---------------------------------------------------------------- rectangles, no noise
EXACT = Gripper(variance=0.0)


@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_rectangle_opposite_faces(rectangle, mu):
    # Right/left faces (x = +-2, normals -+x): closes iff |y1 - y2| <= mu * 4.
    y1, y2 = np.meshgrid(np.linspace(-0.8, 0.8, 9), np.linspace(-0.8, 0.8, 9))
    theta1, theta2 = np.arctan(y1 / 2), np.pi - np.arctan(y2 / 2)
    closes = np.abs(y1 - y2) <= mu * 4
    keep = np.abs(np.abs(y1 - y2) - mu * 4) > 0.02
    est = estimate_mc(
        rectangle, [0.0, 0.0], theta1, theta2, metric=Metric.closure(mu), gripper=EXACT, n_samples=1
    )
    np.testing.assert_array_equal(est.probability[keep], closes[keep])
    # Top/bottom faces (y = +-1): closes iff |x1 - x2| <= mu * 2.
    x1, x2 = y1 * 2, y2 * 2
    theta1, theta2 = np.arctan2(1.0, x1), np.arctan2(-1.0, x2)
    closes = np.abs(x1 - x2) <= mu * 2
    keep = np.abs(np.abs(x1 - x2) - mu * 2) > 0.02
    est = estimate_mc(
        rectangle, [0.0, 0.0], theta1, theta2, metric=Metric.closure(mu), gripper=EXACT, n_samples=1
    )
    np.testing.assert_array_equal(est.probability[keep], closes[keep])


def test_rectangle_adjacent_faces_never_close_below_mu_one(rectangle):
    y1, x2 = np.meshgrid(np.linspace(-0.8, 0.8, 9), np.linspace(-1.8, 1.8, 9))
    theta1, theta2 = np.arctan(y1 / 2), np.arctan2(1.0, x2)  # right face, top face
    est = estimate_mc(
        rectangle,
        [0.0, 0.0],
        theta1,
        theta2,
        metric=Metric.closure(0.95),
        gripper=EXACT,
        n_samples=1,
    )
    np.testing.assert_array_equal(est.probability, 0.0)


# ---------------------------------------------------------------- statistical validity
def test_interval_coverage_over_repeated_runs(circle):
    delta = 1.7
    p = float(circle_independent_p(delta, 1.0, SIGMA2))
    runs = 200
    covered = 0
    for seed in range(runs):
        est = estimate_mc(circle, [0.0, 0.0], delta, 0.0, n_samples=150, rng=seed)
        covered += bool(est.lower <= p <= est.upper)
    binomial_se = np.sqrt(0.95 * 0.05 / runs)
    assert abs(covered / runs - 0.95) <= 3 * binomial_se, covered


# ---------------------------------------------------------------- properties
angles = st.floats(0, 2 * np.pi, allow_nan=False)
plans = st.lists(st.tuples(angles, angles), min_size=1, max_size=5)
fast = settings(max_examples=12, deadline=None)


@fast
@given(plans=plans, seed=st.integers(0, 2**32 - 1))
def test_probability_is_in_the_unit_interval(plans, seed):
    t1, t2 = np.array(plans).T
    est = estimate_mc(WOBBLY, [0.1, -0.2], t1, t2, n_samples=30, rng=seed)
    assert np.all((0 <= est.lower) & (est.lower <= est.probability))
    assert np.all((est.probability <= est.upper) & (est.upper <= 1))


@fast
@given(
    plans=plans,
    alpha=st.floats(-np.pi, np.pi),
    scale=st.floats(0.2, 5.0),
    shift=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    seed=st.integers(0, 2**32 - 1),
)
def test_invariant_under_rotation_translation_and_scale(plans, alpha, scale, shift, seed):
    t1, t2 = np.array(plans).T
    center = np.array([0.2, 0.1])
    matrix = scale * np.array([[np.cos(alpha), -np.sin(alpha)], [np.sin(alpha), np.cos(alpha)]])
    moved = WOBBLY.transformed(matrix, shift)
    kwargs = {"n_samples": 40, "rng": seed}
    before = estimate_mc(WOBBLY, center, t1, t2, **kwargs)
    after = estimate_mc(moved, matrix @ center + shift, t1 + alpha, t2 + alpha, **kwargs)
    # Common random numbers: identical up to a rare indicator flip from rounding.
    np.testing.assert_allclose(after.probability, before.probability, atol=1.5 / 40)


@fast
@given(plans=plans, seed=st.integers(0, 2**32 - 1))
def test_finger_swap_symmetry(plans, seed):
    t1, t2 = np.array(plans).T
    # Without noise the closure indicator is symmetric: exactly equal.
    exact = [
        estimate_mc(WOBBLY, [0.1, 0.0], a, b, gripper=EXACT, n_samples=1).probability
        for a, b in ((t1, t2), (t2, t1))
    ]
    np.testing.assert_array_equal(*exact)
    # With independent noise: equal in distribution.
    one, two = (
        estimate_mc(WOBBLY, [0.1, 0.0], a, b, n_samples=200, rng=seed)
        for a, b in ((t1, t2), (t2, t1))
    )
    se = np.sqrt(one.std_error**2 + two.std_error**2)
    assert np.all(np.abs(one.probability - two.probability) <= 4 * se + 2 / 200)


@fast
@given(
    plans=plans, mus=st.lists(st.floats(0.05, 3.0), min_size=2, max_size=4), seed=st.integers(0, 99)
)
def test_non_decreasing_in_mu(plans, mus, seed):
    t1, t2 = np.array(plans).T
    p = [
        estimate_mc(
            WOBBLY, [0.0, 0.1], t1, t2, metric=Metric.closure(mu), n_samples=40, rng=seed
        ).probability
        for mu in sorted(mus)
    ]
    assert np.all(np.diff(np.array(p), axis=0) >= 0)


# ---------------------------------------------------------------- batch independence
@pytest.mark.parametrize(
    "options",
    [
        {"gripper": Gripper.independent()},
        {"gripper": Gripper.parallel()},
        {"gripper": Gripper.independent(), "pose": PoseNoise(0.05)},
    ],
    ids=["independent", "parallel", "center-noise"],
)
def test_a_plan_alone_equals_the_plan_in_a_batch(wobbly, options, monkeypatch):
    rng = np.random.default_rng(0)
    t1, t2 = rng.uniform(0, 2 * np.pi, (2, 7, 5))
    centers = rng.uniform(-0.3, 0.3, (7, 1, 2))
    kwargs = {**options, "n_samples": 50, "rng": 42}
    batch = estimate_mc([wobbly, wobbly.transformed(np.eye(2) * 1.1)], centers, t1, t2, **kwargs)
    assert batch.shape == (7, 5)
    shapes = [wobbly, wobbly.transformed(np.eye(2) * 1.1)]
    for i, j in [(0, 0), (3, 2), (6, 4)]:
        alone = estimate_mc(shapes, centers[i, 0], t1[i, j], t2[i, j], **kwargs)
        assert alone.shape == ()
        assert alone.probability == batch.probability[i, j]
    monkeypatch.setattr(estimate_module, "_CHUNK", 64)  # plans split into many chunks
    chunked = estimate_mc(shapes, centers, t1, t2, **kwargs)
    np.testing.assert_array_equal(chunked.probability, batch.probability)


def test_reproducible_from_a_seed_and_reports_misses(wobbly):
    a = estimate_mc(wobbly, [0.0, 0.0], [0.0, 1.0], [3.0, 4.0], rng=7)
    b = estimate_mc(wobbly, [0.0, 0.0], [0.0, 1.0], [3.0, 4.0], rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a.probability, b.probability)
    np.testing.assert_array_equal(a.extra["miss_rate"], 0.0)
    outside = estimate_mc(wobbly, [0.0, 9.0], 0.0, 1.0, rng=7)  # center far above: rays miss
    assert outside.probability == 0.0 and outside.extra["miss_rate"] == 1.0


# ---------------------------------------------------------------- the paper's setting on MPEG-7
@pytest.mark.parametrize("name", ["bottle", "key"])
def test_paper_setting_on_mpeg7(mpeg7_dir, name):
    shapes = ShapeSet.from_aligned(load_class(mpeg7_dir, name))
    assert len(shapes) == 20
    theta = np.arange(21) * 2 * np.pi / 21
    t1, t2 = np.meshgrid(theta, theta, indexing="ij")
    gripper = Gripper.independent(variance=0.05)
    est = estimate_mc(
        shapes,
        [0.0, 0.0],
        t1,
        t2,
        gripper=gripper,
        metric=Metric.closure(1.0),
        n_samples=100,
        rng=0,
    )
    p, se = est.probability, est.std_error
    assert est.shape == (21, 21) and est.n_samples == 2000
    assert np.all((p >= 0) & (p <= 1)) and p.max() > 0.5
    upper = np.triu_indices(21, 1)
    close = np.abs(p - p.T) <= 4 * np.sqrt(se**2 + se.T**2) + 1 / 2000
    assert close[upper].mean() >= 0.9
    if name == "bottle":
        pair = estimate_mc(shapes, [0.0, 0.0], [np.pi / 2, 0.0], [-np.pi / 2, np.pi], rng=0)
        across, along = pair.probability
        assert across - along > 4 * np.hypot(*pair.std_error)


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_samples": 0}, "n_samples"),
        ({"n_samples": 2.5}, "n_samples"),
        ({"n_shapes": 0}, "n_shapes"),
        ({"center": [np.nan, 0.0]}, "center: expected finite"),
        ({"center": [0.0, 0.0, 0.0]}, "center: expected shape"),
        ({"theta1": [0.0, np.inf]}, "theta1"),
        ({"theta2": np.nan}, "theta2"),
        ({"theta1": np.zeros(3), "theta2": np.zeros(2)}, "broadcastable"),
        ({"shapes": []}, "shapes: expected at least one"),
        ({"shapes": "circle"}, "shapes: expected a ShapeDistribution"),
        ({"shapes": 3}, "shapes: expected a ShapeDistribution"),
        ({"gripper": "independent"}, "gripper"),
        ({"gripper": PoseNoise(0.05)}, "gripper"),
        ({"metric": 1.0}, "metric"),
        ({"pose": 0.05}, "pose"),
        ({"pose": Gripper()}, "pose"),
        ({"confidence": 1.5}, "confidence"),
    ],
)
def test_validation(circle, kwargs, match):
    args = {"shapes": circle, "center": [0.0, 0.0], "theta1": 0.0, "theta2": np.pi}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        estimate_mc(**args)


@pytest.mark.parametrize("mu", [0.0, -1.0, np.nan, np.inf, True])
def test_validation_of_mu(circle, mu):
    with pytest.raises(InputError, match="mu"):
        estimate_mc(circle, [0.0, 0.0], 0.0, np.pi, metric=Metric.closure(mu))


def test_validation_of_mixed_shape_types(circle):
    with pytest.raises(InputError, match="shapes: expected ClosedBSpline shapes, got ndarray"):
        estimate_mc([circle, circle.coef], [0.0, 0.0], 0.0, np.pi)

    class Broken:
        is_finite = False

        def sample(self, n, *, rng=None):
            return [circle, "not a shape"][:n]

        def enumerate(self):
            raise TypeError

    with pytest.raises(InputError, match="shapes: expected ClosedBSpline shapes, got str"):
        estimate_mc(Broken(), [0.0, 0.0], 0.0, np.pi, n_shapes=2)


def test_validation_of_finite_weights(circle):
    class ZeroWeights:
        is_finite = True

        def sample(self, n, *, rng=None):
            return [circle] * n

        def enumerate(self):
            return [circle, circle], np.zeros(2)

    with pytest.raises(InputError, match="shapes: expected finite weights"):
        estimate_mc(ZeroWeights(), [0.0, 0.0], 0.0, np.pi)
    # With n_shapes the set is sampled instead of enumerated.
    est = estimate_mc(ZeroWeights(), [0.0, 0.0], 0.0, np.pi, n_shapes=3, n_samples=10, rng=0)
    assert est.n_samples == 30 and est.extra["n_shapes"] == 3
