"""The epsilon-optimal screen of the planner's candidate centers (issue 24).

The exhaustive planner computes every candidate center's map at ``K`` directions and takes
the best value ``P*(c)`` of each. The screen computes every center's map at ``K/2`` (a quarter
of the cells for independent fingers) and only some at ``K``, such that the best value found,
``L = max P*(c)`` over the centers computed at ``K``, satisfies ``L >= max_c P*(c) - epsilon``.

The rule
--------
With ``Q(c)`` a center's best value at ``K/2`` and ``B`` a bound on ``P*(c) - Q(c)``:

1. order the centers by ``Q`` (descending);
2. compute at ``K`` the next batch of centers with ``Q(c) + B >= L + epsilon``, update ``L``
   (and ``B``, below); repeat until no such center is left;
3. every center left has ``P*(c) <= Q(c) + B < L + epsilon``, so no center beats ``L`` by
   ``epsilon`` or more. Centers that tie with ``L`` within ``epsilon`` are not computed.

The bound ``B`` is ``safety * max(s, d)``, ``safety = 2``:

* ``s``, the noise kernel's smoothness: the map is the closure indicator (in [0, 1]) convolved
  with the normal direction noise of standard deviation ``sigma``, so its second derivative
  along any unit direction is at most ``2 phi(1) / sigma**2 = 0.484 / sigma**2`` (``phi`` the
  standard normal density: the mass of the kernel's negative second-derivative lobe). At the
  map's maximum the gradient is zero, and the nearest ``K/2`` grid point is within
  ``sqrt(n) h / 2`` (``h = 4 pi / K``, ``n`` = 2 directions for independent fingers, 1 for the
  jaw), so the ``K/2`` maximum is at most ``s = 0.242 n (h / 2)**2 / sigma**2`` below the
  smooth map's maximum (``s = 0.0030`` at K = 360, 12.8 degrees, independent fingers);
* ``d``, calibrated on the data, as the planner goes: the largest ``P*(c) - Q(c)`` seen at the
  centers computed at ``K`` (it carries the grids' own discretization error, which the
  smoothness term does not).

``B`` only grows, and every center pruned is checked against the final ``B`` (the loop ends
only when no center is left with ``Q(c) + B >= L + epsilon`` at the last ``B``). The guarantee
holds exactly when ``B`` bounds ``P*(c) - Q(c)``; the benchmark ``bench_epsilon_planner.py``
checks it against the exhaustive search on the MPEG-7 classes. The screen needs closure maps
in [0, 1] and direction noise (``variance > 0``); otherwise, or when ``K/2`` is below the
grid's least resolution, the planner computes every center at ``K``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planargrasp.estimators._grid_args import MIN_RESOLUTION
from planargrasp.estimators.multicenter import CenterMaps, center_maps, default_threads
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.spline import ClosedBSpline

__all__ = [
    "SAFETY",
    "SCREEN_KEYS",
    "Screen",
    "coarse_resolution",
    "screened_maps",
    "smoothness_bound",
]

SAFETY = 2.0  # factor on the coarse-to-fine bound
SCREEN_KEYS = ("screen_resolution", "screen_bound", "centers_at_k", "centers_pruned")  # attrs
_CURVATURE = 2 * math.exp(-0.5) / math.sqrt(2 * math.pi)  # 2 phi(1) = 0.484


@dataclass(frozen=True)
class Screen:
    """What the screen did.

    Attributes
    ----------
    epsilon : the guarantee's slack.
    coarse_resolution : ``K/2``, the screening grid.
    bound : the final coarse-to-fine bound ``B``.
    smoothness : its kernel term ``s`` (before the safety factor).
    observed : the largest ``P*(c) - Q(c)`` seen (``d``).
    refined : (C,) bool, the centers computed at ``K``.
    best : the best value ``L`` at ``K``.
    """

    epsilon: float
    coarse_resolution: int
    bound: float
    smoothness: float
    observed: float
    refined: np.ndarray
    best: float

    def attrs(self) -> dict[str, float | int]:
        """The guarantee as attributes of the result (the "where to grasp" map, a batch plan
        piece): ``optimality`` (epsilon), ``screen_resolution`` (``K/2``), ``screen_bound``
        (``B``), ``centers_at_k`` (refined) and ``centers_pruned`` (left at ``K/2``)."""
        n = int(np.count_nonzero(self.refined))
        return {
            "optimality": float(self.epsilon),
            "screen_resolution": int(self.coarse_resolution),
            "screen_bound": float(self.bound),
            "centers_at_k": n,
            "centers_pruned": int(self.refined.size - n),
        }


def coarse_resolution(k: int, gripper: Gripper) -> int | None:
    """The screening grid ``K/2`` (even for the parallel jaw), None if below the least one."""
    k2 = k // 2
    if gripper.is_parallel:
        k2 -= k2 % 2
    if k2 < MIN_RESOLUTION or k % k2:
        return None
    return k2


def smoothness_bound(k2: int, gripper: Gripper) -> float:
    """The kernel term ``s`` of the bound: ``0.242 n (h / 2)**2 / sigma**2``, ``h = 2 pi / k2``.

    Returns
    -------
    float
        ``inf`` without direction noise.
    """
    if gripper.variance <= 0:
        return math.inf
    n = 1 if gripper.is_parallel else 2
    half = 0.5 * (2 * math.pi / k2)
    return 0.5 * _CURVATURE * n * half**2 / gripper.variance


def screened_maps(
    splines: list[ClosedBSpline],
    weights: np.ndarray,
    centers: np.ndarray,
    *,
    epsilon: float,
    resolution: int,
    mu: float,
    gripper: Gripper,
    peaks: int,
    threads: int | None,
    length_scale: np.ndarray | None,
) -> tuple[CenterMaps, Screen] | None:
    """`center_maps` at ``K`` where it can matter, ``K/2`` elsewhere (the module's rule).

    Parameters
    ----------
    splines, weights, centers, resolution, mu, gripper, peaks, threads, length_scale
        As `planargrasp.estimators.multicenter.center_maps` (closure at ``mu``).
    epsilon : float
        The guarantee's slack (> 0).

    Returns
    -------
    (CenterMaps, Screen) or None
        The maps' summaries: the centers computed at ``K`` with their ``K`` values and peaks,
        the others with their ``K/2`` ones, every peak value of those capped strictly below
        ``L`` (the top candidate is a ``K`` one); None where the screen does not apply
        (the caller then computes every center at ``K``).
    """
    k = int(resolution)
    k2 = coarse_resolution(k, gripper)
    smooth = smoothness_bound(k2, gripper) if k2 is not None else math.inf
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    if not math.isfinite(smooth) or len(c) < 2:
        return None
    kw = dict(mu=mu, gripper=gripper, peaks=peaks, threads=threads, length_scale=length_scale)
    coarse = center_maps(splines, weights, c, resolution=k2, **kw)
    best = coarse.best.copy()
    peak_value, peak_theta = coarse.peak_value.copy(), coarse.peak_theta.copy()
    refined = np.zeros(len(c), dtype=bool)
    order = np.argsort(-coarse.best, kind="stable")
    batch = 2 * (threads or default_threads())
    top, observed = -math.inf, 0.0
    bound = SAFETY * smooth
    while True:
        todo = [i for i in order if not refined[i] and coarse.best[i] + bound >= top + epsilon]
        if not todo:
            break
        idx = np.array(todo[:batch])
        fine = center_maps(splines, weights, c[idx], resolution=k, **kw)
        best[idx], peak_value[idx], peak_theta[idx] = fine.best, fine.peak_value, fine.peak_theta
        refined[idx] = True
        top = max(top, float(fine.best.max()))
        observed = max(observed, float(np.max(fine.best - coarse.best[idx])))
        bound = SAFETY * max(smooth, observed)
    below = np.nextafter(top, -math.inf)
    peak_value[~refined] = np.minimum(peak_value[~refined], below)
    maps = CenterMaps(
        centers=c,
        best=best,
        peak_value=peak_value,
        peak_theta=peak_theta,
        resolution=k,
        gripper=gripper.kind,
        maps=None,
    )
    return maps, Screen(epsilon, k2, bound, smooth, observed, refined, top)
