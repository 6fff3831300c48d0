"""The planner's pose-robust values: each candidate plan's probability under pose noise.

With a `PoseNoise` the planner ranks by ``P_pose`` (`planargrasp.estimators._pose_quadrature`):
for each candidate the maps at the executed centers of the pose quadrature (``PLAN_ORDERS``
Gauss-Hermite nodes) are computed at once on the planner's threads
(`planargrasp.estimators.multicenter.center_maps`), averaged with the directions turned, and the
local maximum of that average nearest the candidate's directions (within the suppression
radius) is the candidate's value and directions.

Why extra centers and not the lattice's maps: a quadrature node lies at ``~1.7 sigma`` from the
candidate, and the lattice spacing (hundreds of centers over the object: several pixels) is
far coarser than the default ``sigma`` (1 px), so interpolating the lattice's maps would
measure the lattice, not the noise; only the node at the candidate itself is a lattice center.
The lattice is fine enough once its spacing is below the nodes' spacing (``sigma``), which
the planner's default lattice never is for the default noise.

The search stops where it cannot gain (``SEARCH_TOLERANCE``, 1e-3, of the metric's largest
value ``upper``: 1 for a probability, `PlanMetric.upper`):

* **ranking** (`robust_ranking`): the lattice's candidates are evaluated best plain value
  first; once the ``top + 2`` the planner keeps are distinct and each within the tolerance of
  ``upper``, the others (up to ``max(3 top, 12)`` in all) are not evaluated, since none can
  beat them by more;
* **refinement** (`robust_refine`, `robust_search`): a candidate within the tolerance of
  ``upper`` is neither refined nor moved by the compass search, since no move can raise it
  by more.

The guarantee, for the returned top plan against the full search's (tolerance 0): its value
is at most the full search's (the full search evaluates a superset and only accepts moves
that raise a value) and at least the full search's minus ``SEARCH_TOLERANCE``; a plan left
unsearched is within the tolerance of ``upper`` (every returned plan, where the ranking
stopped early). Candidates that are
not cut are evaluated and searched as before, bit for bit, and the "where to grasp" values
are untouched. For the default 1 px noise on the MPEG-7 bottles (independent fingers) the
chosen plans all have ``P_pose > 0.999``: the ranking evaluates 8 candidates instead of 15
and the search none (``tests/test_plan_speed.py``; the node maps saved in
``benchmarks/bench_plan_warm.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planargrasp.estimators._pose_quadrature import combine, pose_nodes
from planargrasp.estimators.multicenter import _peaks, center_maps
from planargrasp.planning._candidates import Candidate, _nearest_peak
from planargrasp.uncertainty.pose import PoseNoise

__all__ = [
    "PLAN_ORDERS",
    "SEARCH_TOLERANCE",
    "NodeMaps",
    "robust_candidates",
    "robust_ranking",
    "robust_refine",
    "robust_search",
]

PLAN_ORDERS = (3, 3)  # Gauss-Hermite nodes per translation axis and of the rotation
_PEAKS = 8
_MOVES = 3  # steps of the robust compass search
SEARCH_TOLERANCE = 1e-3  # a candidate this close to the largest value is not searched


def _key(c: np.ndarray) -> tuple[float, float]:
    return (round(float(c[0]), 12), round(float(c[1]), 12))


class NodeMaps:
    """The plain maps at quadrature nodes, each computed once per planner call: candidates,
    their refinements and the compass search's probes share most of their nodes."""

    def __init__(
        self, splines, weights, *, resolution, mu, gripper, threads, metric, length_scale=None
    ) -> None:
        self._args = (splines, weights)
        self._kw = dict(
            resolution=resolution,
            mu=mu,
            gripper=gripper,
            peaks=0,
            keep_maps=True,
            threads=threads,
            metric=metric,
            length_scale=length_scale,
        )
        self._maps: dict[tuple[float, float], np.ndarray] = {}
        self._known: dict[bytes, np.ndarray] = {}  # by the centers' bits (-0.0 is not 0.0)
        self.reused = 0  # nodes whose map came from `known`

    @property
    def resolution(self) -> int:
        """Directions ``K`` of the maps."""
        return int(self._kw["resolution"])

    def __len__(self) -> int:
        return len(self._maps)

    def known(self, centers: np.ndarray, maps: np.ndarray) -> None:
        """Maps already computed with the same settings (the lattice's): ``centers`` (C, 2),
        ``maps`` (C, K) or (C, K, K).

        A node first seen at exactly one of these centers (the same bits: a ranked
        candidate's own center is its middle node) takes its map instead of computing it
        again; it is the same map bit for bit (a center's map depends on that center only,
        not on the other centers of a call, nor on the peaks asked for). Nodes elsewhere are
        computed as before, so the values are those without `known`.
        """
        for c, m in zip(np.asarray(centers, np.float64), maps, strict=True):
            self._known.setdefault(c.tobytes(), m)

    def fill(self, centers: np.ndarray) -> None:
        """Compute the maps at the centers not seen yet (one multi-center call)."""
        wanted = {}
        for c in centers:
            key = _key(c)
            if key in self._maps or key in wanted:
                continue
            m = self._known.get(np.asarray(c, np.float64).tobytes()) if self._known else None
            if m is None:
                wanted[key] = c
            else:
                self._maps[key] = m
                self.reused += 1
        if wanted:
            maps = center_maps(*self._args, np.array(list(wanted.values())), **self._kw).maps
            self._maps.update(zip(wanted, maps, strict=True))

    def get(self, centers: np.ndarray) -> np.ndarray:
        """The maps at ``centers`` (N, ...), computing the missing ones."""
        self.fill(centers)
        return np.stack([self._maps[_key(c)] for c in centers])


def _robust(
    cache: NodeMaps, pose: PoseNoise, center: np.ndarray, theta, parallel, k, radius
) -> Candidate:
    """The robust value at ``center``: the local maximum of the pose-averaged map nearest
    ``theta`` within ``radius`` (else the value at ``theta``)."""
    nodes, shifts, w, diagonal = pose_nodes(pose, center, orders=PLAN_ORDERS)
    p = combine(cache.get(nodes), shifts, w, diagonal)
    values, cells = _peaks(p, _PEAKS)
    v, th = _nearest_peak(values, cells * (2 * np.pi / k), np.asarray(theta), parallel, radius)
    if not np.isfinite(v):  # no local maximum near: the value at its directions
        i, j = np.round(np.asarray(theta) * k / (2 * np.pi)).astype(int)
        v = float(p[i % k] if parallel else p[i % k, j % k])
        th = np.asarray(theta)
    return Candidate(float(v), np.asarray(center, float), np.asarray(th))


def robust_candidates(
    candidates: list[Candidate], pose: PoseNoise, cache: NodeMaps, *, parallel: bool, radius: float
) -> list[Candidate]:
    """The candidates with their pose-robust values and directions (same order).

    ``pose`` is in class units; ``radius`` the direction distance within which the robust
    map's local maximum is taken (the candidate's own directions when none is there).
    """
    rules = [pose_nodes(pose, np.asarray(c.center), orders=PLAN_ORDERS)[0] for c in candidates]
    if rules:
        cache.fill(np.concatenate(rules))
    k = cache.resolution
    return [_robust(cache, pose, c.center, c.theta, parallel, k, radius) for c in candidates]


def robust_ranking(
    candidates: list[Candidate],
    pose: PoseNoise,
    cache: NodeMaps,
    *,
    keep: int,
    suppress: Callable[[list[Candidate], int], list[Candidate]],
    parallel: bool,
    radius: float,
    upper: float = 1.0,
    tolerance: float | None = None,
) -> list[Candidate]:
    """The pose-robust values of the planner's ranked candidates, best plain value first.

    ``candidates`` are the lattice's distinct candidates, best first; the planner then keeps
    the ``keep`` best by robust value (``suppress(pool, keep)``, its suppression). The first
    ``keep`` are evaluated, then as many more as the suppression merged away, until
    ``suppress`` keeps ``keep`` of them, each within ``tolerance`` (default
    `SEARCH_TOLERANCE`) of ``upper``: the others are then not evaluated, since none can
    exceed ``upper``, so the kept plans are within ``tolerance`` of any the others could give,
    and the robust search leaves them as they are (module docstring). Once a kept one is
    farther from ``upper``, all are evaluated (`robust_candidates`, bit for bit).

    Returns
    -------
    list of Candidate
        The evaluated candidates with their robust values, in the order of ``candidates``.
    """
    tol = SEARCH_TOLERANCE if tolerance is None else tolerance
    kw = dict(parallel=parallel, radius=radius)
    n = min(keep, len(candidates))
    done = robust_candidates(candidates[:n], pose, cache, **kw)
    while n < len(candidates):
        kept = suppress(done, keep)
        if any(_open(c, upper, tol) for c in kept):
            break  # one of them could be beaten by more than the tolerance: rank them all
        if len(kept) == keep:
            return done
        more = candidates[n : n + keep - len(kept)]  # as many as merged away
        done += robust_candidates(more, pose, cache, **kw)
        n += len(more)
    return done + robust_candidates(candidates[n:], pose, cache, **kw)


def _open(c: Candidate, upper: float, tolerance: float) -> bool:
    """Whether a move could still raise the candidate's value by more than ``tolerance``."""
    return c.value < upper - tolerance


def robust_refine(
    candidates: list[Candidate],
    pose: PoseNoise,
    cache: NodeMaps,
    *,
    propose: Callable[[list[Candidate]], list[Candidate]],
    parallel: bool,
    radius: float,
    upper: float = 1.0,
    tolerance: float | None = None,
) -> list[Candidate]:
    """The pose-robust refinement of the chosen candidates (robust values, same order).

    ``propose`` (the plain refinement, `planargrasp.planning._candidates.refine`) moves each
    open candidate on the plain maps; a move is kept when its robust value is higher (a move
    toward a cliff raises the plain value, not the robust one); then `robust_search`.
    Candidates within ``tolerance`` (default `SEARCH_TOLERANCE`) of ``upper``, the metric's
    largest value, are kept as they are (module docstring).
    """
    tol = SEARCH_TOLERANCE if tolerance is None else tolerance
    current = list(candidates)
    todo = [q for q, c in enumerate(current) if _open(c, upper, tol)]
    if todo:
        moved = propose([current[q] for q in todo])
        again = robust_candidates(moved, pose, cache, parallel=parallel, radius=radius)
        for q, m in zip(todo, again, strict=True):
            if m.value > current[q].value:
                current[q] = m
    return robust_search(
        current, pose, cache, parallel=parallel, radius=radius, upper=upper, tolerance=tol
    )


def robust_search(
    candidates: list[Candidate],
    pose: PoseNoise,
    cache: NodeMaps,
    *,
    parallel: bool,
    radius: float,
    moves: int = _MOVES,
    upper: float = 1.0,
    tolerance: float | None = None,
) -> list[Candidate]:
    """A compass search of each candidate's center on the pose-robust value.

    The steps are the translation rule's node spacing along the covariance's axes
    (``sqrt(3) sigma_a`` for the 3-point rule), so a probe's nodes are mostly its neighbour's
    (``cache``): each move costs about 3 new maps per probe. Up to ``moves`` moves per
    candidate, each to the best of the probes when it is higher; a candidate within
    ``tolerance`` (default `SEARCH_TOLERANCE`) of ``upper`` stops (module docstring). The
    candidates carry their robust values (`robust_candidates`).
    """
    tol = SEARCH_TOLERANCE if tolerance is None else tolerance
    lam, vec = np.linalg.eigh(pose.covariance)
    steps = [vec[:, a] * np.sqrt(3 * lam[a]) for a in range(2) if lam[a] > 0]
    if not steps or moves < 1:
        return list(candidates)
    probes = np.concatenate([np.stack(steps), -np.stack(steps)])
    k = cache.resolution
    current = list(candidates)
    active = [q for q, c in enumerate(current) if _open(c, upper, tol)]
    for _ in range(moves):
        if not active:
            break
        asks = [(q, current[q].center + d) for q in active for d in probes]
        cache.fill(np.concatenate([pose_nodes(pose, c, orders=PLAN_ORDERS)[0] for _, c in asks]))
        best = {q: current[q] for q in active}
        for q, c in asks:
            cand = _robust(cache, pose, c, current[q].theta, parallel, k, radius)
            if cand.value > best[q].value:
                best[q] = cand
        active = [q for q in active if best[q] is not current[q]]
        for q in active:
            current[q] = best[q]
        active = [q for q in active if _open(current[q], upper, tol)]
    return current
