"""Probability maps over approach directions, integrated curves, best plans.

Maps are `xarray.Dataset` objects with variables ``probability``, ``std_error``, ``lower`` and
``upper`` over dims ``(center, theta1, theta2)`` for independent fingers (Eq. 15) and
``(center, theta1)`` for a parallel-jaw gripper (Eq. 16; ``theta2 = theta1 + pi``). Angles are in
radians, CCW from +x; the ``center`` coordinate holds the offsets ``c`` along the class's
principal axis (units of ``sqrt(lambda1)``, see `planargrasp.planning.centers`) and ``center_x``,
``center_y`` the points. Attributes are NetCDF-safe (`save_maps`, `load_maps`).

The approach centers (`planargrasp.planning.centers`) and the noise-free per-shape analysis
(`planargrasp.planning.partners`) are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable
from numbers import Integral
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.estimators._grid_args import DEFAULT_RESOLUTION
from planargrasp.estimators.result import Estimate
from planargrasp.grasp.gripper import Gripper, as_gripper
from planargrasp.grasp.metric import Metric, as_metric
from planargrasp.planning._metrics import MU_LADDER, metric_setup
from planargrasp.planning.centers import (
    ClassAxis,
    class_axis,
    plan_grid,
    shape_set,
)

if TYPE_CHECKING:  # xarray (with pandas) is imported on first use: about 0.5 s
    import xarray as xr
from planargrasp.planning.dataset import MapStack, _describe, _seed_attr

__all__ = [
    "ESTIMATORS",
    "best_plans",
    "integrated_score",
    "load_maps",
    "probability_maps",
    "save_maps",
]

ESTIMATORS: tuple[str, ...] = ("grid", "mc")
_VARIABLES = ("probability", "std_error", "lower", "upper")


def _grid_estimate(gm: Any, confidence: float) -> tuple[Estimate, float]:
    """A `planargrasp.estimators.grid.GridMap` as an `Estimate` plus its discretization error."""
    return gm.to_estimate(confidence=confidence), float(gm.discretization_error)


def probability_maps(
    shapes: Any,
    c: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    estimator: Literal["grid", "mc"] = "grid",
    resolution: int = DEFAULT_RESOLUTION,
    n_samples: int = 100,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    confidence: float = 0.95,
    axis: ClassAxis | None = None,
    error_estimate: bool = True,
) -> xr.Dataset:
    """Probability of force closure over finger directions at approach centers on the axis.

    Parameters
    ----------
    shapes : ShapeSet, sequence of ClosedBSpline / AlignedShape, or ShapeDistribution
        The shape class or model (its own second moment places the centers, unless ``axis`` is
        given; a continuous model's from 200 draws). A continuous model (affine, matching,
        PCA) is sampled ``n_shapes`` times (default 100), the same shapes at every center.
    c : (m,) array_like
        Center offsets along the principal axis in units of ``sqrt(lambda1)`` (see
        `approach_centers`).
    gripper : Gripper, optional
        The fingers and their direction noise (default ``Gripper.independent()``): Eq. 15
        (one actuator per finger) or Eq. 16 (parallel jaws, ``theta2 = theta1 + pi``).
    metric : Metric, optional
        What is mapped (default ``Metric.closure()``): closure at ``mu`` or under a friction
        law, the Ferrari-Canny epsilon (``probability`` holds the expected epsilon, or
        ``P(epsilon >= threshold)``; torque scale default the class's ``sqrt(lambda1)``,
        origin the class center), or the minimum friction (adds ``probability_ladder`` and
        ``mu_needed``: `planargrasp.planning._metrics`); recorded in the attributes.
    estimator : {"grid", "mc"}
        ``"grid"``: `planargrasp.estimators.grid.grid_maps` (exact over the shape set, noise
        integrated on a ``resolution`` grid; fast). ``"mc"``:
        `~planargrasp.estimators.mc.estimate_mc` on the ``resolution`` plan grid (the paper's
        was 21 directions, about 0.3 rad: give ``resolution=21`` for it).
    resolution : int
        Number of finger directions ``K`` (``2 pi k / K``); default 180, as everywhere.
    n_samples : int
        Monte Carlo samples per plan (``"mc"`` only).
    n_shapes : int, optional
        Passed to the estimator (shapes drawn per map; None: the whole set of a finite class,
        100 for a continuous model). Drawn shapes give the cluster-t interval
        (``docs/intervals.md``); the dataset's ``interval`` attribute names it.
    rng : int or Generator, optional
        Seed, per SPEC 7. Every center gets the same shapes (and, for ``"mc"``, the same noise
        offsets), so differences between centers are not sampling noise (common random
        numbers).
    confidence : float
        Level of the ``lower``/``upper`` interval.
    axis : ClassAxis, optional
        Place the centers with this axis instead of the class's own.
    error_estimate : bool
        Grid only: also compute each map on ``K/2`` directions for ``discretization_error``
        (NaN when False; about +25% time).

    Returns
    -------
    xarray.Dataset
        See `planargrasp.planning.dataset`; attributes ``mu``, ``variance``, ``gripper``,
        ``estimator``, ``resolution``, ``n_samples``, ``seed``, ``shape_model``, ``lambda1``,
        ``lambda2``, ``planargrasp_version`` and the metric's.
    """
    return map_estimates(
        shapes,
        c,
        gripper=gripper,
        metric=metric,
        estimator=estimator,
        resolution=resolution,
        n_samples=n_samples,
        n_shapes=n_shapes,
        rng=rng,
        confidence=confidence,
        axis=axis,
        error_estimate=error_estimate,
    ).to_dataset()


def map_estimates(
    shapes: Any,
    c: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    estimator: Literal["grid", "mc"] = "grid",
    resolution: int = DEFAULT_RESOLUTION,
    n_samples: int = 100,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    confidence: float = 0.95,
    axis: ClassAxis | None = None,
    error_estimate: bool = True,
    attrs: dict[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> MapStack:
    """The computation of `probability_maps` before labelling (command line and batch).

    Summaries that need no labels (`MapStack.integrated`, the attributes) are read from it
    without importing xarray; ``.to_dataset()`` is `probability_maps`'s result. Not part of the
    public API.

    Parameters
    ----------
    shapes, c, gripper, metric, estimator, resolution, n_samples, n_shapes, rng, confidence
        As `probability_maps`.
    axis, error_estimate
        As `probability_maps`.
    attrs : dict, optional
        Extra dataset attributes (e.g. ``shape_model``, ``class_name``).
    progress : callable, optional
        Called as ``progress(done, total)`` for each center (Monte Carlo: as it is done; grid:
        once all are, since they share the shapes' work); nothing is printed here.

    Returns
    -------
    MapStack
        The per-center estimates, directions, centers and attributes.
    """
    if estimator not in ESTIMATORS:
        raise InputError(f"expected one of {ESTIMATORS}, got {estimator!r}", source="estimator")
    gripper, metric = as_gripper(gripper), as_metric(metric)
    shape_model = shape_set(shapes)
    axis_rng, rng_maps = np.random.default_rng(rng).spawn(2)
    axis = axis if axis is not None else class_axis(shape_model, rng=axis_rng)
    c = np.atleast_1d(np.asarray(c, dtype=np.float64))
    if c.ndim != 1 or not np.all(np.isfinite(c)):
        raise InputError(f"expected a 1-D array of finite offsets, got {c!r}", source="c")
    theta = plan_grid(resolution)
    centers = axis.centers(c)
    # One seed for every center: the same shapes (and MC noise offsets) at each center.
    seed = rng_maps.bit_generator.seed_seq
    resolved, metric_attrs = metric_setup(metric, float(axis.eigenvalues[0]), axis.center)
    estimates, disc = [], []
    if estimator == "grid":
        from planargrasp.estimators.grid import grid_maps

        maps = grid_maps(
            shape_model,
            centers,
            gripper=gripper,
            metric=resolved,
            resolution=int(resolution),
            n_shapes=n_shapes,
            rng=seed,
            error_estimate=error_estimate,
        )
        for gm in maps:
            est, d = _grid_estimate(gm, confidence)
            estimates.append(est)
            disc.append(d)
        for i in range(c.size if progress is not None else 0):  # the maps came all at once
            progress(i + 1, c.size)  # type: ignore[misc]
    else:
        from planargrasp.estimators.mc import estimate_mc

        t1, t2 = np.meshgrid(theta, theta, indexing="ij")
        if gripper.is_parallel:
            t1, t2 = theta, theta + np.pi
        for i, center in enumerate(centers):
            est = estimate_mc(
                shape_model,
                center,
                t1,
                t2,
                gripper=gripper,
                metric=resolved,
                n_samples=n_samples,
                n_shapes=n_shapes,
                rng=seed,
                confidence=confidence,
            )
            estimates.append(est)
            if progress is not None:
                progress(i + 1, c.size)
    extra = {"discretization_error": disc} if disc else None
    meta = {
        "mu": float(metric.mu),  # the mu used: fixed, or a law's median (as the planner's)
        "variance": float(gripper.variance),
        "estimator": estimator,
        "resolution": int(resolution),
        "n_samples": int(n_samples) if estimator == "mc" else 0,
        "n_shapes": n_shapes,
        "seed": _seed_attr(rng),
        "shape_model": _describe(shape_model),
        "lambda1": float(axis.eigenvalues[0]),
        "lambda2": float(axis.eigenvalues[1]),
        "class_center": axis.center,
        "class_axis": axis.axis,
        **metric_attrs,
        **(attrs or {}),
    }
    ladder = None
    if metric.kind == "min-friction":  # one fixed-mu map per ladder value, same shapes and seed
        ladder = {
            m: np.stack(
                [
                    e.probability
                    for e in map_estimates(
                        shape_model,
                        c,
                        gripper=gripper,
                        metric=Metric.closure(m),
                        estimator=estimator,
                        resolution=resolution,
                        n_samples=n_samples,
                        n_shapes=n_shapes,
                        rng=rng,
                        confidence=confidence,
                        axis=axis,
                        error_estimate=False,
                    ).estimates
                ]
            )
            for m in MU_LADDER
        }
    return MapStack(estimates, theta, c, centers, gripper.kind, meta, extra, ladder)


def integrated_score(ds: xr.Dataset) -> xr.DataArray:
    """Mean probability over all finger directions at each center (paper Fig. 12), ``(center,)``.

    The mean of the map: the fraction of the approach-direction space (a uniform measure on the
    torus, or the circle for parallel jaws) that closes, NaN cells skipped.

    Parameters
    ----------
    ds : xarray.Dataset
        A map dataset (`probability_maps`).

    Returns
    -------
    xarray.DataArray
        ``(center,)`` scores in [0, 1].
    """
    dims = [d for d in ("theta1", "theta2") if d in ds["probability"].dims]
    score = ds["probability"].mean(dim=dims, skipna=True)
    score.attrs.update(long_name="integrated probability (map mean)", units="1")
    return score.rename("integrated_score")


def best_plans(ds: xr.Dataset, *, top: int = 1, exchangeable: bool = True) -> xr.Dataset:
    """The ``top`` most probable plans at each center.

    Parameters
    ----------
    ds : xarray.Dataset
        A map dataset (`probability_maps`).
    top : int
        Plans per center, >= 1.
    exchangeable : bool
        Count ``(theta1, theta2)`` and ``(theta2, theta1)`` as one plan (the fingers are
        interchangeable): rank only ``theta1 < theta2`` for independent fingers and only
        ``theta1 < pi`` for parallel jaws.

    Returns
    -------
    xarray.Dataset
        Dims ``(center, rank)``: ``theta1``, ``theta2`` (radians; ``theta1 + pi`` mod ``2 pi``
        for parallel jaws), ``probability``, ``std_error``, ``lower``, ``upper``. Ties keep the
        grid order (lowest ``theta1``, then ``theta2``); NaN cells are ranked last.
    """
    if isinstance(top, bool) or not isinstance(top, Integral) or top < 1:
        raise InputError(f"expected an integer >= 1, got {top!r}", source="top")
    prob = ds["probability"]
    theta1 = ds["theta1"].values
    parallel = "theta2" not in prob.dims
    if parallel:
        t1 = theta1
        t2 = np.mod(theta1 + np.pi, 2 * np.pi)
        # Jaws at theta1 and theta1 + pi are the same grasp with the fingers swapped.
        allowed = (t1 < np.pi) if exchangeable else np.ones(t1.size, bool)
    else:
        g1, g2 = np.meshgrid(theta1, ds["theta2"].values, indexing="ij")
        t1, t2 = g1.ravel(), g2.ravel()
        allowed = (t1 < t2) if exchangeable else np.ones(t1.size, bool)
    n_plans = int(allowed.sum())
    k = min(int(top), n_plans)
    flat = {n: ds[n].values.reshape(ds.sizes["center"], -1) for n in _VARIABLES}
    key = np.where(allowed & np.isfinite(flat["probability"]), flat["probability"], -np.inf)
    order = np.argsort(-key, axis=1, kind="stable")[:, :k]
    out = {
        "theta1": (("center", "rank"), t1[order], {"units": "rad"}),
        "theta2": (("center", "rank"), t2[order], {"units": "rad"}),
    }
    for name in _VARIABLES:
        out[name] = (("center", "rank"), np.take_along_axis(flat[name], order, axis=1))
    coords = {name: ds[name] for name in ("center", "center_x", "center_y") if name in ds.coords}
    import xarray as xr

    result = xr.Dataset(out, coords={**coords, "rank": np.arange(1, k + 1)})
    result.attrs.update(ds.attrs)
    return result


def save_maps(
    ds: xr.Dataset, path: str | Path | IO[bytes], *, compress: bool = True
) -> Path | IO[bytes]:
    """Write a map dataset to NetCDF-4 (engine h5netcdf; gzip level 1 after the byte shuffle if
    ``compress``).

    The file is built in memory and written with one ordinary write, so a failed write (a full
    disk) is an `OSError` here and never reaches the HDF5 library.

    Parameters
    ----------
    ds : xarray.Dataset
        A map dataset (`probability_maps`).
    path : str, Path or binary file
        Target file name, or a binary file open for writing.
    compress : bool
        Gzip the variables.

    Returns
    -------
    Path or binary file
        ``path``.
    """
    import io

    # level 1 after the byte shuffle: a smaller file than level 4 without it, in 2/3 the time
    zlib = {"zlib": True, "complevel": 1, "shuffle": True}
    encoding = {name: dict(zlib) for name in ds.data_vars} if compress else {}
    buffer = io.BytesIO()
    ds.to_netcdf(buffer, engine="h5netcdf", encoding=encoding)
    if hasattr(path, "write"):
        path.write(buffer.getbuffer())
        return path
    path = Path(path)
    path.write_bytes(buffer.getbuffer())
    return path


def load_maps(path: str | Path) -> xr.Dataset:
    """Read a map dataset written by `save_maps` into memory.

    Parameters
    ----------
    path : str or Path
        A NetCDF file written by `save_maps`.

    Returns
    -------
    xarray.Dataset
        The maps, loaded (the file is closed).
    """
    import xarray as xr

    with xr.open_dataset(Path(path), engine="h5netcdf") as ds:
        return ds.load()
