"""Per-shape accumulation of grid maps and their noise convolution (used by `grid`)."""

from __future__ import annotations

import math

import numba
import numpy as np

from planargrasp.estimators._accumulation import (
    accumulate_independent,
    accumulate_tip_independent,
)
from planargrasp.estimators._grid_args import (
    MIN_RESOLUTION,
)
from planargrasp.estimators._grid_kernels import accumulate_parallel
from planargrasp.estimators._grid_nodes import GridContacts, grid_contacts, stacked
from planargrasp.estimators._smoothing import _mirror, smooth_cells
from planargrasp.estimators.gridmap import GridMap, periodic_interp
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.spline import ClosedBSpline

_BLOCK = 16  # theta1 rows per kernel block
_THREADED_PAIRS = 1 << 21  # pair tests per call from which the kernel uses Numba's threads
_SHAPE_CHUNK = 16  # shapes traced and accumulated together


def _accumulate(
    parts: list[GridContacts],
    weights: np.ndarray,
    mu: float,
    raw: np.ndarray,
    cell: np.ndarray,
    metric: tuple | None = None,
    ob: np.ndarray | None = None,
) -> None:
    """Add the weighted indicator and cell-average maps of some shapes (upper triangle for
    independent fingers, see `_finish`); ``metric``: ``(law, quality, cache)`` for a friction
    law or an epsilon metric (`planargrasp.estimators.metrics`), None for closure at ``mu``;
    ``ob``: (M, 3) opening ``w_min, w_max, L`` per shape for fingertip contacts
    (`_tip_kernels`), None for point fingers with an unlimited opening."""
    if ob is not None:
        from planargrasp.estimators._tip_kernels import tip_accumulate_parallel
        from planargrasp.estimators._tip_nodes import stacked_tips

        arrays, tips = stacked(parts), stacked_tips(parts)
        if raw.ndim == 1:
            tc, lm, qc, ql = tips
            pt, nr, nsub, start, qp, qn = arrays
            tip_accumulate_parallel(
                pt, nr, tc, lm, nsub, start, qp, qn, qc, ql, mu, ob, weights, raw, cell
            )
            return
        k = raw.shape[0]
        threads = len(parts) * k * k // 2 >= _THREADED_PAIRS and numba.get_num_threads() > 1
        accumulate_tip_independent(
            arrays, tips, mu, ob, weights, raw, cell, block=_BLOCK, threads=threads
        )
        return
    if metric is not None:
        from planargrasp.estimators.metrics import accumulate as _accumulate_metric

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
    probability = smooth_cells(cell, variance) if variance > 0 else np.clip(raw, 0.0, 1.0)
    return probability, raw


def opening_bounds(gripper: Gripper, scales: np.ndarray) -> np.ndarray:
    """``(w_min, w_max, L)`` per shape, shape (M, 3), in each shape's units (`_tip_kernels`):
    the gripper's opening times the shape's length scale, and ``L = 1`` (the class frame's
    unit: the margins do not depend on ``w_max``, so the maps are monotone in it)."""
    lo, hi = gripper.opening
    ob = np.ones((len(scales), 3))
    ob[:, 0] = lo * np.asarray(scales, float)
    ob[:, 1] = hi * np.asarray(scales, float)
    return ob


def shape_contacts(
    spline: ClosedBSpline,
    center: np.ndarray,
    resolutions: tuple[int, ...],
    parallel: bool,
    profile: np.ndarray,
    gripper: Gripper,
    scale: float,
) -> list[GridContacts]:
    """`grid_contacts` for point fingers with an unlimited opening, else `tip_contacts` with
    the fingertip radius in the shape's units (``scale``: its length scale)."""
    if gripper.is_point:
        return grid_contacts(spline, center, resolutions, parallel, profile)
    from planargrasp.estimators._tip_nodes import tip_contacts

    radius = gripper.finger_radius * float(scale)
    return tip_contacts(spline, center, resolutions, parallel, radius, profile)


def _maps(
    shapes: list[tuple[ClosedBSpline, float, np.ndarray, float]],
    n: int,
    sampled: bool,
    center: np.ndarray,
    resolutions: tuple[int, ...],
    mu: float,
    gripper: Gripper,
    metric: tuple | None = None,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Probability, raw indicator average and shape-sampling standard error per resolution.

    ``shapes``: (spline, weight > 0, turning profile, length scale). The shapes are processed
    in chunks of ``_SHAPE_CHUNK``, so memory does not grow with their number.
    """
    parallel = gripper.is_parallel
    tips = not gripper.is_point
    shapes_of = [(k,) if parallel else (k, k) for k in resolutions]
    if not sampled:
        sums = [(np.zeros(shape), np.zeros(shape)) for shape in shapes_of]
        for lo in range(0, len(shapes), _SHAPE_CHUNK):
            chunk = shapes[lo : lo + _SHAPE_CHUNK]
            parts = [
                shape_contacts(s, center, resolutions, parallel, prof, gripper, sc)
                for s, _, prof, sc in chunk
            ]
            weights = np.array([w for _, w, _, _ in chunk])
            ob = opening_bounds(gripper, np.array([sc for *_, sc in chunk])) if tips else None
            for r, (raw, cell) in enumerate(sums):
                _accumulate([p[r] for p in parts], weights, mu, raw, cell, metric, ob)
        return [(*_finish(raw, cell, gripper.variance), np.zeros(raw.shape)) for raw, cell in sums]
    # Drawn shapes: per-shape maps, for the spread of the shape average.
    sums = [(np.zeros(shape), np.zeros(shape), np.zeros(shape)) for shape in shapes_of]
    for spline, weight, profile, scale in shapes:
        parts = shape_contacts(spline, center, resolutions, parallel, profile, gripper, scale)
        ob = opening_bounds(gripper, np.array([scale])) if tips else None
        for part, (raw_sum, p_sum, p_sq), shape in zip(parts, sums, shapes_of, strict=True):
            raw, cell = np.zeros(shape), np.zeros(shape)
            _accumulate([part], np.ones(1), mu, raw, cell, metric, ob)
            p_s, raw = _finish(raw, cell, gripper.variance)
            raw_sum += weight * raw
            p_sum += weight * p_s
            p_sq += weight * p_s**2
    out = []
    for raw_sum, p_sum, p_sq in sums:
        p = np.clip(p_sum, 0.0, 1.0)
        # Sample variance of the per-shape maps; one shape: the bound p (1 - p) of [0, 1] values.
        spread = np.clip(p_sq - p_sum**2, 0.0, None) * n / (n - 1) if n > 1 else p * (1 - p)
        out.append((p, raw_sum, np.sqrt(spread / n)))
    return out


def _coarse_resolution(k: int, parallel: bool) -> int:
    """The comparison grid: ``K/2`` (even for the parallel jaw), or ``2K`` if that is too small."""
    k2 = k // 2
    if parallel:
        k2 -= k2 % 2
    return k2 if k2 >= MIN_RESOLUTION else 2 * k


def _grid_map(
    drawn: tuple[list[ClosedBSpline], np.ndarray, int, bool, np.ndarray],
    profiles: list[np.ndarray],
    center: np.ndarray,
    k: int,
    mu: float,
    gripper: Gripper,
    error_estimate: bool,
    metric: tuple | None = None,
) -> GridMap:
    splines, weights, n, sampled, scales = drawn
    parallel = gripper.is_parallel
    used = [(s, w, sc) for s, w, sc in zip(splines, weights, scales, strict=True) if w > 0]
    shapes = [(s, w, prof, sc) for (s, w, sc), prof in zip(used, profiles, strict=True)]
    k2 = _coarse_resolution(k, parallel)
    resolutions = (k, k2) if error_estimate else (k,)
    maps = _maps(shapes, n, sampled, center, resolutions, mu, gripper, metric)
    if metric is not None:
        from planargrasp.estimators.metrics import unscale

        maps = unscale(maps, mu, metric[1])
    probability, raw, std_error = maps[0]
    max_error = rms_error = math.nan
    if error_estimate:
        other = maps[1][0]
        coarse, fine = (other, probability) if k2 < k else (probability, other)
        t = 2 * np.pi * np.arange(coarse.shape[0]) / coarse.shape[0]
        if fine.shape[0] == 2 * coarse.shape[0]:
            fine_at = fine[::2] if parallel else fine[::2, ::2]
        elif parallel:
            fine_at = periodic_interp(fine, t, 0.0)
        else:
            fine_at = periodic_interp(fine, t[:, None], t[None, :])
        diff = fine_at - coarse
        max_error, rms_error = float(np.max(np.abs(diff))), float(np.sqrt(np.mean(diff**2)))
    return GridMap(
        theta=2 * np.pi * np.arange(k) / k,
        probability=probability,
        raw=raw,
        std_error=std_error,
        discretization_error=max_error,
        discretization_rms=rms_error,
        gripper=gripper.kind,
        mu=mu,
        variance=gripper.variance,
        center=center,
        resolution=k,
        n_shapes=n,
        sampled=sampled,
    )
