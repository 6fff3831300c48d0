"""Which plans count as one grasp: suppression by center and directions, and by contacts.

The planner keeps a plan only if it differs from every better plan kept (greedy non-maximum
suppression, best first). Two plans count once when

* their centers are closer than ``min_separation[0]`` (class units) **and** their directions
  closer than ``min_separation[1]`` (radians; `planargrasp.planning._candidates.angle_distance`),
  the rule of the lattice search; **or**
* their contacts on the class's typical shape (its medoid,
  `planargrasp.planning.centers.typical_shape`) are closer than the contact distance ``d``:
  the contact distance of two plans is the larger of the two fingers' contact displacements,
  least over the finger swap (the same grasp with its fingers named the other way round),

  ``D(a, b) = min(max(|p1a - p1b|, |p2a - p2b|), max(|p1a - p2b|, |p2a - p1b|))``,

  so plans are distinct only when at least one finger touches the typical shape at least
  ``d`` away from where the other plan's finger touches it. A plan whose finger misses the
  typical shape has no contacts there: only the first rule applies to it.

``d = contact_separation * diameter`` (``PlanSearch.contact_separation``, default 5 % of the
typical shape's diameter: the largest distance between two of its outline points), and with
fingertips of radius ``r`` (class frame on the typical shape) at least ``2 r``: two fingertips
closer than their own width touch the same spot. ``contact_separation = 0`` turns the contact
rule off (today's suppression, bit for bit).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planargrasp.defaults import DEFAULT_CONTACT_SEPARATION
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning._candidates import Candidate, angle_distance, close
from planargrasp.planning.centers import typical_shape
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.shapes import ShapeSet

__all__ = ["DEFAULT_CONTACT_SEPARATION", "DistinctPlans", "contact_distance", "shape_diameter"]

_OUTLINE_POINTS = 512  # outline points of the diameter


def shape_diameter(spline: ClosedBSpline, *, n: int = _OUTLINE_POINTS) -> float:
    """Largest distance between two of ``n`` equally spaced outline points of ``spline``."""
    p = spline.sample(n)
    return float(np.sqrt(np.max(np.sum((p[:, None] - p[None]) ** 2, axis=-1))))


def contact_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Contact distance of plans with contacts ``a``, ``b`` ``(..., 2, 2)`` ``[finger, xy]``:
    the larger finger displacement, least over the finger swap; NaN where a contact is NaN."""
    d = np.linalg.norm(a - b, axis=-1)  # (..., 2)
    s = np.linalg.norm(a - b[..., ::-1, :], axis=-1)
    return np.minimum(np.max(d, axis=-1), np.max(s, axis=-1))


def _key(c: Candidate) -> tuple[bytes, bytes]:
    return np.asarray(c.center, float).tobytes(), np.asarray(c.theta, float).tobytes()


@dataclass(frozen=True, eq=False)
class DistinctPlans:
    """The suppression rule of one planner run (module docstring).

    Attributes
    ----------
    separation : (center distance, direction distance), the center/direction rule.
    parallel : whether directions compare as a jaw angle modulo pi.
    shape : the typical shape (class frame) the contacts are taken on; None: no contact rule.
    distance : the contact distance ``d`` (class units); 0: no contact rule.
    radius : fingertip radius on ``shape`` (class units).
    """

    separation: tuple[float, float]
    parallel: bool
    shape: ClosedBSpline | None = None
    distance: float = 0.0
    radius: float = 0.0
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of(
        cls,
        splines: list[ClosedBSpline],
        weights: np.ndarray,
        *,
        search: Any,
        gripper: Gripper,
        length_scale: Any = None,
    ) -> DistinctPlans:
        """The rule of a `PlanSearch` for a finite class (``splines``, ``weights``).

        ``length_scale``: the class-frame length of one source unit, per shape ``(m,)`` or one
        number (`ShapeSet.length_scale`; default 1), for the fingertip radius.
        """
        separation, parallel = search.min_separation, gripper.is_parallel
        fraction = float(getattr(search, "contact_separation", 0.0))
        if fraction == 0 or not splines:
            return cls(separation, parallel)
        i = typical_shape(ShapeSet(list(splines), weights)) if len(splines) > 1 else 0
        scale = 1.0 if length_scale is None else np.broadcast_to(length_scale, (len(splines),))[i]
        radius = float(gripper.finger_radius) * float(scale)
        distance = max(fraction * shape_diameter(splines[i]), 2 * radius)
        return cls(separation, parallel, splines[i], distance, radius)

    @property
    def uses_contacts(self) -> bool:
        """Whether the contact rule is on."""
        return self.shape is not None and self.distance > 0

    def contacts(self, cands: list[Candidate]) -> np.ndarray:
        """(N, 2, 2) contacts ``[plan, finger, xy]`` of ``cands`` on the typical shape."""
        missing = [c for c in cands if _key(c) not in self._cache]
        if missing and self.shape is not None:
            centers = np.array([c.center for c in missing], float)
            theta = np.array([c.theta for c in missing], float)
            hit = contacts_from_rays(self.shape, centers[:, None, :], theta, radius=self.radius)
            for c, p in zip(missing, hit.point, strict=True):
                self._cache[_key(c)] = p
        if not cands:
            return np.zeros((0, 2, 2))
        return np.array([self._cache[_key(c)] for c in cands])

    def same(self, a: Candidate, b: Candidate) -> bool:
        """Whether ``a`` and ``b`` count once."""
        if close(a, b, self.separation, self.parallel):
            return True
        if not self.uses_contacts:
            return False
        pa, pb = self.contacts([a, b])
        return bool(contact_distance(pa, pb) < self.distance)  # NaN (a miss): False

    def same_as_any(self, cand: Candidate, kept: list[Candidate]) -> bool:
        """Whether ``cand`` counts once with any of ``kept``: ``any(same(cand, k))``, the rule
        tested against all of them at once (the same decisions: a center distance within
        1e-9 of the separation is decided by `close` itself)."""
        if not kept:
            return False
        center = np.asarray(cand.center, float)
        centers = np.array([k.center for k in kept], float)
        thetas = np.array([k.theta for k in kept], float)
        ok = angle_distance(np.asarray(cand.theta, float), thetas, self.parallel)
        ok = ok < self.separation[1]
        diff = center - centers
        dist = np.sqrt(np.sum(diff * diff, axis=-1))
        edge = np.abs(dist - self.separation[0]) <= 1e-9 * self.separation[0]
        near = dist < self.separation[0]
        for i in np.flatnonzero(edge & ok):  # np.linalg.norm's own rounding decides these
            near[i] = close(cand, kept[i], self.separation, self.parallel)
        if np.any(near & ok):
            return True
        if not self.uses_contacts:
            return False
        p = self.contacts([cand, *kept])
        return bool(np.any(contact_distance(p[0][None], p[1:]) < self.distance))

    def suppress(self, candidates: list[Candidate], n: int) -> list[Candidate]:
        """Greedy non-maximum suppression: best first, dropping any candidate that counts once
        with one kept; at most ``n`` kept."""
        order = sorted(candidates, key=lambda c: -c.value)
        if self.uses_contacts:
            self.contacts(order)  # one kernel call for all
        kept: list[Candidate] = []
        for cand in order:
            if len(kept) == n:
                break
            if not self.same_as_any(cand, kept):
                kept.append(cand)
        return kept

    def top_plans(
        self,
        chosen: list[Candidate],
        pool: list[Candidate],
        top: int,
        fine: Callable[[list[Candidate]], list[tuple[Candidate, float]]],
    ) -> tuple[list[Candidate], list[tuple[Candidate, float]]]:
        """The ``top`` distinct plans after ``fine`` (the fine maps, the costliest step), which
        runs only on the candidates kept.

        Refined plans that merge (count once after ``fine`` moved them) leave room for the next
        distinct candidates: from ``chosen`` (the refined set), then from ``pool`` (the
        lattice's), and again from the pool's untried ones until ``top`` are kept or the pool
        has no candidate left that differs from the kept ones.

        Returns
        -------
        kept : the distinct plans, best first (at most ``top``).
        finals : every ``(candidate, discretization error)`` that ``fine`` returned.
        """
        finals: list[tuple[Candidate, float]] = []
        tried: set[int] = set()
        for source in (chosen, pool):
            kept = self.suppress([c for c, _ in finals], top)
            if len(kept) == top:
                break
            rest = [c for c in source if not self.same_as_any(c, kept)]
            batch = self.suppress(rest, top - len(kept))
            tried.update(map(id, batch))
            finals += fine(batch)
        kept = self.suppress([c for c, _ in finals], top)
        while len(kept) < top:  # merged again after the fine maps: the pool's next ones
            rest = [c for c in pool if id(c) not in tried and not self.same_as_any(c, kept)]
            batch = self.suppress(rest, top - len(kept))
            if not batch:
                break
            tried.update(map(id, batch))
            finals += fine(batch)
            kept = self.suppress([c for c, _ in finals], top)
        return kept, finals

    @property
    def contact_distance(self) -> float:
        """The contact distance in force (class units; 0 when the contact rule is off)."""
        return float(self.distance if self.uses_contacts else 0.0)
