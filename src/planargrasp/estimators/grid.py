"""Exact-grid estimator of the probability of force closure (paper Eqs. 11, 14-16).

For a fixed shape and approach center ``x0`` force closure is a fixed function ``F(theta1,
theta2)`` on the torus, and Gaussian execution noise on the finger directions makes
``P(FC | plan)`` the shape average of ``F`` convolved with a wrapped Gaussian. On ``K`` directions
``theta_k = 2 pi k / K`` (cell width ``h = 2 pi / K``) the estimator

1. traces the exact outermost contacts of each shape at every ``theta_k``, and at the nodes of
   the intervals ``[theta_i, theta_i+1]`` that need refining: where the contacts jump (a ray
   tangent to the curve, a finger starting to miss) and where the contact normal turns by more
   than ``3 h`` (`planargrasp.estimators._grid_nodes`);
2. tests all ``K x K`` finger pairs (a Numba kernel, upper triangle only: ``F`` is exactly
   symmetric) and forms two maps, averaged over the shapes with their weights: ``raw``, the
   indicator at the grid points (point samples, bit-identical to
   `planargrasp.grasp.closure.force_closure`), and the cell averages: the area fraction of each cell
   ``[theta_i, theta_i+1] x [theta_j, theta_j+1]`` where the grasp closes, with the closure
   margin interpolated linearly over each cell or sub-cell (`_grid_kernels`). Point
   samples would make the error ``O(h)`` at every discontinuity of ``F`` (1e-2 at K = 360);
   the cell averages make it ``O(h**2)``;
3. convolves the cell averages on the torus with the execution noise by FFT. The kernel is the
   wrapped normal integrated over each cell (differences of
   `~planargrasp.uncertainty.noise.wrapped_normal_cdf`), so
   the result is the exact noise integral of the
   piecewise-constant map: a positive kernel (values stay in [0, 1]) that is right for any
   ``sigma``, also ``sigma < h`` where a sampled Gaussian or the Fourier coefficients
   ``exp(-sigma**2 k**2 / 2)`` would alias or ring. Independent fingers (Eq. 15): the separable
   2-D kernel, variance ``noise.variance`` per finger. Parallel jaw (Eq. 16): the 1-D map along
   ``theta2 = theta1 + pi`` (``K`` even), convolved in 1-D. Variance 0: no convolution, the map
   is ``raw`` (exact at the grid points).

Values between grid points are interpolated bilinearly on the torus (linearly in ``theta1`` for
the parallel jaw); the smoothed map varies on the scale ``sigma``, so this adds about
``h**2 / (8 sigma**2)`` times its local relative curvature (at variance 0 it interpolates the
indicator). The discretization error of a map is estimated by recomputing it on ``K/2``
directions with the same shapes and comparing the two at the coarse grid points
(``discretization_error`` max, ``discretization_rms``): that is about the error of the coarse
map, an over-estimate of the fine map's (about 4 times at ``O(h**2)``).

Memory: the per-shape work is a few ``(block + 1) x (K + 1)`` byte buffers per thread; the maps
are a few ``(K, K)`` float arrays (8 MB each at ``K = 1024``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.estimators._grid_args import (
    MIN_RESOLUTION,
    _center,
    _confidence,
    _draw,
    _mu,
    _noise,
    _resolution,
)
from planargrasp.estimators._grid_kernels import accumulate_independent, accumulate_parallel
from planargrasp.estimators._grid_nodes import GridContacts, grid_contacts, shape_profile, stacked
from planargrasp.estimators._smoothing import _mirror, _smooth
from planargrasp.estimators.gridmap import GridMap, _estimate, _periodic_interp
from planargrasp.estimators.metrics import Quality, resolve_metric, unscale
from planargrasp.estimators.metrics import accumulate as _accumulate_metric
from planargrasp.estimators.result import Estimate
from planargrasp.grasp.plans import check_plans
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.noise import ExecutionNoise
from planargrasp.uncertainty.shapes import ShapeDistribution

__all__ = ["GridMap", "estimate_grid", "probability_map", "probability_maps"]

_BLOCK = 16  # theta1 rows per kernel block
_THREADED_PAIRS = 1 << 23  # pair tests per call from which the kernel uses Numba's threads
_SHAPE_CHUNK = 16  # shapes traced and accumulated together


# ----------------------------------------------------------------------------- maps


def _accumulate(
    parts: list[GridContacts], weights: np.ndarray, mu: float, raw: np.ndarray, cell: np.ndarray,
    metric: tuple | None = None,
) -> None:  # fmt: skip
    """Add the weighted indicator and cell-average maps of some shapes (upper triangle for
    independent fingers, see `_finish`); ``metric``: ``(law, quality, cache)`` for a friction
    law or an epsilon metric (`planargrasp.estimators.metrics`), None for closure at ``mu``."""
    if metric is not None:
        k = raw.shape[0]
        threads = len(parts) * k * k // 2 >= _THREADED_PAIRS and numba.get_num_threads() > 1
        _accumulate_metric(stacked(parts), weights, mu, *metric[:2], raw, cell, threads, metric[2])
        return
    if raw.ndim == 1:
        accumulate_parallel(*stacked(parts), mu, weights, raw, cell)
        return
    k = raw.shape[0]
    threads = len(parts) * k * k // 2 >= _THREADED_PAIRS and numba.get_num_threads() > 1
    accumulate_independent(*stacked(parts), mu, weights, raw, cell, block=_BLOCK, threads=threads)


def _finish(raw: np.ndarray, cell: np.ndarray, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """Probability and raw indicator map from the accumulated maps."""
    if raw.ndim == 2:
        raw, cell = _mirror(raw), _mirror(cell)
    probability = _smooth(cell, variance) if variance > 0 else np.clip(raw, 0.0, 1.0)
    return probability, raw


def _maps(
    shapes: list[tuple[ClosedBSpline, float, np.ndarray]],
    n: int,
    sampled: bool,
    center: np.ndarray,
    resolutions: tuple[int, ...],
    mu: float,
    noise: ExecutionNoise,
    metric: tuple | None = None,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Probability, raw indicator average and shape-sampling standard error per resolution.

    ``shapes``: (spline, weight > 0, turning profile). The shapes are processed in chunks of
    ``_SHAPE_CHUNK``, so memory does not grow with their number.
    """
    parallel = noise.gripper == "parallel"
    shapes_of = [(k,) if parallel else (k, k) for k in resolutions]
    if not sampled:
        sums = [(np.zeros(shape), np.zeros(shape)) for shape in shapes_of]
        for lo in range(0, len(shapes), _SHAPE_CHUNK):
            chunk = shapes[lo : lo + _SHAPE_CHUNK]
            parts = [grid_contacts(s, center, resolutions, parallel, prof) for s, _, prof in chunk]
            weights = np.array([w for _, w, _ in chunk])
            for r, (raw, cell) in enumerate(sums):
                _accumulate([p[r] for p in parts], weights, mu, raw, cell, metric)
        return [(*_finish(raw, cell, noise.variance), np.zeros(raw.shape)) for raw, cell in sums]
    # Drawn shapes: per-shape maps, for the spread of the shape average.
    sums = [(np.zeros(shape), np.zeros(shape), np.zeros(shape)) for shape in shapes_of]
    for spline, weight, profile in shapes:
        parts = grid_contacts(spline, center, resolutions, parallel, profile)
        for part, (raw_sum, p_sum, p_sq), shape in zip(parts, sums, shapes_of, strict=True):
            raw, cell = np.zeros(shape), np.zeros(shape)
            _accumulate([part], np.ones(1), mu, raw, cell, metric)
            p_s, raw = _finish(raw, cell, noise.variance)
            raw_sum += weight * raw
            p_sum += weight * p_s
            p_sq += weight * p_s**2
    out = []
    for raw_sum, p_sum, p_sq in sums:
        with np.errstate(invalid="ignore", divide="ignore"):
            variance = np.clip(p_sq - p_sum**2, 0.0, None) * (n / (n - 1) if n > 1 else np.nan)
        out.append((np.clip(p_sum, 0.0, 1.0), raw_sum, np.sqrt(variance / n)))
    return out


def _coarse_resolution(k: int, parallel: bool) -> int:
    """The comparison grid: ``K/2`` (even for the parallel jaw), or ``2K`` if that is too small."""
    k2 = k // 2
    if parallel:
        k2 -= k2 % 2
    return k2 if k2 >= MIN_RESOLUTION else 2 * k


def _grid_map(
    drawn: tuple[list[ClosedBSpline], np.ndarray, int, bool],
    profiles: list[np.ndarray],
    center: np.ndarray,
    k: int,
    mu: float,
    noise: ExecutionNoise,
    error_estimate: bool,
    metric: tuple | None = None,
) -> GridMap:
    splines, weights, n, sampled = drawn
    parallel = noise.gripper == "parallel"
    used = [(s, w) for s, w in zip(splines, weights, strict=True) if w > 0]
    shapes = [(s, w, prof) for (s, w), prof in zip(used, profiles, strict=True)]
    k2 = _coarse_resolution(k, parallel)
    resolutions = (k, k2) if error_estimate else (k,)
    maps = _maps(shapes, n, sampled, center, resolutions, mu, noise, metric)
    maps = maps if metric is None else unscale(maps, mu, metric[1])
    probability, raw, std_error = maps[0]
    max_error = rms_error = math.nan
    if error_estimate:
        other = maps[1][0]
        coarse, fine = (other, probability) if k2 < k else (probability, other)
        t = 2 * np.pi * np.arange(coarse.shape[0]) / coarse.shape[0]
        if fine.shape[0] == 2 * coarse.shape[0]:
            fine_at = fine[::2] if parallel else fine[::2, ::2]
        elif parallel:
            fine_at = _periodic_interp(fine, t, 0.0)
        else:
            fine_at = _periodic_interp(fine, t[:, None], t[None, :])
        diff = fine_at - coarse
        max_error, rms_error = float(np.max(np.abs(diff))), float(np.sqrt(np.mean(diff**2)))
    return GridMap(
        theta=2 * np.pi * np.arange(k) / k,
        probability=probability,
        raw=raw,
        std_error=std_error,
        discretization_error=max_error,
        discretization_rms=rms_error,
        gripper=noise.gripper,
        mu=mu,
        variance=noise.variance,
        center=center,
        resolution=k,
        n_shapes=n,
        sampled=sampled,
    )


def probability_maps(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    centers: ArrayLike,
    *,
    mu: float = 1.0,
    noise: ExecutionNoise | None = None,
    resolution: int = 360,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    error_estimate: bool = True,
    friction: object = None,
    quality: Quality | None = None,
) -> tuple[GridMap, ...]:
    """`probability_map` at several approach centers, averaging over one draw of shapes.

    Parameters
    ----------
    centers : (M, 2) array
        Approach centers.
    shapes, mu, noise, resolution, n_shapes, rng, error_estimate, friction, quality
        As in `probability_map`; the shapes are drawn once and shared by all centers.

    Returns
    -------
    tuple of GridMap
        One per center, in order.
    """
    c = np.asarray(centers, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 2 or not np.all(np.isfinite(c)):
        raise InputError(
            f"expected finite centers of shape (M, 2), got {c.shape}", source="centers"
        )
    mu, law, quality = resolve_metric(_mu(mu), friction, quality)
    metric = None if law is None and quality is None else (law, quality, {})
    noise = _noise(noise)
    k = _resolution(resolution, noise.gripper)
    drawn = _draw(shapes, n_shapes, rng)
    profiles = [shape_profile(s) for s, w in zip(drawn[0], drawn[1], strict=True) if w > 0]
    return tuple(
        _grid_map(drawn, profiles, x0, k, mu, noise, bool(error_estimate), metric) for x0 in c
    )


def probability_map(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    center: ArrayLike,
    *,
    mu: float = 1.0,
    noise: ExecutionNoise | None = None,
    resolution: int = 360,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    error_estimate: bool = True,
    friction: object = None,
    quality: Quality | None = None,
) -> GridMap:
    """Probability of force closure over all plans ``theta_k = 2 pi k / K`` at one center.

    Parameters
    ----------
    shapes : ShapeDistribution, ClosedBSpline or sequence of ClosedBSpline
        The shape uncertainty. A finite distribution is enumerated with its weights unless
        ``n_shapes`` is given; otherwise ``n_shapes`` shapes are drawn (default 100).
    center : (2,) array
        Approach center ``x0``.
    mu : float
        Coulomb friction coefficient, finite and > 0.
    noise : ExecutionNoise, optional
        Execution noise (default ``ExecutionNoise()``); ``center_sigma`` must be 0.
    resolution : int
        Number of directions ``K >= 8`` (even for the parallel jaw).
    n_shapes : int, optional
        Shapes to draw (with ``rng``); the map then carries their standard error.
    rng : Generator, int or None
        Seed for drawing shapes (unused for an enumerated set).
    error_estimate : bool
        Also compute the map on ``K/2`` directions to fill ``discretization_error`` (about
        +25% time); NaN when False.
    friction, quality : FrictionLaw or str, Quality, optional
        A law of ``mu`` (the map is ``E[S(mu*)]``, ``GridMap.mu`` its median; a point mass is
        the fixed-``mu`` map bit for bit), or the Ferrari-Canny metric (fixed ``mu``): see
        `planargrasp.estimators.metrics`.

    Returns
    -------
    GridMap
        ``probability`` of shape (K, K) (independent) or (K,) (parallel jaw).

    Raises
    ------
    InputError
        For a bad ``resolution``, ``mu``, ``noise`` (or ``center_sigma > 0``), ``center``,
        ``n_shapes`` or ``shapes``.

    Examples
    --------
    >>> from planargrasp.shape.spline import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> circle, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=32)
    >>> gm = probability_map(circle, [0.0, 0.0], resolution=36)
    >>> gm.probability.shape, bool(gm.at(0.0, np.pi) > gm.at(0.0, np.pi / 2))
    ((36, 36), True)
    """
    return probability_maps(
        shapes, _center(center)[None], mu=mu, noise=noise, resolution=resolution,
        n_shapes=n_shapes, rng=rng, error_estimate=error_estimate, friction=friction,
        quality=quality,
    )[0]  # fmt: skip


def estimate_grid(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    center: ArrayLike,
    theta1: ArrayLike,
    theta2: ArrayLike,
    *,
    mu: float = 1.0,
    noise: ExecutionNoise | None = None,
    resolution: int = 360,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    confidence: float = 0.95,
    friction: object = None,
    quality: Quality | None = None,
) -> Estimate:
    """Grid estimate of the probability of force closure of arbitrary plans.

    The call and the result match `planargrasp.estimators.mc.estimate_mc` (less ``n_samples``, plus
    ``resolution``): one `probability_map` per distinct center, interpolated at the plans.

    Parameters
    ----------
    shapes, mu, noise, resolution, n_shapes, rng, friction, quality
        As in `probability_map` (the shapes are drawn once for all centers).
    center : (2,) or (*plan, 2) array
        Approach centers.
    theta1, theta2 : (*plan) arrays
        Planned directions; the plan shape is the broadcast of ``center[..., 0]``, ``theta1``
        and ``theta2``. The parallel jaw ignores the values of ``theta2``.
    confidence : float
        Level of ``lower``/``upper``: ``probability -+ z * std_error``, clipped to [0, 1].

    Returns
    -------
    Estimate
        ``method="grid"``; ``std_error`` is the shape-sampling error (0 for an enumerated finite
        set, then ``lower == upper == probability``); ``n_samples`` the number of shapes.
        ``extra``: ``resolution``, ``discretization_error`` and ``discretization_rms`` (plan
        shape: those of the map each plan was read from), ``interpolation`` (``"bilinear"``)
        and ``maps`` (the `GridMap` objects).

    Examples
    --------
    >>> from planargrasp.shape.spline import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> circle, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=32)
    >>> est = estimate_grid(circle, [0.0, 0.0], 0.0, [np.pi, np.pi / 2], resolution=72)
    >>> est.probability.shape, bool(est.probability[0] > est.probability[1])
    ((2,), True)
    """
    _, centers, t1, t2, plan_shape = check_plans(center, theta1, theta2)
    confidence = _confidence(confidence)
    unique, group = np.unique(centers, axis=0, return_inverse=True)
    maps = probability_maps(
        shapes, unique, mu=mu, noise=noise, resolution=resolution, n_shapes=n_shapes, rng=rng,
        friction=friction, quality=quality,
    )  # fmt: skip
    group = group.reshape(-1)
    p, se = np.empty(t1.size), np.empty(t1.size)
    err, rms = np.empty(t1.size), np.empty(t1.size)
    for g, gm in enumerate(maps):
        rows = group == g
        p[rows] = gm.at(t1[rows], t2[rows])
        se[rows] = _periodic_interp(gm.std_error, t1[rows], t2[rows])
        err[rows], rms[rows] = gm.discretization_error, gm.discretization_rms
    extra = {
        "resolution": maps[0].resolution,
        "discretization_error": err.reshape(plan_shape),
        "discretization_rms": rms.reshape(plan_shape),
        "interpolation": "bilinear",
        "maps": maps,
    }
    return _estimate(
        np.clip(p, 0.0, np.inf if quality is not None and quality.is_mean else 1.0).reshape(
            plan_shape), se.reshape(plan_shape), maps[0].n_shapes,
        confidence, extra,
    )  # fmt: skip
