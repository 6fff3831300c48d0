"""Exact-grid probability maps at many approach centers at once (the planner's inner loop).

The maps are those of `planargrasp.estimators.grid.grid_map` (the same contacts, nodes,
cell averages and noise convolution, bit for bit at the grid points), computed for many centers
with what does not depend on the center shared: the shapes' spans, turning profiles and the
compiled kernels. Each center is one Numba call over all the shapes (packed into flat arrays
once) that releases the Python lock (`planargrasp.estimators._multi_kernels.center_map`), so
the centers run on ``threads`` threads at once; the per-center Python work is one FFT and the
peak search. No discretization-error map is
computed here: the planner asks `grid_map` for it at the plans it returns.

`center_maps_pair` computes the maps of both point grippers (independent fingers and the
parallel jaw) from one set of contacts per center (`planargrasp.estimators._both_kernels`),
equal bit for bit to two `center_maps` calls.

`upsampled_maps` computes the cell averages at ``K/F`` (``F = 2`` or more) and evaluates their
map on the ``K`` grid, for the planner's epsilon-optimal screen (`planargrasp.planning._screen`).

What is kept per center is small: the best probability (the "where to grasp" value), its
directions, and the ``peaks`` largest local maxima of the map (candidates for the planner's
suppression and refinement); the whole maps only on request (``keep_maps``).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planargrasp.errors import InputError
from planargrasp.estimators import _multi_metrics
from planargrasp.estimators._both_kernels import center_both_map
from planargrasp.estimators._grid_maps import (
    _BLOCK,
    _SHAPE_CHUNK,
    _accumulate,
    opening_bounds,
    shape_contacts,
)
from planargrasp.estimators._grid_nodes import GridContacts, shape_profile, stacked
from planargrasp.estimators._multi_kernels import (
    center_jaw_map,
    center_map,
    grid_directions,
    local_maxima,
    shape_center_contacts,
)
from planargrasp.estimators._smoothing import (
    _mirror,
    smooth_cells,
    smooth_upsampled,
)
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.spline import ClosedBSpline

__all__ = ["default_threads"]  # center_maps and CenterMaps: the planner's, not public


def default_threads() -> int:
    """Threads for the centers: the CPUs this process may use, at most 8.

    Returns
    -------
    int
        At least 1.
    """
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, min(8, n))


@dataclass(frozen=True, eq=False)
class CenterMaps:
    """Per-center summaries of the grid maps.

    Attributes
    ----------
    centers : (C, 2) approach centers.
    best : (C,) largest probability of each center's map.
    peak_value : (C, P) the ``P`` largest local maxima of each map, descending (NaN-padded:
        ``-inf`` where a map has fewer).
    peak_theta : (C, P, 2) their directions ``(theta1, theta2)`` (``theta2 = theta1 + pi`` for
        the parallel jaw); for independent fingers ``theta1 <= theta2`` (the fingers are
        exchangeable).
    resolution : ``K``.
    gripper : ``"independent"`` or ``"parallel"``.
    maps : (C, K, K) or (C, K) probability maps when kept, else None.
    """

    centers: NDArray[np.float64]
    best: NDArray[np.float64]
    peak_value: NDArray[np.float64]
    peak_theta: NDArray[np.float64]
    resolution: int
    gripper: str
    maps: NDArray[np.float64] | None


def _peaks(p: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n`` largest local maxima (periodic 3 x 3 or 3 neighbourhood) and their indices.

    Independent fingers: only ``theta1 <= theta2`` (the fingers are exchangeable); parallel
    jaw: only ``theta1 < pi`` (the jaw at ``theta1 + pi`` is the same grasp). Ties go to the
    lower flat index.
    """
    idx = local_maxima(np.ascontiguousarray(p), True, n) if n > 0 else np.zeros(0, np.int64)
    values = np.full(n, -np.inf)
    values[: idx.size] = p.reshape(-1)[idx]
    cells = np.zeros((n, 2), dtype=np.int64)
    if p.ndim == 2:
        cells[: idx.size] = np.stack(np.unravel_index(idx, p.shape), axis=-1)
    else:
        cells[: idx.size, 0] = idx
        cells[: idx.size, 1] = (idx + p.shape[0] // 2) % p.shape[0]
    return values, cells


@dataclass(frozen=True, eq=False)
class _Packed:
    """Shapes packed into flat arrays for `center_map` (one kernel call per center)."""

    polys: np.ndarray
    poff: np.ndarray
    ctrl: np.ndarray
    coff: np.ndarray
    circles: np.ndarray  # per span, as polys: `ClosedBSpline.span_circles`
    bounds: np.ndarray  # ... and `ClosedBSpline.span_bounds` (fingertips)
    knot_spacing: np.ndarray
    period: np.ndarray
    profile: np.ndarray
    proff: np.ndarray
    n_bins: np.ndarray
    weight: np.ndarray
    shapes: list[tuple[ClosedBSpline, float, np.ndarray, int]]  # (spline, weight, profile, bins)

    @property
    def point_args(self) -> tuple[np.ndarray, ...]:
        """The point-finger kernels' shape arguments (`center_map`, `center_jaw_map`,
        `center_both_map`), in their order."""
        return (
            self.polys,
            self.poff,
            self.ctrl,
            self.coff,
            self.knot_spacing,
            self.period,
            self.profile,
            self.proff,
            self.n_bins,
            self.weight,
        )


def _pack(shapes: list[tuple[ClosedBSpline, float, np.ndarray, int]]) -> _Packed:
    def offsets(sizes: list[int]) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)

    def read_only(a: np.ndarray) -> np.ndarray:
        a.flags.writeable = False
        return a

    splines = [s for s, _, _, _ in shapes]
    # The control points and turning profiles read-only, as `ClosedBSpline.coef` and
    # `shape_profile` are: the planner's kernels then share the grid path's specialisations of
    # the ray and node kernels (`span_bins`, `_center_ray`, `plan_nodes` ...), one compile each.
    return _Packed(
        polys=np.ascontiguousarray(np.concatenate([s.polys for s in splines]), dtype=np.float64),
        poff=offsets([s.polys.shape[0] for s in splines]),
        ctrl=read_only(
            np.ascontiguousarray(np.concatenate([s.coef for s in splines]), dtype=np.float64)
        ),
        coff=offsets([s.coef.shape[0] for s in splines]),
        circles=np.ascontiguousarray(np.concatenate([s.span_circles for s in splines])),
        bounds=np.ascontiguousarray(np.concatenate([s.span_bounds for s in splines])),
        knot_spacing=np.array([s.knot_spacing for s in splines], dtype=np.float64),
        period=np.array([s.period for s in splines], dtype=np.float64),
        profile=read_only(
            np.ascontiguousarray(np.concatenate([p for _, _, p, _ in shapes]), dtype=float)
        ),
        proff=offsets([p.size for _, _, p, _ in shapes]),
        n_bins=np.array([b for _, _, _, b in shapes], dtype=np.int64),
        weight=np.array([w for _, w, _, _ in shapes], dtype=np.float64),
        shapes=shapes,
    )


def _metric_maps(shapes, center, k, parallel, mu, metric, raw, cell) -> None:
    """The raw and cell maps under a friction law or epsilon (`_multi_metrics`)."""
    directions = grid_directions(k)
    for lo in range(0, len(shapes), _SHAPE_CHUNK):
        chunk = shapes[lo : lo + _SHAPE_CHUNK]
        parts = [
            GridContacts(
                *shape_center_contacts(
                    spline.polys,
                    spline.coef,
                    spline.knot_spacing,
                    spline.period,
                    profile,
                    center[0],
                    center[1],
                    k,
                    parallel,
                    bins,
                    directions,
                )
            )
            for spline, _, profile, bins in chunk
        ]
        weights = np.array([w for _, w, _, _ in chunk])
        _multi_metrics.accumulate(stacked(parts), weights, mu, metric, raw, cell)


def _tip_maps(packed, scales, center, k, parallel, mu, gripper, raw, cell) -> None:
    """The raw and cell maps with fingertips or an opening range (`grid_map`'s path:
    `planargrasp.estimators._tip_nodes` and `_tip_kernels`). The parallel jaw with fingertips
    is one kernel call for all the shapes (`tip_center_jaw_map`, the same maps bit for bit).
    Their kernels are imported here: a plan with point fingers does not define them."""
    from planargrasp.estimators._tip_kernels import tip_center_jaw_map
    from planargrasp.estimators._tip_nodes import tip_center_contacts

    if parallel and gripper.finger_radius > 0:
        tip_center_jaw_map(
            packed.polys,
            packed.poff,
            packed.ctrl,
            packed.coff,
            packed.circles,
            packed.bounds,
            packed.knot_spacing,
            packed.period,
            packed.profile,
            packed.proff,
            gripper.finger_radius * np.asarray(scales, float),
            opening_bounds(gripper, scales),
            packed.weight,
            float(center[0]),
            float(center[1]),
            k,
            mu,
            raw,
            cell,
        )
        return
    shapes = packed.shapes
    for lo in range(0, len(shapes), _SHAPE_CHUNK):
        chunk = shapes[lo : lo + _SHAPE_CHUNK]
        scale = scales[lo : lo + _SHAPE_CHUNK]
        if gripper.finger_radius > 0:  # one kernel per shape: `tip_contacts`, bit for bit
            parts = [
                GridContacts(
                    *tip_center_contacts(
                        spline.polys,
                        spline.coef,
                        spline.span_circles,
                        spline.span_bounds,
                        spline.knot_spacing,
                        spline.period,
                        profile,
                        float(center[0]),
                        float(center[1]),
                        k,
                        parallel,
                        gripper.finger_radius * float(sc),
                    )
                )
                for (spline, _, profile, _), sc in zip(chunk, scale, strict=True)
            ]
        else:
            parts = [
                shape_contacts(spline, center, (k,), parallel, profile, gripper, sc)[0]
                for (spline, _, profile, _), sc in zip(chunk, scale, strict=True)
            ]
        weights = np.array([w for _, w, _, _ in chunk])
        _accumulate(parts, weights, mu, raw, cell, None, opening_bounds(gripper, scale))


def _one_center(
    packed: _Packed, center, k, parallel, mu, variance, metric=None, tips=None, finish=None
) -> np.ndarray:
    """The probability map at one center (as `grid_map` at ``error_estimate=False``);
    ``tips``: ``(gripper, length scales)`` for fingertips or an opening range; ``finish``:
    what turns the cell sums into the map (default `_finish_map`)."""
    finish = _finish_map if finish is None else finish
    shape = (k,) if parallel else (k, k)
    raw, cell = np.zeros(shape), np.zeros(shape)
    if tips is not None:
        _tip_maps(packed, tips[1], center, k, parallel, mu, tips[0], raw, cell)
        return finish(raw, cell, parallel, variance, mu, metric)
    if metric is not None:
        _metric_maps(packed.shapes, center, k, parallel, mu, metric, raw, cell)
        return finish(raw, cell, parallel, variance, mu, metric)
    args = (*packed.point_args, float(center[0]), float(center[1]), k, mu, raw, cell)
    if parallel:
        center_jaw_map(*args)
    else:
        center_map(*args, _BLOCK)
    return finish(raw, cell, parallel, variance, mu, metric)


def _finish_map(raw, cell, parallel, variance, mu, metric) -> np.ndarray:
    """The map from the accumulated upper triangle (or jaw line): mirrored, then smoothed."""
    if variance > 0:  # the noise-free indicator map is not needed
        p = smooth_cells(cell if parallel else _mirror(cell), variance)
    else:
        p = np.clip(raw if parallel else _mirror(raw), 0.0, 1.0)
    return p if metric is None else _multi_metrics.finish(p, mu, metric)


def _shape_list(splines, weights) -> list[tuple[ClosedBSpline, float, np.ndarray, int]]:
    """``(spline, weight, turning profile, angle bins)`` of the shapes of weight > 0.

    Angle bins of the span lists: fewer than `contacts_from_rays` uses (the bins are rebuilt
    at every center, for a few hundred rays only); the contacts are the same.
    """
    return [
        (s, float(w), shape_profile(s), int(np.clip(4 * s.n_ctrl, 256, 1024)))
        for s, w in zip(splines, weights, strict=True)
        if w > 0
    ]


def _inputs(splines, weights, centers, gripper: Gripper, length_scale):
    """What `center_maps` and `upsampled_maps` start from: the shapes of weight > 0
    (`_shape_list`), their (M,) length scales, the ``tips`` argument of `_one_center` (None
    for point fingers with an unlimited opening) and the centers as a (C, 2) array."""
    shapes = _shape_list(splines, weights)
    scales = np.ones(len(weights)) if length_scale is None else np.asarray(length_scale, float)
    scales = scales[np.asarray(weights) > 0]
    tips = None if gripper.is_point else (gripper, scales)
    return shapes, scales, tips, np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)


def center_maps(
    splines: list[ClosedBSpline],
    weights: np.ndarray,
    centers: np.ndarray,
    *,
    resolution: int,
    mu: float,
    gripper: Gripper,
    peaks: int = 4,
    keep_maps: bool = False,
    per_shape: bool = False,
    threads: int | None = None,
    metric: tuple | None = None,
    length_scale: np.ndarray | None = None,
) -> CenterMaps:
    """Grid maps of a finite weighted set of shapes at every center, summarized.

    Parameters
    ----------
    splines : list of ClosedBSpline
        The shapes.
    weights : (M,) array
        Their weights (summing to 1); shapes of weight 0 are skipped.
    centers : (C, 2) array
        Approach centers.
    resolution : int
        Directions ``K`` (checked by the caller: ``>= 8``, even for the parallel jaw).
    mu : float
        Friction coefficient (checked by the caller).
    gripper : Gripper
        The fingers and their direction noise; fingertips or an opening range take
        `grid_map`'s path per center (closure at ``mu`` only): with a radius ``r > 0`` each
        shape's contacts are one Numba call per center
        (`planargrasp.estimators._tip_nodes.tip_center_contacts`, the contacts of
        `tip_contacts` bit for bit), and for the parallel jaw the contacts and the map of all
        the shapes are one call (`planargrasp.estimators._tip_kernels.tip_center_jaw_map`);
        with ``r = 0`` `tip_contacts` itself.
    peaks : int
        Local maxima kept per center.
    keep_maps : bool
        Also return every map (memory ``C K**2`` floats for independent fingers).
    per_shape : bool
        Keep each shape's own map instead (``maps`` of shape (C, M, ...), for the PAC search;
        the summaries are then those of the weighted mean map).
    threads : int, optional
        Centers computed at once (default `default_threads`).
    metric : tuple, optional
        A friction law or epsilon metric (`planargrasp.estimators._multi_metrics.prepare`);
        None: closure at ``mu``.
    length_scale : (M,) array, optional
        Each shape's class-frame length of one source unit (the gripper's lengths are in
        source units; `planargrasp.uncertainty.shapes.length_scales`); default 1.

    Returns
    -------
    CenterMaps
    """
    k = int(resolution)
    parallel = gripper.is_parallel
    shapes, scales, tips, c = _inputs(splines, weights, centers, gripper, length_scale)
    if tips is not None and metric is not None:
        raise InputError(
            "expected closure maps with fingertips or an opening range, got another metric",
            source="metric",
        )
    packed = _pack(shapes)
    singles = [_pack([(s, 1.0, pr, b)]) for s, _, pr, b in shapes] if per_shape else []
    single_tips = [None] * len(singles) if tips is None else [(gripper, sc[None]) for sc in scales]

    def work(x0: np.ndarray):
        if per_shape:
            each = np.stack(
                [
                    _one_center(one, x0, k, parallel, mu, gripper.variance, metric, t)
                    for one, t in zip(singles, single_tips, strict=True)
                ]
            )
            p = np.tensordot(packed.weight, each, axes=1)
        else:
            p = _one_center(packed, x0, k, parallel, mu, gripper.variance, metric, tips)
        values, cells = _peaks(p, peaks)
        kept = each if per_shape else (p if keep_maps else None)
        return kept, float(np.max(p)), values, cells

    n_threads = _multi_metrics.threads_for_centers(metric, threads or default_threads())
    results = _over_centers(work, c, n_threads)
    return _summary(results, c, k, gripper.kind, peaks, keep_maps or per_shape)


def upsampled_maps(
    splines: list[ClosedBSpline],
    weights: np.ndarray,
    centers: np.ndarray,
    *,
    resolution: int,
    mu: float,
    gripper: Gripper,
    peaks: int = 4,
    threads: int | None = None,
    length_scale: np.ndarray | None = None,
    factor: int = 2,
) -> CenterMaps:
    """`center_maps` from the cell averages at ``K/F``, evaluated on the ``K`` grid (the
    epsilon-optimal screen, `planargrasp.planning._screen`).

    Each center's contacts and cell averages are those of `center_maps` at ``K/F``; the map is
    `planargrasp.estimators._smoothing.smooth_upsampled` (the ``K/F`` map at the ``K`` grid
    points: ``1 / F**2`` of the cells of a ``K`` map for independent fingers, ``F**2``
    convolutions at ``K/F``); its maxima are found on the ``K`` grid.

    Parameters
    ----------
    splines, weights, centers, mu, gripper, peaks, threads, length_scale
        As `center_maps` (closure at ``mu``; ``gripper.variance > 0``).
    resolution : int
        ``K``, a multiple of ``factor`` (and ``K/F`` even for the parallel jaw; checked by the
        caller).
    factor : int
        ``F >= 2``, the screen's coarsening (`planargrasp.planning._screen.screen_factor`).

    Returns
    -------
    CenterMaps
        At ``K`` (``resolution``): the maps' best values, peaks and directions on the ``K``
        grid (at the ``K`` points of phase 0 the values are the ``K/F`` map's).
    """
    k, f = int(resolution), int(factor)
    kc = k // f
    parallel = gripper.is_parallel
    shapes, _, tips, c = _inputs(splines, weights, centers, gripper, length_scale)
    packed = _pack(shapes)

    def finish(raw, cell, parallel, variance, mu, metric) -> np.ndarray:
        return smooth_upsampled(cell if parallel else _mirror(cell), variance, factor=f)

    def work(x0: np.ndarray):
        p = _one_center(packed, x0, kc, parallel, mu, gripper.variance, None, tips, finish)
        values, cells = _peaks(p, peaks)
        return None, float(np.max(p)), values, cells

    results = _over_centers(work, c, threads or default_threads())
    return _summary(results, c, k, gripper.kind, peaks, False)


def _over_centers(work, c: np.ndarray, n_threads: int) -> list:
    """``work`` of each center of ``c`` (n, 2), in order, on ``n_threads`` threads."""
    if n_threads > 1 and len(c) > 1:
        with ThreadPoolExecutor(max_workers=n_threads) as pool:
            return list(pool.map(work, c))
    return [work(x0) for x0 in c]


def _summary(results: list, c: np.ndarray, k: int, kind: str, peaks: int, maps: bool) -> CenterMaps:
    """The `CenterMaps` of the per-center ``(map or None, best, peak values, peak cells)``."""
    best = np.array([r[1] for r in results])
    peak_value = np.stack([r[2] for r in results]) if results else np.zeros((0, peaks))
    cells = np.stack([r[3] for r in results]) if results else np.zeros((0, peaks, 2), int)
    return CenterMaps(
        centers=c,
        best=best,
        peak_value=peak_value,
        peak_theta=(2 * np.pi / k) * cells,
        resolution=k,
        gripper=kind,
        maps=np.stack([r[0] for r in results]) if maps and results else None,
    )


def center_maps_pair(
    splines: list[ClosedBSpline],
    weights: np.ndarray,
    centers: np.ndarray,
    *,
    resolution: int,
    mu: float,
    grippers: tuple[Gripper, Gripper],
    peaks: int = 4,
    keep_maps: bool = False,
    threads: int | None = None,
) -> tuple[CenterMaps, CenterMaps]:
    """`center_maps` of the independent fingers and the parallel jaw from one set of contacts.

    At every center the ``K`` grid rays, the span bins and the tangent rays of each shape are
    traced once, and the nodes of the intervals where both grippers' subdivision plans agree
    are computed once (`planargrasp.estimators._both_kernels.center_both_map`); each map is
    then smoothed with its own gripper's noise. The maps are those of two `center_maps` calls
    bit for bit.

    Parameters
    ----------
    splines, weights, centers, resolution, mu, peaks, keep_maps, threads
        As in `center_maps`; ``resolution`` even.
    grippers : (Gripper, Gripper)
        One independent-finger and one parallel-jaw gripper, both with point fingers and an
        unlimited opening (checked by the caller), in either order.

    Returns
    -------
    (CenterMaps, CenterMaps)
        In the order of ``grippers``.
    """
    k = int(resolution)
    jaw_first = grippers[0].is_parallel
    free, jaw = (grippers[1], grippers[0]) if jaw_first else grippers
    packed = _pack(_shape_list(splines, weights))
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)

    def work(x0: np.ndarray):
        raw, cell = np.zeros((k, k)), np.zeros((k, k))
        jaw_raw, jaw_cell = np.zeros(k), np.zeros(k)
        center_both_map(
            *packed.point_args,
            float(x0[0]),
            float(x0[1]),
            k,
            mu,
            raw,
            cell,
            jaw_raw,
            jaw_cell,
            _BLOCK,
        )
        out = []
        for parallel, r, ce, g in ((False, raw, cell, free), (True, jaw_raw, jaw_cell, jaw)):
            p = _finish_map(r, ce, parallel, g.variance, mu, None)
            values, cells = _peaks(p, peaks)
            out.append((p if keep_maps else None, float(np.max(p)), values, cells))
        return out

    results = _over_centers(work, c, threads or default_threads())
    pair = tuple(
        _summary([r[i] for r in results], c, k, g.kind, peaks, keep_maps)
        for i, g in enumerate((free, jaw))
    )
    return (pair[1], pair[0]) if jaw_first else pair
