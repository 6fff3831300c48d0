"""The "where to grasp" map of a plan result: an xarray DataArray, and its NetCDF file."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # xarray (with pandas) is imported on first use: about 0.5 s
    import xarray as xr

__all__ = ["WhereValues", "save_where"]


@dataclass(frozen=True, eq=False)
class WhereValues:
    """The "where to grasp" values of the candidate centers, before they are labelled.

    `planargrasp.planning.result.PlanResult.where` builds the DataArray from them on first
    use, so a plan that is only printed does not import xarray.

    Attributes
    ----------
    best : (C,) best value reachable from each candidate center.
    centers : (C, 2) candidate centers (class frame).
    index : (C, 2) int lattice indices ``(i, j)`` (center ``(i d, j d)``), or None for user
        centers.
    spacing : the lattice spacing ``d`` (NaN for user centers).
    attrs : the DataArray's attributes.
    """

    best: NDArray[np.float64]
    centers: NDArray[np.float64]
    index: NDArray[np.int64] | None
    spacing: float
    attrs: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, best, centers, lattice, attrs: dict[str, Any]) -> WhereValues:
        """From the candidates' values and their `planargrasp.planning.lattice.Lattice`.

        Parameters
        ----------
        best : (C,) array
        centers : (C, 2) array
        lattice : Lattice or None
            None for user centers.
        attrs : dict

        Returns
        -------
        WhereValues
        """
        index = None if lattice is None else np.asarray(lattice.index)
        spacing = np.nan if lattice is None else float(lattice.spacing)
        return cls(np.asarray(best, float), np.asarray(centers, float), index, spacing, attrs)

    def to_dataarray(self) -> xr.DataArray:
        """The map over ``(y, x)`` (lattice; NaN off the region) or over ``center``.

        Returns
        -------
        xarray.DataArray
        """
        return _where(self.best, self.centers, self.index, self.spacing, self.attrs)


def _where(best, centers, index, spacing, attrs: dict[str, Any]) -> xr.DataArray:
    import xarray as xr

    if index is None:
        return xr.DataArray(
            best,
            dims=("center",),
            coords={"x": ("center", centers[:, 0]), "y": ("center", centers[:, 1])},
            name="where",
            attrs=attrs,
        )
    i, j = index[:, 0], index[:, 1]
    grid = np.full((j.max() - j.min() + 1, i.max() - i.min() + 1), np.nan)
    grid[j - j.min(), i - i.min()] = best
    d = spacing
    return xr.DataArray(
        grid,
        dims=("y", "x"),
        coords={"y": d * np.arange(j.min(), j.max() + 1), "x": d * np.arange(i.min(), i.max() + 1)},
        name="where",
        attrs={**attrs, "spacing": d},
    )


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
