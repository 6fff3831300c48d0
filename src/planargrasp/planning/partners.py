"""Noise-free analysis of single shapes: closing partners of a finger, per-shape scores.

Without execution noise a plan either closes on a shape or not (paper Figs. 8 and 13):
`closure_partners` lists the second-finger directions that close with a chosen first finger,
`shape_scores` the fraction of closing plans per shape and approach center, whose weighted mean
is the integrated score of the noisy maps (`planargrasp.planning.maps.integrated_score`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.defaults import DEFAULT_RESOLUTION
from planargrasp.errors import InputError
from planargrasp.grasp.closure import force_closure
from planargrasp.grasp.contacts import Contacts, contacts_from_rays
from planargrasp.grasp.gripper import Gripper, as_gripper
from planargrasp.grasp.metric import Metric, as_metric
from planargrasp.planning.centers import ClassAxis, class_axis, plan_grid, shape_set
from planargrasp.shape.spline import ClosedBSpline

__all__ = ["closure_partners", "shape_scores"]


def closure_partners(
    spline: ClosedBSpline,
    center: ArrayLike,
    theta1: float,
    theta2: ArrayLike,
    *,
    mu: float = 1.0,
) -> tuple[Contacts, Contacts, NDArray[np.bool_]]:
    """Second-finger contacts that close with a chosen first finger (paper Figs. 8 and 13).

    Parameters
    ----------
    spline : ClosedBSpline
        One shape (no uncertainty, no noise).
    center : (2,) array
        Approach center.
    theta1 : float
        First finger direction (radians).
    theta2 : (K,) array
        Candidate second finger directions.
    mu : float
        Friction coefficient.

    Returns
    -------
    first : Contacts
        Batch shape ``()``: the first finger's contact (the "square").
    second : Contacts
        Batch shape ``(K,)``: the contacts of all candidate directions (the green points).
    closes : (K,) bool array
        Which candidates form a force-closure grasp with ``first`` (the triangles / stars).
    """
    first = contacts_from_rays(spline, center, np.float64(theta1))
    second = contacts_from_rays(spline, center, np.asarray(theta2, dtype=np.float64))
    closes = force_closure(first.point, first.normal, second.point, second.normal, mu=mu)
    return first, second, closes & second.hit & bool(first.hit)


def shape_scores(
    shapes: Any,
    c: ArrayLike,
    *,
    gripper: Gripper | None = None,
    metric: Metric | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    axis: ClassAxis | None = None,
) -> NDArray[np.float64]:
    """Per-shape integrated score without execution noise: the fraction of closing plans.

    The mean of a noisy map over the whole direction torus (circle for parallel jaws) equals the
    mean of the noise-free closure indicator, whatever the angle-noise law (Fubini: every
    executed direction is as likely to come from some plan), and it is linear in the shape
    weights. So ``weights @ shape_scores(...)`` is `integrated_score` of the maps of any
    variance, and the rows give paired per-shape differences between centers.

    Parameters
    ----------
    shapes : ShapeSet or sequence of ClosedBSpline / AlignedShape
    c : (m,) array_like
        Center offsets (units of sqrt(lambda1)), placed with ``axis`` (default: the class's).
    gripper : Gripper, optional
        Independent fingers (default) or a parallel jaw; its noise does not matter here.
    metric : Metric, optional
        Closure at a fixed ``mu`` (default ``Metric.closure()``).
    resolution : int
        Finger directions, as in `probability_maps`.
    axis : ClassAxis, optional

    Returns
    -------
    scores : (n_shapes, m) array
    """
    gripper, metric = as_gripper(gripper), as_metric(metric)
    if metric.kind != "closure" or metric.friction is not None:
        raise InputError(f"expected closure at a fixed mu, got {metric!r}", source="metric")
    mu, parallel = metric.mu, gripper.is_parallel
    model = shape_set(shapes)
    if not model.is_finite:
        raise InputError("expected a finite shape set, got a continuous model", source="shapes")
    splines, _ = model.enumerate()
    axis = class_axis(model) if axis is None else axis
    theta = plan_grid(resolution)
    centers = axis.centers(np.atleast_1d(np.asarray(c, dtype=np.float64)))
    out = np.empty((len(splines), centers.shape[0]))
    for i, spline in enumerate(splines):
        for j, x0 in enumerate(centers):
            a = contacts_from_rays(spline, x0, theta)
            b = contacts_from_rays(spline, x0, theta + np.pi) if parallel else a
            if parallel:
                fc = force_closure(a.point, a.normal, b.point, b.normal, mu=mu)
            else:
                fc = force_closure(
                    a.point[:, None], a.normal[:, None], b.point[None], b.normal[None], mu=mu
                )
            out[i, j] = fc.mean()
    return out
