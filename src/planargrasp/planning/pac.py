"""PAC search for the best plan under a continuous shape model (successive elimination).

Under a continuous model (affine shape space, matching errors, PCA) the probability of a plan is
the mean over shapes of the per-shape probability ``X(q) = P(FC | plan, q)``, which the exact
grid gives, for one drawn shape, at every direction of a center at once. Draws on one shape are
correlated (they share it), so the i.i.d. unit is the shape: ``X_1, X_2, ...`` of independent
shape draws, values in [0, 1].

Arms are the (center, direction-cell) pairs, ``N = C K**2`` (``C K`` for the parallel jaw).
After ``n`` shapes at a center, every arm of it has the Chernoff bounds in Kullback-Leibler
form, valid for any variable in [0, 1]:
``{q : n kl(mean, q) <= L(n)}``, ``L(n) = log(pi**2 N n**2 / (3 delta))``, which hold for all
arms and all ``n`` at once with probability at least ``1 - delta`` (union bound, ``sum 1/n**2 =
pi**2 / 6``, two sides). The bounds grow with the mean, so a center's upper bound is that of
its largest mean, ``UCB_c``, and its best plan's lower bound is ``LCB_c``. Each round draws
``batch`` shapes for the active centers; a center with ``UCB_c < max LCB`` is dropped; the search
stops when the empirical best center ``b`` has ``LCB_b >= UCB_c - epsilon`` for every active
``c`` (itself included). Then, with probability at least ``1 - delta``, the returned plan is
within ``epsilon`` of every candidate plan.

Uniform allocation to the same ``(epsilon, delta)`` with the same bounds spends ``n*`` shapes at
every center, ``n*`` the round at which the search stopped (it cannot stop earlier: the
stopping rule reads the same bounds of the same centers); `PlanResult` reports both counts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.estimators.multicenter import center_maps
from planargrasp.planning._candidates import Candidate, suppress
from planargrasp.planning.lattice import class_lattice
from planargrasp.uncertainty.noise import ExecutionNoise
from planargrasp.uncertainty.shapes import ShapeDistribution

__all__ = ["kl_bounds", "pac_plans"]

_PILOT = 20  # shapes drawn to place the lattice
_CONTACT_SHAPES = 20  # drawn shapes whose contacts a PAC plan reports
_MC_SHAPES = 200  # fresh shapes of the Monte Carlo re-estimate


def _kl(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-15, 1 - 1e-15)
    q = np.clip(q, 1e-15, 1 - 1e-15)
    return p * np.log(p / q) + (1 - p) * np.log((1 - p) / (1 - q))


def kl_bounds(mean: ArrayLike, n: int, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper Chernoff-KL bounds ``{q : n kl(mean, q) <= level}`` (bisection).

    Parameters
    ----------
    mean : (...) sample means in [0, 1].
    n : number of samples.
    level : ``log(1 / failure probability)`` of each side.

    Returns
    -------
    lower, upper : (...) arrays
    """
    m = np.asarray(mean, dtype=np.float64)
    lo_a, lo_b = np.zeros_like(m), m.copy()
    up_a, up_b = m.copy(), np.ones_like(m)
    bound = level / n
    for _ in range(50):
        mid = 0.5 * (lo_a + lo_b)
        out = _kl(m, mid) > bound
        lo_a, lo_b = np.where(out, mid, lo_a), np.where(out, lo_b, mid)
        mid = 0.5 * (up_a + up_b)
        out = _kl(m, mid) > bound
        up_a, up_b = np.where(out, up_a, mid), np.where(out, mid, up_b)
    return lo_b, up_a


def pac_plans(
    model: ShapeDistribution,
    *,
    noise: ExecutionNoise,
    mu: float,
    resolution: int,
    top: int,
    centers: ArrayLike | None,
    n_centers: int,
    separation: tuple[float, float],
    confidence: float,
    rng: np.random.Generator,
    epsilon: float,
    delta: float,
    attrs: dict[str, Any],
    mc_samples: int,
    threads: int | None,
    batch: int = 8,
    max_shapes: int = 4096,
    metric: Any = None,
):
    """The PAC search of `plan_grasps` for a continuous model (see the module docstring).

    Parameters
    ----------
    model : ShapeDistribution
        The continuous shape model to sample.
    noise, mu, resolution, top, centers, n_centers, separation, confidence, mc_samples, threads
        As in `planargrasp.planning.planner.plan_grasps`.
    rng : numpy.random.Generator
        Source of the shape draws (SPEC 7).
    epsilon, delta : float
        The returned plan is within ``epsilon`` of the best candidate with probability at
        least ``1 - delta``.
    attrs : dict
        Attributes for the "where to grasp" map.
    batch : int
        Shapes drawn per round.
    max_shapes : int
        Most shapes drawn before the search stops undecided.
    metric : PlanMetric
        The ranked metric (`planargrasp.planning._plan_metrics`): closure at ``mu`` or under a
        friction law, or ``P(epsilon >= epsilon0)``; per-shape values in [0, 1].

    Returns
    -------
    PlanResult
        The plans, ranked, with ``pac_lower`` set and the number of shapes used.
    """
    from planargrasp.planning.planner import PlanResult, _finish, _user_centers
    from planargrasp.planning.where import _where

    for name, value in (("epsilon", epsilon), ("delta", delta)):
        if not (isinstance(value, float | int) and 0 < value < 1):
            raise InputError(f"expected a number in (0, 1), got {value!r}", source=name)
    shape_rng = rng.spawn(1)[0]
    pilot = list(model.sample(_PILOT, rng=shape_rng))
    w_pilot = np.full(len(pilot), 1.0 / len(pilot))
    if centers is None:
        lattice = class_lattice(pilot, w_pilot, n_centers=n_centers)
        cand, spacing = lattice.centers, lattice.spacing
    else:
        lattice, spacing = None, np.nan
        cand = _user_centers(centers, pilot, w_pilot)
    parallel = noise.gripper == "parallel"
    k = resolution
    n_arms = len(cand) * (k if parallel else k * k)
    sums = np.zeros((len(cand), k) if parallel else (len(cand), k, k))
    counts = np.zeros(len(cand), dtype=np.int64)
    active = np.ones(len(cand), dtype=bool)
    drawn: list = []
    used = 0
    best_c = 0
    while True:
        new = list(model.sample(batch, rng=shape_rng))
        drawn.extend(new[: max(0, _CONTACT_SHAPES - len(drawn))])
        idx = np.flatnonzero(active)
        cm = center_maps(new, np.full(batch, 1.0 / batch), cand[idx], resolution=k, mu=mu,
                         noise=noise, peaks=1, per_shape=True, threads=threads,
                         metric=metric.grid)  # fmt: skip
        sums[idx] += cm.maps.sum(axis=1)
        counts[idx] += batch
        used += batch * idx.size
        n = int(counts[idx[0]])  # all active centers have the same count
        level = float(np.log(np.pi**2 * n_arms * n**2 / (3 * delta)))
        best_mean = (sums[idx] / n).reshape(idx.size, -1).max(axis=1)
        lcb, ucb = kl_bounds(best_mean, n, level)
        b = int(np.argmax(best_mean))
        best_c = int(idx[b])
        stop = lcb[b] >= ucb.max() - epsilon
        active[idx[ucb < lcb.max()]] = False
        active[best_c] = True
        if stop or n >= max_shapes:
            break
    n_star = int(counts[best_c])
    pool = []
    for c in np.flatnonzero(counts == n_star):
        mean = sums[c] / n_star
        flat = int(np.argmax(mean))
        if parallel:
            t1 = np.mod(2 * np.pi * flat / k, np.pi)
            theta = np.array([t1, t1 + np.pi])
        else:
            theta = 2 * np.pi * np.array(np.unravel_index(flat, mean.shape)) / k
        pool.append(Candidate(float(mean.reshape(-1)[flat]), cand[c], theta))
    kept = suppress(pool, separation, parallel, top)
    kept.sort(key=lambda c: (c.center is not cand[best_c], -c.value))  # the PAC plan first
    lcbs = kl_bounds(np.array([c.value for c in kept]), n_star, level)[0]
    plans = _finish(
        kept, [np.nan] * len(kept), model, drawn, None, None, mu=mu, noise=noise,
        mc_samples=mc_samples, confidence=confidence, rng=rng, n_shapes=_MC_SHAPES,
        pac_lower=lcbs, metric=metric,
    )  # fmt: skip
    # The "where" value of a center: its largest mean over the shapes it was given.
    means = sums.reshape(len(cand), -1).max(axis=1) / np.maximum(counts, 1)
    where = _where(means, cand, lattice, {**attrs, "method": "pac", "note": "mean over the "
                   "shapes each center got before it was eliminated"})  # fmt: skip
    return PlanResult(
        plans=plans, where=where, centers=cand,
        spacing=float(spacing), gripper=noise.gripper, mu=mu, variance=noise.variance,
        resolution=k, confidence=confidence, method="pac", shape_samples=int(used),
        uniform_samples=int(len(cand) * n_star), stopped=bool(stop), metric=metric.attrs,
    )  # fmt: skip
