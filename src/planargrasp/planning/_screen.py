"""The epsilon-optimal screen of the planner's candidate centers (issue 24).

The exhaustive planner computes every candidate center's map at ``K`` directions and takes
the best value ``P*(c)`` of each (the largest of the map at the ``K`` grid points). The screen
computes every center's cell averages at ``K/F`` (``1 / F**2`` of the cells for independent
fingers; the factor ``F`` per ``K`` below, 2 at K = 180, 4 at K = 360, then ``K/2`` for the
survivors, "Levels") and only some centers at ``K``, such that the best value found, ``L =
max P*(c)`` over the centers computed at ``K``, satisfies ``L >= max_c P*(c) - epsilon``.

The screening value
-------------------
``Q'(c)`` is the largest value of the ``K/F`` map evaluated at the ``K`` grid points
(`planargrasp.estimators._smoothing.smooth_upsampled`: the ``K/F`` cell averages convolved
with the noise at the ``F`` phases of the ``K`` points per axis; at phase 0 it is the ``K/F``
map itself). ``P*(c)`` and ``Q'(c)`` are maxima over the same points, so the grid offset (the
``K/F`` grid missing the peak, which a maximum over the ``K/F`` points alone pays) is gone;
what is left is that the ``K/F`` cells average over ``F`` times the width.

The rule
--------
With ``B`` a bound on ``P*(c) - Q'(c)``:

1. order the centers by ``Q'`` (descending);
2. compute at ``K`` the next batch of centers with ``min(Q'(c) + B, 1) >= L + epsilon``,
   update ``L`` (and ``B``, below); repeat until no such center is left;
3. every center left has ``P*(c) <= min(Q'(c) + B, 1) < L + epsilon`` (a probability is at
   most 1, so once ``L > 1 - epsilon`` no center is left), so no center beats ``L`` by
   ``epsilon`` or more. Centers that tie with ``L`` within ``epsilon`` are not computed.

The bound ``B`` is ``safety * max(s, d)``, ``safety = 2``:

* ``s``, the cells' term (`cell_term`). A map of cell averages on cells of width ``H``,
  evaluated at a point ``x``, is ``sum_M D_M G(x - cell M)`` (``D_M`` the indicator's average
  over cell ``M``, ``G`` the kernel's mass): the indicator ``I`` at ``z = c_M + u`` (``c_M``
  the cell's center, ``|u| <= H / 2``) meets the kernel averaged over the cell, ``g(x - c_M) +
  (H**2 / 24) g''(x - c_M)``, instead of ``g(x - c_M - u)``. Expanding both in ``u`` and ``I``
  in ``u`` within the cell, the zeroth order cancels (``E u**2 = H**2 / 12``), and the first
  order of ``I`` meets the first of the kernel: the map is the smooth map ``P = I * g`` plus
  ``(H**2 / 12) I' * g' = (H**2 / 12) P''``, to second order, per axis (the 2-D cells are
  products: ``(H**2 / 12) Lap P``). For an indicator ``I'`` is its edges, so this is the
  average over where the edges fall in their cells (one edge at offset ``t`` contributes
  between 0 and twice it: ``s`` also bounds that spread while the edges near the maximum are
  few, two per axis). The ``K`` map has ``H = h = 2 pi / K``, the ``K/F`` one ``H = F h``, so
  ``P*(c) - Q'(c)`` is about ``-((F**2 - 1) h**2 / 12) Lap P`` at the maximum, where the
  Laplacian is negative (``F = 2``: ``-(h**2 / 4) Lap P``). The indicator is in [0, 1], so
  ``-Lap P`` is at most the mass of the kernel Laplacian's negative lobe: ``2 / e / sigma**2``
  for the 2-D normal (independent fingers; the lobe ``r < sqrt(2) sigma``), ``2 phi(1) /
  sigma**2`` in 1-D (the parallel jaw; ``phi`` the standard normal density). So ``s = ((F**2
  - 1) h**2 / 12) lambda / sigma**2``; for independent fingers of 12.8 degrees of noise
  (0.66 times that for the jaw): 0.0045 at K = 180 (``F = 2``), 0.0011 at K = 360 with ``F =
  2``, 0.0056 with ``F = 4`` (the jaw 0.0030, 0.0007, 0.0037). The old screen's term for the
  grid offset (``0.242 n (h / 2)**2 / sigma**2`` at ``K/2``, ``n`` axes) was twice ``s`` for
  the jaw and 2.6 times for independent fingers at ``F = 2``;
* ``d``, calibrated on the data, as the planner goes: the largest ``P*(c) - Q'(c)`` seen at
  the centers computed at ``K`` (it carries the two grids' own quadrature differences, which
  the cells' term does not: they reach a few 1e-3 at centers far below the top, 1e-3 near it).

``B`` only grows, and every center pruned is checked against the final ``B`` (the loop ends
only when no center is left with ``min(Q'(c) + B, 1) >= L + epsilon`` at the last ``B``). The
guarantee holds exactly when ``B`` bounds ``P*(c) - Q'(c)``; the benchmark
``bench_epsilon_planner.py`` checks it against the exhaustive search on the MPEG-7 classes
(``benchmarks/README.md``, "Upsampled screen" and "Coarser screen"). A rigorous bound from
the cell averages alone (the ``K`` cells of one ``K/2`` cell differ from its average by at
most ``n D (1 - D)`` in all, ``n`` = 4 or 2) was measured too (bottle, K = 180): 5 to 7 times
the differences seen at the maxima, and the two grids' quadrature differences exceeded it by
up to 0.004 at some grid points, so it replaces neither term.

The factor
----------
`screen_factor`: ``F = 2`` where ``K/2`` is a screening grid (``K`` even, ``K/2`` at least the
grid's least resolution, ``K/2`` even for the jaw): the screen checked on the 60 MPEG-7
classes at K = 180, cells 4 degrees wide. A larger ``F`` is taken, the largest one, where
``K/F`` is a screening grid (``F`` divides ``K``, ``K/F`` at least the least resolution and
even for the jaw) and the cells' term without its gripper constant, ``(F**2 - 1) h**2 / (12
sigma**2)``, is at most ``CELLS_CAP = (1 / 12) (4 / 12.8)**2``, the ``H**2 / (12 sigma**2)``
of cells ``H = sigma / 3.2`` wide (4 degrees at 12.8 degrees of noise): 4/3 of the K = 180,
``F = 2`` screen's. At the default noise that is the coarse grid ``K/F >= 90``: ``F = 4`` at
K = 360 (``s`` 1.25 times the K = 180 one; its guarantee measured on its own,
``benchmarks/README.md``), 3 at K = 270 (where the jaw has no ``K/2`` screen), 8 at K = 720, 2
at K = 180 and below; smaller noise keeps ``F = 2`` (at 6.4 degrees up to K = 360). The
screen needs closure maps in [0, 1] and direction noise (``variance > 0``); otherwise, or where
no factor applies, the planner computes every center at ``K``.

Levels
------
Where ``F > 2`` (`screen_levels`: ``(4, 2)`` at K = 360) the centers that pass the ``K/F`` test
are screened at ``K/2`` too before any is computed at ``K`` (its cells cost a quarter of the
``K`` ones for independent fingers, and its bound is tighter): a center is computed at ``K``
only when it passes the test of every level computed for it, each level with its own bound
``B_j = safety * max(s_j, d_j)`` (``s_j`` its cells' term, ``d_j`` its largest ``P*(c) -
Q'_j(c)`` seen at the centers computed at ``K``). A center left out has ``P*(c) <= min(Q'_j(c)
+ B_j, 1) < L + epsilon`` at some level ``j``, so the guarantee is that of each level's bound.
The first batch (before ``L`` is known) goes to ``K`` by its ``K/F`` order, with its ``K/2``
maps computed too (they calibrate ``d_2``); after that, the ``K/2`` maps of the centers that
pass the ``K/F`` test, then the ``K`` maps of the next batch that passes both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planargrasp.estimators._grid_args import MIN_RESOLUTION
from planargrasp.estimators.multicenter import (
    CenterMaps,
    center_maps,
    default_threads,
    upsampled_maps,
)
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.spline import ClosedBSpline

__all__ = [
    "SAFETY",
    "SCREEN_KEYS",
    "Screen",
    "cell_term",
    "coarse_resolution",
    "screen_factor",
    "screen_levels",
    "screened_maps",
]

SAFETY = 2.0  # factor on the coarse-to-fine bound
SCREEN_KEYS = ("screen_resolution", "screen_bound", "centers_at_k", "centers_pruned")  # attrs
_LOBE_1D = 2 * math.exp(-0.5) / math.sqrt(2 * math.pi)  # 2 phi(1) = 0.484
_LOBE_2D = 2 * math.exp(-1.0)  # 2 / e = 0.736
CELLS_CAP = (4 / 12.8) ** 2 / 12  # a factor F > 2 keeps (F**2 - 1) h**2 / (12 sigma**2) below


@dataclass(frozen=True)
class Screen:
    """What the screen did.

    Attributes
    ----------
    epsilon : the guarantee's slack.
    coarse_resolution : ``K/F``, the screening grid.
    bound : the final coarse-to-fine bound ``B``.
    cells : its cells' term ``s`` (before the safety factor; `cell_term`).
    observed : the largest ``P*(c) - Q'(c)`` seen (``d``).
    refined : (C,) bool, the centers computed at ``K``.
    best : the best value ``L`` at ``K``.
    levels : the factors ``F``, coarse to fine (`screen_levels`; the first one is
        ``coarse_resolution``'s and ``bound``'s).
    bounds : each level's final bound.
    at_level : the centers computed at each level.
    """

    epsilon: float
    coarse_resolution: int
    bound: float
    cells: float
    observed: float
    refined: np.ndarray
    best: float
    levels: tuple[int, ...] = (2,)
    bounds: tuple[float, ...] = ()
    at_level: tuple[int, ...] = ()

    def attrs(self) -> dict[str, float | int]:
        """The guarantee as attributes of the result (the "where to grasp" map, a batch plan
        piece): ``optimality`` (epsilon), ``screen_resolution`` (``K/F``), ``screen_bound``
        (``B``), ``centers_at_k`` (refined) and ``centers_pruned`` (left at ``K/F``)."""
        n = int(np.count_nonzero(self.refined))
        return {
            "optimality": float(self.epsilon),
            "screen_resolution": int(self.coarse_resolution),
            "screen_bound": float(self.bound),
            "centers_at_k": n,
            "centers_pruned": int(self.refined.size - n),
        }


def _applies(k: int, f: int, gripper: Gripper) -> bool:
    """Whether ``K/F`` is a screening grid: ``F`` divides ``K``, ``K/F`` at least the least
    resolution, and even for the parallel jaw."""
    kc = k // f
    return k % f == 0 and kc >= MIN_RESOLUTION and not (gripper.is_parallel and kc % 2)


def screen_factor(k: int, gripper: Gripper) -> int | None:
    """The screen's factor ``F`` at ``K`` (the module's docstring, "The factor").

    Parameters
    ----------
    k : int
        The fine grid ``K``.
    gripper : Gripper
        Its kind (the jaw needs ``K/F`` even) and direction noise.

    Returns
    -------
    int or None
        The largest ``F > 2`` with ``K/F`` a screening grid and ``(F**2 - 1) h**2 / (12
        sigma**2) <= CELLS_CAP`` (``h = 2 pi / K``); else 2 where ``K/2`` is one; None where
        no factor applies.
    """
    k = int(k)
    best = 2 if _applies(k, 2, gripper) else None
    if gripper.variance <= 0:
        return best
    h2 = (2 * math.pi / k) ** 2 / gripper.variance
    for f in range(3, k // MIN_RESOLUTION + 1):
        if (f * f - 1) * h2 / 12 > CELLS_CAP:
            break  # it grows with F
        if _applies(k, f, gripper):
            best = f
    return best


def coarse_resolution(k: int, gripper: Gripper) -> int | None:
    """The screening grid ``K/F`` (`screen_factor`), None where there is none."""
    f = screen_factor(k, gripper)
    return None if f is None else int(k) // f


def cell_term(k: int, gripper: Gripper, *, factor: int = 2) -> float:
    """The cells' term ``s`` of the bound: ``((F**2 - 1) h**2 / 12) lambda / sigma**2``, ``h =
    2 pi / k`` (``F = 2``: ``(h**2 / 4) lambda / sigma**2``).

    ``lambda = 2 / e`` for independent fingers (the 2-D normal's Laplacian), ``2 phi(1)`` for
    the parallel jaw (the module's docstring).

    Parameters
    ----------
    k : int
        The fine grid ``K``.
    gripper : Gripper
        Its direction noise.
    factor : int
        ``F``: the screen's cells are at ``K/F``.

    Returns
    -------
    float
        ``inf`` without direction noise.
    """
    if gripper.variance <= 0:
        return math.inf
    lobe = _LOBE_1D if gripper.is_parallel else _LOBE_2D
    h = 2 * math.pi / k
    return (factor * factor - 1) / 12 * h**2 * lobe / gripper.variance  # F = 2: 0.25 exactly


def screen_levels(k: int, gripper: Gripper) -> tuple[int, ...] | None:
    """The screen's factors, coarse to fine: ``(F,)`` (`screen_factor`), and ``(F, 2)`` where
    ``F > 2`` and ``K/2`` is a screening grid too (the module's docstring, "Levels"); None
    where no factor applies."""
    f = screen_factor(k, gripper)
    if f is None:
        return None
    return (f, 2) if f > 2 and _applies(int(k), 2, gripper) else (f,)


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
    levels: tuple[int, ...] | None = None,
) -> tuple[CenterMaps, Screen] | None:
    """`center_maps` at ``K`` where it can matter, ``K/F`` elsewhere (the module's rule).

    Parameters
    ----------
    splines, weights, centers, resolution, mu, gripper, peaks, threads, length_scale
        As `planargrasp.estimators.multicenter.center_maps` (closure at ``mu``).
    epsilon : float
        The guarantee's slack (> 0).
    levels : tuple of int, optional
        The factors ``F``, coarse to fine (decreasing; default `screen_levels`; others for the
        benchmarks and tests: each must divide ``K``, with ``K/F`` at least the least
        resolution and even for the jaw).

    Returns
    -------
    (CenterMaps, Screen) or None
        The maps' summaries: the centers computed at ``K`` with their ``K`` values and peaks
        (those of `center_maps` bit for bit), the others with those of their finest ``K/F``
        cells computed on the ``K`` grid (`upsampled_maps`), every peak value of those capped
        strictly below ``L`` (the top candidate is a ``K`` one); None where the screen does
        not apply (the caller then computes every center at ``K``).
    """
    k = int(resolution)
    fs = screen_levels(k, gripper) if levels is None else tuple(int(f) for f in levels)
    if fs is not None and (
        not fs
        or any(f < 2 or not _applies(k, f, gripper) for f in fs)
        or any(a <= b for a, b in zip(fs, fs[1:], strict=False))
    ):
        raise ValueError(f"no screen at K = {k} with the factors {fs}")
    cells = [cell_term(k, gripper, factor=f) for f in fs] if fs is not None else [math.inf]
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    if not math.isfinite(cells[0]) or len(c) < 2:
        return None
    kw = dict(mu=mu, gripper=gripper, peaks=peaks, threads=threads, length_scale=length_scale)
    coarse = upsampled_maps(splines, weights, c, resolution=k, factor=fs[0], **kw)
    best = coarse.best.copy()
    peak_value, peak_theta = coarse.peak_value.copy(), coarse.peak_theta.copy()
    # Per level: each center's Q' (NaN where not computed), the observed d and the bound B.
    value = [coarse.best] + [np.full(len(c), np.nan) for _ in fs[1:]]
    observed = [0.0] * len(fs)
    bound = [SAFETY * s for s in cells]
    refined = np.zeros(len(c), dtype=bool)
    order = np.argsort(-coarse.best, kind="stable")
    batch = 2 * (threads or default_threads())
    top = -math.inf

    def level(j: int, idx: list[int]) -> None:
        """Level ``j``'s maps at the centers ``idx`` (their peaks replace the coarser ones)."""
        if idx:
            at = np.array(idx)
            m = upsampled_maps(splines, weights, c[at], resolution=k, factor=fs[j], **kw)
            value[j][at], peak_value[at], peak_theta[at] = m.best, m.peak_value, m.peak_theta

    def passes(i: int, j: int) -> bool:  # not computed (NaN): passes, to be computed
        v = value[j][i]
        return not v == v or min(v + bound[j], 1.0) >= top + epsilon

    while True:
        todo = [i for i in order if not refined[i] and passes(i, 0)]
        if todo and math.isfinite(top):
            for j in range(1, len(fs)):  # the finer levels of the survivors, coarse to fine
                level(j, [i for i in todo if np.isnan(value[j][i])])
                todo = [i for i in todo if passes(i, j)]
        else:  # the first batch (L unknown yet) goes to K: its finer levels only calibrate d
            for j in range(1, len(fs)):
                level(j, todo[:batch])
        if not todo:
            break
        idx = np.array(todo[:batch])
        fine = center_maps(splines, weights, c[idx], resolution=k, **kw)
        best[idx], peak_value[idx], peak_theta[idx] = fine.best, fine.peak_value, fine.peak_theta
        refined[idx] = True
        top = max(top, float(fine.best.max()))
        for j in range(len(fs)):
            observed[j] = max(observed[j], float(np.max(fine.best - value[j][idx])))
            bound[j] = SAFETY * max(cells[j], observed[j])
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
    at_level = tuple(int(np.count_nonzero(~np.isnan(v))) for v in value)
    screen = Screen(
        epsilon,
        k // fs[0],
        bound[0],
        cells[0],
        observed[0],
        refined,
        top,
        fs,
        tuple(bound),
        at_level,
    )
    return maps, screen
