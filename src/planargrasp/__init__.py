"""planargrasp: probability of force closure for two-finger grasps of planar objects.

Implements Christopoulos & Schrater, "Handling shape and contact location uncertainty in
grasping two-dimensional planar objects" (IROS 2007), and goes past it.

``import planargrasp as pg`` gives every entry point of the pipeline, stage by stage:

* shapes: `load_class`, `synthetic_class`, `contour_from_file`, `contour_from_image`,
  `read_points`, `contour_from_points`, `fit_contour`, `fit_closed_spline`, `ClosedBSpline`,
  `Contour`, `AlignedShape`;
* uncertainty: `ShapeSet`, `AffineShapeSpace`, `MatchingErrorModel`, `PCAShapeModel`,
  `PoseNoise`;
* grasps: `Gripper`, `Metric`, `contacts_from_rays`, `Contacts`, `force_closure`;
* estimators: `estimate_mc`, `estimate_grid`, `grid_maps`, `Estimate`, `GridMap`;
* planning: `plan_grasps` (`PlanResult` of `GraspPlan`), `approach_centers`,
  `probability_maps`, `integrated_score`, `best_plans`, `save_maps`, `load_maps`;
* report: `reproduce`;
* errors: `InputError`, `ShapeWarning`, `collect_shape_warnings`.

The names are listed in ``__init__.pyi`` (``from .module import name``), which type checkers
read and `lazy_loader.attach_stub` turns into a module ``__getattr__`` that imports each name on
first use, so ``import planargrasp`` does not load NumPy's heavy companions (SciPy, Numba,
xarray, matplotlib). To publish a name, add it to the stub's import and ``__all__``. The
stages are subpackages with stubs of their own: ``pg.shape``, ``pg.uncertainty``,
``pg.grasp``, ``pg.estimators``, ``pg.planning``, ``pg.report``, ``pg.batch``, ``pg.cli``.
"""

from __future__ import annotations

from typing import Any

import lazy_loader as _lazy

_getattr, _, _names = _lazy.attach_stub(__name__, __file__)
__all__ = ["__version__", *_names]


def _version() -> str:
    """The installed distribution's version (importlib.metadata costs about 40 ms: on use)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("planargrasp")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0.0.0"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()[name] = value = _version()  # later look-ups skip __getattr__
        return value
    if name not in _names:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return _getattr(name)  # imports the module, caches the name in this module's namespace


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
