"""The grasp planner: the best two-finger approaches over a whole object, and how sure they are.

`plan_grasps` answers "where do I grasp this object?" for a shape class (a finite set of
shapes, exact) or a continuous shape model (PAC search, `planargrasp.planning.pac`):

1. candidate approach centers: a lattice over the class's region
   (`planargrasp.planning.lattice`), or the user's centers;
2. at every candidate, the exact-grid map over both finger directions (independent fingers) or
   the jaw angle (parallel jaw), all centers at once (`planargrasp.estimators.multicenter`);
   each map's local maxima are the candidate plans, and the map's maximum is the "where to
   grasp" value of its center;
3. the best ``top + 2`` candidates after non-maximum suppression are refined: the center by a
   compass search down to a quarter of the lattice spacing, the directions on a grid twice
   (independent) or four times (parallel) as fine, whose map also gives the discretization
   error;
4. the ``top`` distinct plans, ranked by their grid probability (the number shown), each
   re-estimated by Monte Carlo with fresh draws (Wilson interval), with the contacts on every
   shape and, for each target image, in that image's pixel and metric frames
   (`planargrasp.planning.frames`). The ranked value is a metric: closure at ``mu`` or under a
   friction law, or the Ferrari-Canny epsilon (`planargrasp.planning._plan_metrics`).
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.estimators._grid_args import _confidence, _mu, _resolution
from planargrasp.estimators.multicenter import center_maps
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.planning._candidates import (
    Candidate,
    close,
    fine_directions,
    fine_directions_batch,
    refine,
    suppress,
)
from planargrasp.planning._plan_metrics import plan_metric
from planargrasp.planning.frames import plan_in_image
from planargrasp.planning.lattice import class_lattice, inside_fraction
from planargrasp.planning.result import GraspPlan, PlanResult
from planargrasp.planning.where import WhereValues
from planargrasp.shape.classes import AlignedShape
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.noise import ExecutionNoise
from planargrasp.uncertainty.shapes import ShapeDistribution, ShapeSet

__all__ = ["plan_grasps"]

DEFAULT_SEPARATION = (0.25, 0.35)  # class units, radians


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


def _positive(value: object, name: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < minimum:
        raise InputError(f"expected an integer >= {minimum}, got {value!r}", source=name)
    return int(value)


def _shapes(shapes: Any) -> tuple[list[AlignedShape] | None, ShapeDistribution]:
    if isinstance(shapes, ShapeDistribution):
        return None, shapes
    if isinstance(shapes, ClosedBSpline):
        return None, ShapeSet([shapes])
    if isinstance(shapes, Sequence) and not isinstance(shapes, str) and len(shapes):
        if all(isinstance(s, AlignedShape) for s in shapes):
            return list(shapes), ShapeSet([s.spline for s in shapes])
        return None, ShapeSet(list(shapes))
    raise InputError(
        f"expected AlignedShapes, ClosedBSplines or a ShapeDistribution, got "
        f"{type(shapes).__name__}",
        source="shapes",
    )


def _user_centers(value: ArrayLike, splines, weights) -> np.ndarray:
    c = np.asarray(value, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 2 or len(c) == 0 or not np.all(np.isfinite(c)):
        raise InputError(
            f"expected finite centers of shape (m, 2), got {c.shape}", source="centers"
        )
    outside = inside_fraction(splines, weights, c) == 0
    if outside.any():
        bad = ", ".join(f"({x:.3g}, {y:.3g})" for x, y in c[outside][:5])
        raise InputError(
            f"expected centers inside at least one shape, got {int(outside.sum())} outside "
            f"every shape: {bad}",
            source="centers",
        )
    return c


def _contacts(splines, center, theta) -> tuple[np.ndarray, np.ndarray]:
    pts, nrm = [], []
    for s in splines:
        hit = contacts_from_rays(s, center, np.asarray(theta))
        pts.append(hit.point)
        nrm.append(hit.normal)
    return np.array(pts), np.array(nrm)


def plan_grasps(
    shapes: Any,
    *,
    gripper: str = "independent",
    mu: float = 1.0,
    variance: float = 0.05,
    centers: ArrayLike | None = None,
    resolution: int = 360,
    top: int = 5,
    min_separation: float | tuple[float, float] = DEFAULT_SEPARATION,
    confidence: float = 0.95,
    rng: np.random.Generator | int | None = None,
    n_centers: int = 200,
    refine_plans: bool = True,
    mc_samples: int = 200,
    targets: Sequence[AlignedShape] | None = None,
    epsilon: float = 0.05,
    delta: float = 0.05,
    threads: int | None = None,
    friction: object = None,
    metric: str = "closure",
    rho: float | None = None,
    epsilon0: float | None = None,
    epsilon_norm: str = "l1",
) -> PlanResult:
    """The best distinct grasp plans of a shape class, in the class frame and image frames.

    Parameters
    ----------
    shapes : sequence of AlignedShape or ClosedBSpline, ShapeSet, or ShapeDistribution
        The class (class frame). AlignedShapes also give the image frames; a continuous model
        (``is_finite`` False: affine space, matching errors, PCA) runs the PAC search.
    gripper : {"independent", "parallel"}
    mu : float
        Friction coefficient, > 0.
    variance : float
        Finger-direction noise variance, rad**2, >= 0.
    centers : (m, 2) array, optional
        Candidate centers (class frame), each inside at least one shape; default the lattice.
    resolution : int
        Directions ``K`` per finger (even for the parallel jaw).
    top : int
        Plans returned, >= 1.
    min_separation : float or (float, float)
        Two plans closer than this in center (class units) and in directions (radians: the
        larger finger difference, least over the finger swap; the jaw angle modulo pi) count once.
    confidence : float
        Level of the Monte Carlo intervals.
    rng : Generator, int or None
        Seed of the Monte Carlo re-estimate (and of the PAC shape draws).
    n_centers : int
        Least number of lattice centers.
    refine_plans : bool
        Refine the best plans below the lattice spacing and the direction step.
    mc_samples : int
        Noise draws per shape for each plan's Monte Carlo re-estimate.
    targets : sequence of AlignedShape, optional
        Images to state the plans in (default: every input AlignedShape; none for a model).
    epsilon, delta : float
        PAC search only: the plan is within ``epsilon`` of the best candidate with probability
        at least ``1 - delta``.
    threads : int, optional
        Centers computed at once.
    friction, metric, rho, epsilon0, epsilon_norm
        As in `planargrasp.planning.maps.probability_maps`: a law of ``mu`` (replaces ``mu``),
        and ``"closure"``, ``"epsilon"`` (fixed ``mu``) or ``"min-friction"``; the plans are
        ranked by this metric (`planargrasp.planning._plan_metrics`).

    Returns
    -------
    PlanResult

    Raises
    ------
    InputError
        For bad settings, centers outside every shape, ``top < 1``.
    """
    aligned, model = _shapes(shapes)
    noise = ExecutionNoise(variance=variance, gripper=gripper)
    mu = _mu(mu)
    k = _resolution(resolution, noise.gripper)
    top = _positive(top, "top")
    mc_samples = _positive(mc_samples, "mc_samples")
    confidence = _confidence(confidence)
    separation = _separation(min_separation)
    parallel = noise.gripper == "parallel"
    rng = np.random.default_rng(rng)
    pm = plan_metric(
        model,
        mu=mu,
        rng=rng,
        friction=friction,
        metric=metric,
        rho=rho,
        epsilon0=epsilon0,
        epsilon_norm=epsilon_norm,
    )
    mu = pm.mu
    attrs = {
        "frame": "class",
        "gripper": noise.gripper,
        "mu": mu,
        "variance": noise.variance,
        "resolution": k,
        **pm.attrs,
        "units": pm.label,
    }
    if not model.is_finite:
        from planargrasp.planning.pac import pac_plans

        return pac_plans(
            model,
            noise=noise,
            mu=mu,
            resolution=k,
            top=top,
            centers=centers,
            n_centers=n_centers,
            separation=separation,
            confidence=confidence,
            rng=rng,
            epsilon=epsilon,
            delta=delta,
            attrs=attrs,
            mc_samples=mc_samples,
            threads=threads,
            metric=pm,
            targets=targets,
        )
    splines, weights = model.enumerate()
    splines, weights = list(splines), np.asarray(weights, dtype=np.float64)
    if centers is None:
        lattice = class_lattice(splines, weights, n_centers=_positive(n_centers, "n_centers"))
        cand_centers, spacing = lattice.centers, lattice.spacing
    else:
        lattice, spacing = None, np.nan
        cand_centers = _user_centers(centers, splines, weights)
    cm = center_maps(
        splines,
        weights,
        cand_centers,
        resolution=k,
        mu=mu,
        noise=noise,
        peaks=4,
        threads=threads,
        metric=pm.grid,
    )
    pool = [
        Candidate(float(v), cm.centers[c], cm.peak_theta[c, p])
        for c in range(len(cm.centers))
        for p, v in enumerate(cm.peak_value[c])
        if np.isfinite(v)
    ]
    chosen = suppress(pool, separation, parallel, top + 2 if refine_plans else top)
    step = spacing if np.isfinite(spacing) else _user_step(cand_centers)
    if refine_plans and np.isfinite(step):
        chosen = refine(
            chosen,
            splines,
            weights,
            step=step,
            levels=2,
            resolution=k,
            mu=mu,
            noise=noise,
            radius=separation[1] or np.pi,
            threads=threads,
            metric=pm,
        )
    factor = (4 if parallel else 2) if refine_plans else 1

    def fine(cands: list[Candidate]) -> list[tuple[Candidate, float]]:
        if pm.grid is None:  # closure at mu: the candidates' fine maps at once, on threads
            return fine_directions_batch(
                cands,
                splines,
                weights,
                resolution=k,
                factor=factor,
                mu=mu,
                noise=noise,
                threads=threads,
            )
        return [
            fine_directions(
                c, splines, weights, resolution=k, factor=factor, mu=mu, noise=noise, metric=pm
            )
            for c in cands
        ]

    # The fine maps (the costliest step) only for the plans kept; refined plans that merged
    # leave room for the next distinct ones, from the refined set, then from the lattice.
    finals: list[tuple[Candidate, float]] = []
    for source in (chosen, pool):
        kept = suppress([c for c, _ in finals], separation, parallel, top)
        if len(kept) == top:
            break
        rest = [c for c in source if not any(close(c, q, separation, parallel) for q in kept)]
        finals += fine(suppress(rest, separation, parallel, top - len(kept)))
    kept = suppress([c for c, _ in finals], separation, parallel, top)
    errors = {id(c): e for c, e in finals}
    plans = _finish(
        kept,
        [errors[id(c)] for c in kept],
        model,
        splines,
        aligned,
        targets,
        mu=mu,
        noise=noise,
        mc_samples=mc_samples,
        confidence=confidence,
        rng=rng,
        metric=pm,
        weights=weights,
        resolution=k,
    )
    return PlanResult(
        plans=plans,
        where_values=WhereValues.of(cm.best, cm.centers, lattice, attrs),
        centers=cm.centers,
        spacing=float(spacing),
        gripper=noise.gripper,
        mu=mu,
        variance=noise.variance,
        resolution=k,
        confidence=confidence,
        method="grid",
        metric=pm.attrs,
    )


def _user_step(c: np.ndarray) -> float:
    """Refinement step for user centers: the median nearest-neighbour distance (NaN for one)."""
    if len(c) < 2:
        return np.nan
    d = np.linalg.norm(c[:, None] - c[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    return float(np.median(d.min(axis=1)))


def _finish(
    kept,
    errors,
    model,
    splines,
    aligned,
    targets,
    *,
    mu,
    noise,
    mc_samples,
    confidence,
    rng,
    metric,
    n_shapes=None,
    pac_lower=None,
    weights=None,
    resolution=None,
) -> tuple[GraspPlan, ...]:
    """Monte Carlo check, contacts and image frames of the kept candidates."""
    if not kept:
        return ()
    parallel = noise.gripper == "parallel"
    centers = np.array([c.center for c in kept])
    t1 = np.array([c.theta[0] for c in kept])
    t2 = np.mod(t1 + np.pi, 2 * np.pi) if parallel else np.array([c.theta[1] for c in kept])
    mc_p, mc_lo, mc_hi, n_mc, interval = metric.check(
        model,
        centers,
        t1,
        t2,
        noise=noise,
        mc_samples=mc_samples,
        confidence=confidence,
        rng=rng.spawn(1)[0],
        n_shapes=n_shapes,
    )
    ladder, needed = metric.ladder(
        splines, weights, centers, t1, t2, noise=noise, resolution=resolution
    )
    targets = list(targets) if targets is not None else (aligned or [])
    members = {id(a): i for i, a in enumerate(aligned or [])}
    plans = []
    for r, cand in enumerate(kept):
        theta = np.array([t1[r], t2[r]])
        pts, nrm = _contacts(splines, cand.center, theta)
        images = []
        for tg in targets:
            i = members.get(id(tg))
            if i is None:  # a target outside the class: its own contacts, (2, 2) each
                tp, tn = _contacts([tg.spline], cand.center, theta)
                p, n = tp[0], tn[0]
            else:
                p, n = pts[i], nrm[i]
            images.append(plan_in_image(tg, cand.center, theta[0], theta[1], p, n))
        plans.append(
            GraspPlan(
                rank=r + 1,
                center=np.asarray(cand.center, float),
                theta1=float(theta[0]),
                theta2=float(theta[1]),
                probability=float(cand.value),
                discretization_error=float(errors[r]),
                mc_probability=float(mc_p[r]),
                mc_lower=float(mc_lo[r]),
                mc_upper=float(mc_hi[r]),
                mc_samples=n_mc,
                contact_point=pts,
                contact_normal=nrm,
                images=tuple(images),
                pac_lower=np.nan if pac_lower is None else float(pac_lower[r]),
                mc_interval=interval,
                ladder=None if ladder is None else ladder[r],
                mu_needed=float(np.nan if needed is None else needed[r]),
            )
        )
    return tuple(plans)
