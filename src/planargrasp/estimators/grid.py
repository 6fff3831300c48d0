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
   `~planargrasp.grasp.gripper.wrapped_normal_cdf`), so
   the result is the exact noise integral of the
   piecewise-constant map: a positive kernel (values stay in [0, 1]) that is right for any
   ``sigma``, also ``sigma < h`` where a sampled Gaussian or the Fourier coefficients
   ``exp(-sigma**2 k**2 / 2)`` would alias or ring. Independent fingers (Eq. 15): the separable
   2-D kernel, variance ``gripper.variance`` per finger. Parallel jaw (Eq. 16): the 1-D map along
   ``theta2 = theta1 + pi`` (``K`` even), convolved in 1-D. Variance 0: no convolution, the map
   is ``raw`` (exact at the grid points).

Values between grid points are interpolated bilinearly on the torus (linearly in ``theta1`` for
the parallel jaw); the smoothed map varies on the scale ``sigma``, so this adds about
``h**2 / (8 sigma**2)`` times its local relative curvature (at variance 0 it interpolates the
indicator). The discretization error of a map is estimated by recomputing it on ``K/2``
directions with the same shapes and comparing the two at the coarse grid points
(``discretization_error`` max, ``discretization_rms``): that is about the error of the coarse
map, an over-estimate of the fine map's (about 4 times at ``O(h**2)``).

Fingertips of radius ``r > 0`` and an opening range (``Gripper.finger_radius``,
``Gripper.opening``, in source units: shape ``i`` uses them times its ``length_scale``): the
contacts at the grid directions and nodes are the fingertips' first touches, with their centers
(`planargrasp.estimators._tip_nodes`; the nodes also cover the fingertip's jumps), and the
opening is one more factor in the closure table: an exact indicator at the grid points and
``min(closure margin, opening margin)`` in the cell averages
(`planargrasp.estimators._tip_kernels`; ``docs/conventions.md``, "Fingertips and opening").
Point fingers with an unlimited opening take the path above, bit for bit. Friction-law and
epsilon maps need point fingers with an unlimited opening.

Memory: the per-shape work is a few ``(block + 1) x (K + 1)`` byte buffers per thread; the maps
are a few ``(K, K)`` float arrays (8 MB each at ``K = 1024``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.estimators._grid_args import (
    DEFAULT_RESOLUTION,
    _center,
    _confidence,
    _draw,
    _gripper,
    _metric,
    _resolution,
)
from planargrasp.estimators._grid_maps import _grid_map
from planargrasp.estimators._grid_nodes import shape_profile
from planargrasp.estimators._pose_quadrature import pose_grid_maps
from planargrasp.estimators.gridmap import GridMap, _estimate, periodic_interp
from planargrasp.estimators.result import Estimate
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.grasp.plans import check_plans
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.pose import PoseNoise, as_pose, pose_length_scale
from planargrasp.uncertainty.shapes import ShapeDistribution

__all__ = ["DEFAULT_RESOLUTION", "GridMap", "estimate_grid", "grid_map", "grid_maps"]


# ----------------------------------------------------------------------------- maps


def grid_maps(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    centers: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    error_estimate: bool = True,
    pose: PoseNoise | None = None,
) -> tuple[GridMap, ...]:
    """`grid_map` at several approach centers, averaging over one draw of shapes.

    Parameters
    ----------
    centers : (M, 2) array
        Approach centers.
    shapes, gripper, metric, resolution, n_shapes, rng, error_estimate, pose
        As in `grid_map`; the shapes are drawn once and shared by all centers.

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
    _, mu, law, quality = _metric(metric)
    kernel_metric = None if law is None and quality is None else (law, quality, {})
    gripper = _gripper(gripper)
    if kernel_metric is not None and not gripper.is_point:
        raise InputError(
            f"expected closure maps (Metric.closure(mu)) with fingertips or an opening range in "
            f"the grid estimator, got {metric!r} (estimate_mc takes both)",
            source="metric",
        )
    k = _resolution(resolution, gripper.kind)
    drawn = _draw(shapes, n_shapes, rng)
    profiles = [shape_profile(s) for s, w in zip(drawn[0], drawn[1], strict=True) if w > 0]
    pose = as_pose(pose).scaled(pose_length_scale(shapes))
    if not pose.is_zero:
        return pose_grid_maps(
            drawn, profiles, c, k, mu, gripper, bool(error_estimate), kernel_metric, pose
        )
    return tuple(
        _grid_map(drawn, profiles, x0, k, mu, gripper, bool(error_estimate), kernel_metric)
        for x0 in c
    )


def grid_map(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    center: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    error_estimate: bool = True,
    pose: PoseNoise | None = None,
) -> GridMap:
    """Probability of force closure over all plans ``theta_k = 2 pi k / K`` at one center.

    Parameters
    ----------
    shapes : ShapeDistribution, ClosedBSpline or sequence of ClosedBSpline
        The shape uncertainty. A finite distribution is enumerated with its weights unless
        ``n_shapes`` is given; otherwise ``n_shapes`` shapes are drawn (default 100).
    center : (2,) array
        Approach center ``x0``.
    gripper : Gripper, optional
        The fingers and their direction noise (default ``Gripper.independent()``).
    metric : Metric, optional
        What is mapped (default ``Metric.closure()``, P(force closure) at ``mu = 1``): under a
        friction law the map is ``E[S(mu*)]`` (a point mass is the fixed-``mu`` map bit for
        bit); the Ferrari-Canny epsilon needs a fixed ``mu`` (torque scale ``rho`` default 1,
        origin default ``(0, 0)``); see `planargrasp.estimators.metrics`. The minimum-friction
        metric maps closure (its ladder is `planargrasp.planning.maps.probability_maps`').
    resolution : int
        Number of directions ``K >= 8`` (even for the parallel jaw); default
        `DEFAULT_RESOLUTION` (180, 2 degree steps), the project's default everywhere.
    n_shapes : int, optional
        Shapes to draw (with ``rng``); the map then carries their standard error.
    rng : Generator, int or None
        Seed for drawing shapes (unused for an enumerated set).
    error_estimate : bool
        Also compute the map on ``K/2`` directions to fill ``discretization_error`` (about
        +25% time), and with pose noise the lower-order pose quadrature to fill
        ``quadrature_error``; NaN when False.
    pose : PoseNoise, optional
        The object's pose error (translation and rotation; default none): the map is the
        average over the pose of the maps at the executed centers, read at the turned
        directions, by a Gauss-Hermite quadrature (`planargrasp.estimators._pose_quadrature`;
        the translation in source units times the shapes' mean ``length_scale``). None or a
        zero noise: today's map, bit for bit.

    Returns
    -------
    GridMap
        ``probability`` of shape (K, K) (independent) or (K,) (parallel jaw).

    Raises
    ------
    InputError
        For a bad ``resolution``, ``gripper``, ``metric``, ``center``,
        ``n_shapes`` or ``shapes``.

    Examples
    --------
    >>> from planargrasp.shape.fit import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> circle, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=32)
    >>> gm = grid_map(circle, [0.0, 0.0], resolution=36)
    >>> gm.probability.shape, bool(gm.at(0.0, np.pi) > gm.at(0.0, np.pi / 2))
    ((36, 36), True)
    """
    return grid_maps(
        shapes,
        _center(center)[None],
        gripper=gripper,
        metric=metric,
        resolution=resolution,
        n_shapes=n_shapes,
        rng=rng,
        error_estimate=error_estimate,
        pose=pose,
    )[0]


def estimate_grid(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    center: ArrayLike,
    theta1: ArrayLike,
    theta2: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    confidence: float = 0.95,
    pose: PoseNoise | None = None,
) -> Estimate:
    """Grid estimate of the probability of force closure of arbitrary plans.

    The call and the result match `planargrasp.estimators.mc.estimate_mc` (less ``n_samples``, plus
    ``resolution``): one `grid_map` per distinct center, interpolated at the plans.

    Parameters
    ----------
    shapes, gripper, metric, resolution, n_shapes, rng, pose
        As in `grid_map` (the shapes are drawn once for all centers).
    center : (2,) or ``(*plan, 2)`` array
        Approach centers.
    theta1, theta2 : ``(*plan)`` arrays
        Planned directions; the plan shape is the broadcast of ``center[..., 0]``, ``theta1``
        and ``theta2``. The parallel jaw ignores the values of ``theta2``.
    confidence : float
        Level of ``lower``/``upper``. Drawn shapes: the Wilson interval at the effective size
        ``p (1 - p) / std_error**2`` with Student's ``t`` quantile at ``n_shapes - 1`` degrees
        of freedom (the Wilson interval over ``n_shapes`` where ``std_error`` is 0; see
        `planargrasp.estimators.intervals.shape_sampling_interval`), ``interval="cluster-t"``.
        An enumerated set: ``lower == upper == probability``, ``interval="exact"``.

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
    >>> from planargrasp.shape.fit import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> circle, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=32)
    >>> est = estimate_grid(circle, [0.0, 0.0], 0.0, [np.pi, np.pi / 2], resolution=72)
    >>> est.probability.shape, bool(est.probability[0] > est.probability[1])
    ((2,), True)
    """
    _, centers, t1, t2, plan_shape = check_plans(center, theta1, theta2)
    confidence = _confidence(confidence)
    unique, group = np.unique(centers, axis=0, return_inverse=True)
    maps = grid_maps(
        shapes,
        unique,
        gripper=gripper,
        metric=metric,
        resolution=resolution,
        n_shapes=n_shapes,
        rng=rng,
        pose=pose,
    )
    group = group.reshape(-1)
    p, se = np.empty(t1.size), np.empty(t1.size)
    err, rms = np.empty(t1.size), np.empty(t1.size)
    for g, gm in enumerate(maps):
        rows = group == g
        p[rows] = gm.at(t1[rows], t2[rows])
        se[rows] = periodic_interp(gm.std_error, t1[rows], t2[rows])
        err[rows], rms[rows] = gm.discretization_error, gm.discretization_rms
    extra = {
        "resolution": maps[0].resolution,
        "discretization_error": err.reshape(plan_shape),
        "discretization_rms": rms.reshape(plan_shape),
        "interpolation": "bilinear",
        "maps": maps,
    }
    if not as_pose(pose).is_zero:
        q = np.array([gm.quadrature_error for gm in maps])[group]
        extra["quadrature_error"] = q.reshape(plan_shape)
        extra["quadrature_rms"] = np.array([gm.quadrature_rms for gm in maps])[group].reshape(
            plan_shape
        )
    return _estimate(
        np.clip(p, 0.0, np.inf if _metric(metric)[0].is_mean else 1.0).reshape(plan_shape),
        se.reshape(plan_shape),
        maps[0].n_shapes,
        confidence,
        extra,
        sampled=maps[0].sampled,
    )
