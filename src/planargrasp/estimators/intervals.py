"""Confidence intervals for two-stage sampling: shapes drawn first, then noise on each shape.

When the shapes are drawn (from a continuous model, or a finite set sampled with ``n_shapes``),
the outcomes on one shape are correlated: they share the shape. The honest standard error of
the average is then that of the per-shape means ``y_i`` (cluster-robust),
``se = sd(y_1 .. y_n) / sqrt(n)``, and for few shapes the interval uses Student's t with
``n - 1`` degrees of freedom. See ``docs/intervals.md`` for which estimator reports which
interval.

* `estimate_from_clusters` (Monte Carlo, sampled shapes): ``p -+ t_{n-1} se``, joined with the
  Wilson interval of the pooled count (``n * m`` draws), clipped to [0, 1]. The expected
  cluster variance is never below the pooled binomial one (it adds the between-shape spread),
  so the join changes little where the t-interval is informative and gives the
  zero-variance case (every shape the same fraction, e.g. all 0 or all 1) a non-zero width.
* `shape_sampling_interval` (grid, sampled shapes: per-shape values are exact noise
  integrals): ``p -+ t_{n-1} se`` clipped to [0, 1]; where ``se == 0`` (all drawn shapes give
  the same value), the Wilson interval of ``n p`` out of ``n`` shapes: a bound that treats each
  shape as one binary trial, the widest case for values in [0, 1].
* One drawn shape (``n = 1``) says nothing about the spread between shapes: both use the Wilson
  interval of one trial and the standard error ``sqrt(p (1 - p))``, the largest standard
  deviation of a [0, 1] variable with mean ``p``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import t as student_t

from planargrasp.errors import InputError
from planargrasp.estimators.result import Estimate, wilson_interval

__all__ = ["estimate_from_clusters", "shape_sampling_interval", "t_interval"]


def _quantile(confidence: float, dof: int) -> float:
    if not (isinstance(confidence, float | int) and 0 < confidence < 1):
        raise InputError(f"expected a number in (0, 1), got {confidence!r}", source="confidence")
    return float(student_t.ppf(0.5 + confidence / 2, dof))


def t_interval(
    p: ArrayLike, std_error: ArrayLike, n: int, *, confidence: float = 0.95
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Student-t interval ``p -+ t_{n-1} std_error`` clipped to [0, 1].

    Parameters
    ----------
    p, std_error : broadcastable arrays
        Mean of ``n`` independent per-shape values and its standard error.
    n : int
        Number of independent values, >= 2.
    confidence : float
        Two-sided level in (0, 1).

    Returns
    -------
    lower, upper : ndarray, shape ``broadcast(p, std_error)``

    Examples
    --------
    >>> lo, hi = t_interval(0.5, 0.1, 10)
    >>> round(float(lo), 4), round(float(hi), 4)
    (0.2738, 0.7262)
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise InputError(f"expected an integer >= 2, got {n!r}", source="n")
    q = _quantile(confidence, int(n) - 1)
    p, se = np.broadcast_arrays(np.asarray(p, float), np.asarray(std_error, float))
    return np.clip(p - q * se, 0.0, 1.0), np.clip(p + q * se, 0.0, 1.0)


def shape_sampling_interval(
    p: ArrayLike, std_error: ArrayLike, n: int, *, confidence: float = 0.95
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Interval of a mean of ``n`` drawn shapes' exact values (the grid estimator).

    Parameters
    ----------
    p, std_error : broadcastable arrays
        Mean of the per-shape values in [0, 1] and its standard error ``sd / sqrt(n)``.
    n : int
        Number of drawn shapes, >= 1.
    confidence : float
        Two-sided level in (0, 1).

    Returns
    -------
    lower, upper : ndarray, shape ``broadcast(p, std_error)``
        `t_interval` where ``std_error > 0`` (and ``n >= 2``), else the Wilson interval of
        ``n p`` successes out of ``n`` (see the module docstring).
    """
    p, se = np.broadcast_arrays(np.asarray(p, float), np.asarray(std_error, float))
    p = np.clip(p, 0.0, 1.0)
    w_lo, w_hi = wilson_interval(p * n, n, confidence=confidence)
    if n < 2:
        return w_lo, w_hi
    t_lo, t_hi = t_interval(p, se, int(n), confidence=confidence)
    spread = np.isfinite(se) & (se > 0)
    return np.where(spread, t_lo, w_lo), np.where(spread, t_hi, w_hi)


def estimate_from_clusters(
    fractions: ArrayLike,
    n_per_cluster: int,
    *,
    method: str,
    confidence: float = 0.95,
    extra: Mapping[str, Any] | None = None,
) -> Estimate:
    """Estimate from per-shape success fractions of equally likely drawn shapes.

    Parameters
    ----------
    fractions : (n, *plan) array
        ``y_i``: successes of shape ``i`` divided by ``n_per_cluster``, in [0, 1].
    n_per_cluster : int
        Draws per shape ``m`` (>= 1).
    method, confidence, extra
        Stored in the `Estimate`.

    Returns
    -------
    Estimate
        ``probability = mean(y)``; ``std_error = max(sd(y) / sqrt(n), sqrt(p (1 - p) / (n m)))``
        (cluster-robust, never below the pooled binomial one); the interval: Student-t with
        ``n - 1`` degrees of freedom joined with the pooled Wilson interval (see the module
        docstring); ``n_samples = n m``; ``interval = "cluster-t"``.

    Examples
    --------
    >>> est = estimate_from_clusters([[0.2], [0.4], [0.6]], 10, method="monte-carlo")
    >>> round(float(est.probability[0]), 3), round(float(est.std_error[0]), 4)
    (0.4, 0.1155)
    """
    y = np.asarray(fractions, dtype=np.float64)
    if y.ndim < 1 or y.shape[0] < 1 or not np.all((y >= 0) & (y <= 1)):
        raise InputError(
            f"expected fractions in [0, 1] of shape (n >= 1, ...), got {y.shape}",
            source="fractions",
        )
    if isinstance(n_per_cluster, bool) or not isinstance(n_per_cluster, int | np.integer):
        raise InputError(f"expected an integer >= 1, got {n_per_cluster!r}", source="n")
    n, m = y.shape[0], int(n_per_cluster)
    if m < 1:
        raise InputError(f"expected an integer >= 1, got {m}", source="n")
    p = y.mean(axis=0)
    pooled = np.sqrt(p * (1 - p) / (n * m))
    lower, upper = wilson_interval(p * (n * m), n * m, confidence=confidence)
    if n == 1:
        se = np.sqrt(p * (1 - p))
        lower, upper = wilson_interval(p, 1, confidence=confidence)
    else:
        cluster = y.std(axis=0, ddof=1) / np.sqrt(n)
        t_lo, t_hi = t_interval(p, cluster, n, confidence=confidence)
        lower, upper = np.minimum(lower, t_lo), np.maximum(upper, t_hi)
        se = np.maximum(cluster, pooled)
    return Estimate(
        probability=p,
        std_error=se,
        lower=lower,
        upper=upper,
        n_samples=n * m,
        method=method,
        confidence=confidence,
        extra=extra or {},
        interval="cluster-t",
    )
