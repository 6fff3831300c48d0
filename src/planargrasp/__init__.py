"""planargrasp: probability of force closure for two-finger grasps of planar objects.

Implements Christopoulos & Schrater, "Handling shape and contact location uncertainty in
grasping two-dimensional planar objects" (IROS 2007), and goes past it.

``import planargrasp as pg`` gives every entry point of the pipeline, stage by stage:

* shapes: `load_class`, `synthetic_class`, `contour_from_file`, `contour_from_image`,
  `read_points`, `contour_from_points`, `fit_contour`, `fit_closed_spline`, `ClosedBSpline`;
* uncertainty: `ShapeSet`, `AffineShapeSpace`, `MatchingErrorModel`, `PCAShapeModel`,
  `PoseNoise`;
* grasps: `contacts_from_rays`, `force_closure`;
* estimators: `estimate_mc`, `estimate_grid`, `grid_maps`, `Estimate`, `GridMap`;
* planning: `approach_centers`, `probability_maps`, `integrated_score`, `best_plans`,
  `save_maps`, `load_maps`;
* report: `reproduce`.

The names are imported on first use (module ``__getattr__``), so ``import planargrasp`` does not
load NumPy's heavy companions (SciPy, Numba, xarray, matplotlib). The stages are also reachable
as subpackages: ``pg.shape``, ``pg.uncertainty``, ``pg.grasp``, ``pg.estimators``,
``pg.planning``, ``pg.report``.
"""

from __future__ import annotations

import importlib
from typing import Any

# Public name -> module that defines it. To publish a name, add one line here.
_LAZY: dict[str, str] = {
    # shape/
    "ClosedBSpline": "planargrasp.shape.spline",
    "fit_closed_spline": "planargrasp.shape.fit",
    "contour_from_file": "planargrasp.shape.contour",
    "contour_from_image": "planargrasp.shape.contour",
    "read_points": "planargrasp.shape.outlines",
    "contour_from_points": "planargrasp.shape.outlines",
    "fit_contour": "planargrasp.shape.classes",
    "load_class": "planargrasp.shape.classes",
    "synthetic_class": "planargrasp.shape.synthetic",
    # uncertainty/
    "ShapeSet": "planargrasp.uncertainty.shapes",
    "AffineShapeSpace": "planargrasp.uncertainty.affine_space",
    "MatchingErrorModel": "planargrasp.uncertainty.matching",
    "PCAShapeModel": "planargrasp.uncertainty.pca",
    "PoseNoise": "planargrasp.uncertainty.pose",
    # grasp/
    "Gripper": "planargrasp.grasp.gripper",
    "Metric": "planargrasp.grasp.metric",
    "contacts_from_rays": "planargrasp.grasp.contacts",
    "force_closure": "planargrasp.grasp.closure",
    # estimators/
    "estimate_mc": "planargrasp.estimators.mc",
    "estimate_grid": "planargrasp.estimators.grid",
    "grid_map": "planargrasp.estimators.grid",
    "grid_maps": "planargrasp.estimators.grid",
    "Estimate": "planargrasp.estimators.result",
    "GridMap": "planargrasp.estimators.gridmap",
    # planning/
    "plan_grasps": "planargrasp.planning.planner",
    "PlanSearch": "planargrasp.planning.planner",
    "approach_centers": "planargrasp.planning.centers",
    "probability_maps": "planargrasp.planning.maps",
    "integrated_score": "planargrasp.planning.maps",
    "best_plans": "planargrasp.planning.maps",
    "save_maps": "planargrasp.planning.maps",
    "load_maps": "planargrasp.planning.maps",
    # report/
    "reproduce": "planargrasp.report.reproduce",
    # errors
    "InputError": "planargrasp.errors",
    "ShapeWarning": "planargrasp.errors",
}
_SUBPACKAGES = ("shape", "uncertainty", "grasp", "estimators", "planning", "report")

__all__ = ["__version__", *_LAZY]


def _version() -> str:
    """The installed distribution's version (importlib.metadata costs about 40 ms: on use)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("planargrasp")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0.0.0"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        value = _version()
    elif name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, *_SUBPACKAGES})
