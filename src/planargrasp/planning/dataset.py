"""Labelled map datasets (xarray) from estimates: dims, coordinates and NetCDF-safe attributes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from numbers import Integral
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp._words import counted
from planargrasp.errors import InputError
from planargrasp.estimators.result import Estimate
from planargrasp.grasp.gripper import GRIPPER_KINDS as GRIPPERS
from planargrasp.uncertainty.shapes import ShapeSet

if TYPE_CHECKING:  # xarray (with pandas) is imported on first use: about 0.5 s
    import xarray as xr


__all__: list[str] = []  # MapStack, maps_from_estimates: the maps' internals

_VARIABLES = ("probability", "std_error", "lower", "upper")


def _netcdf_value(value: Any) -> Any:
    """A NetCDF-safe attribute value: str, int, float or 1-D numeric array."""
    if value is None:
        return "none"
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, Integral):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if isinstance(value, str):
        return value
    array = np.asarray(value)
    if array.dtype.kind in "biuf" and array.ndim <= 1:
        return array.astype(np.float64 if array.dtype.kind == "f" else np.int64)
    return str(value)


def _describe(model: Any) -> str:
    if isinstance(model, ShapeSet):
        w = model.weights
        kind = "equal weights" if np.allclose(w, w[0]) else "weighted"
        return f"ShapeSet({counted(len(model), 'shape')}, {kind})"
    return type(model).__name__


def _seed_attr(rng: Any) -> Any:
    if rng is None:
        return "none"
    if isinstance(rng, Integral) and not isinstance(rng, bool):
        return int(rng)
    if isinstance(rng, np.random.SeedSequence):
        return str(rng.entropy)
    return type(rng).__name__


def maps_from_estimates(
    estimates: Sequence[Estimate],
    *,
    theta: ArrayLike,
    c: ArrayLike,
    centers: ArrayLike,
    gripper: str = "independent",
    attrs: dict[str, Any] | None = None,
    extra: dict[str, Sequence[ArrayLike]] | None = None,
) -> xr.Dataset:
    """Stack per-center estimates into a labelled map dataset.

    Parameters
    ----------
    estimates : sequence of Estimate, one per center
        Plan shape ``(K, K)`` (``[i, j]`` for ``theta1[i], theta2[j]``) for the independent
        gripper, ``(K,)`` for the parallel one.
    theta : (K,) array
        Finger directions (radians).
    c : (m,) array
        Center offsets (units of sqrt(lambda1)).
    centers : (m, 2) array
        Center points.
    gripper : {"independent", "parallel"}
    attrs : dict, optional
        Dataset attributes, made NetCDF-safe (None -> "none", bool -> int).
    extra : dict, optional
        More per-center variables, each value of the plan shape or a scalar per center (e.g.
        ``discretization_error``, dims ``(center,)``).

    Returns
    -------
    xarray.Dataset
        Variables ``probability``, ``std_error``, ``lower``, ``upper`` (and ``extra``) over
        ``(center, theta1, theta2)`` or ``(center, theta1)``.
    """
    import xarray as xr

    data, coords, attrs = _map_parts(
        estimates, theta=theta, c=c, centers=centers, gripper=gripper, attrs=attrs, extra=extra
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _map_parts(
    estimates: Sequence[Estimate],
    *,
    theta: ArrayLike,
    c: ArrayLike,
    centers: ArrayLike,
    gripper: str,
    attrs: dict[str, Any] | None,
    extra: dict[str, Sequence[ArrayLike]] | None,
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """The data variables and coordinates (name -> ``(dims, array, attrs)``) and the dataset
    attributes of `maps_from_estimates`, checked: what `xarray.Dataset` or the NetCDF writer
    (`planargrasp.planning._netcdf`) is given."""
    if gripper not in GRIPPERS:
        raise InputError(f"expected one of {GRIPPERS}, got {gripper!r}", source="gripper")
    theta = np.asarray(theta, dtype=np.float64)
    c = np.atleast_1d(np.asarray(c, dtype=np.float64))
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    k = theta.size
    plan_shape = (k, k) if gripper == "independent" else (k,)
    if len(estimates) != c.size or centers.shape[0] != c.size:
        raise InputError(
            f"expected one estimate and one center per offset ({c.size}), got "
            f"{len(estimates)} estimates and {centers.shape[0]} centers",
            source="estimates",
        )
    for est in estimates:
        if est.shape != plan_shape:
            raise InputError(
                f"expected plan shape {plan_shape} for the {gripper} gripper, got {est.shape}",
                source="estimates",
            )
    dims = ("center", "theta1", "theta2")[: 1 + len(plan_shape)]
    confidence = float(estimates[0].confidence) if estimates else 0.95
    bound = {"confidence": confidence}
    var_attrs: dict[str, dict[str, Any]] = {
        "probability": {"long_name": "probability of force closure", "units": "1"},
        "std_error": {"long_name": "standard error of probability", "units": "1"},
        "lower": {"long_name": "lower confidence bound", **bound},
        "upper": {"long_name": "upper confidence bound", **bound},
    }
    data = {
        name: (dims, np.stack([np.asarray(getattr(e, name)) for e in estimates]), var_attrs[name])
        for name in _VARIABLES
    }
    for name, values in (extra or {}).items():
        stacked = np.stack([np.asarray(v, dtype=np.float64) for v in values])
        data[name] = (dims[: stacked.ndim], stacked, {})
    coords: dict[str, Any] = {
        "center": (("center",), c, {"units": "sqrt(lambda1)", "long_name": "center offset"}),
        "center_x": (("center",), centers[:, 0], {"long_name": "approach center x"}),
        "center_y": (("center",), centers[:, 1], {"long_name": "approach center y"}),
        "theta1": (("theta1",), theta, {"units": "rad", "long_name": "finger 1 direction"}),
    }
    if gripper == "independent":
        coords["theta2"] = (("theta2",), theta, {"units": "rad", "long_name": "finger 2 direction"})
    interval = str(estimates[0].interval) if estimates else "wilson"
    return data, coords, _dataset_attrs(gripper, confidence, interval, attrs)


def _dataset_attrs(
    gripper: str, confidence: float, interval: str, attrs: dict[str, Any] | None
) -> dict[str, Any]:
    """The dataset attributes: the gripper, interval and version, then ``attrs``, NetCDF-safe."""
    from planargrasp import __version__

    base = {
        "gripper": gripper,
        "confidence": confidence,
        "interval": interval,
        "planargrasp_version": __version__,
    }
    return {key: _netcdf_value(v) for key, v in {**base, **(attrs or {})}.items()}


@dataclass(frozen=True)
class MapStack:
    """Per-center map estimates before they are labelled: what a map dataset is built from.

    `planargrasp.planning.maps.map_estimates` returns one; `to_dataset` gives the labelled
    `xarray.Dataset` of `probability_maps`. Summaries that need no labels (the integrated
    score, the attributes) are read here without importing xarray (about 0.5 s at start-up).

    Attributes
    ----------
    estimates : list of Estimate
        One per center, plan shape ``(K, K)`` or ``(K,)``.
    theta : (K,) array
        Finger directions (radians).
    c : (m,) array
        Center offsets (units of sqrt(lambda1)).
    centers : (m, 2) array
        Center points.
    gripper : str
        ``"independent"`` or ``"parallel"``.
    attrs : dict
        Dataset attributes (before the gripper, interval and version are added).
    extra : dict
        More per-center variables (`maps_from_estimates`).
    ladder : dict or None
        ``metric="min-friction"``: mu -> ``(m, ...)`` fixed-mu probability maps.
    """

    estimates: list[Estimate]
    theta: np.ndarray
    c: np.ndarray
    centers: np.ndarray
    gripper: str
    attrs: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Sequence[ArrayLike]] | None = None
    ladder: dict[float, np.ndarray] | None = None

    def integrated(self) -> np.ndarray:
        """The map mean over the finger directions at each center, NaN cells skipped, ``(m,)``.

        Returns
        -------
        (m,) array
            As `planargrasp.planning.maps.integrated_score` of `to_dataset`.
        """
        out = np.empty(len(self.estimates))
        for i, est in enumerate(self.estimates):
            p = np.asarray(est.probability, dtype=np.float64)
            finite = np.isfinite(p)
            out[i] = p[finite].mean() if finite.any() else np.nan
        return out

    def dataset_attrs(self) -> dict[str, Any]:
        """The attributes `to_dataset` gives the dataset (NetCDF-safe).

        Returns
        -------
        dict
            Attribute name -> value.
        """
        confidence = float(self.estimates[0].confidence) if self.estimates else 0.95
        interval = str(self.estimates[0].interval) if self.estimates else "wilson"
        return _dataset_attrs(self.gripper, confidence, interval, self.attrs)

    def netcdf(self, *, attrs: dict[str, Any] | None = None, compress: bool = True) -> bytes:
        """The NetCDF-4 file `planargrasp.planning.maps.save_maps` writes of `to_dataset`,
        written without importing xarray (`planargrasp.planning._netcdf`).

        Parameters
        ----------
        attrs : dict, optional
            More dataset attributes (NetCDF-safe), after the stack's own.
        compress : bool
            Gzip the data variables (level 1, after HDF5's byte shuffle, as `save_maps`).

        Returns
        -------
        bytes
            The file; `xarray.open_dataset` reads it back identical to `to_dataset` (with
            ``attrs``). A min-friction stack (``ladder``) raises `ValueError`: its ladder is
            labelled by xarray (``save_maps(stack.to_dataset(), ...)``).
        """
        if self.ladder is not None:
            raise ValueError("a min-friction stack's ladder is written through to_dataset")
        from planargrasp.planning._netcdf import netcdf_bytes

        data, coords, ds_attrs = _map_parts(
            self.estimates,
            theta=self.theta,
            c=self.c,
            centers=self.centers,
            gripper=self.gripper,
            attrs=self.attrs,
            extra=self.extra,
        )
        return netcdf_bytes(data, coords, {**ds_attrs, **(attrs or {})}, complevel=int(compress))

    def to_dataset(self) -> xr.Dataset:
        """The labelled maps (`maps_from_estimates`, plus the ladder for min-friction).

        Returns
        -------
        xarray.Dataset
            As `planargrasp.planning.maps.probability_maps`.
        """
        ds = maps_from_estimates(
            self.estimates,
            theta=self.theta,
            c=self.c,
            centers=self.centers,
            gripper=self.gripper,
            attrs=self.attrs,
            extra=self.extra,
        )
        if self.ladder is not None:
            from planargrasp.planning._metrics import add_ladder

            ladder = self.ladder
            ds = add_ladder(ds, lambda m, i: ladder[m][i])
        return ds
