"""The metric options of `planargrasp.planning.maps.probability_maps` (friction law, epsilon,
minimum friction) and the variables they add to a map dataset.

``metric="min-friction"`` adds, next to ``probability`` (closure at ``mu`` or under the law),
``probability_ladder`` over ``(center, mu_ladder, theta...)``: P(force closure) at each fixed
``mu`` of `MU_LADDER` (graspnetAPI's labels 0.2, 0.4, ..., 1.2, here under shape and execution
uncertainty), one fixed-``mu`` map per value; and ``mu_needed``: the smallest ladder value whose
P(force closure) is >= 0.5, i.e. the ladder's upper bound on the median of ``mu*`` over shapes
and noise, NaN (missing) where even 1.2 does not reach 0.5.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from planargrasp.errors import InputError

if TYPE_CHECKING:  # xarray (with pandas) is imported on first use
    import xarray as xr

__all__ = ["MU_LADDER", "add_ladder", "metric_setup"]

MU_LADDER = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
METRICS = ("closure", "epsilon", "min-friction")


def metric_setup(
    metric: str,
    friction: object,
    rho: float | None,
    epsilon0: float | None,
    epsilon_norm: str,
    lambda1: float,
    center: np.ndarray,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Estimator keyword arguments (``friction``, ``quality``) and the dataset attributes."""
    from planargrasp.estimators.metrics import Quality
    from planargrasp.grasp.friction import parse_friction

    if metric not in METRICS:
        raise InputError(f"expected one of {METRICS}, got {metric!r}", source="metric")
    law = None if friction is None else parse_friction(friction)  # type: ignore[arg-type]
    attrs: dict[str, Any] = {"metric": metric}
    if law is not None:
        attrs.update(law.attrs())
    kwargs: dict[str, Any] = {"friction": law}
    if metric == "epsilon":
        rho = math.sqrt(lambda1) if rho is None else rho
        quality = Quality(
            rho=rho, norm=epsilon_norm, epsilon0=epsilon0, origin=tuple(np.asarray(center, float))
        )
        kwargs["quality"] = quality
        attrs.update(quality.attrs())
        attrs["metric_value"] = (
            "expected epsilon" if epsilon0 is None else f"P(epsilon >= {epsilon0:g})"
        )
    elif epsilon0 is not None:
        raise InputError(f"expected metric 'epsilon', got {metric!r}", source="epsilon0")
    if metric == "min-friction":
        attrs["mu_ladder"] = np.array(MU_LADDER)
        attrs["mu_needed_level"] = 0.5
    return kwargs, attrs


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
