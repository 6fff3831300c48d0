"""The settings of a batch run: the classes of a data folder and every option that shapes results.

`batch_settings` is what ``settings.json`` holds; a store is resumed only by a run with equal
settings.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from numbers import Real
from pathlib import Path
from typing import Any

from planargrasp.defaults import DEFAULT_RESOLUTION, DEFAULT_TOP
from planargrasp.errors import InputError
from planargrasp.grasp.gripper import Gripper, as_gripper
from planargrasp.grasp.metric import Metric, as_metric

__all__ = ["batch_settings", "discover_classes"]

_IMAGE_SUFFIXES = (".png", ".gif", ".bmp", ".tif", ".tiff", ".jpg", ".jpeg")


def discover_classes(data: str | os.PathLike[str]) -> list[str]:
    """Class names in a folder of ``NAME-<number>.<image suffix>`` files, sorted (case-blind).

    Names that differ only in case are one class (as `~planargrasp.shape.classes.class_files`
    matches them).

    Parameters
    ----------
    data : path
        Folder of silhouettes.

    Returns
    -------
    list of str
        One name per class (the spelling of the first file seen), sorted case-blind.

    Raises
    ------
    InputError
        ``data`` is not a folder, or holds no ``NAME-<number>`` image.
    """
    folder = Path(data)
    if not folder.is_dir():
        raise InputError(f"expected a folder of images, got {folder} (not a folder)", source="DATA")
    names: dict[str, str] = {}
    for p in folder.iterdir():
        m = re.match(r"^(.+)-(\d+)$", p.stem)
        if m and p.suffix.lower() in _IMAGE_SUFFIXES:
            names.setdefault(m.group(1).lower(), m.group(1))
    if not names:
        raise InputError(
            f"expected images named CLASS-<number>.png in {folder}, found none", source="DATA"
        )
    return [names[k] for k in sorted(names)]


def batch_settings(
    data: str | os.PathLike[str],
    *,
    classes: Sequence[str] | None = None,
    center: Sequence[float] = (0.0,),
    grippers: Sequence[Gripper] = (Gripper.independent(), Gripper.parallel()),
    metric: Metric | None = None,
    plan: bool = False,
    epsilon: float = 0.0,
    top: int = DEFAULT_TOP,
    resolution: int = DEFAULT_RESOLUTION,
    error_estimate: bool = False,
    seed: int = 0,
    fit: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Every setting that shapes a run's results, as stored in ``settings.json``.

    Parameters
    ----------
    data : path
        Folder of silhouettes ``CLASS-<number>.png``.
    classes : sequence of str, optional
        Class names; None: every class in ``data`` (`discover_classes`).
    center : sequence of float
        Center offsets along each class's principal axis (units of sqrt(lambda1)).
    grippers : sequence of Gripper
        The grippers, one map (and plan) piece each; one finger-direction variance, fingertip
        radius and opening for all (recorded as ``finger_radius`` and ``opening``, ``[w_min,
        w_max]`` with ``null`` for an unlimited ``w_max``, in source units).
    metric : Metric, optional
        What the maps and plans hold (default ``Metric.closure()``); stored as ``mu`` and the
        `planargrasp.batch._metric.metric_settings` keys.
    plan : bool
        Also run the planner (`planargrasp.planning.planner.plan_grasps`) per class and gripper.
    epsilon : float
        With ``plan``: the planner's epsilon-optimal search (`PlanSearch.optimality
        <planargrasp.planning.planner.PlanSearch>`, ``batch --epsilon``): each class's top plan
        is within ``epsilon`` of the exhaustive search's best center; 0 (the default):
        exhaustive. Recorded as ``epsilon`` where it is > 0 (needs ``plan``); without it the
        run is exhaustive and its settings are those of stores written before the option, so
        they resume as before.
    top : int
        Plans kept per class and gripper.
    resolution, seed
        Finger directions per axis, run seed.
    error_estimate : bool
        Also estimate each map's discretization error (`probability_maps`' check against the
        map on ``K/2`` directions, stored as ``discretization_error``). Off by default: it
        costs about 40 % more time per map and changes no probability (at ``K = 360`` the
        error is about 1e-3).
    fit : dict, optional
        ``load_class`` options (``blur_order``, ``n_ctrl``, ``smoothing``, ``pixel_size``,
        ``threshold``, ``polarity``, ``strict_border``).

    Returns
    -------
    dict
        JSON-ready settings. Its ``shape_model`` is ``"class"``, the one shape distribution
        of a batch: the class's own shapes, equal weights (``batch --shape-model class``).
    """
    from planargrasp.batch._metric import metric_settings
    from planargrasp.shape.classes import class_files

    metric = as_metric(metric)
    metric_keys = metric_settings(metric)
    grippers = [as_gripper(g) for g in grippers]
    if not grippers or len({(g.variance, g.finger_radius, g.opening) for g in grippers}) != 1:
        raise InputError(
            f"expected one or more grippers with one variance, fingertip radius and opening, "
            f"got {grippers!r}",
            source="grippers",
        )
    epsilon = _epsilon(epsilon, plan)
    found = discover_classes(data)
    if classes is None:
        classes = found
    else:
        for name in classes:
            class_files(data, name)  # a clear error naming the classes present
    fit_defaults = {
        "blur_order": None,
        "n_ctrl": None,
        "smoothing": 1e-3,
        "pixel_size": 1.0,
        "threshold": None,
        "polarity": "auto",
        "strict_border": False,
    }
    return {
        "data": str(Path(data).resolve()),
        "classes": list(dict.fromkeys(classes)),
        "center": [float(c) for c in center],
        "gripper": list(dict.fromkeys(g.kind for g in grippers)),
        "plan": bool(plan),
        **({"epsilon": epsilon} if epsilon else {}),
        "top": int(top),
        "shape_model": "class",
        "estimator": "grid",
        "mu": float(metric.mu),
        "variance": float(grippers[0].variance),
        **gripper_settings(grippers[0]),
        "resolution": int(resolution),
        "error_estimate": bool(error_estimate),
        "seed": int(seed),
        **metric_keys,
        "fit": {**fit_defaults, **(fit or {})},
    }


def _epsilon(value: Any, plan: bool) -> float:
    """The planner's ``epsilon`` in [0, 1) (0: exhaustive), as `PlanSearch.optimality`."""
    ok = isinstance(value, Real) and not isinstance(value, bool) and 0 <= value < 1
    if not ok:
        raise InputError(f"expected a number in [0, 1), got {value!r}", source="epsilon")
    if value and not plan:
        raise InputError(
            f"expected epsilon with plan (--plan: it is the planner's), got {value!r} without",
            source="epsilon",
        )
    return float(value)


def gripper_settings(gripper: Gripper) -> dict[str, Any]:
    """``finger_radius`` and ``opening`` (``[w_min, w_max]``, None for an infinite ``w_max``)."""
    lo, hi = gripper.opening
    return {
        "finger_radius": float(gripper.finger_radius),
        "opening": [float(lo), float(hi) if math.isfinite(hi) else None],
    }


def gripper_from_settings(kind: str, settings: dict[str, Any]) -> Gripper:
    """The gripper of a run's settings (stores written before the fingertips: point fingers)."""
    lo, hi = settings.get("opening", [0.0, None])
    opening = (float(lo), math.inf if hi is None else float(hi))
    return Gripper(kind, settings["variance"], settings.get("finger_radius", 0.0), opening)  # type: ignore[arg-type]


def gripper_note(settings: dict[str, Any]) -> str:
    """The gripper's lengths for a report's settings line: ``""`` for point fingers with an
    unlimited opening, else e.g. ``", fingertip radius 2 px, opening 0 to 300 px"`` (with a
    pixel size, the lengths are in its unit: ``", fingertip radius 11, opening 0 to 85 (unit of
    the pixel size 0.1)"``)."""
    radius = float(settings.get("finger_radius", 0.0))
    lo, hi = settings.get("opening") or (0.0, None)
    size = float(settings.get("fit", {}).get("pixel_size", 1.0))
    unit = " px" if size == 1.0 else ""  # else the source unit: that of the pixel size
    note = f", fingertip radius {radius:g}{unit}" if radius else ""
    if hi is not None:
        note += f", opening {lo:g} to {hi:g}{unit}"
    elif lo:
        note += f", opening >= {lo:g}{unit}"
    return note + (f" (unit of the pixel size {size:g})" if note and not unit else "")
