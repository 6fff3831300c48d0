"""Accuracy checks of a reproduction run: grid resolution and Monte Carlo against the grid."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.centers import ClassAxis
from planargrasp.planning.maps import integrated_score, probability_maps

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["accuracy_checks"]

_REQUIRED = np.array([-0.5, 0.0, 0.5])


def accuracy_checks(
    shapes: list[Any],
    axis: ClassAxis,
    ind: xr.Dataset,
    *,
    mu: float,
    variance: float,
    resolution: int,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """Accuracy checks: ``S`` on half the directions, and Monte Carlo (the paper's 21 x 21
    plans, 100 samples per shape) against the grid map at the center of mass.

    The grid map is interpolated periodically (its first direction repeated at ``2 pi``), so
    the 21 Monte Carlo directions are inside it at any resolution (at 16 directions the last
    ones lie past the grid's last direction).
    """
    half = probability_maps(
        shapes,
        _REQUIRED,
        gripper=Gripper.independent(variance=variance),
        metric=Metric.closure(mu),
        resolution=resolution // 2,
        axis=axis,
        error_estimate=False,
    )
    s_full = integrated_score(ind).sel(center=_REQUIRED, method="nearest").values
    mc = probability_maps(
        shapes,
        [0.0],
        gripper=Gripper.independent(variance=variance),
        metric=Metric.closure(mu),
        estimator="mc",
        resolution=21,
        n_samples=100,
        rng=rng,
        axis=axis,
    )
    theta, ends = mc["theta1"].values, np.r_[ind["theta1"].values, 2 * np.pi]
    grid = ind["probability"].sel(center=0.0, method="nearest")
    grid = grid.pad(theta1=(0, 1), theta2=(0, 1), mode="wrap")
    grid = grid.assign_coords(theta1=ends, theta2=ends).interp(theta1=theta, theta2=theta)
    diff = mc["probability"].values[0] - grid.values
    return {
        "integrated_half_resolution_diff": float(np.max(np.abs(s_full - integrated_score(half)))),
        "mc_vs_grid_max_abs_diff": float(np.max(np.abs(diff))),
        "mc_vs_grid_rms_diff": float(np.sqrt(np.mean(diff**2))),
        "mc_max_std_error": float(mc["std_error"].max()),
        "mc_plans": int(diff.size),
        "mc_samples_per_shape": 100,
    }
