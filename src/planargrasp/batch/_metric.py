"""The metric of a batch run as stored in ``settings.json``, and what a store's numbers are.

A run's `planargrasp.grasp.metric.Metric` is stored as its `Metric.settings` keys (friction
spec, ``metric``, ``rho``, ``epsilon0``, ``epsilon_norm``) beside ``mu``, so they are part of
the settings hash: a store made with another metric refuses to resume. `metric_from_settings`
reads it back; `metric_label` says what a store's numbers are. A store written before these
settings existed reads as the default (closure at ``mu``).
"""

from __future__ import annotations

from typing import Any

from planargrasp.errors import InputError
from planargrasp.grasp.metric import Metric

__all__ = ["is_default_metric", "metric_from_settings", "metric_label", "metric_settings"]


def metric_settings(metric: Metric) -> dict[str, Any]:
    """The run's metric as JSON-ready settings, refusing what the batch's grid cannot map.

    Raises
    ------
    InputError
        Naming ``friction`` for the epsilon metric under a friction law (the grid estimator
        needs a fixed ``mu``).
    """
    if metric.kind == "epsilon" and metric.friction is not None:
        raise InputError(
            "expected a fixed friction (--mu, or fixed:MU) with the epsilon metric: the grid "
            f"estimator needs one, got {metric.friction.spec}",
            source="friction",
        )
    return metric.settings()


def metric_from_settings(settings: dict[str, Any]) -> Metric:
    """The `Metric` of a run's settings (missing keys, an older store: closure at ``mu``)."""
    return Metric.from_settings(settings, settings["mu"])


def is_default_metric(settings: dict[str, Any]) -> bool:
    """Whether the store holds closure at a fixed ``mu`` (the default)."""
    m = metric_from_settings(settings)
    return m.kind == "closure" and m.friction is None


def metric_label(settings: dict[str, Any]) -> str:
    """What the maps' ``probability`` of a store is, e.g. ``"P(force closure) at mu = 1"``.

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
    m = metric_from_settings(settings)
    law = f"under friction {m.friction.spec}" if m.friction else f"at mu = {settings['mu']:g}"
    if m.kind != "epsilon":
        return f"P(force closure) {law}"
    rho = "sqrt(lambda1)" if m.rho is None else f"{m.rho:g}"
    return f"{m.label()} ({m.norm}, rho = {rho}) {law}"
