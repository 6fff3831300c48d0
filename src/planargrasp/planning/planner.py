"""The grasp planner: the best two-finger approaches over a whole object, and how sure they are.

`plan_grasps` answers "where do I grasp this object?" for a shape class (a finite set of
shapes, exact) or a continuous shape model (PAC search, `planargrasp.planning.pac`):

1. candidate approach centers: a lattice over the class's region
   (`planargrasp.planning.lattice`), or the user's centers;
2. at every candidate, the exact-grid map over both finger directions (independent fingers) or
   the jaw angle (parallel jaw), all centers at once (`planargrasp.estimators.multicenter`);
   each map's local maxima are the candidate plans, and the map's maximum is the "where to
   grasp" value of its center; with ``PlanSearch(optimality=eps)`` only the centers that can
   beat the best by ``eps`` are computed at ``K``, the others at a coarser grid (``K/2`` at
   K = 180, ``K/4`` then ``K/2`` at K = 360: `planargrasp.planning._screen`);
3. the best ``top + 2`` candidates after non-maximum suppression are refined: the center by a
   compass search down to a quarter of the lattice spacing, the directions on a grid twice
   (independent) or four times (parallel) as fine, whose map also gives the discretization
   error;
4. the ``top`` distinct plans (distinct in center and directions, and in their contacts on the
   class's typical shape: `PlanSearch.contact_separation`, `planargrasp.planning._distinct`),
   ranked by their grid probability (the number shown), each re-estimated by Monte Carlo with
   fresh draws (Wilson interval), with the contacts, fingertip circles and opening on every
   shape and, for each target image, in that image's pixel and metric frames
   (`planargrasp.planning.frames`). The ranked value is a metric: closure at ``mu`` or under a
   friction law, or the Ferrari-Canny epsilon (`planargrasp.planning._plan_metrics`).

With pose noise (``pose=``) steps 3 and 4 rank by the pose-robust probability instead
(`planargrasp.planning._pose_ranking`; ``docs/conventions.md``, "Pose noise").
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, replace
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.defaults import DEFAULT_TOP
from planargrasp.errors import InputError
from planargrasp.estimators._grid_args import DEFAULT_RESOLUTION, _confidence, _resolution
from planargrasp.estimators._grid_args import _gripper as _grid_gripper
from planargrasp.estimators.multicenter import CenterMaps, center_maps, center_maps_pair
from planargrasp.grasp.gripper import Gripper, nonnegative, positive_count
from planargrasp.grasp.metric import Metric, as_metric
from planargrasp.planning._candidates import (
    Candidate,
    fine_directions,
    fine_directions_batch,
    refine,
)
from planargrasp.planning._distinct import DEFAULT_CONTACT_SEPARATION, DistinctPlans
from planargrasp.planning._finishing import finish_plans, user_centers
from planargrasp.planning._plan_metrics import plan_metric
from planargrasp.planning._pose_ranking import NodeMaps, robust_ranking, robust_refine
from planargrasp.planning._screen import screened_maps
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.result import PlanResult
from planargrasp.planning.where import WhereValues
from planargrasp.shape.classes import AlignedShape
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.pose import PoseNoise, as_pose, pose_length_scale
from planargrasp.uncertainty.shapes import ShapeDistribution, ShapeSet, length_scales

__all__ = ["DEFAULT_SEPARATION", "PlanSearch", "plan_grasps", "plan_grasps_both"]

DEFAULT_SEPARATION = (0.25, 0.35)  # class units, radians


def _unit_interval(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0 < value < 1:
        raise InputError(f"expected a number in (0, 1), got {value!r}", source=name)
    return float(value)


@dataclass(frozen=True)
class PlanSearch:
    """How `plan_grasps` searches: the candidate lattice, refinement, suppression, the Monte
    Carlo check and the PAC search's guarantee; checked at construction.

    Parameters
    ----------
    n_centers : int
        Least number of lattice centers (>= 1).
    refine : bool
        Refine the best plans below the lattice spacing and the direction step.
    min_separation : float or (float, float)
        Two plans closer than this in center (class units) and in directions (radians: the
        larger finger difference, least over the finger swap; the jaw angle modulo pi) count
        once; a number is the center distance, with the default direction distance.
    contact_separation : float
        Two plans also count once when their contacts on the class's typical shape (its
        medoid) are closer than ``d = contact_separation x`` its diameter (at least the
        fingertip diameter ``2 r``): the larger of the two fingers' contact displacements,
        least over the finger swap (`planargrasp.planning._distinct`). Default 0.05; 0 turns
        this rule off. The kept plans' contacts on the typical shape are at least ``d`` apart.
    mc_samples : int
        Noise draws per shape for each plan's Monte Carlo re-estimate (>= 1; 0: no re-estimate,
        the plans' ``mc_*`` fields are NaN).
    optimality : float, optional
        Finite classes: the top plan's center is within ``optimality`` of the best lattice
        (or user) center's value at ``K``, the exhaustive search's, by the screen of
        `planargrasp.planning._screen` (every center at ``K/F``, at ``K`` only those that can
        beat the best found by ``optimality``); None or 0: every center at ``K`` (exhaustive,
        the default). With the screen, the where values of the centers not computed at ``K``
        are those of their coarser cells on the ``K`` grid, and the result's
        ``where_values.attrs`` record the screen
        (`planargrasp.planning._screen.Screen.attrs`: ``optimality``, ``screen_resolution``,
        ``screen_bound``, ``centers_at_k``, ``centers_pruned``; none of them when the search
        was exhaustive). Closure at a fixed ``mu`` with direction noise only; other metrics
        search exhaustively (``docs/conventions.md``, "Epsilon-optimal search").
    epsilon, delta : float
        PAC search only: the plan is within ``epsilon`` of the best candidate with
        probability at least ``1 - delta``; both in (0, 1).
    threads : int, optional
        Centers computed at once (default: the usable cores).

    Examples
    --------
    >>> PlanSearch(n_centers=100, min_separation=0.3).min_separation
    (0.3, 0.35)
    """

    n_centers: int = 200
    refine: bool = True
    min_separation: float | tuple[float, float] = DEFAULT_SEPARATION
    contact_separation: float = DEFAULT_CONTACT_SEPARATION
    mc_samples: int = 200
    epsilon: float = 0.05
    delta: float = 0.05
    threads: int | None = None
    optimality: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_centers", positive_count(self.n_centers, "n_centers"))
        if self.mc_samples != 0:  # 0: no Monte Carlo check
            object.__setattr__(self, "mc_samples", positive_count(self.mc_samples, "mc_samples"))
        object.__setattr__(self, "refine", bool(self.refine))
        object.__setattr__(self, "min_separation", _separation(self.min_separation))
        object.__setattr__(
            self, "contact_separation", nonnegative("contact_separation", self.contact_separation)
        )
        object.__setattr__(self, "epsilon", _unit_interval(self.epsilon, "epsilon"))
        object.__setattr__(self, "delta", _unit_interval(self.delta, "delta"))
        if self.threads is not None:
            object.__setattr__(self, "threads", positive_count(self.threads, "threads"))
        object.__setattr__(self, "optimality", _optimality(self.optimality))


def _optimality(value: object) -> float | None:
    if value is None or (isinstance(value, Real) and not isinstance(value, bool) and value == 0):
        return None
    return _unit_interval(value, "optimality")


def as_search(value: object) -> PlanSearch:
    """``value`` if it is a `PlanSearch` (None: the default one), else an `InputError`."""
    if value is None:
        return PlanSearch()
    if not isinstance(value, PlanSearch):
        raise InputError(f"expected a PlanSearch, got {type(value).__name__}", source="search")
    return value


def _separation(value: Any) -> tuple[float, float]:
    pair = (value, DEFAULT_SEPARATION[1]) if isinstance(value, Real) else value
    try:
        a, b = (float(v) for v in pair)
    except (TypeError, ValueError):
        raise InputError(
            f"expected a number or a pair (center distance, radians), got {value!r}",
            source="min_separation",
        ) from None
    if not (np.isfinite(a) and np.isfinite(b) and a >= 0 and b >= 0):
        raise InputError(f"expected finite values >= 0, got {value!r}", source="min_separation")
    return a, b


def _shapes(shapes: Any) -> tuple[list[AlignedShape] | None, ShapeDistribution]:
    if isinstance(shapes, ShapeDistribution):
        return None, shapes
    if isinstance(shapes, ClosedBSpline):
        return None, ShapeSet([shapes])
    if isinstance(shapes, Sequence) and not isinstance(shapes, str) and len(shapes):
        if all(isinstance(s, AlignedShape) for s in shapes):
            return list(shapes), ShapeSet(list(shapes))  # with their length scales
        return None, ShapeSet(list(shapes))
    raise InputError(
        f"expected AlignedShapes, ClosedBSplines or a ShapeDistribution, got "
        f"{type(shapes).__name__}",
        source="shapes",
    )


def plan_grasps(
    shapes: Any,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    top: int = DEFAULT_TOP,
    centers: ArrayLike | None = None,
    targets: Sequence[AlignedShape] | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    confidence: float = 0.95,
    rng: np.random.Generator | int | None = None,
    search: PlanSearch | None = None,
    pose: PoseNoise | None = None,
) -> PlanResult:
    """The best distinct grasp plans of a shape class, in the class frame and image frames.

    Parameters
    ----------
    shapes : sequence of AlignedShape or ClosedBSpline, ShapeSet, or ShapeDistribution
        The class (class frame). AlignedShapes also give the image frames; a continuous model
        (``is_finite`` False: affine space, matching errors, PCA) runs the PAC search.
    gripper : Gripper, optional
        The fingers and their direction noise (default ``Gripper.independent()``); its
        fingertip radius and opening range are in source units (image pixels, or pixel-size
        units, of each shape; ``docs/conventions.md``, "Fingertips and opening"), and need
        closure at a fixed ``mu`` as the metric.
    metric : Metric, optional
        What the plans are ranked by (default ``Metric.closure()``): closure at ``mu`` or
        under a friction law, the Ferrari-Canny epsilon (fixed ``mu``; torque scale default
        the class's ``sqrt(lambda1)``, origin its center) or the minimum friction
        (`planargrasp.planning._plan_metrics`).
    top : int
        Plans returned, >= 1.
    centers : (m, 2) array, optional
        Candidate centers (class frame), each inside at least one shape; default the lattice.
    targets : sequence of AlignedShape, optional
        Images to state the plans in (default: every input AlignedShape; none for a model).
    resolution : int
        Directions ``K`` per finger (even for the parallel jaw); default 180, as everywhere.
    confidence : float
        Level of the Monte Carlo intervals.
    rng : Generator, int or None
        Seed of the Monte Carlo re-estimate (and of the PAC shape draws).
    search : PlanSearch, optional
        Lattice size, refinement, suppression distance, Monte Carlo check size, the PAC
        search's ``epsilon`` and ``delta``, threads (default ``PlanSearch()``).
    pose : PoseNoise, optional
        The object's pose error (default none): the plans are ranked by, and report, their
        pose-robust probability (`planargrasp.planning._pose_ranking`), and the Monte Carlo
        check samples the same pose noise. Its translation is in the shapes' source units
        (AlignedShapes: their images' pixels, or pixel_size units), converted with the
        class's mean length of one source unit; the "where to grasp" values stay those
        without pose noise. A finite class only (a continuous model: `InputError`).

    Returns
    -------
    PlanResult

    Raises
    ------
    InputError
        For bad settings, centers outside every shape, ``top < 1``.

    Examples
    --------
    >>> import planargrasp as pg
    >>> keys = pg.synthetic_class("key", n=3, rng=0, size=96)
    >>> res = pg.plan_grasps(keys, gripper=pg.Gripper.parallel(), top=2, rng=0,
    ...                      search=pg.PlanSearch(n_centers=30, mc_samples=20))
    >>> len(res.plans), res.gripper
    (2, 'parallel')
    """
    return _plan_grasps(
        shapes,
        gripper=gripper,
        metric=metric,
        top=top,
        centers=centers,
        targets=targets,
        resolution=resolution,
        confidence=confidence,
        rng=rng,
        search=search,
        pose=pose,
        maps=center_maps,
    )


def _plan_grasps(
    shapes,
    *,
    gripper,
    metric,
    top,
    centers,
    targets,
    resolution,
    confidence,
    rng,
    search,
    pose,
    maps,
) -> PlanResult:
    """`plan_grasps`, its lattice's maps from ``maps`` (`center_maps`, or `_PairMaps`)."""
    aligned, model = _shapes(shapes)
    pose = as_pose(pose)
    if not pose.is_zero and not model.is_finite:
        raise InputError(
            "expected a finite shape class with pose noise (the PAC search of a continuous "
            "model has none yet), got a continuous model",
            source="pose",
        )
    source_pose = pose  # in source units: the Monte Carlo check scales it as the planner does
    pose = pose.scaled(pose_length_scale(shapes))
    gripper, metric = _grid_gripper(gripper), as_metric(metric)
    search = as_search(search)
    k = _resolution(resolution, gripper.kind)
    top = positive_count(top, "top")
    confidence = _confidence(confidence)
    separation, mc_samples, threads = search.min_separation, search.mc_samples, search.threads
    refine_plans = search.refine
    parallel = gripper.is_parallel
    rng = np.random.default_rng(rng)
    pm = plan_metric(model, metric, rng=rng)
    mu = pm.mu
    if not gripper.is_point and (pm.name != "closure" or pm.grid is not None):
        raise InputError(
            f"expected Metric.closure(mu) with fingertips or an opening range, got {metric!r}",
            source="metric",
        )
    attrs = {
        "frame": "class",
        "gripper": gripper.kind,
        "mu": mu,
        "variance": gripper.variance,
        "resolution": k,
        **pm.attrs,
        "units": pm.label,
        **({} if pose.is_zero else pose.attrs()),
    }
    if not model.is_finite:
        from planargrasp.planning.pac import pac_plans

        return pac_plans(
            model,
            gripper=gripper,
            metric=pm,
            search=search,
            resolution=k,
            top=top,
            centers=centers,
            targets=targets,
            confidence=confidence,
            rng=rng,
            attrs=attrs,
        )
    splines, weights = model.enumerate()
    splines, weights = list(splines), np.asarray(weights, dtype=np.float64)
    scales = length_scales(model, splines)  # the gripper's lengths per shape (source units)
    if centers is None:
        lattice = class_lattice(splines, weights, n_centers=search.n_centers)
        cand_centers, spacing = lattice.centers, lattice.spacing
    else:
        lattice, spacing = None, np.nan
        cand_centers = user_centers(centers, splines, weights)
    screened = None
    if search.optimality is not None and pm.grid is None and pm.name == "closure":
        screened = screened_maps(
            splines,
            weights,
            cand_centers,
            epsilon=search.optimality,
            resolution=k,
            mu=mu,
            gripper=gripper,
            peaks=4,
            threads=threads,
            length_scale=scales,
        )
    if screened is not None:
        cm, screen = screened
        attrs |= screen.attrs()
    else:
        cm = maps(
            splines,
            weights,
            cand_centers,
            resolution=k,
            mu=mu,
            gripper=gripper,
            peaks=4,
            threads=threads,
            metric=pm.grid,
            length_scale=scales,
            keep_maps=parallel and not pose.is_zero,  # small: the pose ranking reuses them
        )
    pool = [
        Candidate(float(v), cm.centers[c], cm.peak_theta[c, p])
        for c in range(len(cm.centers))
        for p, v in enumerate(cm.peak_value[c])
        if np.isfinite(v)
    ]
    distinct = DistinctPlans.of(
        splines,
        weights,
        search=search,
        gripper=gripper,
        length_scale=scales,
    )
    cache = NodeMaps(
        splines,
        weights,
        resolution=k,
        mu=mu,
        gripper=gripper,
        threads=threads,
        metric=pm.grid,
        length_scale=scales,
    )
    if cm.maps is not None:  # the jaw's lattice maps: its candidates' middle nodes
        cache.known(cm.centers, cm.maps)
    n_chosen = top + 2 if refine_plans else top
    if not pose.is_zero:  # rank a wider set of the lattice's candidates by P_pose
        pool = robust_ranking(
            distinct.suppress(pool, max(3 * top, 12)),
            pose,
            cache,
            keep=n_chosen,
            suppress=distinct.suppress,
            parallel=parallel,
            radius=separation[1] or np.pi,
            upper=pm.upper,
        )
    chosen = distinct.suppress(pool, n_chosen)
    step = spacing if np.isfinite(spacing) else _user_step(cand_centers)
    if refine_plans and np.isfinite(step):
        propose = functools.partial(
            refine,
            splines=splines,
            weights=weights,
            step=step,
            levels=2,
            resolution=k,
            mu=mu,
            gripper=gripper,
            radius=separation[1] or np.pi,
            threads=threads,
            metric=pm,
            length_scale=scales,
        )
        # With pose noise the compass search on the plain maps proposes and P_pose decides.
        if pose.is_zero:
            chosen = propose(chosen)
        else:
            chosen = robust_refine(
                chosen,
                pose,
                cache,
                propose=propose,
                parallel=parallel,
                radius=separation[1] or np.pi,
                upper=pm.upper,
            )
    factor = (4 if parallel else 2) if refine_plans else 1

    def fine(cands: list[Candidate]) -> list[tuple[Candidate, float]]:
        if not pose.is_zero:  # the robust plan as it is; the plain fine map's error
            return [(c, e) for c, (_, e) in zip(cands, plain_fine(cands), strict=True)]
        return plain_fine(cands)

    def plain_fine(cands: list[Candidate]) -> list[tuple[Candidate, float]]:
        if pm.grid is None:  # closure at mu: the candidates' fine maps at once, on threads
            return fine_directions_batch(
                cands,
                splines,
                weights,
                resolution=k,
                factor=factor,
                mu=mu,
                gripper=gripper,
                threads=threads,
                length_scale=scales,
            )
        return [
            fine_directions(
                c,
                splines,
                weights,
                resolution=k,
                factor=factor,
                mu=mu,
                gripper=gripper,
                metric=pm,
                length_scale=scales,
            )
            for c in cands
        ]

    # The fine maps (the costliest step) only for the plans kept; refined plans that merged
    # leave room for the next distinct ones, from the refined set, then from the lattice.
    kept, finals = distinct.top_plans(chosen, pool, top, fine)
    errors = {id(c): e for c, e in finals}
    plans = finish_plans(
        kept,
        [errors[id(c)] for c in kept],
        model if pose.is_zero else ShapeSet(splines, weights, length_scale=scales),
        splines,
        aligned,
        targets,
        gripper=gripper,
        mc_samples=mc_samples,
        confidence=confidence,
        rng=rng,
        metric=pm if pose.is_zero else replace(pm, pose=source_pose),
        weights=weights,
        resolution=k,
    )
    return PlanResult(
        plans=plans,
        where_values=WhereValues.of(cm.best, cm.centers, lattice, attrs),
        centers=cm.centers,
        spacing=float(spacing),
        gripper=gripper.kind,
        mu=mu,
        variance=gripper.variance,
        resolution=k,
        confidence=confidence,
        method="grid",
        metric=pm.attrs,
        contact_distance=distinct.contact_distance,
    )


def plan_grasps_both(
    shapes: Any,
    *,
    grippers: Sequence[Gripper] | None = None,
    metric: Metric | None = None,
    top: int = DEFAULT_TOP,
    centers: ArrayLike | None = None,
    targets: Sequence[AlignedShape] | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    confidence: float = 0.95,
    rng: np.random.Generator | int | None = None,
    search: PlanSearch | None = None,
    pose: PoseNoise | None = None,
) -> tuple[PlanResult, ...]:
    """`plan_grasps` for several grippers at once, sharing the lattice's contacts (issue 24).

    The parallel-jaw map of a center is the anti-diagonal ``theta2 = theta1 + pi`` of the
    same closure tables as the independent-finger map: both trace the same rays from the same
    center. For an independent-finger and a parallel-jaw gripper with point fingers and an
    unlimited opening, under closure at a fixed ``mu``, the lattice's maps of both are
    computed in one pass (`planargrasp.estimators.multicenter.center_maps_pair`: the contacts
    once per center and shape, then both maps); the rest of each plan (refinement, fine maps,
    Monte Carlo check, pose ranking) is its gripper's own. Other grippers (fingertips, an
    opening range) and metrics, the screen of ``PlanSearch(optimality=...)`` and a continuous
    shape model (the PAC search) are planned by separate passes, with the same results.

    Each result is the one ``plan_grasps(shapes, gripper=g, ...)`` returns with the same
    arguments: the same maps bit for bit and the same plans (an int ``rng`` seeds each
    gripper's plans alike, as separate calls with it; None seeds each afresh; a Generator is
    drawn from gripper by gripper, in order, as by consecutive calls).

    Parameters
    ----------
    shapes, metric, top, centers, targets, resolution, confidence, rng, search, pose
        As in `plan_grasps`.
    grippers : sequence of Gripper, optional
        One or more grippers (default ``(Gripper.independent(), Gripper.parallel())``);
        ``resolution`` must suit every one (even with a parallel jaw).

    Returns
    -------
    tuple of PlanResult
        One per gripper, in the order of ``grippers``.

    Raises
    ------
    InputError
        As `plan_grasps`; an empty ``grippers`` or a ``resolution`` that does not suit one of
        them before any work.

    Examples
    --------
    >>> import planargrasp as pg
    >>> keys = pg.synthetic_class("key", n=3, rng=0, size=96)
    >>> both = pg.plan_grasps_both(keys, top=1, rng=0,
    ...                            search=pg.PlanSearch(n_centers=30, mc_samples=20))
    >>> [r.gripper for r in both]
    ['independent', 'parallel']
    """
    if grippers is None:
        grippers = (Gripper.independent(), Gripper.parallel())
    if isinstance(grippers, Gripper) or not isinstance(grippers, Sequence) or not grippers:
        raise InputError(
            f"expected a non-empty sequence of Grippers, got {grippers!r}", source="grippers"
        )
    values = [_grid_gripper(g) for g in grippers]
    for g in values:  # every gripper's settings are checked before any work
        _resolution(resolution, g.kind)
    maps = _PairMaps.of(values) if as_search(search).optimality is None else None
    return tuple(
        _plan_grasps(
            shapes,
            gripper=g,
            metric=metric,
            top=top,
            centers=centers,
            targets=targets,
            resolution=resolution,
            confidence=confidence,
            rng=rng,
            search=search,
            pose=pose,
            maps=center_maps if maps is None else maps,
        )
        for g in values
    )


class _PairMaps:
    """`center_maps` for `plan_grasps_both`: the first call for either gripper of the pair
    computes both (`center_maps_pair`) and keeps the other's for its own call; any other call
    (another gripper, another metric, other inputs) is `center_maps` itself."""

    def __init__(self, pair: tuple[Gripper, Gripper]) -> None:
        self.pair = pair
        self.kept: tuple[tuple, dict[str, CenterMaps]] | None = None

    @classmethod
    def of(cls, grippers: list[Gripper]) -> _PairMaps | None:
        """The pair of the first independent and the first parallel point gripper, if any."""
        free = next((g for g in grippers if g.is_point and not g.is_parallel), None)
        jaw = next((g for g in grippers if g.is_point and g.is_parallel), None)
        return None if free is None or jaw is None else cls((free, jaw))

    def __call__(self, splines, weights, centers, *, gripper, metric, **options) -> CenterMaps:
        if metric is not None or gripper not in self.pair:
            return center_maps(splines, weights, centers, gripper=gripper, metric=metric, **options)
        options.pop("keep_maps", None)  # no maps kept: the jaw's pose ranking computes its own
        key = (splines, weights, centers, options)
        if self.kept is not None and _same(self.kept[0], key) and gripper.kind in self.kept[1]:
            return self.kept[1].pop(gripper.kind)  # each kept map is handed out once
        options = {k: v for k, v in options.items() if k != "length_scale"}  # point fingers
        free, jaw = center_maps_pair(splines, weights, centers, grippers=self.pair, **options)
        self.kept = (key, {"independent": free, "parallel": jaw})
        return self.kept[1].pop(gripper.kind)


def _same(a: tuple, b: tuple) -> bool:
    """Whether two `_PairMaps` calls have the same inputs (the same shapes, by identity)."""
    (s1, w1, c1, o1), (s2, w2, c2, o2) = a, b
    same_options = o1.keys() == o2.keys() and all(
        np.array_equal(o1[k], o2[k]) if k == "length_scale" else o1[k] == o2[k] for k in o1
    )
    return (
        len(s1) == len(s2)
        and all(x is y for x, y in zip(s1, s2, strict=True))
        and np.array_equal(w1, w2)
        and np.array_equal(c1, c2)
        and same_options
    )


def _user_step(c: np.ndarray) -> float:
    """Refinement step for user centers: the median nearest-neighbour distance (NaN for one)."""
    if len(c) < 2:
        return np.nan
    d = np.linalg.norm(c[:, None] - c[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    return float(np.median(d.min(axis=1)))
