"""The "where to grasp" map of a plan result: an xarray DataArray, and its NetCDF file."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

__all__ = ["save_where"]


def _where(best, centers, lattice, attrs: dict[str, Any]) -> xr.DataArray:
    if lattice is None:
        return xr.DataArray(
            best, dims=("center",),
            coords={"x": ("center", centers[:, 0]), "y": ("center", centers[:, 1])},
            name="where", attrs=attrs,
        )  # fmt: skip
    i, j = lattice.index[:, 0], lattice.index[:, 1]
    grid = np.full((j.max() - j.min() + 1, i.max() - i.min() + 1), np.nan)
    grid[j - j.min(), i - i.min()] = best
    d = lattice.spacing
    return xr.DataArray(
        grid, dims=("y", "x"),
        coords={"y": d * np.arange(j.min(), j.max() + 1), "x": d * np.arange(i.min(), i.max() + 1)},
        name="where", attrs={**attrs, "spacing": d},
    )  # fmt: skip


def save_where(result: Any, path: Any) -> None:
    """Write the "where to grasp" map of ``result`` (and the plans' centers) as NetCDF.

    Parameters
    ----------
    result : PlanResult
        From `planargrasp.planning.planner.plan_grasps`.
    path : str, Path or binary file
        Target file name, or a binary file open for writing (the file is then built in memory
        and written with one ordinary write).

    Returns
    -------
    None
    """
    ds = result.where.to_dataset(name="where")
    ds["plan_center"] = (("plan", "xy"), np.array([p.center for p in result.plans]).reshape(-1, 2))
    ds["plan_theta"] = (
        ("plan", "finger"),
        np.array([[p.theta1, p.theta2] for p in result.plans]).reshape(-1, 2),
    )
    ds["plan_probability"] = (("plan",), np.array([p.probability for p in result.plans]))
    ds.attrs.update({k: v for k, v in result.where.attrs.items()})
    ds.attrs["method"] = result.method
    import io

    if hasattr(path, "write"):  # built in memory, written with one ordinary write (full disk)
        buffer = io.BytesIO()
        ds.to_netcdf(buffer, engine="h5netcdf")
        path.write(buffer.getvalue())
    else:
        ds.to_netcdf(path, engine="h5netcdf")
