"""Metric maps (friction law, Ferrari-Canny epsilon) in the multi-center grid estimator.

`planargrasp.estimators.multicenter` calls `accumulate` instead of its fixed-``mu`` kernels when
it is given a metric, and `finish` on the smoothed map: the per-pair values and cell rules are
those of the single-center grid estimator (`planargrasp.estimators.metrics.accumulate`,
`planargrasp.estimators._metric_kernels`) on the same stacked contacts, so a multi-center map
equals `planargrasp.estimators.grid.grid_map` with the same ``friction`` / ``quality``.

The metric kernels hold the Python lock, so `threads_for_centers` runs the centers one at a
time and the kernels use Numba's threads instead.
"""

from __future__ import annotations

import numba
import numpy as np

from planargrasp.estimators import metrics as _metrics

__all__ = ["MultiMetric", "accumulate", "finish", "prepare", "threads_for_centers"]

_THREADED_PAIRS = 1 << 12  # pairs per shape from which the kernel runs on Numba's threads
MultiMetric = tuple  # (law, quality, cache): cache holds the kernels' kind, params and table


def prepare(law: object, quality: object, mu: float) -> MultiMetric | None:
    """The metric argument of `planargrasp.estimators.multicenter.center_maps`.

    Parameters
    ----------
    law : FrictionLaw or None
        A non-degenerate friction law (`planargrasp.grasp.metric.Metric`), or
        None for a fixed ``mu``.
    quality : Quality or None
        The Ferrari-Canny metric (at the fixed ``mu``), or None for closure.
    mu : float
        The fixed friction coefficient (of the epsilon metric).

    Returns
    -------
    tuple or None
        ``(law, quality, cache)`` with the kernels' constants filled once (read-only
        afterwards, so centers on several threads may share it); None for closure at ``mu``.

    Raises
    ------
    InputError
        For an epsilon metric under a friction law (the grid needs a fixed ``mu``).
    """
    if law is None and quality is None:
        return None
    kind, table, q = _metrics.grid_kind(law, quality)  # type: ignore[arg-type]
    params = q.params(mu) if q is not None else np.zeros(7)
    return (law, quality, {"kind": kind, "table": table, "params": params})


def accumulate(
    arrays: tuple[np.ndarray, ...],
    weights: np.ndarray,
    mu: float,
    metric: MultiMetric,
    raw: np.ndarray,
    cell: np.ndarray,
) -> None:
    """Add the metric maps of a chunk of shapes at one center to ``raw`` and ``cell``.

    Parameters
    ----------
    arrays : tuple of ndarray
        ``(pt, nr, nsub, start, qp, qn)`` of ``M`` shapes (`_grid_nodes.stacked`).
    weights : (M,) ndarray
        Shape weights.
    mu : float
        Fixed friction coefficient (epsilon metric).
    metric : tuple
        From `prepare`.
    raw, cell : (K, K) or (K,) ndarray
        Accumulators (upper triangle for independent fingers), updated in place.

    Returns
    -------
    None
    """
    k = raw.shape[0]
    threads = k * k >= _THREADED_PAIRS and numba.get_num_threads() > 1
    _metrics.accumulate(arrays, weights, mu, metric[0], metric[1], raw, cell, threads, metric[2])


def finish(p: np.ndarray, mu: float, metric: MultiMetric) -> np.ndarray:
    """The smoothed map in the metric's units (an expected epsilon is stored scaled).

    Parameters
    ----------
    p : (K, K) or (K,) ndarray
        The smoothed (or raw, at variance 0) map of the kernels.
    mu : float
        Fixed friction coefficient.
    metric : tuple
        From `prepare`.

    Returns
    -------
    ndarray
        ``p`` times `Quality.bound` for an expected epsilon, else ``p``.
    """
    return _metrics.unscale([(p,)], mu, metric[1])[0][0]


def threads_for_centers(metric: MultiMetric | None, threads: int) -> int:
    """Centers at once: ``threads`` for closure at ``mu``, 1 for a metric (its kernels hold the
    Python lock and run on Numba's threads).

    Parameters
    ----------
    metric : tuple or None
        From `prepare`.
    threads : int
        Threads asked for.

    Returns
    -------
    int
    """
    return threads if metric is None else 1
