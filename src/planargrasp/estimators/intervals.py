"""Confidence intervals for two-stage sampling: shapes drawn first, then noise on each shape.

When the shapes are drawn (from a continuous model, or a finite set sampled with ``n_shapes``),
the outcomes on one shape are correlated: they share the shape. The honest standard error of
the average is then that of the per-shape means ``y_i`` (cluster-robust),
``se = sd(y_1 .. y_n) / sqrt(n)``, and for few shapes the interval needs a small-sample
quantile. Both estimators use the Wilson interval at the *effective* sample size
``n_eff = p (1 - p) / se**2`` with Student's ``t`` quantile at ``n - 1`` degrees of freedom in
place of the normal one (`t_wilson_interval`; the design-effect corrected score interval of
survey statistics, Korn & Graubard 1998, Kott & Carr 1997). Against the symmetric
``p -+ t se`` it keeps the Wilson asymmetry near 0 and 1: in our coverage runs (10 shapes,
P 0.4-0.8) ``p -+ t se`` covered 92-96%, this 94-97%. ``interval = "cluster-t"``.

* `estimate_from_clusters` (Monte Carlo): ``se`` never below the pooled binomial
  ``sqrt(p (1 - p) / (n m))`` (``n_eff <= n m``; the expected cluster variance is never below
  it, as it adds the between-shape spread), so where every shape gives the same fraction (all
  0 or all 1, say) the interval is the pooled Wilson interval of the ``n m`` draws, not empty.
* `shape_sampling_interval` (grid: per-shape values are exact noise integrals, no pooled
  count): where ``se == 0`` (all drawn shapes give the same value), the Wilson interval of
  ``n p`` out of ``n`` shapes, a bound that treats each shape as one binary trial (the widest
  case for values in [0, 1]).
* One drawn shape (``n = 1``) says nothing about the spread between shapes: both use the Wilson
  interval of one trial and the standard error ``sqrt(p (1 - p))``, the largest standard
  deviation of a [0, 1] variable with mean ``p``.

See ``docs/intervals.md`` for which estimator reports which interval.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import stdtrit  # Student's t quantile, without importing scipy.stats

from planargrasp.errors import InputError
from planargrasp.estimators.result import Estimate, wilson_interval

__all__ = ["estimate_from_clusters", "shape_sampling_interval", "t_wilson_interval"]


def t_wilson_interval(
    p: ArrayLike, n_effective: ArrayLike, n: int, *, confidence: float = 0.95
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Wilson interval at an effective sample size with Student's t quantile.

    Parameters
    ----------
    p : array
        Estimated proportion, in [0, 1].
    n_effective : array, broadcastable with ``p``
        ``p (1 - p) / se**2``, > 0.
    n : int
        Number of independent clusters (shapes), >= 2: the quantile has ``n - 1`` degrees of
        freedom.
    confidence : float
        Two-sided level in (0, 1).

    Returns
    -------
    lower, upper : ndarray, shape ``broadcast(p, n_effective)``
        The Wilson formula (`planargrasp.estimators.result.wilson_interval`) with
        ``z = t_{n-1}((1 + confidence) / 2)``, clipped to [0, 1] (exactly 0 at ``p = 0`` and
        1 at ``p = 1``).

    Examples
    --------
    >>> lo, hi = t_wilson_interval(0.5, 25.0, 10)
    >>> round(float(lo), 4), round(float(hi), 4)
    (0.2939, 0.7061)
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise InputError(f"expected an integer >= 2, got {n!r}", source="n")
    if not (isinstance(confidence, float | int) and 0 < confidence < 1):
        raise InputError(f"expected a number in (0, 1), got {confidence!r}", source="confidence")
    z = float(stdtrit(int(n) - 1, 0.5 + confidence / 2))
    p, m = np.broadcast_arrays(np.asarray(p, float), np.asarray(n_effective, float))
    scale = 1 + z**2 / m
    center = (p + z**2 / (2 * m)) / scale
    half = z / scale * np.sqrt(p * (1 - p) / m + z**2 / (4 * m**2))
    lower = np.where(p == 0, 0.0, np.clip(center - half, 0.0, 1.0))
    return lower, np.where(p == 1, 1.0, np.clip(center + half, 0.0, 1.0))


def _n_effective(p: np.ndarray, se: np.ndarray, cap: float) -> np.ndarray:
    """``p (1 - p) / se**2``, at most ``cap`` (also where ``se == 0``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        n_eff = np.where(se > 0, p * (1 - p) / se**2, cap)
    return np.clip(n_eff, 1.0, cap)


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
        `t_wilson_interval` where ``std_error > 0`` (and ``n >= 2``), else the Wilson interval
        of ``n p`` successes out of ``n`` (see the module docstring).
    """
    p, se = np.broadcast_arrays(np.asarray(p, float), np.asarray(std_error, float))
    p = np.clip(p, 0.0, 1.0)
    w_lo, w_hi = wilson_interval(p * n, n, confidence=confidence)
    if n < 2:
        return w_lo, w_hi
    spread = np.isfinite(se) & (se > 0)
    t_lo, t_hi = t_wilson_interval(p, _n_effective(p, se, np.inf), int(n), confidence=confidence)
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
    fractions : ``(n, *plan)`` array
        ``y_i``: successes of shape ``i`` divided by ``n_per_cluster``, in [0, 1].
    n_per_cluster : int
        Draws per shape ``m`` (>= 1).
    method, confidence, extra
        Stored in the `Estimate`.

    Returns
    -------
    Estimate
        ``probability = mean(y)``; ``std_error = max(sd(y) / sqrt(n), sqrt(p (1 - p) / (n m)))``
        (cluster-robust, never below the pooled binomial one); the interval:
        `t_wilson_interval` at ``n_eff = p (1 - p) / std_error**2`` (see the module
        docstring); ``n_samples = n m``; ``interval = "cluster-t"``.

    Examples
    --------
    >>> est = estimate_from_clusters([[0.2], [0.4], [0.6]], 10, method="mc")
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
    if n == 1:
        se = np.sqrt(p * (1 - p))
        lower, upper = wilson_interval(p, 1, confidence=confidence)
    else:
        cluster = y.std(axis=0, ddof=1) / np.sqrt(n)
        se = np.maximum(cluster, np.sqrt(p * (1 - p) / (n * m)))
        n_eff = _n_effective(p, se, float(n * m))
        lower, upper = t_wilson_interval(p, n_eff, n, confidence=confidence)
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
