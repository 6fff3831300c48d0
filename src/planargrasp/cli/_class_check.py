"""Do the images given as one class look like one class? The warning of ``map``, ``best``, ``plan``.

Two rules, documented in ``docs/class-check.md``; the images warn when either does. Both use the
aligned shapes (centroid at 0, principal axis along +x, scaled to ``lambda1 = 1``) and the same
split test (`check_one_class`) with their own limits.

* **Radial profiles.** Each shape is its radial profile ``r(phi)`` (the distance from the
  centroid to the outermost contour point along 180 directions); two shapes are
  ``d = min RMS(r_a(phi) - r_b(phi + k))`` apart, the minimum over every rotation ``k`` and the
  mirror image. Units: ``sqrt(lambda1)``. Limits `RATIO_LIMIT` and `SPREAD_FLOOR`; two images
  are compared with `pair_limits`, which depends on what they look like (below).
* **Outlines and descriptors.** Each shape is resampled to `N_POINTS` points at equal
  arc-length steps; two outlines are the symmetric mean nearest-point (chamfer) distance apart,
  the minimum over the 4 axis flips of one of them. Three scale-free descriptors (elongation
  ``lambda2 / lambda1``, solidity, ``perimeter^2 / (4 pi area)``) differ by ``|log a - log b|``.
  The dissimilarity is the chamfer distance over `CHAMFER_UNIT` plus each descriptor's
  difference over its `DESCRIPTOR_UNITS` (the medians within an MPEG-7 class): its median
  within a class is about 5. Limits ``OUTLINE_*``, derived on 40 MPEG-7 classes by
  ``benchmarks/calibrate_class_check.py`` (1.1 times the largest ratio of a class, the 99th
  percentile of a same-class pair, half the median within-class dissimilarity).
* **The split test.** The images are split in the two groups that are farthest apart for their
  spread (the 2-medoid split: pairs of images as the two medoids, each image to its nearer one).
  The split's *ratio* is the median distance between the groups over the larger of the groups'
  spreads (median distance within a group of at least two images; not less than the spread
  floor). A ratio above the limit warns: one image (a group of one) or a group of them differs
  from the rest far more than the rest differ among themselves. Two images have no spread: they
  warn when they are more than the pair limit apart.
* **The pair limit of two images.** Within an MPEG-7 class, long, solid, simple shapes (keys,
  bottles) differ less in radial profile than round, ragged or articulated ones (trees,
  lizards), so one fixed limit (`PAIR_LIMIT`, 0.71) is loose for the first kind: a key and a
  spoon, both long and simple, came out about 0.68 apart. `pair_limits` scales the limit with
  the two images' geometric-mean descriptors, ``PAIR_LIMIT_SCALE * elongation**0.185 *
  solidity**-0.621 * compactness**0.187`` (`PAIR_LIMIT_POWERS`): a least-squares fit of
  ``log d`` on the log descriptors over the same-class pairs of 40 MPEG-7 classes, moved up to
  its 99th-percentile residual (``benchmarks/calibrate_class_check.py``). It is 0.54 for two
  keys, about 0.46 for a key and a spoon, 0.61 for a key and an apple. The fixed `PAIR_LIMIT`
  remains `check_one_class`'s default.

A warning says "look", its absence proves nothing.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "OUTLINE_PAIR_LIMIT",
    "OUTLINE_RATIO_LIMIT",
    "OUTLINE_SPREAD_FLOOR",
    "PAIR_LIMIT",
    "RATIO_LIMIT",
    "SPREAD_FLOOR",
    "ClassCheck",
    "check_one_class",
    "class_dissimilarities",
    "class_warning",
    "hull_area",
    "hull_areas",
    "outline_distances",
    "pair_limits",
    "profile_distances",
    "radial_profiles",
    "shape_descriptors",
    "shape_dissimilarities",
    "shape_outlines",
    "two_image_warnings",
]

N_POINTS = 64  # outline points at equal arc-length steps
FLIPS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
CHAMFER_UNIT = 0.147  # sqrt(lambda1): median chamfer distance within an MPEG-7 class
DESCRIPTOR_UNITS = np.array([0.154, 0.0566, 0.134])  # median |log ratio| within an MPEG-7 class
DESCRIPTOR_WEIGHTS = np.array([1.0, 1.0, 1.0])  # elongation, solidity, compactness
OUTLINE_RATIO_LIMIT = 8.1  # the same limits for the outline dissimilarity (dimensionless)
OUTLINE_SPREAD_FLOOR = 2.5
OUTLINE_PAIR_LIMIT = 26.0
N_DIRECTIONS = 180
RATIO_LIMIT = 4.5  # a split this much farther apart than its groups' spread warns
SPREAD_FLOOR = 0.1  # sqrt(lambda1): a class spread below this counts as this (near-copies)
PAIR_LIMIT = 0.71  # sqrt(lambda1): two images farther apart warn (fixed; see pair_limits)
PAIR_LIMIT_SCALE = 0.561  # sqrt(lambda1): the pair limit of descriptors (1, 1, 1)
PAIR_LIMIT_POWERS = np.array([0.185, -0.621, 0.187])  # of elongation, solidity, compactness
MAX_SEEDS = 40  # candidate medoids of the split (farthest-point order) for large classes


@dataclass(frozen=True)
class ClassCheck:
    """The verdict of `check_one_class`.

    Attributes
    ----------
    warn : whether the images look like more than one class.
    odd : indices of the smaller group (the images that differ), empty when ``warn`` is False.
    distance : median dissimilarity between the two groups.
    spread : the groups' spread it is compared with (NaN for two images).
    ratio : ``distance / spread`` (NaN for two images).
    """

    warn: bool
    odd: tuple[int, ...]
    distance: float
    spread: float
    ratio: float


def radial_profiles(splines: list) -> NDArray[np.float64]:
    """``(n, 180)`` radial profiles from the origin (the aligned shapes' centroid); 0 for a miss."""
    from planargrasp.grasp.contacts import contacts_from_rays

    phi = 2 * np.pi * np.arange(N_DIRECTIONS) / N_DIRECTIONS
    return np.array(
        [np.nan_to_num(contacts_from_rays(s, np.zeros(2), phi).distance) for s in splines]
    )


def profile_distances(profiles: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, n)`` rotation- and mirror-invariant RMS distances of ``(n, K)`` radial profiles."""
    r = np.asarray(profiles, dtype=float)
    k = r.shape[-1]
    power = np.sum(r * r, axis=-1)
    spectra = np.fft.rfft(r, axis=-1)
    mirrored = np.fft.rfft(r[:, ::-1], axis=-1)
    best = np.full((len(r), len(r)), np.inf)
    for other in (spectra, mirrored):
        # cross[i, j, s] = sum_phi r_i(phi) r_j(phi - s), for every shift s at once
        cross = np.fft.irfft(spectra[:, None] * np.conj(other[None]), n=k, axis=-1).max(axis=-1)
        best = np.minimum(best, power[:, None] + power[None] - 2 * cross)
    d = np.sqrt(np.maximum(best, 0.0) / k)
    np.fill_diagonal(d, 0.0)
    return np.minimum(d, d.T)


def shape_outlines(splines: list, *, n_points: int = N_POINTS) -> NDArray[np.float64]:
    """``(n, n_points, 2)`` points at equal arc-length steps along each (aligned) spline."""
    out = np.empty((len(splines), n_points, 2))
    for k, spline in enumerate(splines):
        p = spline.sample(16 * n_points)
        closed = np.vstack([p, p[:1]])
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
        t = np.arange(n_points) * (s[-1] / n_points)
        out[k] = np.stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])], -1)
    return out


def _monotone_chains(chains: list[NDArray[np.float64]]) -> list[NDArray[np.float64]]:
    """Andrew's monotone chain of each ``(n_i, 2)`` point sequence (sorted along the chain).

    Every inner point that does not turn strictly left from its neighbours is dropped, in all
    the chains at once, until none is left: a few dozen passes of array arithmetic instead of
    a Python loop over the points. A vertex of a chain is never dropped (its neighbours lie
    strictly above a line through it), and what is left, a chain of strict left turns from
    the first point to the last through every vertex, is the chain itself: a point between
    two consecutive vertices lies on or above their edge, and a convex chain lies below it.
    """
    points = np.concatenate(chains)
    owner = np.repeat(np.arange(len(chains)), [len(c) for c in chains])
    while len(points) > 2:
        a, b, c = points[:-2], points[1:-1], points[2:]
        turn = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        inner = (owner[:-2] == owner[1:-1]) & (owner[1:-1] == owner[2:])
        keep = np.concatenate([[True], ~inner | (turn > 0.0), [True]])
        if keep.all():
            break
        points, owner = points[keep], owner[keep]
    return np.split(points, np.cumsum(np.bincount(owner, minlength=len(chains)))[:-1])


def hull_areas(point_sets: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """The areas of the convex hulls of ``(n_i, 2)`` point sets (Andrew's monotone chain,
    shoelace), all at once.

    Equal to ``scipy.spatial.ConvexHull(points).volume`` to rounding; written here because
    importing `scipy.spatial` costs about 0.12 s at every command's start, ten times the
    hulls of a 20-image class.

    Parameters
    ----------
    point_sets : list of (n_i, 2) arrays, n_i >= 3

    Returns
    -------
    (len(point_sets),) array
        0 for collinear points.
    """
    chains = []
    for points in point_sets:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ordered = p[np.lexsort((p[:, 1], p[:, 0]))]
        chains += [ordered, ordered[::-1]]  # the lower chain, then the upper
    hulls = _monotone_chains(chains)
    areas = np.empty(len(point_sets))
    for k, (lower, upper) in enumerate(zip(hulls[0::2], hulls[1::2], strict=True)):
        ring = np.concatenate([lower[:-1], upper[:-1]])
        x, y = ring[:, 0], ring[:, 1]
        areas[k] = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return areas


def hull_area(points: NDArray[np.float64]) -> float:
    """The area of the convex hull of ``(n, 2)`` points, n >= 3 (`hull_areas` of one set)."""
    return float(hull_areas([points])[0])


def shape_descriptors(splines: list) -> NDArray[np.float64]:
    """``(n, 3)`` elongation ``lambda2 / lambda1``, solidity and ``perimeter^2 / (4 pi area)``."""
    out = np.empty((len(splines), 3))
    hulls = hull_areas([spline.sample(1024) for spline in splines])
    for k, (spline, hull) in enumerate(zip(splines, hulls, strict=True)):
        evals = np.linalg.eigvalsh(spline.second_moment)
        area = abs(spline.area)
        out[k] = (evals[0] / evals[1], min(1.0, area / hull), spline.length**2 / (4 * np.pi * area))
    return out


def outline_distances(outlines: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, n)`` flip-invariant chamfer distances of ``(n, m, 2)`` outlines.

    The symmetric mean nearest-point distance ``(mean_a min_b |a - b| + mean_b min_a |a - b|)
    / 2``, the minimum over the 4 axis flips of one outline. Units: those of the points.
    """
    p = np.asarray(outlines, dtype=float)
    n = len(p)
    sq = np.sum(p * p, axis=-1)
    best = np.full((n, n), np.inf)
    for flip in FLIPS:
        other = np.ascontiguousarray((p * flip).transpose(0, 2, 1))
        for i in range(n - 1):
            rest = slice(i + 1, n)
            d2 = sq[i][None, :, None] + sq[rest][:, None, :] - 2 * (p[i] @ other[rest])
            # the root of the least square: the least root (both rounded the same), for 2 m
            # roots instead of m**2
            near_a = np.sqrt(np.maximum(d2.min(axis=2), 0.0))
            near_b = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
            chamfer = 0.5 * (near_a.mean(axis=1) + near_b.mean(axis=1))
            best[i, rest] = np.minimum(best[i, rest], chamfer)
    best = np.minimum(best, best.T)
    np.fill_diagonal(best, 0.0)
    return best


def shape_dissimilarities(
    chamfer: NDArray[np.float64], descriptors: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(n, n)`` dissimilarities from ``(n, n)`` chamfer distances and ``(n, 3)`` descriptors."""
    logs = np.log(np.asarray(descriptors, dtype=float))
    steps = np.abs(logs[:, None, :] - logs[None, :, :]) / DESCRIPTOR_UNITS
    return np.asarray(chamfer) / CHAMFER_UNIT + steps @ DESCRIPTOR_WEIGHTS


def pair_limits(descriptors: NDArray[np.float64]) -> NDArray[np.float64]:
    """The radial-profile distance above which two images warn, for every pair of images.

    Parameters
    ----------
    descriptors : (n, 3) array
        The images' `shape_descriptors` (elongation, solidity, compactness).

    Returns
    -------
    (n, n) array
        ``PAIR_LIMIT_SCALE * prod(g ** PAIR_LIMIT_POWERS)``, ``g`` the two descriptors'
        geometric means, in ``sqrt(lambda1)``: the 99th percentile of the same-class pair
        distance of MPEG-7 shapes like these two (module docstring).
    """
    logs = np.log(np.asarray(descriptors, dtype=float))
    mean = 0.5 * (logs[:, None, :] + logs[None, :, :])
    return PAIR_LIMIT_SCALE * np.exp(mean @ PAIR_LIMIT_POWERS)


def two_image_warnings(splines: list) -> NDArray[np.bool_]:
    """Whether each pair of the images, given alone as two images, would warn.

    Parameters
    ----------
    splines : list of n ClosedBSpline
        The aligned shapes.

    Returns
    -------
    (n, n) bool array
        True where the two images are farther apart than their `pair_limits` in radial profile
        or than `OUTLINE_PAIR_LIMIT` in outline dissimilarity: what `class_warning` says of
        those two (all pairs at once, for the calibration and the tests).
    """
    profiles = profile_distances(radial_profiles(splines))
    descriptors = shape_descriptors(splines)
    outlines = shape_dissimilarities(outline_distances(shape_outlines(splines)), descriptors)
    return (profiles > pair_limits(descriptors)) | (outlines > OUTLINE_PAIR_LIMIT)


@functools.cache
def _upper(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    return np.triu_indices(n, 1)


def _median(values: NDArray[np.float64]) -> float:
    """`numpy.median` of all the values (the same float; a tenth of its overhead, which the
    few hundred splits of a class's check pay)."""
    v = np.sort(values, axis=None)
    n = v.size
    if n == 0 or np.isnan(v[-1]):
        return np.nan
    return float(v[n // 2]) if n % 2 else float((v[n // 2 - 1] + v[n // 2]) / 2)


def _median_within(d: NDArray[np.float64], group: NDArray[np.intp]) -> float:
    if len(group) < 2:
        return np.nan
    block = d[np.ix_(group, group)]
    return _median(block[_upper(len(group))])


def _spread_out(d: NDArray[np.float64], m: int) -> list[int]:
    """Up to ``m`` images, each the farthest from those before (all of them when ``n <= m``)."""
    n = len(d)
    if n <= m:
        return list(range(n))
    chosen = [int(np.argmin(d.sum(axis=1)))]
    nearest = d[chosen[0]].copy()
    while len(chosen) < m:
        chosen.append(int(np.argmax(nearest)))
        nearest = np.minimum(nearest, d[chosen[-1]])
    return chosen


def check_one_class(
    distances: NDArray[np.float64],
    *,
    ratio_limit: float = RATIO_LIMIT,
    pair_limit: float = PAIR_LIMIT,
    spread_floor: float = SPREAD_FLOOR,
) -> ClassCheck:
    """Whether the ``(n, n)`` dissimilarities of a class's images split in two far groups.

    Parameters
    ----------
    distances : (n, n) array
        `profile_distances` or `class_dissimilarities` of the aligned shapes.
    ratio_limit, pair_limit, spread_floor : float
        The limits (module docstring): those of the radial profiles by default, the
        ``OUTLINE_*`` ones for `class_dissimilarities`.

    Returns
    -------
    ClassCheck
        The most separated 2-medoid split and whether it passes the limits (module docstring).
        Over 40 images the medoid pairs are drawn from 40 images spread over the class
        (farthest-point order), which keeps the check under a second.
    """
    d = np.asarray(distances, dtype=float)
    n = len(d)
    if n < 2:
        return ClassCheck(False, (), 0.0, np.nan, np.nan)
    if n == 2:
        far = bool(d[0, 1] > pair_limit)
        return ClassCheck(far, (1,) if far else (), float(d[0, 1]), np.nan, np.nan)
    best = None
    seeds = _spread_out(d, MAX_SEEDS)
    seen: set[bytes] = set()  # a split met again has the same ratio: it cannot be better
    for i, a in enumerate(seeds):
        for b in seeds[i + 1 :]:
            near_a = d[:, a] <= d[:, b]
            split = near_a.tobytes()
            if split in seen:
                continue
            seen.add(split)
            ga, gb = np.flatnonzero(near_a), np.flatnonzero(~near_a)
            if len(gb) == 0:
                continue
            between = _median(d[np.ix_(ga, gb)])
            spreads = [_median_within(d, ga), _median_within(d, gb)]
            spread = max(spread_floor, np.nanmax(spreads))
            ratio = between / spread
            if best is None or ratio > best[0]:
                small = ga if len(ga) < len(gb) else gb
                best = (ratio, between, spread, tuple(int(i) for i in small))
    assert best is not None  # n >= 3: some split has two non-empty groups
    ratio, between, spread, small = best
    warn = bool(ratio > ratio_limit)
    return ClassCheck(warn, small if warn else (), between, spread, ratio)


def class_dissimilarities(splines: list) -> NDArray[np.float64]:
    """``(n, n)`` `shape_dissimilarities` of aligned splines."""
    return shape_dissimilarities(
        outline_distances(shape_outlines(splines)), shape_descriptors(splines)
    )


def _outline_check(splines: list) -> ClassCheck:
    return check_one_class(
        class_dissimilarities(splines),
        ratio_limit=OUTLINE_RATIO_LIMIT,
        pair_limit=OUTLINE_PAIR_LIMIT,
        spread_floor=OUTLINE_SPREAD_FLOOR,
    )


def class_warning(shapes: list) -> str | None:
    """The warning for aligned shapes that look like more than one class, or None.

    The radial-profile rule is tried first, then the outline rule (module docstring); two
    images are held to the radial-profile limit of their `pair_limits`.
    """
    if len(shapes) < 2:
        return None
    splines = [s.spline for s in shapes]
    two = len(splines) == 2
    limit = float(pair_limits(shape_descriptors(splines))[0, 1]) if two else PAIR_LIMIT
    check = check_one_class(profile_distances(radial_profiles(splines)), pair_limit=limit)
    pair_text = f"{limit:.2f} for two shapes of this elongation, solidity and compactness"
    limits = (pair_text, RATIO_LIMIT, "radial-profile distance after alignment, in sqrt(lambda1)")
    if not check.warn:
        check = _outline_check(splines)
        unit = "outline and descriptor dissimilarity after alignment, median 5 within a class"
        limits = (f"{OUTLINE_PAIR_LIMIT:g}", OUTLINE_RATIO_LIMIT, unit)
    if not check.warn:
        return None
    pair_text, ratio_limit, unit = limits
    if two:
        a, b = (str(s.source or f"shape {i}") for i, s in enumerate(shapes))
        return (
            f"the images may not be one class: {a} and {b} are {check.distance:.2f} apart in "
            f"shape (limit {pair_text}; {unit}); P mixes them as one class"
        )
    names = [str(shapes[i].source or f"shape {i}") for i in check.odd]
    n_odd = len(names)
    listed = ", ".join(names[:5]) + (f" and {n_odd - 5} more" if n_odd > 5 else "")
    verb = "differs" if n_odd == 1 else "differ"
    return (
        f"the images may not be one class: {listed} {verb} from the others by "
        f"{check.distance:.2f} in shape, {check.ratio:.1f} times the spread "
        f"{check.spread:.2f} within them (limit {ratio_limit:g}; {unit}); P mixes them as one "
        "class"
    )
