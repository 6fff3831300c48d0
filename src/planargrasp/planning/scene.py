"""Scenes: every object of a top-down image planned on its own, its neighbours as obstacles.

`plan_scene` takes a photo (segmented by `~planargrasp.shape.segment.segment_photo`), a
boolean mask or a label image, and for every object of at least ``min_pixels`` pixels:

1. fits its outline in the image frame (pixels, x = col, y = (H - 1) - row, y up: the frame of
   `planargrasp.shape.contour`), aligns it as `load_class` does, and plans it (`plan_grasps`
   with the object as the target image, as ``planargrasp plan --target`` does, its lattice
   and plan separation in class units) under its **shape uncertainty** (``shapes``, below) and
   the gripper's finger-direction noise, the plans stated in the image frame;
2. scores every candidate plan by **P(closure and clear)**: at the plan's approach center the
   grid estimator's closure indicator on ``K`` x ``K`` finger directions (``K`` for the
   parallel jaw) is multiplied by one *clearance indicator per finger direction* before the
   noise convolution, so the probability counts only executed approaches whose both fingers
   stay clear;
3. ranks by it, keeps the ``top`` plans whose nominal approach is clear, and names, for every
   candidate whose nominal approach is blocked, the neighbours that block it (a candidate of a
   class whose finger misses the object's own outline is dropped).

**Clearance** (`Clearance`). Finger ``i`` moves along its ray, toward the approach center,
from its start at the gripper's opening to its contact. Its footprint is a rectangle
``finger_width`` wide (across the ray) and ``finger_depth`` deep behind its tip; the region
it sweeps is the rectangle from the contact out to ``depth`` past the start. The indicator of
a direction is 1 when no obstacle pixel centre lies in that region: exact on the obstacle
masks, tested on their outline pixels (an obstacle inside the region has outline pixels in
it: the region reaches the object, outside every obstacle). The start is at half the
gripper's largest opening (``Gripper.opening[1]``) from the approach center (a direction
whose contact lies beyond it is not clear: the jaw cannot open around the object there), or,
when that is unlimited, the jaw opened ``finger_width`` wider than it needs: ``finger_width``
past the farther of the two contacts of the parallel jaw (both fingers start at the same
distance), past the finger's own contact for independent fingers. The
obstacles are the other objects and, with ``border=True``, the outside of the image.

**Shape uncertainty** (``shapes``). By default an object is its own outline (a one-image
class: only the finger noise). A *class* (a sequence of `AlignedShape` as `load_class` gives,
a `ShapeSet`, or any shape distribution in the class's aligned frame) is applied to every
object: each object is its target, the plans are those of ``plan_grasps(class,
targets=[object])``. A *callable* ``model(own)`` builds a distribution around each object's
own `AlignedShape` (an affine space or matching errors of its outline, as ``planargrasp scene
--shape-model`` does). A continuous distribution is represented, per object, by ``n_shapes``
draws (default `DEFAULT_SCENE_SHAPES`), shared by its planning and its scoring, so ``P`` is
the average over those draws (Monte Carlo error about ``sqrt(P (1 - P) / n_shapes)``). The
gripper's lengths (fingertip radius, opening) stay in the scene image's pixels for every
shape (one pixel is ``1 / sqrt(|det|)`` of the object's alignment in class units). The
closure indicator averages over the shapes (mapped into the image by the object's alignment);
the clearance indicator is that of the object's observed outline (the fingers start and stop
where the image shows the object, and the neighbours are where the image shows them), so
``P(closure and clear) = smooth(mean_shapes[closure] x clear)``.

**Work.** The objects are fitted, their shapes drawn and planned at once on as many threads
as the process has CPUs (at most 8, each planner on one thread; the compiled kernels release
the GIL), the costliest first, so that one object's Python steps overlap another's kernels.
Each object's result depends on its own inputs only (its draws on its own child seed), not on
the threads.

Lengths are in pixels; with a `~planargrasp.planning.calibration.Calibration` each plan is
also stated in the table frame (`~planargrasp.planning.calibration.table_pose`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.errors import InputError
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.calibration import Calibration, TablePose, table_pose

__all__ = [
    "DEFAULT_SCENE_SHAPES",
    "SCENE_SCHEMA",
    "Clearance",
    "SceneObject",
    "ScenePlan",
    "SceneResult",
    "plan_scene",
]

SCENE_SCHEMA_VERSION = 2  # 2: shape_uncertainty, per object n_shapes
DEFAULT_SCENE_SHAPES = 50  # draws of a continuous shape model per object
_SPARE = 1  # candidates asked of the planner beyond ``top``, for the blocked ones
_MAX_ROUNDS = 3  # times the planner is asked again (twice as many) when too few are clear
_OBJECT_THREADS: int | None = None  # objects planned at once; None: the CPUs (`_object_threads`)


@dataclass(frozen=True)
class Clearance:
    """What must stay clear of the neighbours (pixels; see the module docstring).

    Attributes
    ----------
    finger_width : float
        Width of a finger's footprint across its ray (> 0).
    finger_depth : float or None
        Depth of the footprint behind the fingertip; default ``finger_width``.
    border : bool
        Whether the outside of the image is an obstacle too.
    """

    finger_width: float = 8.0
    finger_depth: float | None = None
    border: bool = False

    def __post_init__(self) -> None:
        for name in ("finger_width", "finger_depth"):
            value = getattr(self, name)
            if value is None and name == "finger_depth":
                continue
            if isinstance(value, bool) or not (
                isinstance(value, int | float) and np.isfinite(value) and value > 0
            ):
                raise InputError(
                    f"expected a positive length in pixels, got {value!r}", source=name
                )

    @property
    def depth(self) -> float:
        """The footprint's depth (``finger_depth``, else ``finger_width``)."""
        return float(self.finger_width if self.finger_depth is None else self.finger_depth)


@dataclass(frozen=True, eq=False)
class ScenePlan:
    """One plan of one object of a scene (image frame: pixels, y up, unless stated).

    Attributes
    ----------
    label : the object's label in `SceneResult.labels`.
    rank : 1 for the object's best; 0 for a blocked candidate.
    center_xy : (2,) approach center.
    theta1, theta2 : finger directions (radians, CCW from +x, y up).
    contact_xy, contact_rc : (2, 2) ``[finger, xy]`` contacts, and as ``(row, col)``.
    probability : P(closure and clear) under the finger noise.
    closure : P(closure) alone (the same computation without the clearance).
    blockers : names of what blocks the nominal approach (``"object 3"``, ``"border"``);
        empty for a clear one.
    start : (2,) distance of each finger's start from ``center_xy`` (pixels).
    table : the table pose, with a calibration; else None.
    """

    label: int
    rank: int
    center_xy: NDArray[np.float64]
    theta1: float
    theta2: float
    contact_xy: NDArray[np.float64]
    contact_rc: NDArray[np.float64]
    probability: float
    closure: float
    blockers: tuple[str, ...]
    start: NDArray[np.float64] | None = None
    table: TablePose | None = None


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One object of a scene: its outline, its plans, its blocked candidates.

    Attributes
    ----------
    label : its label in `SceneResult.labels`.
    area : its pixels.
    spline : its `~planargrasp.shape.spline.ClosedBSpline` in the image frame (pixels, y up).
    plans : the clear plans, best first (``rank`` 1, 2, ...).
    blocked : the candidates whose nominal approach is blocked, each naming its ``blockers``.
    n_shapes : the shapes its probabilities average over (1: its own outline).
    """

    label: int
    area: int
    spline: Any
    plans: tuple[ScenePlan, ...]
    blocked: tuple[ScenePlan, ...]
    n_shapes: int = 1


@dataclass(frozen=True, eq=False)
class SceneResult:
    """What `plan_scene` returns.

    Attributes
    ----------
    objects : one `SceneObject` per object, by label.
    labels : (H, W) int32 label image (0: table).
    clearance, gripper, calibration : the settings.
    shape_model : where the shape uncertainty came from: ``"outline"`` (none: each object's
        own outline), ``"class"`` (a finite class given for the objects), ``"affine"``,
        ``"matching"``, ``"pca"`` (a continuous model, drawn ``n_shapes`` times per object), or
        the distribution's type name.
    """

    objects: tuple[SceneObject, ...]
    labels: NDArray[np.int32]
    clearance: Clearance
    gripper: Gripper
    calibration: Calibration | None
    shape_model: str = "outline"

    def as_json(self) -> dict[str, object]:
        """The robot-ready record (strict JSON: every number finite; see `SCENE_SCHEMA`)."""
        cal = self.calibration
        out: dict[str, object] = {
            "schema_version": SCENE_SCHEMA_VERSION,
            "units": {
                "image": "px, x = col, y = (H - 1) - row (y up)",
                "table": cal.units if cal else None,
                "angles": "rad, CCW from +x",
            },
            "frame_id": cal.frame_id if cal else None,
            "image_shape": list(self.labels.shape),
            "gripper": {"kind": self.gripper.kind, "variance": self.gripper.variance},
            "clearance": {
                "finger_width": self.clearance.finger_width,
                "finger_depth": self.clearance.depth,
                "border": self.clearance.border,
            },
            "calibration": cal.as_dict() if cal else None,
            "shape_uncertainty": {
                "model": self.shape_model,
                "n_shapes": [obj.n_shapes for obj in self.objects],
                "probability": "P(closure and clear): the mean over the shapes of closure, times"
                " the clearance on the observed outline, smoothed by the finger noise",
            },
            "objects": [],
        }
        for obj in self.objects:
            out["objects"].append(  # type: ignore[union-attr]
                {
                    "label": obj.label,
                    "area_px": obj.area,
                    "n_shapes": obj.n_shapes,
                    "plans": [_plan_json(p) for p in obj.plans],
                    "blocked": [_plan_json(p) for p in obj.blocked],
                }
            )
        return out


def plan_scene(
    image: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    clearance: Clearance | None = None,
    top: int = 3,
    calibration: Calibration | None = None,
    min_pixels: int = 64,
    resolution: int = 180,
    rng: np.random.Generator | int | None = None,
    segment: dict[str, Any] | None = None,
    shapes: Any = None,
    n_shapes: int | None = None,
) -> SceneResult:
    """Plan every object of a top-down scene with its neighbours as obstacles.

    Parameters
    ----------
    image : (H, W) bool or int array, or (H, W[, 3]) photo
        A boolean mask (objects True, split into 4-connected components), a label image
        (integers, 0 the table; any other dtype kind than bool with more than two values), or
        a gray / colour photo (float, or uint8 with more than two levels), segmented by
        `~planargrasp.shape.segment.segment_photo`.
    gripper
        Default ``Gripper.parallel()`` (the robot's jaw).
    metric
        What is estimated (default ``Metric.closure()``).
    clearance
        Finger footprint and border rule (default `Clearance()`).
    top
        Clear plans kept per object.
    calibration
        States each plan in the table frame too.
    min_pixels
        Smallest object planned; smaller components are ignored (but stay obstacles).
    resolution
        Directions ``K`` per finger.
    rng
        Seed of the draws of a continuous shape model (one `SeedSequence` child per object, so
        an object's draws do not depend on the others).
    segment
        Keywords of `segment_photo` for a photo (``threshold``, ``polarity``, ...).
    shapes
        Each object's shape uncertainty (module docstring): None (its own outline), a class
        or distribution in the class's aligned frame applied to every object (each object its
        target), or a callable ``model(own: AlignedShape) -> distribution`` built around
        each object's own outline.
    n_shapes
        Draws of a continuous distribution per object (default `DEFAULT_SCENE_SHAPES`); a
        finite class is enumerated unless given.

    Returns
    -------
    SceneResult

    Raises
    ------
    InputError
        No object in the image (or an implausible segmentation of a photo), bad options.
    """
    from scipy import ndimage

    from planargrasp.grasp.gripper import as_gripper

    gripper = Gripper.parallel() if gripper is None else as_gripper(gripper)
    clearance = Clearance() if clearance is None else clearance
    if not isinstance(clearance, Clearance):
        raise InputError(
            f"expected a Clearance, got {type(clearance).__name__}", source="clearance"
        )
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise InputError(f"expected a positive whole number, got {top!r}", source="top")
    labels = _labels(image, min_pixels, segment)
    areas = np.bincount(labels.ravel())[1:]
    planned = [int(k) + 1 for k in np.flatnonzero(areas >= min_pixels)]
    if not planned:
        raise InputError(
            f"no object of at least {min_pixels} px in the scene (largest"
            f" {int(areas.max()) if areas.size else 0} px); expected one or more objects",
            source="image",
        )
    if n_shapes is not None and (
        isinstance(n_shapes, bool) or not isinstance(n_shapes, int) or n_shapes < 1
    ):
        raise InputError(
            f"expected a positive whole number of shapes, got {n_shapes!r}", source="n_shapes"
        )
    seeds = np.random.SeedSequence(np.random.default_rng(rng).integers(2**63)).spawn(len(planned))
    outline = labels * (labels != ndimage.grey_erosion(labels, size=3, mode="nearest"))
    outline |= labels * (labels != ndimage.grey_dilation(labels, size=3, mode="nearest"))
    workers = _object_threads(len(planned))
    sizes = (top, resolution, 1 if workers > 1 else None)
    settings = (gripper, metric, clearance, calibration)

    def plan_one(item: tuple[int, np.random.SeedSequence]) -> tuple[SceneObject, str]:
        label, seed = item
        own = _aligned_shape(labels == label, f"object {label}")
        model, name = _object_shapes(shapes, own, n_shapes, np.random.default_rng(seed))
        return _plan_object(labels, outline, own, model, label, settings, sizes), name

    work = list(zip(planned, seeds, strict=True))
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor

        # the costliest first (spline segments ~ perimeter / sqrt(area)), for an even finish
        perimeter = np.bincount(outline.ravel(), minlength=labels.max() + 1)
        order = sorted(work, key=lambda item: -perimeter[item[0]] / np.sqrt(areas[item[0] - 1]))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            done = dict(zip((item[0] for item in order), pool.map(plan_one, order), strict=True))
        results = [done[label] for label in planned]
    else:
        results = [plan_one(item) for item in work]
    objects = [obj for obj, _ in results]
    names = {name for _, name in results}
    labels.flags.writeable = False
    shape_model = names.pop() if len(names) == 1 else "+".join(sorted(names))
    return SceneResult(tuple(objects), labels, clearance, gripper, calibration, shape_model)


def _object_threads(n_objects: int) -> int:
    """Objects planned at once: the CPUs this process may use (`default_threads`), at most
    ``n_objects``, or `_OBJECT_THREADS` when set; each planner then runs on one thread."""
    from planargrasp.estimators.multicenter import default_threads

    n = default_threads() if _OBJECT_THREADS is None else _OBJECT_THREADS
    return max(1, min(n_objects, n))


def _object_shapes(
    shapes: Any, own: Any, n_shapes: int | None, rng: np.random.Generator
) -> tuple[Any, str]:
    """The finite shape set (class frame) an object is planned on, and the model's name."""
    from planargrasp.uncertainty.shapes import ShapeSet

    if shapes is None:
        return ShapeSet([own]), "outline"
    model = shapes(own) if callable(shapes) and not hasattr(shapes, "is_finite") else shapes
    if isinstance(model, list | tuple):
        model = ShapeSet(list(model))
    if not hasattr(model, "is_finite") or not hasattr(model, "sample"):
        raise InputError(
            "expected a class (AlignedShape sequence, ShapeSet), a shape distribution or a"
            f" callable returning one, got {type(model).__name__}",
            source="shapes",
        )
    names = {
        "ShapeSet": "class",
        "AffineShapeSpace": "affine",
        "MatchingErrorModel": "matching",
        "PCAShapeModel": "pca",
    }
    name = names.get(type(model).__name__, type(model).__name__)
    if model.is_finite and n_shapes is None:
        draws, weights = model.enumerate()
    else:
        draws = model.sample(DEFAULT_SCENE_SHAPES if n_shapes is None else n_shapes, rng=rng)
        weights = None
    # the gripper's lengths are in this image's pixels, whatever images a class came from
    scale = np.full(len(draws), ShapeSet([own]).length_scale[0])
    return ShapeSet(list(draws), weights, length_scale=scale), name


def _plan_object(
    labels: np.ndarray,
    outline: np.ndarray,
    own: Any,
    model: Any,
    label: int,
    settings: tuple[Gripper, Metric | None, Clearance, Calibration | None],
    sizes: tuple[int, int, int | None],
) -> SceneObject:
    """Plan one object (``own``, its `AlignedShape`) on ``model`` (a `ShapeSet`, class frame).

    The planner is asked for ``top + _SPARE`` candidates; when fewer than ``top`` of them are
    clear and the planner had more to give, it is asked again for twice as many (at most
    ``_MAX_ROUNDS`` times).
    """
    from planargrasp.planning.planner import PlanSearch, plan_grasps
    from planargrasp.uncertainty.shapes import ShapeSet

    gripper, metric, clearance, calibration = settings
    top, k, threads = sizes
    spline = own.spline.transformed(own.matrix, own.offset)  # the image frame
    obstacles = _obstacle_points(outline, label, clearance.border, labels.shape)
    splines, weights = model.enumerate()
    in_image = ShapeSet([s.transformed(own.matrix, own.offset) for s in splines], weights)
    n = top + _SPARE
    for _ in range(_MAX_ROUNDS):
        candidates = plan_grasps(
            model,
            gripper=gripper,
            metric=metric,
            top=n,
            targets=[own],
            resolution=k,
            rng=0,  # unused: no Monte Carlo check, a finite set
            search=PlanSearch(mc_samples=0, threads=threads),
        )
        scored = _score(
            [plan.images[0] for plan in candidates.plans],
            label,
            spline,
            in_image,
            obstacles,
            settings,
            labels.shape,
            k,
        )
        if sum(not p.blockers for p in scored) >= top or len(candidates.plans) < n:
            break
        n *= 2
    clear_plans = sorted((p for p in scored if not p.blockers), key=lambda p: -p.probability)
    kept = tuple(replace(p, rank=r) for r, p in enumerate(clear_plans[:top], start=1))
    blocked = tuple(p for p in scored if p.blockers)
    area = int(np.count_nonzero(labels == label))
    return SceneObject(label, area, spline, kept, blocked, len(splines))


def _score(
    images: list,
    label: int,
    spline: Any,
    in_image: Any,
    obstacles: tuple[np.ndarray, np.ndarray],
    settings: tuple[Gripper, Metric | None, Clearance, Calibration | None],
    shape: tuple[int, int],
    k: int,
) -> list[ScenePlan]:
    """Every candidate (`ImagePlan`) scored by P(closure and clear), all at once."""
    from planargrasp.estimators.grid import grid_maps
    from planargrasp.estimators.gridmap import periodic_interp
    from planargrasp.grasp.contacts import contacts_from_rays

    gripper, metric, clearance, calibration = settings
    if not images:
        return []
    h = shape[0]
    centers = np.array([im.center_xy for im in images], dtype=float)  # (M, 2)
    t12 = np.array([[im.theta1, im.theta2] for im in images], dtype=float)  # (M, 2)
    maps = grid_maps(
        in_image,
        centers,
        gripper=gripper,
        metric=metric,
        resolution=k,
        error_estimate=False,
    )
    theta = 2 * np.pi * np.arange(k) / k
    hits = contacts_from_rays(spline, centers[:, None, :], theta).distance  # (M, K)
    clear = _clear_turns(
        centers, theta, hits, _start_distance(gripper, hits, clearance), clearance, obstacles
    )
    nominal = contacts_from_rays(spline, centers[:, None, :], t12)  # (M, 2)
    start = _start_distance(gripper, nominal.distance, clearance)  # (M, 2)
    ones = np.ones(k, bool)
    out = []
    for i, gm in enumerate(maps):
        xy = np.asarray(nominal.point[i], dtype=float)
        if not np.isfinite(xy).all():
            continue  # a plan of the class whose finger misses this object's outline
        t1, t2 = float(t12[i, 0]), float(t12[i, 1])
        ok, names = _clear(centers[i], t12[i], nominal.distance[i], start[i], clearance, obstacles)
        blockers = tuple(sorted({n for row in names for n in row}))
        rc = np.stack([(h - 1) - xy[:, 1], xy[:, 0]], axis=-1)
        joint = float(periodic_interp(_joint(gm.raw, clear[i], gripper), t1, t2))
        closure = float(periodic_interp(_joint(gm.raw, ones, gripper), t1, t2))
        pose = table_pose(calibration, rc) if calibration is not None and ok.all() else None
        probability = joint if ok.all() else 0.0
        out.append(
            ScenePlan(
                label, 0, centers[i], t1, t2, xy, rc, probability, closure, blockers, start[i], pose
            )
        )
    return out


def _aligned_shape(mask: np.ndarray, source: str) -> Any:
    """The object as a one-image class: fitted in the image frame, aligned (as `load_class`)."""
    from planargrasp.shape.classes import AlignedShape, align_spline, fit_contour
    from planargrasp.shape.contour import contour_from_image
    from planargrasp.shape.masks import blur_mask, clean_mask

    silhouette = blur_mask(clean_mask(mask, source=source), order=None, source=source)
    spline, report = fit_contour(contour_from_image(silhouette, source=source), max_error=1.0)
    aligned, inv, inv_offset = align_spline(spline)
    return AlignedShape(aligned, inv, inv_offset, report, source, mask.shape, 1.0, None)


def _start_distance(gripper: Gripper, distance: np.ndarray, clearance: Clearance) -> np.ndarray:
    """Distance of each direction's finger start from the approach center (module docstring).

    ``distance`` is ``(..., n)`` contact distances of directions on a full turn (parallel jaw:
    the opposite direction ``n / 2`` steps away) or ``(..., 2)`` the two fingers of plans.
    """
    widest = float(gripper.opening[1])
    if np.isfinite(widest):
        return np.full(distance.shape, widest / 2)
    d = np.where(np.isfinite(distance), distance, 0.0)
    if gripper.is_parallel:
        d = np.maximum(d, np.roll(d, -(d.shape[-1] // 2), axis=-1))
    return d + clearance.finger_width


def _obstacle_points(
    outline: np.ndarray, label: int, border: bool, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Outline pixel centres of the other objects (and the image's outside), xy, and labels."""
    h, w = shape
    rows, cols = np.nonzero((outline > 0) & (outline != label))
    names = outline[rows, cols].astype(np.int64)
    if border:
        ring_c = np.r_[np.arange(-1, w + 1), np.arange(-1, w + 1), np.full(h, -1), np.full(h, w)]
        ring_r = np.r_[np.full(w + 2, -1), np.full(w + 2, h), np.arange(h), np.arange(h)]
        rows, cols = np.r_[rows, ring_r], np.r_[cols, ring_c]
        names = np.r_[names, np.full(ring_r.size, -1)]
    xy = np.stack([cols, (h - 1) - rows], axis=-1).astype(float)
    return xy, names


def _clear(
    center: np.ndarray,
    theta: np.ndarray,
    distance: np.ndarray,
    start: np.ndarray,
    clearance: Clearance,
    obstacles: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, list[list[str]]]:
    """Clearance indicator per direction, and the names of the obstacles in each swept region."""
    xy, names = obstacles
    n = theta.size
    if xy.shape[0] == 0:
        return np.isfinite(distance), [[] for _ in range(n)]
    q = xy - center
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    along = q @ u.T  # (P, n)
    across = q @ np.stack([-u[:, 1], u[:, 0]], axis=-1).T
    near = np.where(np.isfinite(distance), distance, np.inf)
    inside = (along >= near[None, :]) & (along <= (start + clearance.depth)[None, :])
    inside &= np.abs(across) <= clearance.finger_width / 2
    hit = inside.any(axis=0)
    out: list[list[str]] = []
    for j in range(n):
        if hit[j]:
            labs = np.unique(names[inside[:, j]])
            out.append([("border" if v < 0 else f"object {v}") for v in labs])
        else:
            out.append([])
    return np.isfinite(distance) & (distance <= start) & ~hit, out


def _clear_turns(
    centers: np.ndarray,
    theta: np.ndarray,
    distance: np.ndarray,
    start: np.ndarray,
    clearance: Clearance,
    obstacles: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """`_clear`'s indicator for ``(M, 2)`` centers on ``(K,)`` directions at once: ``(M, K)``.

    Each obstacle point is tested only against the directions whose ray passes within half a
    finger width of it: its angle seen from the center, widened by ``asin(w / 2 / r)``.
    """
    xy, _ = obstacles
    reach = np.isfinite(distance) & (distance <= start)
    if xy.shape[0] == 0:
        return reach
    k = theta.size
    step = 2 * np.pi / k
    half = clearance.finger_width / 2
    hit = np.zeros(distance.shape, bool)
    for m, center in enumerate(centers):
        q = xy - center
        r = np.hypot(q[:, 0], q[:, 1])
        finite = distance[m][np.isfinite(distance[m])]
        near = float(finite.min()) if finite.size else 0.0
        far = float(np.max(start[m])) + clearance.depth
        keep = (r >= near - half) & (r <= far + half)
        if not keep.any():
            continue
        q, r = q[keep], r[keep]
        phi = np.arctan2(q[:, 1], q[:, 0])
        spread = np.arcsin(np.minimum(1.0, half / np.maximum(r, 1e-12)))
        lo = np.floor((phi - spread) / step).astype(np.intp)
        hi = np.ceil((phi + spread) / step).astype(np.intp)
        width = int((hi - lo).max()) + 1
        cols = (lo[:, None] + np.arange(width)[None, :]) % k  # (P, W) candidate directions
        valid = np.arange(width)[None, :] <= (hi - lo)[:, None]
        u = np.stack([np.cos(theta[cols]), np.sin(theta[cols])], axis=-1)  # (P, W, 2)
        along = np.einsum("pwc,pc->pw", u, q)
        across = u[..., 0] * q[:, None, 1] - u[..., 1] * q[:, None, 0]
        d, s0 = distance[m][cols], start[m][cols]
        inside = valid & (along >= np.where(np.isfinite(d), d, np.inf))
        inside &= (along <= s0 + clearance.depth) & (np.abs(across) <= half)
        hit[m, cols[inside]] = True
    return reach & ~hit


def _joint(raw: np.ndarray, clear: np.ndarray, gripper: Gripper) -> np.ndarray:
    """The noise-smoothed map of the closure indicator times the fingers' clearance."""
    from planargrasp.estimators._smoothing import smooth_cells

    c = clear.astype(float)
    if raw.ndim == 1:  # parallel jaw: theta2 = theta1 + pi
        cell = raw * c * np.roll(c, -(c.size // 2))
    else:
        cell = raw * c[:, None] * c[None, :]
    return smooth_cells(cell, gripper.variance) if gripper.variance > 0 else np.clip(cell, 0, 1)


def _labels(image: ArrayLike, min_pixels: int, segment: dict[str, Any] | None) -> np.ndarray:
    from scipy import ndimage

    a = np.asarray(image)
    if a.dtype.kind == "b" and a.ndim == 2:
        return ndimage.label(a)[0].astype(np.int32)
    if a.ndim == 2 and a.dtype.kind in "iu":
        values = np.unique(a)
        if values.size <= 2 and set(values.tolist()) <= {0, 1}:
            return ndimage.label(a > 0)[0].astype(np.int32)
        if a.dtype.kind == "i" and values.min() >= 0 and a.dtype != np.uint8:
            return a.astype(np.int32)
    from planargrasp.shape.segment import segment_photo

    seg = segment_photo(a, min_pixels=min_pixels, **(segment or {}))
    return np.array(seg.labels, dtype=np.int32)


def _plan_json(p: ScenePlan) -> dict[str, object]:
    out: dict[str, object] = {
        "rank": p.rank,
        "probability": p.probability,
        "closure": p.closure,
        "center_xy": p.center_xy.tolist(),
        "theta1": p.theta1,
        "theta2": p.theta2,
        "contacts_xy": p.contact_xy.tolist(),
        "contacts_rc": p.contact_rc.tolist(),
        "width_px": float(np.linalg.norm(p.contact_xy[1] - p.contact_xy[0])),
        "blockers": list(p.blockers),
    }
    if p.table is not None:
        t = p.table
        out["pose"] = {
            "position": [*t.position.tolist(), 0.0],
            "orientation": t.quaternion.tolist(),
            "yaw": t.yaw,
        }
        out["approach"] = t.approach.tolist()
        out["width"] = t.width
        out["contacts_table"] = t.contacts.tolist()
    return out


SCENE_SCHEMA: dict[str, object] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "required": [
        "schema_version",
        "units",
        "image_shape",
        "gripper",
        "clearance",
        "shape_uncertainty",
        "objects",
    ],
    "properties": {
        "schema_version": {"const": SCENE_SCHEMA_VERSION},
        "units": {"type": "object", "required": ["image", "angles"]},
        "image_shape": {"type": "array", "items": {"type": "integer"}, "minItems": 2},
        "shape_uncertainty": {
            "type": "object",
            "required": ["model", "n_shapes"],
            "properties": {
                "model": {"type": "string"},
                "n_shapes": {"type": "array", "items": {"type": "integer", "minimum": 1}},
            },
        },
        "objects": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["label", "area_px", "n_shapes", "plans", "blocked"],
                "properties": {
                    "label": {"type": "integer", "minimum": 1},
                    "n_shapes": {"type": "integer", "minimum": 1},
                    "class": {"type": "string"},
                    "plans": {"type": "array", "items": {"$ref": "#/$defs/plan"}},
                    "blocked": {"type": "array", "items": {"$ref": "#/$defs/plan"}},
                },
            },
        },
    },
    "$defs": {
        "xy": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
        "plan": {
            "type": "object",
            "required": [
                "rank",
                "probability",
                "closure",
                "center_xy",
                "theta1",
                "theta2",
                "contacts_xy",
                "contacts_rc",
                "width_px",
                "blockers",
            ],
            "properties": {
                "probability": {"type": "number", "minimum": 0, "maximum": 1},
                "closure": {"type": "number", "minimum": 0, "maximum": 1},
                "center_xy": {"$ref": "#/$defs/xy"},
                "contacts_xy": {"type": "array", "items": {"$ref": "#/$defs/xy"}},
                "blockers": {"type": "array", "items": {"type": "string"}},
                "pose": {
                    "type": "object",
                    "required": ["position", "orientation", "yaw"],
                    "properties": {
                        "position": {
                            "type": "array",
                            "items": {"type": "number"},
                            "minItems": 3,
                            "maxItems": 3,
                        },
                        "orientation": {
                            "type": "array",
                            "items": {"type": "number"},
                            "minItems": 4,
                            "maxItems": 4,
                        },
                    },
                },
                "width": {"type": "number", "minimum": 0},
            },
        },
    },
}
"""JSON Schema (draft 2020-12) of `SceneResult.as_json`."""
