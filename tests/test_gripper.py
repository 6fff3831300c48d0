"""Tests for planargrasp.grasp.gripper (Gripper, wrapped_normal_cdf) and
planargrasp.uncertainty.pose (PoseNoise): statistical checks of the samplers, validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.stats import chi2, norm

from planargrasp.errors import InputError
from planargrasp.grasp.gripper import Gripper, wrapped_normal_cdf
from planargrasp.uncertainty.pose import PoseNoise

ALPHA = 1e-6  # false-failure probability of each statistical check
Z = norm.isf(ALPHA / 2)
N = 200_000


def assert_normal_sample(x: np.ndarray, sigma: float) -> None:
    """Mean 0 (z bound) and variance sigma**2 (chi-square bounds) at level ALPHA each."""
    n = x.size
    assert abs(x.mean()) <= Z * sigma / np.sqrt(n)
    statistic = np.sum((x - x.mean()) ** 2) / sigma**2
    assert chi2.ppf(ALPHA / 2, n - 1) <= statistic <= chi2.isf(ALPHA / 2, n - 1)


def assert_uncorrelated(x: np.ndarray, y: np.ndarray) -> None:
    assert abs(np.corrcoef(x.ravel(), y.ravel())[0, 1]) <= Z / np.sqrt(x.size)


def test_defaults_follow_the_paper():
    gripper = Gripper()
    assert (gripper.variance, gripper.kind, gripper.is_parallel) == (0.05, "independent", False)
    assert gripper.sigma == pytest.approx(np.sqrt(0.05))
    assert Gripper.independent() == gripper
    assert Gripper.parallel().is_parallel
    assert PoseNoise().translation == 0.0
    assert PoseNoise().is_zero
    with pytest.raises(dataclasses.FrozenInstanceError):
        gripper.variance = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        PoseNoise().translation = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("name", ["independent", "parallel"])
def test_constructors_agree(name):
    made = getattr(Gripper, name)(variance=0.2)
    assert made == Gripper.from_name(name, variance=0.2) == Gripper(name, 0.2)
    assert made.kind == name
    assert made.is_parallel == (name == "parallel")


@pytest.mark.parametrize("variance", [0.01, 0.05, 0.5])
def test_independent_errors_are_normal_with_the_variance(variance):
    gripper = Gripper.independent(variance=variance)
    t1, t2 = gripper.sample(0.3, 2.0, n_samples=N, rng=1)
    assert t1.shape == t2.shape == (N,)
    assert_normal_sample(t1 - 0.3, np.sqrt(variance))
    assert_normal_sample(t2 - 2.0, np.sqrt(variance))
    assert_uncorrelated(t1, t2)


def test_parallel_jaw_keeps_the_fingers_opposed():
    gripper = Gripper.parallel(variance=0.05)
    theta1 = np.array([0.0, 1.0, -2.5])
    t1, t2 = gripper.sample(theta1, np.nan, n_samples=N // 3, rng=2)
    assert t1.shape == t2.shape == (3, N // 3)
    # The plan's theta2 (NaN here) is ignored: theta2_e is theta1_e + pi to the last bit.
    np.testing.assert_array_equal(t2, t1 + np.pi)
    np.testing.assert_allclose(t2 - t1, np.pi, rtol=0, atol=1e-14)
    assert_normal_sample(t1 - theta1[:, None], gripper.sigma)


def test_center_noise_is_isotropic_normal():
    center = PoseNoise(translation=0.3).sample([2.0, 3.0], n_samples=N, rng=3)
    assert center.shape == (N, 2)
    assert_normal_sample(center[:, 0] - 2.0, 0.3)
    assert_normal_sample(center[:, 1] - 3.0, 0.3)
    assert_uncorrelated(center[:, 0], center[:, 1])


def test_zero_noise_executes_the_plan():
    t1, t2 = Gripper(variance=0.0).sample(0.1, 0.2, n_samples=3, rng=0)
    np.testing.assert_array_equal(t1, [0.1] * 3)
    np.testing.assert_array_equal(t2, [0.2] * 3)
    center = PoseNoise(translation=0.0).sample([4.0, 5.0], n_samples=3, rng=0)
    np.testing.assert_array_equal(center, [[4.0, 5.0]] * 3)


@pytest.mark.parametrize("kind", ["independent", "parallel"])
def test_plan_shapes_broadcast_with_a_trailing_sample_axis(kind):
    t1, t2 = Gripper.from_name(kind).sample(np.zeros((3, 1)), np.zeros(4), n_samples=7, rng=0)
    assert t1.shape == t2.shape == (3, 4, 7)
    center = PoseNoise(translation=0.1).sample(np.zeros((5, 3, 4, 2)), n_samples=7, rng=0)
    assert center.shape == (5, 3, 4, 7, 2)


def test_samples_per_plan_are_independent_across_plans():
    t1, _ = Gripper(variance=1.0).sample([0.0, 0.0], 0.0, n_samples=N, rng=4)
    assert_uncorrelated(t1[0], t1[1])


def test_rng_follows_spec_7():
    gripper = Gripper()
    first = gripper.sample(0.0, 1.0, n_samples=5, rng=42)
    again = gripper.sample(0.0, 1.0, n_samples=5, rng=np.random.default_rng(42))
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    generator = np.random.default_rng(7)
    one = gripper.sample(0.0, 1.0, n_samples=5, rng=generator)
    two = gripper.sample(0.0, 1.0, n_samples=5, rng=generator)
    assert not np.array_equal(one[0], two[0])
    assert gripper.sample(0.0, 1.0, n_samples=5)[0].shape == (5,)

    pose = PoseNoise(translation=0.2)
    np.testing.assert_array_equal(
        pose.sample([0, 0], n_samples=5, rng=42),
        pose.sample([0, 0], n_samples=5, rng=np.random.default_rng(42)),
    )
    generator = np.random.default_rng(7)
    one_c = pose.sample([0, 0], n_samples=5, rng=generator)
    two_c = pose.sample([0, 0], n_samples=5, rng=generator)
    assert not np.array_equal(one_c, two_c)
    assert pose.sample([0, 0], n_samples=5).shape == (5, 2)


# --- validation ----------------------------------------------------------------------------------


@pytest.mark.parametrize("variance", [-0.1, np.nan, np.inf, "0.05", True, None])
def test_invalid_variance(variance):
    with pytest.raises(InputError, match=r"^variance: expected a finite real number >= 0, got"):
        Gripper(variance=variance)
    with pytest.raises(InputError, match=r"^variance: expected a finite real number >= 0, got"):
        Gripper.parallel(variance=variance)


@pytest.mark.parametrize("translation", [-1.0, np.nan, np.inf, "1"])
def test_invalid_translation(translation):
    with pytest.raises(InputError, match=r"^translation: expected a finite real number >= 0"):
        PoseNoise(translation=translation)


def test_invalid_gripper_lists_the_choices():
    with pytest.raises(InputError, match=r"^gripper: expected one of 'independent', 'parallel'"):
        Gripper(kind="parallel-jaw")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"^gripper: expected one of 'independent', 'parallel'"):
        Gripper.from_name("parallel-jaw")


@pytest.mark.parametrize("n_samples", [0, -3, 2.5, True, "10"])
def test_invalid_n_samples(n_samples):
    with pytest.raises(InputError, match=r"^n_samples: expected an integer >= 1"):
        Gripper().sample(0.0, 1.0, n_samples=n_samples, rng=0)
    with pytest.raises(InputError, match=r"^n_samples: expected an integer >= 1"):
        PoseNoise(translation=0.1).sample([0, 0], n_samples=n_samples, rng=0)


@pytest.mark.parametrize("center", [0.0, [1.0, 2.0, 3.0]])
def test_invalid_center_shape(center):
    with pytest.raises(InputError, match=r"^center: expected shape \(\.\.\., 2\)"):
        PoseNoise().sample(center, n_samples=1, rng=0)


def test_plan_shapes_must_broadcast():
    with pytest.raises(InputError, match="expected broadcastable plan shapes"):
        Gripper().sample(np.zeros(3), np.zeros(4), n_samples=1, rng=0)


# --- wrapped normal ------------------------------------------------------------------------------


def fourier_cdf(x: np.ndarray, sigma: float, terms: int = 400) -> np.ndarray:
    k = np.arange(1, terms + 1)
    series = np.exp(-(k**2) * sigma**2 / 2) * np.sin(k * x[..., None]) / k
    return (x + np.pi) / (2 * np.pi) + series.sum(axis=-1) / np.pi


@pytest.mark.parametrize("sigma", [0.4, 1.0, 3.0, 20.0])
def test_wrapped_normal_cdf_matches_its_fourier_series(sigma):
    x = np.linspace(-np.pi, np.pi, 101)[:-1]
    np.testing.assert_allclose(
        wrapped_normal_cdf(x, sigma=sigma), fourier_cdf(x, sigma), atol=1e-12
    )
    np.testing.assert_allclose(
        wrapped_normal_cdf(x[1:], sigma=sigma) + wrapped_normal_cdf(-x[1:], sigma=sigma), 1.0
    )


def test_wrapped_normal_cdf_limits():
    x = np.array([-10.0, -np.pi, np.pi, 10.0, np.nan])
    np.testing.assert_array_equal(wrapped_normal_cdf(x, sigma=0.7), [0, 0, 1, 1, np.nan])
    np.testing.assert_array_equal(wrapped_normal_cdf([-0.1, 0.0, 0.1], sigma=0.0), [0, 1, 1])
    np.testing.assert_allclose(wrapped_normal_cdf(0.5, sigma=0.05), norm.cdf(10.0), rtol=1e-14)


@pytest.mark.parametrize("sigma", [0.3, 2.0])
def test_wrapped_normal_cdf_matches_sampled_wrapped_errors(sigma):
    theta1, _ = Gripper(variance=sigma**2).sample(1.0, 0.0, n_samples=N, rng=5)
    wrapped = np.sort((theta1 - 1.0 + np.pi) % (2 * np.pi) - np.pi)
    cdf = wrapped_normal_cdf(wrapped, sigma=sigma)
    ranks = np.arange(1, N + 1) / N
    distance = max(np.max(ranks - cdf), np.max(cdf - (ranks - 1 / N)))
    assert distance <= np.sqrt(np.log(2 / ALPHA) / (2 * N))  # Dvoretzky-Kiefer-Wolfowitz


@pytest.mark.parametrize("sigma", [-1.0, np.nan])
def test_wrapped_normal_cdf_rejects_bad_sigma(sigma):
    with pytest.raises(InputError, match=r"^sigma: expected a finite real number >= 0"):
        wrapped_normal_cdf(0.0, sigma=sigma)


@pytest.mark.parametrize("sigma", [1.5, 2.5, 3.1, 3.3, 5.0, 8.0])
def test_wrapped_cdf_series_agree(monkeypatch, sigma):
    """The method of images and the Fourier series give the same CDF (both exact)."""
    from planargrasp.grasp import gripper as module

    x = np.linspace(-4.0, 4.0, 1201)
    monkeypatch.setattr(module, "_FOURIER_SIGMA", np.inf)
    images = module.wrapped_normal_cdf(x, sigma=sigma)
    monkeypatch.setattr(module, "_FOURIER_SIGMA", 0.0)
    fourier = module.wrapped_normal_cdf(x, sigma=sigma)
    np.testing.assert_allclose(fourier, images, atol=2e-15)


def test_huge_noise_is_uniform_and_cheap():
    """Any finite variance: a huge one is the uniform angle (no memory for images)."""
    from planargrasp.estimators.grid import grid_map
    from planargrasp.grasp.metric import Metric
    from planargrasp.shape.analytic import ellipse_points
    from planargrasp.shape.fit import fit_closed_spline
    from planargrasp.uncertainty.shapes import ShapeSet

    x = np.linspace(-np.pi, np.pi, 101)
    np.testing.assert_allclose(
        wrapped_normal_cdf(x, sigma=3e7), (x + np.pi) / (2 * np.pi), atol=1e-15
    )
    shape = ShapeSet([fit_closed_spline(ellipse_points(2.0, 1.0).points, n_ctrl=40)[0]])
    huge = grid_map(
        shape,
        np.zeros(2),
        metric=Metric.closure(0.5),
        resolution=36,
        gripper=Gripper(variance=1e15),
    )
    free = grid_map(
        shape, np.zeros(2), metric=Metric.closure(0.5), resolution=36, gripper=Gripper(variance=0.0)
    )
    # Uniform noise on both fingers: every plan closes with the map's mean probability.
    np.testing.assert_allclose(huge.probability, huge.probability.mean(), atol=1e-12)
    assert huge.probability.mean() == pytest.approx(free.probability.mean(), abs=0.02)
