"""The work of a batch run: the task list, one seed per task, and what the workers run.

A run is a list of `Task` values, one per (class, kind, gripper), in a fixed order (classes as
given, then kinds in `KINDS` order, then grippers), so a task's index does not depend on
scheduling; task ``i`` gets the seed ``SeedSequence(seed, spawn_key=(i,))``, which is the
``i``-th child of ``SeedSequence(seed).spawn(...)``. Each class is fitted once per run
(`fit_class`, a `FitResult`); its pieces are computed from that fit by `compute_piece`, which
writes the piece into the store atomically and returns a small record. Every function a worker
runs first makes the worker's process-wide settings (`planargrasp._process.set_up_worker`: one
thread, a C heap that reuses freed memory). `fit_class` and `compute_piece` return their
errors, not raise them: a bad class must not stop the others.

A new kind of piece is one function ``piece(shapes, task, settings, seed) -> xarray.Dataset``
added to `PIECES` (and its name to `KINDS`).
"""

from __future__ import annotations

import json
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from planargrasp._process import set_up_worker
from planargrasp.batch.settings import gripper_from_settings
from planargrasp.errors import InputError, ShapeWarning, collect_shape_warnings
from planargrasp.grasp.gripper import Gripper

__all__ = [
    "KINDS",
    "PIECES",
    "FitResult",
    "Task",
    "compute_piece",
    "error_message",
    "fit_class",
    "plan_guarantee",
    "planner_available",
    "task_list",
    "task_seed",
    "warm_up",
]

KINDS: tuple[str, ...] = ("maps", "plan")
_FOLDERS = {"maps": "maps", "plan": "plans"}


@dataclass(frozen=True)
class Task:
    """One piece of work: a kind of piece for one class and one gripper.

    Attributes
    ----------
    index : int
        Position in the run's task list (names the task's seed).
    class_name : str
    kind : {"maps", "plan"}
    gripper : {"independent", "parallel"}
    """

    index: int
    class_name: str
    kind: str
    gripper: str

    @property
    def key(self) -> str:
        """``kind/class--gripper``, the task's name in the manifest and the log."""
        return f"{self.kind}/{self.class_name}--{self.gripper}"

    @property
    def piece(self) -> str:
        """The piece's path relative to the store."""
        return f"{_FOLDERS[self.kind]}/{self.class_name}--{self.gripper}.nc"


def task_list(classes: Sequence[str], *, grippers: Sequence[str], plan: bool) -> list[Task]:
    """Every task of a run, in the fixed order that gives each its index and seed.

    Parameters
    ----------
    classes : sequence of str
        Class names, in the run's order.
    grippers : sequence of {"independent", "parallel"}
    plan : bool
        Add a planner task per class and gripper.

    Returns
    -------
    list of Task
    """
    kinds = [k for k in KINDS if k == "maps" or plan]
    combos = [(c, k, g) for c in classes for k in kinds for g in grippers]
    return [Task(i, c, k, g) for i, (c, k, g) in enumerate(combos)]


def task_seed(seed: int, index: int) -> np.random.SeedSequence:
    """The seed of task ``index``: child ``index`` of ``SeedSequence(seed)``.

    Parameters
    ----------
    seed : int
        The run's seed.
    index : int
        The task's index (`Task.index`).

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(seed, spawn_key=(index,))``.
    """
    return np.random.SeedSequence(seed, spawn_key=(index,))


def planner_available() -> bool:
    """Whether `planargrasp.planning.planner` can be imported.

    Returns
    -------
    bool
    """
    try:
        import planargrasp.planning.planner  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fitted class, or the error that stopped it.

    Attributes
    ----------
    class_name : str
    shapes : list of AlignedShape, or None on error
    typical : int
        Index of the class's typical shape (`planargrasp.planning.centers.typical_shape`).
    error : str or None
    seconds : float
    cleaned : tuple of str
        What the loading changed in the class's images (`planargrasp.errors.ShapeWarning`
        messages: components dropped, holes filled, an object at the border), for the pieces'
        ``shape_warnings`` attribute.
    """

    class_name: str
    shapes: list | None
    typical: int
    error: str | None
    seconds: float
    cleaned: tuple[str, ...] = ()


def error_message(exc: BaseException) -> str:
    """An error as recorded in the store: an `InputError`'s message, else with its type.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
    """
    return str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"


def fit_class(data: str, class_name: str, fit: dict[str, Any]) -> FitResult:
    """Load, fit and align one class (on a worker); errors are returned, not raised.

    Parameters
    ----------
    data : str
        Folder of silhouettes.
    class_name : str
    fit : dict
        ``blur_order``, ``n_ctrl``, ``smoothing``, ``pixel_size``, ``threshold``, ``polarity``,
        ``strict_border`` (`planargrasp.shape.classes.load_class`).

    Returns
    -------
    FitResult
    """
    from planargrasp.planning.centers import typical_shape
    from planargrasp.shape.classes import load_class

    set_up_worker()
    start = time.perf_counter()
    try:
        shapes, caught = collect_shape_warnings(lambda: load_class(data, class_name, **fit))
        typical = typical_shape(shapes)
    except Exception as exc:  # a bad image must not stop the other classes
        return FitResult(class_name, None, 0, error_message(exc), time.perf_counter() - start)
    cleaned = tuple(str(w) for w in caught)
    return FitResult(class_name, shapes, typical, None, time.perf_counter() - start, cleaned)


def _common_attrs(fitted: FitResult, task: Task, settings: dict[str, Any]) -> dict[str, Any]:
    from planargrasp.batch.store import settings_hash

    assert fitted.shapes is not None
    typical = fitted.shapes[fitted.typical]
    attrs = {
        "class_name": task.class_name,
        "task": task.key,
        "task_index": task.index,
        "n_shapes": len(fitted.shapes),
        "sources": ", ".join(Path(s.source or "").name for s in fitted.shapes),
        "typical_index": fitted.typical,
        "typical_source": Path(typical.source or "").name,
        "typical_period": typical.spline.period,
        "shape_model": settings["shape_model"],
        "batch_settings_hash": settings_hash(settings),
        "batch_settings": json.dumps(settings, sort_keys=True),
    }
    attrs.update({f"fit_{k}": v for k, v in settings["fit"].items() if v is not None})
    # What the loading changed in the images (as `map` and `plan` tell; every message).
    attrs["n_cleaned_images"] = len({m.split(": ", 1)[0] for m in fitted.cleaned})
    if fitted.cleaned:
        attrs["shape_warnings"] = "; ".join(fitted.cleaned)
    return attrs


def _typical_vars(fitted: FitResult) -> dict[str, Any]:
    assert fitted.shapes is not None
    coef = fitted.shapes[fitted.typical].spline.coef
    return {"typical_coef": (("ctrl", "xy"), coef, {"long_name": "typical shape's control points"})}


def maps_piece(
    fitted: FitResult, task: Task, settings: dict[str, Any], seed: np.random.SeedSequence
) -> xr.Dataset:
    """Probability maps of one class for one gripper at the run's centers (grid estimator)."""
    from planargrasp.batch._metric import metric_from_settings
    from planargrasp.planning.maps import map_estimates

    ds = map_estimates(
        fitted.shapes,
        settings["center"],
        gripper=gripper_from_settings(task.gripper, settings),
        metric=metric_from_settings(settings),
        resolution=settings["resolution"],
        error_estimate=settings.get("error_estimate", False),
        rng=seed,
        attrs=_common_attrs(fitted, task, settings),
    ).to_dataset()
    keep = ("probability", "probability_ladder", "mu_needed")
    keep += ("discretization_error",) * bool(settings.get("error_estimate"))
    out = ds[[name for name in keep if name in ds]]
    out["probability"] = out["probability"].astype(np.float32)
    out = out.assign(_typical_vars(fitted))
    out.attrs.update(interval="exact over the class (grid estimator): lower = upper = probability")
    return out


def _plan_field(plan: Any, name: str) -> Any:
    value = plan.get(name) if isinstance(plan, dict) else getattr(plan, name, None)
    if value is None and name in ("lower", "upper"):  # a GraspPlan: its Monte Carlo check
        value = getattr(plan, f"mc_{name}", None)
    return np.nan if value is None else value


def plans_dataset(result: Any) -> xr.Dataset:
    """The planner's result as a dataset over ``rank`` (an `xarray.Dataset` is kept as is).

    Each plan (an object or a dict) gives ``center`` (2,), ``theta1``, ``theta2``,
    ``probability`` and, where it has them, ``lower``, ``upper``, ``discretization_error``.
    """
    if isinstance(result, xr.Dataset):
        return result
    plans = list(getattr(result, "plans", result))
    center = np.array([np.asarray(_plan_field(p, "center"), float).reshape(2) for p in plans])
    data = {"center_x": ("rank", center[:, 0]), "center_y": ("rank", center[:, 1])}
    for name in ("theta1", "theta2", "probability", "lower", "upper", "discretization_error"):
        data[name] = ("rank", np.array([float(_plan_field(p, name)) for p in plans]))
    return xr.Dataset(data, coords={"rank": np.arange(1, len(plans) + 1)})


def plan_guarantee(result: Any, epsilon: float) -> dict[str, Any]:
    """A plan piece's guarantee, as its attributes.

    Parameters
    ----------
    result : PlanResult
        The planner's result (`planargrasp.planning.planner.plan_grasps`).
    epsilon : float
        The run's ``epsilon`` (``batch --epsilon``; 0: exhaustive).

    Returns
    -------
    dict
        ``epsilon`` (asked), ``screened`` (1 where the epsilon-optimal screen ran: the top
        plan's center is within ``epsilon`` of the exhaustive search's best; 0 where the
        search was exhaustive: asked so, or a metric or gripper noise the screen does not
        cover), ``n_centers`` (the candidates) and, where screened, ``screen_resolution``
        (``K/2``), ``screen_bound``, ``centers_at_k`` and ``centers_pruned``
        (`planargrasp.planning._screen.Screen.attrs`).
    """
    from planargrasp.planning._screen import SCREEN_KEYS

    attrs = result.where_values.attrs
    screened = "centers_at_k" in attrs
    out: dict[str, Any] = {
        "epsilon": float(epsilon),
        "screened": int(screened),
        "n_centers": len(result.centers),
    }
    if screened:
        out |= {k: attrs[k] for k in SCREEN_KEYS}
    return out


def plan_piece(
    fitted: FitResult, task: Task, settings: dict[str, Any], seed: np.random.SeedSequence
) -> xr.Dataset:
    """The planner's top plans for one class and one gripper."""
    try:
        from planargrasp.planning.planner import plan_grasps
    except ImportError as exc:
        raise InputError(f"the planner is not available ({exc})", source="--plan") from None
    from planargrasp.batch._metric import metric_from_settings
    from planargrasp.planning.planner import PlanSearch

    epsilon = float(settings.get("epsilon", 0.0))  # stores before the option: exhaustive
    result = plan_grasps(
        fitted.shapes,
        gripper=gripper_from_settings(task.gripper, settings),
        metric=metric_from_settings(settings),
        resolution=settings["resolution"],
        top=settings["top"],
        rng=np.random.default_rng(seed),
        # the workers are one per core: one center at a time
        search=PlanSearch(threads=1, optimality=epsilon or None),
    )
    out = plans_dataset(result).assign(_typical_vars(fitted))
    out.attrs.update(getattr(result, "metric", {}))
    out.attrs.update(plan_guarantee(result, epsilon))
    out.attrs.update(
        {
            "gripper": task.gripper,
            "mu": settings["mu"],
            "variance": settings["variance"],
            "finger_radius": settings.get("finger_radius", 0.0),
            "resolution": settings["resolution"],
        }
    )
    out.attrs.update(_common_attrs(fitted, task, settings))
    return out


PIECES: dict[str, Callable[..., xr.Dataset]] = {"maps": maps_piece, "plan": plan_piece}


def compute_piece(
    fitted: FitResult, task: Task, settings: dict[str, Any], store: str
) -> dict[str, Any]:
    """Compute one piece (on a worker) and write it into the store atomically.

    Errors (the fit's, or the piece's) are recorded, not raised.

    Parameters
    ----------
    fitted : FitResult
        The task's class, fitted (`fit_class`).
    task : Task
    settings : dict
        The run's settings (`planargrasp.batch.settings.batch_settings`).
    store : str
        The store's folder; the piece goes to ``store/task.piece``.

    Returns
    -------
    dict
        ``task`` (key), ``index``, ``class_name``, ``ok``, ``error`` (str or None), ``seconds``
        (this piece's compute and write time), ``fit_seconds``, ``sha256`` (the written
        piece's checksum, None on error).
    """
    from planargrasp.batch.store import atomic_write_dataset, file_sha256

    set_up_worker()
    start = time.perf_counter()
    record = {
        "task": task.key,
        "index": task.index,
        "class_name": task.class_name,
        "fit_seconds": fitted.seconds,
    }
    error, sha = fitted.error, None
    if error is None:
        try:
            ds = PIECES[task.kind](fitted, task, settings, task_seed(settings["seed"], task.index))
            path = atomic_write_dataset(ds, Path(store) / task.piece)
            sha = file_sha256(path)  # the run holds the store's lock: nothing else writes it
        except Exception as exc:  # recorded with the task; the run goes on
            error = error_message(exc)
    seconds = time.perf_counter() - start
    return {**record, "ok": error is None, "error": error, "seconds": seconds, "sha256": sha}


def warm_up() -> float:
    """Compile (or load from cache) the Numba kernels on this worker.

    Returns
    -------
    float
        Seconds taken.
    """
    from planargrasp.planning.centers import typical_shape
    from planargrasp.planning.maps import probability_maps
    from planargrasp.shape.classes import load_class
    from planargrasp.shape.synthetic import write_class

    set_up_worker()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        write_class(tmp, "bottle", n=2, rng=0, size=96)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = load_class(tmp, "bottle")
    typical_shape(shapes)
    for gripper in ("independent", "parallel"):
        probability_maps(shapes, [0.0], gripper=Gripper.from_name(gripper), resolution=16)
    return time.perf_counter() - start
