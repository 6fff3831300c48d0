"""The `Metric` of `planargrasp.planning.maps.probability_maps` resolved for a class (friction
law, epsilon, minimum friction) and the variables it adds to a map dataset.

``metric="min-friction"`` adds, next to ``probability`` (closure at ``mu`` or under the law),
``probability_ladder`` over ``(center, mu_ladder, theta...)``: P(force closure) at each fixed
``mu`` of `MU_LADDER` (graspnetAPI's labels 0.2, 0.4, ..., 1.2, here under shape and execution
uncertainty), one fixed-``mu`` map per value; and ``mu_needed``: the smallest ladder value whose
P(force closure) is >= 0.5, i.e. the ladder's upper bound on the median of ``mu*`` over shapes
and noise, NaN (missing) where even 1.2 does not reach 0.5.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from planargrasp.grasp.metric import MU_LADDER, Metric

if TYPE_CHECKING:  # xarray (with pandas) is imported on first use
    import xarray as xr

__all__ = ["MU_LADDER", "add_ladder", "metric_setup"]


def metric_setup(
    metric: Metric, lambda1: float, center: np.ndarray
) -> tuple[Metric, dict[str, Any]]:
    """The metric the estimators take (epsilon's torque scale and origin filled in with the
    class's ``sqrt(lambda1)`` and center where unset) and the dataset attributes."""
    attrs: dict[str, Any] = {"metric": metric.kind}
    if metric.friction is not None:
        attrs.update(metric.friction.attrs())
    if metric.kind == "epsilon":
        metric = dataclasses.replace(
            metric,
            rho=math.sqrt(lambda1) if metric.rho is None else metric.rho,
            origin=metric.origin
            if metric.origin is not None
            else tuple(np.asarray(center, float).tolist()),
        )
        attrs.update(metric.quality().attrs())  # type: ignore[union-attr]
        attrs["metric_value"] = metric.label()
    if metric.kind == "min-friction":
        attrs["mu_ladder"] = np.array(MU_LADDER)
        attrs["mu_needed_level"] = 0.5
    return metric, attrs


def add_ladder(ds: xr.Dataset, run: Callable[[float, int], np.ndarray]) -> xr.Dataset:
    """Add ``probability_ladder`` and ``mu_needed``; ``run(mu, center index)`` gives a map."""
    maps = np.stack(
        [np.stack([run(mu, i) for i in range(ds.sizes["center"])]) for mu in MU_LADDER], axis=1
    )
    dims = ds["probability"].dims
    ladder = np.asarray(MU_LADDER)
    out = ds.assign_coords(mu_ladder=("mu_ladder", ladder, {"long_name": "friction coefficient"}))
    out["probability_ladder"] = ((dims[0], "mu_ladder", *dims[1:]), maps)
    out["probability_ladder"].attrs.update(long_name="P(force closure) at fixed mu", units="1")
    reached = maps >= 0.5
    first = np.argmax(reached, axis=1)
    needed = np.where(reached.any(axis=1), ladder[first], np.nan)
    out["mu_needed"] = (dims, needed)
    out["mu_needed"].attrs.update(
        long_name="smallest ladder mu with P(force closure) >= 0.5 (NaN: above the ladder)"
    )
    return out
