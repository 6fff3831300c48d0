"""Continuous shape distributions: Eq. 5 structure, spreads against their covariances, PCA."""

import numpy as np
import pytest

from planargrasp.errors import InputError
from planargrasp.shape.classes import load_class
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.affine_space import IDENTITY_Q, AffineShapeSpace
from planargrasp.uncertainty.matching import MatchingErrorModel
from planargrasp.uncertainty.pca import PCAShapeModel
from planargrasp.uncertainty.shapes import ShapeDistribution


def ellipse(a: float = 2.0, b: float = 1.0, n_ctrl: int = 48, phase: float = 0.0) -> ClosedBSpline:
    t = phase + np.linspace(0, 2 * np.pi, 800, endpoint=False)
    return fit_closed_spline(np.c_[a * np.cos(t), b * np.sin(t)], n_ctrl=n_ctrl)[0]


@pytest.fixture(scope="module")
def base() -> ClosedBSpline:
    return ellipse()


def assert_covariance(samples: np.ndarray, mean: np.ndarray, cov: np.ndarray, k: float = 5.0):
    """Sample mean and covariance within ``k`` standard errors of the truth, entrywise."""
    n = len(samples)
    var = np.diag(cov)
    assert np.all(np.abs(samples.mean(axis=0) - mean) <= k * np.sqrt(var / n) + 1e-12)
    se = np.sqrt((cov**2 + np.outer(var, var)) / n)  # Var(S_ij) of Gaussian data
    assert np.all(np.abs(np.cov(samples.T) - cov) <= k * se + 1e-12)


# ---------------------------------------------------------------- affine shape space (Eqs. 4-5)
def test_w_columns_follow_eq5(base):
    n = base.n_ctrl
    z = np.linspace(-1, 1, n)
    w = AffineShapeSpace(base, z, cov=np.zeros((8, 8))).W
    x, y = base.coef.T
    one, zero = np.ones(n), np.zeros(n)
    expected = [(one, zero), (zero, one), (x, zero), (zero, y), (zero, x), (y, zero), (z, zero)]
    expected.append((zero, z))
    assert w.shape == (2 * n, 8)
    for k, (top, bottom) in enumerate(expected):
        np.testing.assert_array_equal(w[:n, k], top)
        np.testing.assert_array_equal(w[n:, k], bottom)


def test_identity_q_is_the_base_and_the_alternative_order_is_not(base):
    space = AffineShapeSpace(base, cov=np.zeros((8, 8)))
    np.testing.assert_allclose(space.shape_from_q(IDENTITY_Q).coef, base.coef, atol=1e-15)
    # [0, 0, 1, 0, 0, 1, 0, 0] reads Eq. 5 as x' = x + y, y' = 0: a degenerate curve.
    flat = space.shape_from_q([0, 0, 1, 0, 0, 1, 0, 0]).coef
    np.testing.assert_allclose(flat[:, 0], base.coef.sum(axis=1))
    np.testing.assert_allclose(flat[:, 1], 0.0)


def test_q_meaning_translation_linear_map_and_depth(base):
    n = base.n_ctrl
    z = np.linspace(0, 1, n)
    space = AffineShapeSpace(base, z, cov=np.zeros((8, 8)))
    q = np.array([0.5, -1.0, 1.1, 0.9, 0.2, -0.3, 0.4, -0.6])
    got = space.shape_from_q(q).coef
    m = np.array([[q[2], q[5], q[6]], [q[4], q[3], q[7]]])
    points3d = np.c_[base.coef, z]
    np.testing.assert_allclose(got, points3d @ m.T + q[:2], atol=1e-13)
    np.testing.assert_allclose(got, (space.W @ q).reshape(2, n).T, atol=1e-13)


def test_gaussian_q_has_the_given_mean_and_covariance(base):
    rng = np.random.default_rng(1)
    a = rng.normal(size=(8, 8)) * 0.05
    cov = a @ a.T + np.diag(np.full(8, 1e-3))
    mean = IDENTITY_Q + np.r_[0.3, -0.2, np.zeros(6)]
    space = AffineShapeSpace(base, np.linspace(-0.5, 0.5, base.n_ctrl), mean, cov)
    q = space.sample_q(4000, rng=2)
    assert q.shape == (4000, 8)
    assert_covariance(q, mean, cov)


def test_samples_are_w_q_splines_from_a_sampler(base):
    fixed = IDENTITY_Q + np.r_[1.0, 2.0, 0.1, -0.1, 0.05, 0.0, 0.0, 0.0]
    space = AffineShapeSpace(base, cov=lambda n, rng: np.tile(fixed, (n, 1)))
    shapes = space.sample(3, rng=0)
    assert isinstance(space, ShapeDistribution) and not space.is_finite
    assert len(shapes) == 3 and all(isinstance(s, ClosedBSpline) for s in shapes)
    np.testing.assert_allclose(shapes[0].coef, (space.W @ fixed).reshape(2, -1).T)
    assert shapes[0].period == pytest.approx(shapes[0].length)


def test_mirror_images_are_redrawn(base):
    def sampler(n, rng):
        q = np.tile(IDENTITY_Q, (n, 1))
        q[:, 2] = rng.choice([-1.0, 1.0], size=n)  # half of them reflect x
        return q

    space = AffineShapeSpace(base, cov=sampler)
    q = space.sample_q(200, rng=3)
    assert np.all(q[:, 2] == 1.0)
    assert all(s.area > 0 for s in space.sample(20, rng=4))
    mirror = IDENTITY_Q * [1, 1, -1, 1, 1, 1, 1, 1]
    always = AffineShapeSpace(base, cov=lambda n, rng: np.tile(mirror, (n, 1)))
    with pytest.raises(InputError, match="mirror"):
        always.sample(2, rng=0)


def test_continuous_models_cannot_be_enumerated(base):
    models = [
        AffineShapeSpace(base, cov=np.zeros((8, 8))),
        MatchingErrorModel(base, [[0, 0], [1, 0], [0, 1]], 0.1),
        PCAShapeModel(base.coef.T.reshape(-1), np.zeros((0, 2 * base.n_ctrl)), [], 1.0, 0.0),
    ]
    for model in models:
        assert not model.is_finite
        with pytest.raises(TypeError, match="sample"):
            model.enumerate()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cov": np.eye(7)}, "cov"),
        ({"cov": -np.eye(8)}, "cov: expected a symmetric positive"),
        ({"cov": np.triu(np.ones((8, 8)))}, "cov: expected a symmetric"),
        ({"cov": None}, "cov: expected an"),
        ({"cov": np.eye(8), "mean": np.zeros(7)}, "mean"),
        ({"cov": lambda n, rng: np.zeros((n, 8)), "mean": IDENTITY_Q}, "mean: a sampler"),
        ({"cov": np.eye(8), "base_z": np.zeros(3)}, "base_z"),
    ],
)
def test_affine_space_validation(base, kwargs, match):
    with pytest.raises(InputError, match=match):
        AffineShapeSpace(base, **kwargs)


def test_affine_space_validation_of_base_and_sampler(base):
    with pytest.raises(InputError, match="base: expected a ClosedBSpline"):
        AffineShapeSpace(base.coef, cov=np.eye(8))
    bad = AffineShapeSpace(base, cov=lambda n, rng: np.zeros((n, 7)))
    with pytest.raises(InputError, match="q_sampler"):
        bad.sample(2, rng=0)


# ---------------------------------------------------------------- matching errors (Figs. 1-2)
@pytest.fixture(scope="module")
def keypoints() -> np.ndarray:
    return np.random.default_rng(10).uniform(-2, 2, size=(12, 2))


OBSERVED = np.array([[1.2, 0.3, 5.0], [-0.1, 0.8, -2.0]])


def test_noise_free_matching_recovers_the_front_view(base, keypoints):
    scene = base.transformed(OBSERVED[:, :2], OBSERVED[:, 2])
    model = MatchingErrorModel(scene, keypoints, 0.0, OBSERVED)
    np.testing.assert_allclose(model.sample_affine(3, rng=0), np.tile(OBSERVED, (3, 1, 1)))
    for shape in [model.front_view, *model.sample(2, rng=1)]:
        np.testing.assert_allclose(shape.coef, base.coef, atol=1e-12)


def test_fitted_affine_spread_matches_the_analytic_covariance(base, keypoints):
    model = MatchingErrorModel(base, keypoints, 0.05, OBSERVED)
    fits = model.sample_affine(4000, rng=11)
    assert fits.shape == (4000, 2, 3)
    cov = model.affine_covariance()
    assert cov.shape == (6, 6)
    np.testing.assert_allclose(cov[:3, 3:], 0.0)  # the two rows are independent
    np.testing.assert_allclose(cov[:3, :3], cov[3:, 3:])
    assert_covariance(fits.reshape(-1, 6), OBSERVED.reshape(-1), cov)


def test_matching_samples_are_inverse_fits_applied_to_the_outline(base, keypoints):
    model = MatchingErrorModel(base, keypoints, 0.05, OBSERVED)
    fit = model.sample_affine(1, rng=5)[0]
    inv = np.linalg.inv(fit[:, :2])
    np.testing.assert_allclose(
        model.sample(1, rng=5)[0].coef, base.coef @ inv.T - inv @ fit[:, 2], atol=1e-12
    )
    shapes = model.sample(30, rng=6)
    assert all(s.area > 0 for s in shapes)
    areas = np.array([s.area for s in shapes])
    assert areas.std() > 0  # the outline is uncertain


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([[0, 0], [1, 1], [2, 2]], 0.1), "keypoints: expected keypoints not all on one line"),
        (([[0, 0], [1, 0]], 0.1), "keypoints"),
        (([[0, 0], [1, 0], [0, 1]], -0.1), "noise_sigma"),
        (([[0, 0], [1, 0], [0, 1]], 0.1, np.zeros((2, 3))), "observed_transform"),
        (([[0, 0], [1, 0], [0, 1]], 0.1, np.eye(2)), "observed_transform"),
    ],
)
def test_matching_validation(base, args, match):
    with pytest.raises(InputError, match=match):
        MatchingErrorModel(base, *args)


# ---------------------------------------------------------------- PCA shape model
@pytest.fixture(scope="module")
def ellipses() -> list[ClosedBSpline]:
    rng = np.random.default_rng(20)
    return [
        ellipse(a, b, n_ctrl=40, phase=ph)
        for a, b, ph in zip(
            rng.uniform(1.6, 2.4, 15), rng.uniform(0.8, 1.2, 15), rng.uniform(0, 6, 15), strict=True
        )
    ]


def test_pca_ratios_and_modes(ellipses):
    model = PCAShapeModel.fit(ellipses, n_ctrl=32)
    ratio = model.explained_variance_ratio
    assert model.n_ctrl == 32 and model.modes.shape == (len(ratio), 64)
    assert 0.95 <= ratio.sum() <= 1 + 1e-12
    assert np.all(np.diff(model.variances) <= 0)
    np.testing.assert_allclose(model.modes @ model.modes.T, np.eye(len(ratio)), atol=1e-10)
    # Two parameters (the semi-axes) make the family: two modes explain nearly everything.
    assert PCAShapeModel.fit(ellipses, n_ctrl=32, n_modes=2).explained_variance_ratio.sum() > 0.99
    full = PCAShapeModel.fit(ellipses, n_ctrl=32, n_modes=len(ellipses) - 1)
    assert full.explained_variance_ratio.sum() == pytest.approx(1.0)


def test_pca_correspondence_ignores_where_the_parameter_starts():
    # The same curve with its parameter origin moved: resampled coefficients must coincide.
    shapes = [ellipse(2.0, 1.0, n_ctrl=40, phase=ph) for ph in (0.0, 1.0, 2.5, 4.0)]
    model = PCAShapeModel.fit(shapes, n_ctrl=40)
    assert model.total_variance < 1e-6 * np.mean(model.mean**2)
    start = model.mean_shape.evaluate(0.0)
    np.testing.assert_allclose(start, [2.0, 0.0], atol=2e-3)  # starts on the +x axis


def test_pca_zero_variance_samples_are_the_mean(base):
    n = base.n_ctrl
    mean = base.coef.T.reshape(-1)
    model = PCAShapeModel(mean, np.eye(2 * n)[:3], np.zeros(3), base.period, 0.0)
    for shape in model.sample(3, rng=0):
        np.testing.assert_array_equal(shape.coef, base.coef)
    np.testing.assert_array_equal(model.mean_shape.coef, base.coef)


def test_pca_sample_mean_is_the_mean_shape(ellipses):
    model = PCAShapeModel.fit(ellipses, n_ctrl=32)
    draws = model.sample_coefficients(3000, rng=21)
    sd = np.sqrt((model.variances[:, None] * model.modes**2).sum(axis=0))
    assert np.all(np.abs(draws.mean(axis=0) - model.mean) <= 5 * sd / np.sqrt(3000) + 1e-12)
    shapes = model.sample(5, rng=22)
    assert all(s.n_ctrl == 32 and s.area > 0 and s.period == model.period for s in shapes)


def test_pca_on_mpeg7_bottles(mpeg7_dir):
    bottles = [a.spline for a in load_class(mpeg7_dir, "bottle")]
    model = PCAShapeModel.fit(bottles, explained=0.9)
    assert 1 <= len(model.variances) <= 19 and model.explained_variance_ratio.sum() >= 0.9
    assert model.mean_shape.area > 0
    assert all(s.area > 0 for s in model.sample(10, rng=0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_modes": 99}, "n_modes"),
        ({"explained": 0.0}, "explained"),
        ({"explained": 1.5}, "explained"),
        ({"n_ctrl": 3}, "n_ctrl"),
    ],
)
def test_pca_validation(ellipses, kwargs, match):
    with pytest.raises(InputError, match=match):
        PCAShapeModel.fit(ellipses[:4], **kwargs)


def test_pca_validation_of_inputs(ellipses):
    with pytest.raises(InputError, match="shapes: expected at least 2"):
        PCAShapeModel.fit(ellipses[:1])
    with pytest.raises(InputError, match="shapes: expected a ClosedBSpline"):
        PCAShapeModel.fit([ellipses[0], "bottle"])
    with pytest.raises(InputError, match="variances"):
        PCAShapeModel(ellipses[0].coef.T.reshape(-1), np.zeros((1, 80)), [-1.0], 1.0, 0.0)


# ---------------------------------------------------------------- what load_class returns
def test_models_accept_aligned_shapes_and_shape_sets(mpeg7_dir):
    from planargrasp.uncertainty.shapes import ShapeSet

    files = sorted(mpeg7_dir.glob("bottle-*.png"))[:3]
    aligned = load_class(None, "", files=files)
    splines = [a.spline for a in aligned]
    pca = PCAShapeModel.fit(aligned, n_ctrl=24)
    np.testing.assert_array_equal(pca.mean, PCAShapeModel.fit(splines, n_ctrl=24).mean)
    np.testing.assert_array_equal(pca.mean, PCAShapeModel.fit(ShapeSet(aligned), n_ctrl=24).mean)
    for one in (aligned[0], aligned[:1], ShapeSet(aligned[:1])):
        space = AffineShapeSpace(one, cov=np.zeros((8, 8)))
        assert space.base is splines[0]
        model = MatchingErrorModel(one, splines[0].coef[:4], 0.0)
        assert model.outline is splines[0]
    with pytest.raises(InputError, match="expected one shape, got 3"):
        AffineShapeSpace(aligned, cov=np.zeros((8, 8)))
    with pytest.raises(InputError, match="ClosedBSpline or AlignedShape"):
        PCAShapeModel.fit(["a", "b"])
