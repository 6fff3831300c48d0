"""The metric settings of a batch run (friction law, closure / epsilon / minimum friction).

`metric_settings` checks and normalizes them for ``settings.json`` (so they are part of the
settings hash: a store made with other ones refuses to resume); `metric_args` gives the keyword
arguments of `planargrasp.planning.maps.probability_maps` and
`planargrasp.planning.planner.plan_grasps`; `metric_label` says what a store's numbers are. A
store written before these settings existed reads as the default (closure at ``mu``).
"""

from __future__ import annotations

import math
from typing import Any

from planargrasp.errors import InputError

__all__ = ["METRIC_DEFAULTS", "metric_args", "metric_label", "metric_settings"]

METRIC_DEFAULTS: dict[str, Any] = {
    "friction": None,
    "metric": "closure",
    "rho": None,
    "epsilon0": None,
    "epsilon_norm": "l1",
}


def _positive(value: object, name: str) -> float | None:
    if value is None:
        return None
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"expected a number > 0, got {value!r}", source=name) from None
    if not (math.isfinite(x) and x > 0):
        raise InputError(f"expected a finite number > 0, got {value!r}", source=name)
    return x


def metric_settings(
    *,
    friction: object = None,
    metric: str = "closure",
    rho: float | None = None,
    epsilon0: float | None = None,
    epsilon_norm: str = "l1",
) -> dict[str, Any]:
    """The run's metric settings, checked, JSON-ready.

    Parameters
    ----------
    friction : None, str, float or FrictionLaw
        A friction law (`planargrasp.grasp.friction.parse_friction`); stored as its spec.
    metric : {"closure", "epsilon", "min-friction"}
    rho : float, optional
        Torque scale of epsilon (None: each class's ``sqrt(lambda1)``).
    epsilon0 : float, optional
        With ``metric="epsilon"``: ``P(epsilon >= epsilon0)`` instead of the expectation.
    epsilon_norm : {"l1", "linf"}

    Returns
    -------
    dict
        ``friction`` (spec or None), ``metric``, ``rho``, ``epsilon0``, ``epsilon_norm``.

    Raises
    ------
    InputError
        Naming the setting: a bad value, ``epsilon0`` without ``metric="epsilon"``, or the
        epsilon metric under a friction law (the grid estimator needs a fixed ``mu``).
    """
    from planargrasp.grasp.friction import PointMass, parse_friction
    from planargrasp.planning._metrics import METRICS

    if metric not in METRICS:
        raise InputError(f"expected one of {METRICS}, got {metric!r}", source="metric")
    if epsilon_norm not in ("l1", "linf"):
        raise InputError(f"expected 'l1' or 'linf', got {epsilon_norm!r}", source="epsilon_norm")
    law = None if friction is None else parse_friction(friction)  # type: ignore[arg-type]
    if epsilon0 is not None and metric != "epsilon":
        raise InputError(f"expected metric 'epsilon', got {metric!r}", source="epsilon0")
    if metric == "epsilon" and law is not None and not isinstance(law, PointMass):
        raise InputError(
            "expected a fixed friction (--mu, or fixed:MU) with the epsilon metric: the grid "
            f"estimator needs one, got {law.spec}",
            source="friction",
        )
    return {
        "friction": None if law is None else law.spec,
        "metric": metric,
        "rho": _positive(rho, "rho"),
        "epsilon0": _positive(epsilon0, "epsilon0"),
        "epsilon_norm": epsilon_norm,
    }


def metric_args(settings: dict[str, Any]) -> dict[str, Any]:
    """``friction``, ``metric``, ``rho``, ``epsilon0``, ``epsilon_norm`` of a run's settings.

    Parameters
    ----------
    settings : dict
        The run's settings (`planargrasp.batch.settings.batch_settings`); missing keys (a store
        of an older version) are the defaults.

    Returns
    -------
    dict
        Keyword arguments of `probability_maps` and `plan_grasps`.
    """
    return {k: settings.get(k, v) for k, v in METRIC_DEFAULTS.items()}


def metric_label(settings: dict[str, Any]) -> str:
    """What the maps' ``probability`` of a store is, e.g. ``"P(force closure)"``.

    Parameters
    ----------
    settings : dict
        The store's settings.

    Returns
    -------
    str
        ``"P(force closure)"`` (at ``mu`` or ``under friction LAW``), ``"expected epsilon"``
        or ``"P(epsilon >= E0)"`` (with ``rho`` and the norm).
    """
    m = metric_args(settings)
    law = f"under friction {m['friction']}" if m["friction"] else f"at mu = {settings['mu']:g}"
    if m["metric"] != "epsilon":
        return f"P(force closure) {law}"
    value = "expected epsilon" if m["epsilon0"] is None else f"P(epsilon >= {m['epsilon0']:g})"
    rho = "sqrt(lambda1)" if m["rho"] is None else f"{m['rho']:g}"
    return f"{value} ({m['epsilon_norm']}, rho = {rho}) {law}"
