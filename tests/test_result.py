"""Tests for planargrasp.estimators.result: Wilson intervals, coverage, the Estimate value."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.stats import binom, binomtest, norm

from planargrasp.errors import InputError
from planargrasp.estimators.result import (
    Estimate,
    effective_sample_size,
    estimate_from_counts,
    estimate_from_proportion,
    wilson_interval,
)

Z = norm.isf(1e-6 / 2)  # two-sided bound with false-failure probability 1e-6


@pytest.mark.parametrize("confidence", [0.8, 0.95, 0.99])
@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (0, 10), (3, 10), (10, 10), (57, 200)])
def test_wilson_matches_scipy(k, n, confidence):
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    lower, upper = wilson_interval(k, n, confidence=confidence)
    np.testing.assert_allclose([lower, upper], [ci.low, ci.high], rtol=1e-12, atol=1e-15)


def test_wilson_broadcasts():
    k, n = np.arange(5)[:, None], np.array([4, 6, 9])
    lower, upper = wilson_interval(k, n)
    assert lower.shape == upper.shape == (5, 3)
    for i, j in np.ndindex(5, 3):
        expected = wilson_interval(int(k[i, 0]), int(n[j]))
        np.testing.assert_allclose([lower[i, j], upper[i, j]], expected, rtol=1e-15)
    assert np.all(lower <= k / n) and np.all(k / n <= upper)


def test_wilson_of_no_samples_is_nan():
    lower, upper = wilson_interval([0, 2], [0, 4])
    assert np.isnan(lower[0]) and np.isnan(upper[0])
    assert np.isfinite(lower[1]) and np.isfinite(upper[1])


@pytest.mark.parametrize("p", [0.1, 0.3, 0.5, 0.8])
def test_wilson_coverage_at_n_200(p):
    n, draws = 200, 2000
    k = np.arange(n + 1)
    lower, upper = wilson_interval(k, n)
    exact = binom.pmf(k, n, p)[(lower <= p) & (p <= upper)].sum()
    assert abs(exact - 0.95) <= 0.01  # Wilson's coverage oscillates about the nominal level
    successes = np.random.default_rng(11).binomial(n, p, size=draws)
    lower, upper = wilson_interval(successes, n)
    covered = np.mean((lower <= p) & (p <= upper))
    assert abs(covered - exact) <= Z * np.sqrt(exact * (1 - exact) / draws)
    assert abs(covered - 0.95) <= Z * np.sqrt(0.95 * 0.05 / draws) + 0.01


@pytest.mark.parametrize(
    ("successes", "n", "match"),
    [
        (3, 2, r"^successes: expected 0 <= successes <= n"),
        (-1, 2, r"^successes: expected 0 <= successes <= n"),
        (np.nan, 2, r"^successes: expected 0 <= successes <= n"),
        (0, -1, r"^n: expected finite sample sizes >= 0"),
        (0, np.inf, r"^n: expected finite sample sizes >= 0"),
    ],
)
def test_wilson_rejects_bad_counts(successes, n, match):
    with pytest.raises(InputError, match=match):
        wilson_interval(successes, n)


@pytest.mark.parametrize("confidence", [0, 1, 1.5, -0.1, np.nan, "0.95"])
def test_wilson_rejects_bad_confidence(confidence):
    with pytest.raises(InputError, match=r"^confidence: expected a number in \(0, 1\)"):
        wilson_interval(1, 2, confidence=confidence)


def test_estimate_from_counts():
    est = estimate_from_counts([[0, 3, 10]], 10, method="mc", extra={"seed": 1})
    assert est.shape == (1, 3)
    np.testing.assert_allclose(est.probability, [[0.0, 0.3, 1.0]])
    np.testing.assert_allclose(est.std_error, [[0.0, np.sqrt(0.3 * 0.7 / 10), 0.0]])
    lower, upper = wilson_interval([0, 3, 10], 10)
    np.testing.assert_array_equal(est.lower, lower[None])
    np.testing.assert_array_equal(est.upper, upper[None])
    assert est.n_samples == 10 and isinstance(est.n_samples, int)
    assert (est.method, est.confidence, dict(est.extra)) == ("mc", 0.95, {"seed": 1})


def test_estimate_with_varying_sample_sizes_keeps_them():
    est = estimate_from_counts([1, 2, 0], [2, 4, 0], method="grid", confidence=0.9)
    np.testing.assert_array_equal(est.n_samples, [2, 4, 0])
    np.testing.assert_array_equal(est.probability[:2], [0.5, 0.5])
    assert np.isnan(est.probability[2]) and np.isnan(est.lower[2]) and np.isnan(est.std_error[2])
    assert est.confidence == 0.9


def test_estimate_is_immutable():
    est = estimate_from_counts([1, 2], 4, method="mc", extra={"a": 1})
    with pytest.raises(dataclasses.FrozenInstanceError):
        est.method = "x"  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        est.probability[0] = 1.0
    with pytest.raises(TypeError):
        est.extra["a"] = 2  # type: ignore[index]


def test_estimate_copies_its_inputs():
    p = np.array([0.5])
    est = Estimate(p, [0.1], [0.3], [0.7], n_samples=10, method="m")
    p[0] = 0.0
    assert est.probability[0] == 0.5


def test_estimate_checks_shapes_and_confidence():
    with pytest.raises(
        InputError, match=r"^lower: expected shape \(2,\) of probability, got \(3,\)"
    ):
        Estimate([0.5, 0.5], [0.1, 0.1], [0.1, 0.2, 0.3], [0.9, 0.9], n_samples=10, method="m")
    with pytest.raises(InputError, match=r"^n_samples: expected shape \(\) or \(2,\), got \(3,\)"):
        Estimate([0.5, 0.5], [0.1, 0.1], [0.1, 0.2], [0.9, 0.9], n_samples=[1, 2, 3], method="m")
    with pytest.raises(InputError, match=r"^confidence: expected a number in \(0, 1\)"):
        Estimate(0.5, 0.1, 0.2, 0.8, n_samples=10, method="m", confidence=95)


def test_estimate_from_proportion_agrees_with_counts_for_whole_sizes():
    weighted = estimate_from_proportion([0.25, 0.5], 8.0, method="weighted")
    counted = estimate_from_counts([2, 4], 8, method="weighted")
    for name in ("probability", "std_error", "lower", "upper"):
        np.testing.assert_allclose(getattr(weighted, name), getattr(counted, name), rtol=1e-14)
    np.testing.assert_array_equal(weighted.n_samples, [8.0, 8.0])


def test_estimate_from_proportion_with_no_effective_samples_is_nan():
    est = estimate_from_proportion(0.0, 0.0, method="weighted")
    assert np.isnan(est.probability) and np.isnan(est.lower) and np.isnan(est.upper)


@pytest.mark.parametrize(
    ("probability", "n_effective", "match"),
    [
        (1.5, 2.0, r"^probability: expected values in \[0, 1\]"),
        (np.nan, 2.0, r"^probability: expected values in \[0, 1\]"),
        (0.5, -1.0, r"^n_effective: expected finite sizes >= 0"),
    ],
)
def test_estimate_from_proportion_validates(probability, n_effective, match):
    with pytest.raises(InputError, match=match):
        estimate_from_proportion(probability, n_effective, method="weighted")


def test_effective_sample_size():
    weights = np.array([[1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 5.0, 0.0], [0.0] * 4, [1, 1, 2, 2]])
    np.testing.assert_allclose(effective_sample_size(weights), [4.0, 1.0, 0.0, 36 / 10])
    np.testing.assert_allclose(effective_sample_size(weights.T, axis=0), [4.0, 1.0, 0.0, 3.6])
    with pytest.raises(InputError, match=r"^weights: expected finite weights >= 0"):
        effective_sample_size([1.0, -1.0])


# ---------------------------------------------------------------- two-stage (cluster) intervals
def test_t_wilson_is_wilson_with_the_t_quantile():
    from scipy.stats import t as student_t

    from planargrasp.estimators.intervals import t_wilson_interval

    lo, hi = t_wilson_interval(0.3, 50.0, 1_000_000)  # t -> normal: the Wilson interval
    w_lo, w_hi = wilson_interval(15, 50)
    np.testing.assert_allclose([lo, hi], [w_lo, w_hi], rtol=1e-5)
    lo5, hi5 = t_wilson_interval(0.3, 50.0, 5)  # wider with 4 degrees of freedom
    assert lo5 < lo and hi5 > hi
    z = student_t.ppf(0.975, 4)
    center = (0.3 + z**2 / 100) / (1 + z**2 / 50)
    np.testing.assert_allclose((lo5 + hi5) / 2, center)
    with pytest.raises(InputError, match="integer >= 2"):
        t_wilson_interval(0.3, 50.0, 1)


def test_cluster_estimate_uses_the_spread_of_the_shape_means():
    from planargrasp.estimators.intervals import estimate_from_clusters

    y = np.array([[0.1, 0.5], [0.9, 0.5], [0.2, 0.5], [0.8, 0.5]])  # (shapes, plans)
    est = estimate_from_clusters(y, 100, method="mc")
    assert est.interval == "cluster-t" and est.n_samples == 400
    np.testing.assert_allclose(est.probability, [0.5, 0.5])
    np.testing.assert_allclose(est.std_error[0], y[:, 0].std(ddof=1) / 2)
    # No spread between shapes: the pooled binomial standard error and Wilson-like width.
    np.testing.assert_allclose(est.std_error[1], np.sqrt(0.25 / 400))
    assert est.upper[0] - est.lower[0] > 5 * (est.upper[1] - est.lower[1])


@pytest.mark.parametrize("value", [0.0, 1.0])
def test_cluster_estimate_all_equal_has_a_nonzero_width(value):
    from planargrasp.estimators.intervals import estimate_from_clusters

    est = estimate_from_clusters(np.full((10, 1), value), 20, method="mc")
    lo, hi = wilson_interval(200 * value, 200)
    width = float(est.upper[0] - est.lower[0])
    assert width > 0 and est.lower[0] <= value <= est.upper[0]
    assert width >= float(hi - lo)  # t quantile: a bit wider


def test_one_drawn_shape_gives_the_widest_interval():
    from planargrasp.estimators.intervals import estimate_from_clusters, shape_sampling_interval

    est = estimate_from_clusters([[0.5]], 1000, method="mc")
    np.testing.assert_allclose(est.std_error, 0.5)
    np.testing.assert_allclose([est.lower[0], est.upper[0]], np.ravel(wilson_interval(0.5, 1)))
    lo, hi = shape_sampling_interval(0.5, 0.5, 1)
    np.testing.assert_allclose([lo, hi], np.ravel(wilson_interval(0.5, 1)))
    lo, hi = shape_sampling_interval([0.2, 1.0], [0.0, 0.0], 10)  # no spread: over 10 shapes
    np.testing.assert_allclose([lo, hi], wilson_interval([2.0, 10.0], 10))


def test_cluster_estimate_validates():
    from planargrasp.estimators.intervals import estimate_from_clusters

    with pytest.raises(InputError, match=r"fractions in \[0, 1\]"):
        estimate_from_clusters([[1.5]], 10, method="mc")
    with pytest.raises(InputError, match="integer >= 1"):
        estimate_from_clusters([[0.5]], 0, method="mc")
    with pytest.raises(InputError, match="expected a str"):
        Estimate(0.5, 0.1, 0.3, 0.7, 10, "x", interval=3)
