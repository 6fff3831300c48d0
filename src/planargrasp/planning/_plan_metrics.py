"""The planner's metrics: friction laws, the Ferrari-Canny epsilon and minimum friction.

`plan_grasps` ranks plans by the grid value of its metric (``PlanMetric``), the same quantity
`planargrasp.planning.maps.probability_maps` maps with the same options:

* ``metric="closure"``: P(force closure) at the fixed ``mu``, or under a friction law
  ``E[S(mu*)]`` (`planargrasp.grasp.friction`; a point mass is the fixed ``mu``, bit for bit);
* ``metric="epsilon"``: the expected Ferrari-Canny epsilon (``epsilon0`` None) or
  ``P(epsilon >= epsilon0)``, at a fixed ``mu`` only (the exact grid needs one), torque scale
  ``rho`` (default the class's ``sqrt(lambda1)``) about the class's center of mass;
* ``metric="min-friction"``: ranked as ``"closure"``; each returned plan also gets its grid
  P(force closure) at every ``mu`` of `MU_LADDER` (at the planner's resolution, interpolated at
  the plan's directions) and ``mu_needed``, the smallest ladder value with P >= 0.5 (NaN above
  the ladder), as the ``probability_ladder`` / ``mu_needed`` of the maps.

The Monte Carlo re-check (`check`) estimates the same quantity with fresh draws: one ``mu`` per
sample under a law, epsilon per sample. Probabilities get the Wilson interval (enumerated
class) or the cluster-t interval (drawn shapes). The expected epsilon, a variable in
``[0, R]``, ``R = Quality.bound(mu)``, gets the empirical-Bernstein interval of Maurer and
Pontil (2009, Thm. 4), each side at level ``(1 - confidence) / 2``::

    mean -+ (sqrt(2 V log(4 / a) / n) + 7 R log(4 / a) / (3 (n - 1))),   a = 1 - confidence,

``V`` the sample variance of the ``n`` draws (an enumerated class: ``n`` of every shape's noise
draws, independent; the pooled variance bounds the within-shape one, so the bound stays valid;
unequal shape weights use Kish's effective size, an approximation), clipped to ``[0, R]``.

Continuous shape models (the PAC search, `planargrasp.planning.pac`) take friction laws and
``P(epsilon >= epsilon0)`` (per-shape values in [0, 1], as its Chernoff bounds need); the
expected epsilon and ``min-friction`` are refused there with an `InputError` naming
``metric``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planargrasp.errors import InputError
from planargrasp.estimators._multi_metrics import prepare
from planargrasp.estimators.mc import estimate_mc
from planargrasp.estimators.metrics import Quality
from planargrasp.grasp.friction import FrictionLaw
from planargrasp.grasp.metric import Metric
from planargrasp.planning._metrics import MU_LADDER, metric_setup

__all__ = ["MU_LADDER", "PlanMetric", "plan_metric"]


@dataclass(frozen=True, eq=False)
class PlanMetric:
    """What the planner ranks by, and how it is recorded.

    Attributes
    ----------
    name : ``"closure"``, ``"epsilon"`` or ``"min-friction"``.
    mu : the fixed friction coefficient (a law's median under a law).
    law : the friction law, None for a fixed ``mu`` (a point mass included).
    quality : the epsilon metric, or None.
    metric : the `Metric` the single-center grid and Monte Carlo estimators take (epsilon's
        torque scale and origin filled in).
    attrs : NetCDF-safe attributes (`planargrasp.planning._metrics.metric_setup`), plus
        ``metric_value`` (what the numbers are).
    grid : the multi-center kernels' metric (`planargrasp.estimators._multi_metrics.prepare`),
        None for closure at ``mu``.
    pose : the pose noise the Monte Carlo check samples (class units), None for none.
    """

    name: str
    mu: float
    law: FrictionLaw | None
    quality: Quality | None
    metric: Metric
    attrs: dict[str, Any] = field(default_factory=dict)
    grid: tuple | None = None
    pose: Any = None

    @property
    def upper(self) -> float:
        """The largest value a plan can have: 1 for a probability, ``Quality.bound(mu)`` for
        the expected epsilon (the pose-robust search stops within a tolerance of it,
        `planargrasp.planning._pose_ranking`)."""
        if self.quality is not None and self.quality.is_mean:
            return float(self.quality.bound(self.mu))
        return 1.0

    @property
    def label(self) -> str:
        """What a plan's value is, e.g. ``"P(force closure)"`` or ``"expected epsilon"``."""
        return str(self.attrs["metric_value"])

    def check(self, model, centers, t1, t2, *, gripper, mc_samples, confidence, rng, n_shapes):
        """Monte Carlo re-estimate of the plans ``(P,)``: ``(probability, lower, upper, n,
        interval)`` (see the module docstring for the intervals)."""
        est = estimate_mc(
            model,
            centers,
            t1,
            t2,
            gripper=gripper,
            metric=self.metric,
            n_samples=mc_samples,
            rng=rng,
            confidence=confidence,
            n_shapes=n_shapes,
            pose=self.pose,
        )
        n = float(np.asarray(est.n_samples).reshape(-1)[0])
        n_draws = int(est.extra["n_shapes"]) * int(est.extra["n_samples_per_shape"])
        if self.quality is None or not self.quality.is_mean:
            return est.probability, est.lower, est.upper, n_draws, est.interval
        r = self.quality.bound(self.mu)
        variance = np.asarray(est.std_error) ** 2 * n
        log = math.log(4.0 / (1.0 - confidence))
        half = np.sqrt(2 * variance * log / n) + 7 * r * log / (3 * max(n - 1, 1))
        lower = np.clip(est.probability - half, 0.0, r)
        upper = np.clip(est.probability + half, 0.0, r)
        return est.probability, lower, upper, n_draws, "empirical-bernstein"

    def ladder(self, splines, weights, centers, t1, t2, *, gripper, resolution):
        """Grid P(force closure) at each `MU_LADDER` value, ``(P, L)``, and ``mu_needed``
        ``(P,)`` (NaN above the ladder); None, None unless ``name == "min-friction"``."""
        if self.name != "min-friction" or len(centers) == 0:
            return None, None
        from planargrasp.estimators.grid import grid_maps
        from planargrasp.uncertainty.shapes import ShapeSet

        model = ShapeSet(list(splines), np.asarray(weights))
        values = np.empty((len(centers), len(MU_LADDER)))
        for j, m in enumerate(MU_LADDER):
            maps = grid_maps(
                model,
                centers,
                gripper=gripper,
                metric=Metric.closure(m),
                resolution=resolution,
                error_estimate=False,
            )
            values[:, j] = [float(gm.at(a, b)) for gm, a, b in zip(maps, t1, t2, strict=True)]
        reached = values >= 0.5
        needed = np.where(reached.any(axis=1), np.asarray(MU_LADDER)[np.argmax(reached, 1)], np.nan)
        return values, needed


def plan_metric(model: Any, metric: Metric, *, rng: np.random.Generator) -> PlanMetric:
    """The planner's metric from `plan_grasps`'s `Metric` (checked here against the model).

    Parameters
    ----------
    model : ShapeDistribution
        The shape class or model (its axis gives ``rho``'s default and the torque origin).
    metric : Metric
        What the plans are ranked by.
    rng : numpy.random.Generator
        For the class axis of a continuous model (200 draws from a child spawned only then:
        the epsilon metric under a continuous model).

    Returns
    -------
    PlanMetric

    Raises
    ------
    InputError
        Naming ``friction`` for epsilon under a friction law, or ``metric`` for the expected
        epsilon or ``min-friction`` under a continuous model.
    """
    lambda1, center = 1.0, np.zeros(2)
    if metric.kind == "epsilon":
        from planargrasp.planning.centers import class_axis

        axis = class_axis(model, rng=None if model.is_finite else rng.spawn(1)[0])
        lambda1, center = float(axis.eigenvalues[0]), axis.center
    resolved, attrs = metric_setup(metric, lambda1, center)
    mu, law, quality = resolved.mu, resolved.friction, resolved.quality()
    continuous = not model.is_finite
    if quality is not None and law is not None:
        raise InputError(
            "expected a fixed friction (--mu, or fixed:MU) with the epsilon metric: the "
            f"planner's exact grid needs one, got {law.spec}",
            source="friction",
        )
    if continuous and (metric.kind == "min-friction" or metric.is_mean):
        raise InputError(
            "expected 'closure' or 'epsilon' with epsilon0 for a continuous shape model (the "
            f"PAC search needs values in [0, 1]), got {metric.kind!r}"
            + (" without epsilon0" if metric.kind == "epsilon" else ""),
            source="metric",
        )
    attrs.setdefault("metric_value", "P(force closure)")
    return PlanMetric(
        metric.kind, float(mu), law, quality, resolved, attrs, prepare(law, quality, float(mu))
    )
