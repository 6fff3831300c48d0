"""Exact-grid estimator of the probability of force closure (paper Eqs. 11, 14-16).

For a fixed shape and approach center ``x0`` force closure is a fixed function ``F(theta1,
theta2)`` on the torus, and Gaussian execution noise on the finger directions makes
``P(FC | plan)`` the shape average of ``F`` convolved with a wrapped Gaussian. On ``K`` directions
``theta_k = 2 pi k / K`` (cell width ``h = 2 pi / K``) the estimator

1. traces the exact outermost contacts of each shape at every ``theta_k``, and at the nodes of
   the intervals ``[theta_i, theta_i+1]`` that need refining: where the contacts jump (a ray
   tangent to the curve, a finger starting to miss) and where the contact normal turns by more
   than ``3 h`` (`planargrasp.estimators._grid_nodes`);
2. tests all ``K x K`` finger pairs (a Numba kernel, upper triangle only: ``F`` is exactly
   symmetric) and forms two maps, averaged over the shapes with their weights: ``raw``, the
   indicator at the grid points (point samples, bit-identical to
   `planargrasp.grasp.closure.force_closure`), and the cell averages: the area fraction of each cell
   ``[theta_i, theta_i+1] x [theta_j, theta_j+1]`` where the grasp closes, with the closure
   margin interpolated linearly over each cell or sub-cell (`_grid_kernels`). Point
   samples would make the error ``O(h)`` at every discontinuity of ``F`` (1e-2 at K = 360);
   the cell averages make it ``O(h**2)``;
3. convolves the cell averages on the torus with the execution noise by FFT. The kernel is the
   wrapped normal integrated over each cell (differences of
   `~planargrasp.uncertainty.noise.wrapped_normal_cdf`), so
   the result is the exact noise integral of the
   piecewise-constant map: a positive kernel (values stay in [0, 1]) that is right for any
   ``sigma``, also ``sigma < h`` where a sampled Gaussian or the Fourier coefficients
   ``exp(-sigma**2 k**2 / 2)`` would alias or ring. Independent fingers (Eq. 15): the separable
   2-D kernel, variance ``noise.variance`` per finger. Parallel jaw (Eq. 16): the 1-D map along
   ``theta2 = theta1 + pi`` (``K`` even), convolved in 1-D. Variance 0: no convolution, the map
   is ``raw`` (exact at the grid points).

Values between grid points are interpolated bilinearly on the torus (linearly in ``theta1`` for
the parallel jaw); the smoothed map varies on the scale ``sigma``, so this adds about
``h**2 / (8 sigma**2)`` times its local relative curvature (at variance 0 it interpolates the
indicator). The discretization error of a map is estimated by recomputing it on ``K/2``
directions with the same shapes and comparing the two at the coarse grid points
(``discretization_error`` max, ``discretization_rms``): that is about the error of the coarse
map, an over-estimate of the fine map's (about 4 times at ``O(h**2)``).

Memory: the per-shape work is a few ``(block + 1) x (K + 1)`` byte buffers per thread; the maps
are a few ``(K, K)`` float arrays (8 MB each at ``K = 1024``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Literal

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import fft
from scipy.stats import norm

from planargrasp.errors import InputError
from planargrasp.estimators._grid_kernels import accumulate_independent, accumulate_parallel
from planargrasp.estimators._grid_nodes import GridContacts, grid_contacts, shape_profile, stacked
from planargrasp.estimators.result import Estimate
from planargrasp.grasp.plans import check_plans
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.uncertainty.noise import ExecutionNoise, wrapped_normal_cdf
from planargrasp.uncertainty.shapes import ShapeDistribution, ShapeSet

__all__ = ["GridMap", "estimate_grid", "probability_map", "probability_maps"]

MIN_RESOLUTION = 8
_BLOCK = 16  # theta1 rows per kernel block
_THREADED_PAIRS = 1 << 23  # pair tests per call from which the kernel uses Numba's threads
_DEFAULT_SHAPES = 100  # shapes drawn from a continuous distribution when n_shapes is None
_SHAPE_CHUNK = 16  # shapes traced and accumulated together


def _frozen(value: ArrayLike) -> NDArray[np.float64]:
    array = np.array(value, dtype=np.float64)
    array.flags.writeable = False
    return array


def _periodic_interp(values: np.ndarray, theta1: ArrayLike, theta2: ArrayLike) -> np.ndarray:
    """Bilinear (2-D ``values``) or linear (1-D, ``theta2`` ignored) periodic interpolation."""
    t1 = np.asarray(theta1, dtype=np.float64)
    t2 = np.asarray(theta2, dtype=np.float64)
    shape = np.broadcast_shapes(t1.shape, t2.shape)
    k = values.shape[0]
    u = np.mod(np.broadcast_to(t1, shape), 2 * np.pi) * (k / (2 * np.pi))
    i0 = np.floor(u)
    fu = u - i0
    i0 = i0.astype(np.intp) % k
    i1 = (i0 + 1) % k
    if values.ndim == 1:
        return (1 - fu) * values[i0] + fu * values[i1]
    v = np.mod(np.broadcast_to(t2, shape), 2 * np.pi) * (k / (2 * np.pi))
    j0 = np.floor(v)
    fv = v - j0
    j0 = j0.astype(np.intp) % k
    j1 = (j0 + 1) % k
    return (1 - fu) * ((1 - fv) * values[i0, j0] + fv * values[i0, j1]) + fu * (
        (1 - fv) * values[i1, j0] + fv * values[i1, j1]
    )


@dataclass(frozen=True, eq=False)
class GridMap:
    """Probability of force closure on the grid of directions ``theta_k = 2 pi k / K``.

    Attributes
    ----------
    theta : (K,) directions (radians).
    probability : (K, K) for ``gripper="independent"`` (``[i, j]``: ``theta1 = theta_i``,
        ``theta2 = theta_j``), (K,) for ``"parallel"`` (``theta2 = theta1 + pi``).
    raw : same shape; the shape-averaged closure indicator at the grid points, before the noise.
    std_error : same shape; standard error of ``probability`` from sampling the shapes (0 for
        an enumerated finite set).
    discretization_error, discretization_rms : max and RMS difference from the map on ``K/2``
        directions at the coarse grid points (NaN when not computed).
    gripper, mu, variance : the model (``variance`` in rad**2 per finger).
    center : (2,) approach center.
    resolution : ``K``.
    n_shapes : number of shapes averaged.
    sampled : whether the shapes were drawn (``std_error`` then measures that sampling).
    """

    theta: NDArray[np.float64]
    probability: NDArray[np.float64]
    raw: NDArray[np.float64]
    std_error: NDArray[np.float64]
    discretization_error: float
    discretization_rms: float
    gripper: Literal["independent", "parallel"]
    mu: float
    variance: float
    center: NDArray[np.float64]
    resolution: int
    n_shapes: int
    sampled: bool

    def __post_init__(self) -> None:
        for name in ("theta", "probability", "raw", "std_error", "center"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def at(self, theta1: ArrayLike, theta2: ArrayLike) -> NDArray[np.float64]:
        """Probability at arbitrary plans, interpolated periodically.

        Parameters
        ----------
        theta1, theta2 : broadcastable arrays of planned directions (radians). For the
            parallel jaw ``theta2`` only joins the broadcast (``theta2 = theta1 + pi``).

        Returns
        -------
        ndarray, shape ``broadcast(theta1, theta2)``
            Bilinear on the torus (independent) or linear in ``theta1`` (parallel).
        """
        return np.asarray(_periodic_interp(self.probability, theta1, theta2))

    def to_estimate(self, *, confidence: float = 0.95) -> Estimate:
        """The map as an `Estimate` on its grid (plan shape ``probability.shape``)."""
        return _estimate(self.probability, self.std_error, self.n_shapes, confidence, {
            "resolution": self.resolution,
            "discretization_error": self.discretization_error,
            "discretization_rms": self.discretization_rms,
        })  # fmt: skip


# ----------------------------------------------------------------------------- validation


def _resolution(value: object, gripper: str) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < MIN_RESOLUTION:
        raise InputError(
            f"expected an integer >= {MIN_RESOLUTION}, got {value!r}", source="resolution"
        )
    if gripper == "parallel" and value % 2:
        raise InputError(
            f"expected an even number of directions for the parallel jaw (theta + pi must be a "
            f"grid direction), got {value!r}",
            source="resolution",
        )
    return int(value)


def _mu(value: object) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, Real)
        or not (math.isfinite(value) and value > 0)
    ):
        raise InputError(f"expected a finite number > 0, got {value!r}", source="mu")
    return float(value)


def _noise(value: object) -> ExecutionNoise:
    noise = ExecutionNoise() if value is None else value
    if not isinstance(noise, ExecutionNoise):
        raise InputError(f"expected an ExecutionNoise, got {type(value).__name__}", source="noise")
    if noise.center_sigma > 0:
        raise InputError(
            f"expected center_sigma = 0 (noise on the approach center is not a convolution over "
            f"the finger directions; use planargrasp.estimators.mc.estimate_mc), got "
            f"{noise.center_sigma!r}",
            source="noise",
        )
    return noise


def _center(value: ArrayLike) -> np.ndarray:
    c = np.asarray(value, dtype=np.float64)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise InputError(f"expected a finite point of shape (2,), got {value!r}", source="center")
    return c


def _confidence(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not 0 < value < 1:
        raise InputError(f"expected a number in (0, 1), got {value!r}", source="confidence")
    return float(value)


def _check_splines(shapes: list[object]) -> list[ClosedBSpline]:
    if not shapes:
        raise InputError("expected at least one shape, got none", source="shapes")
    kinds = sorted({type(s).__name__ for s in shapes if not isinstance(s, ClosedBSpline)})
    if kinds:
        raise InputError(f"expected ClosedBSpline shapes, got {', '.join(kinds)}", source="shapes")
    return shapes  # type: ignore[return-value]


def _draw(
    shapes: object, n_shapes: object, rng: np.random.Generator | int | None
) -> tuple[list[ClosedBSpline], np.ndarray, int, bool]:
    """Distinct shapes, their weights (summing to 1), the number of shapes and whether drawn."""
    if n_shapes is not None and (
        isinstance(n_shapes, bool) or not isinstance(n_shapes, Integral) or n_shapes < 1
    ):
        raise InputError(f"expected an integer >= 1 or None, got {n_shapes!r}", source="n_shapes")
    if isinstance(shapes, ClosedBSpline):
        shapes = ShapeSet([shapes])
    elif isinstance(shapes, Sequence) and not isinstance(shapes, str):
        shapes = ShapeSet(_check_splines(list(shapes)))
    if not isinstance(shapes, ShapeDistribution):
        raise InputError(
            f"expected a ShapeDistribution, a ClosedBSpline or a sequence of them, got "
            f"{type(shapes).__name__}",
            source="shapes",
        )
    if n_shapes is None and shapes.is_finite:
        drawn, weights = shapes.enumerate()
        weights = np.asarray(weights, dtype=np.float64)
        drawn = _check_splines(list(drawn))
        if weights.shape != (len(drawn),) or not np.all(np.isfinite(weights) & (weights >= 0)):
            raise InputError("expected finite weights >= 0, one per shape", source="shapes")
        return drawn, weights / weights.sum(), len(drawn), False
    n = _DEFAULT_SHAPES if n_shapes is None else int(n_shapes)
    drawn = _check_splines(list(shapes.sample(n, rng=np.random.default_rng(rng))))
    # A shape drawn several times (sampling a finite set) is computed once, with its count.
    index: dict[int, int] = {}
    unique: list[ClosedBSpline] = []
    counts: list[int] = []
    for s in drawn:
        if id(s) not in index:
            index[id(s)] = len(unique)
            unique.append(s)
            counts.append(0)
        counts[index[id(s)]] += 1
    return unique, np.asarray(counts, dtype=np.float64) / n, n, True


# ----------------------------------------------------------------------------- one shape


def _kernel(k: int, sigma: float) -> np.ndarray:
    """Cell-integrated wrapped normal: ``w[m] = P(eps mod 2 pi in [(m - 1) h, m h])``, (K,)."""
    edges = (2 * np.pi / k) * np.arange(-1, k)
    turns = np.floor((edges + np.pi) / (2 * np.pi))
    lifted = turns + wrapped_normal_cdf(edges - 2 * np.pi * turns, sigma=sigma)
    return np.diff(lifted)


def _smooth(cell: np.ndarray, variance: float) -> np.ndarray:
    """Circular convolution of cell averages with the cell-integrated noise kernel."""
    k = cell.shape[0]
    w = _kernel(k, math.sqrt(variance))
    if cell.ndim == 1:
        out = fft.irfft(fft.rfft(cell) * fft.rfft(w), n=k)
    else:
        spectrum = fft.rfft2(cell) * (fft.fft(w)[:, None] * fft.rfft(w)[None, :])
        out = fft.irfft2(spectrum, s=(k, k))
        out = 0.5 * (out + out.T)
    return np.clip(out, 0.0, 1.0)


def _mirror(upper: np.ndarray) -> np.ndarray:
    """The symmetric map from its upper triangle (diagonal included)."""
    full = upper + upper.T
    np.fill_diagonal(full, np.diagonal(upper))
    return full


# ----------------------------------------------------------------------------- maps


def _accumulate(
    parts: list[GridContacts], weights: np.ndarray, mu: float, raw: np.ndarray, cell: np.ndarray
) -> None:
    """Add the weighted indicator and cell-average maps of some shapes (upper triangle for
    independent fingers, see `_finish`)."""
    if raw.ndim == 1:
        accumulate_parallel(*stacked(parts), mu, weights, raw, cell)
        return
    k = raw.shape[0]
    threads = len(parts) * k * k // 2 >= _THREADED_PAIRS and numba.get_num_threads() > 1
    accumulate_independent(*stacked(parts), mu, weights, raw, cell, block=_BLOCK, threads=threads)


def _finish(raw: np.ndarray, cell: np.ndarray, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """Probability and raw indicator map from the accumulated maps."""
    if raw.ndim == 2:
        raw, cell = _mirror(raw), _mirror(cell)
    probability = _smooth(cell, variance) if variance > 0 else np.clip(raw, 0.0, 1.0)
    return probability, raw


def _maps(
    shapes: list[tuple[ClosedBSpline, float, np.ndarray]],
    n: int,
    sampled: bool,
    center: np.ndarray,
    resolutions: tuple[int, ...],
    mu: float,
    noise: ExecutionNoise,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Probability, raw indicator average and shape-sampling standard error per resolution.

    ``shapes``: (spline, weight > 0, turning profile). The shapes are processed in chunks of
    ``_SHAPE_CHUNK``, so memory does not grow with their number.
    """
    parallel = noise.gripper == "parallel"
    shapes_of = [(k,) if parallel else (k, k) for k in resolutions]
    if not sampled:
        sums = [(np.zeros(shape), np.zeros(shape)) for shape in shapes_of]
        for lo in range(0, len(shapes), _SHAPE_CHUNK):
            chunk = shapes[lo : lo + _SHAPE_CHUNK]
            parts = [grid_contacts(s, center, resolutions, parallel, prof) for s, _, prof in chunk]
            weights = np.array([w for _, w, _ in chunk])
            for r, (raw, cell) in enumerate(sums):
                _accumulate([p[r] for p in parts], weights, mu, raw, cell)
        return [(*_finish(raw, cell, noise.variance), np.zeros(raw.shape)) for raw, cell in sums]
    # Drawn shapes: per-shape maps, for the spread of the shape average.
    sums = [(np.zeros(shape), np.zeros(shape), np.zeros(shape)) for shape in shapes_of]
    for spline, weight, profile in shapes:
        parts = grid_contacts(spline, center, resolutions, parallel, profile)
        for part, (raw_sum, p_sum, p_sq), shape in zip(parts, sums, shapes_of, strict=True):
            raw, cell = np.zeros(shape), np.zeros(shape)
            _accumulate([part], np.ones(1), mu, raw, cell)
            p_s, raw = _finish(raw, cell, noise.variance)
            raw_sum += weight * raw
            p_sum += weight * p_s
            p_sq += weight * p_s**2
    out = []
    for raw_sum, p_sum, p_sq in sums:
        with np.errstate(invalid="ignore", divide="ignore"):
            variance = np.clip(p_sq - p_sum**2, 0.0, None) * (n / (n - 1) if n > 1 else np.nan)
        out.append((np.clip(p_sum, 0.0, 1.0), raw_sum, np.sqrt(variance / n)))
    return out


def _coarse_resolution(k: int, parallel: bool) -> int:
    """The comparison grid: ``K/2`` (even for the parallel jaw), or ``2K`` if that is too small."""
    k2 = k // 2
    if parallel:
        k2 -= k2 % 2
    return k2 if k2 >= MIN_RESOLUTION else 2 * k


def _grid_map(
    drawn: tuple[list[ClosedBSpline], np.ndarray, int, bool],
    profiles: list[np.ndarray],
    center: np.ndarray,
    k: int,
    mu: float,
    noise: ExecutionNoise,
    error_estimate: bool,
) -> GridMap:
    splines, weights, n, sampled = drawn
    parallel = noise.gripper == "parallel"
    used = [(s, w) for s, w in zip(splines, weights, strict=True) if w > 0]
    shapes = [(s, w, prof) for (s, w), prof in zip(used, profiles, strict=True)]
    k2 = _coarse_resolution(k, parallel)
    resolutions = (k, k2) if error_estimate else (k,)
    maps = _maps(shapes, n, sampled, center, resolutions, mu, noise)
    probability, raw, std_error = maps[0]
    max_error = rms_error = math.nan
    if error_estimate:
        other = maps[1][0]
        coarse, fine = (other, probability) if k2 < k else (probability, other)
        t = 2 * np.pi * np.arange(coarse.shape[0]) / coarse.shape[0]
        if fine.shape[0] == 2 * coarse.shape[0]:
            fine_at = fine[::2] if parallel else fine[::2, ::2]
        elif parallel:
            fine_at = _periodic_interp(fine, t, 0.0)
        else:
            fine_at = _periodic_interp(fine, t[:, None], t[None, :])
        diff = fine_at - coarse
        max_error, rms_error = float(np.max(np.abs(diff))), float(np.sqrt(np.mean(diff**2)))
    return GridMap(
        theta=2 * np.pi * np.arange(k) / k,
        probability=probability,
        raw=raw,
        std_error=std_error,
        discretization_error=max_error,
        discretization_rms=rms_error,
        gripper=noise.gripper,
        mu=mu,
        variance=noise.variance,
        center=center,
        resolution=k,
        n_shapes=n,
        sampled=sampled,
    )


def probability_maps(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    centers: ArrayLike,
    *,
    mu: float = 1.0,
    noise: ExecutionNoise | None = None,
    resolution: int = 360,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    error_estimate: bool = True,
) -> tuple[GridMap, ...]:
    """`probability_map` at several approach centers, averaging over one draw of shapes.

    Parameters
    ----------
    centers : (M, 2) array
        Approach centers.
    shapes, mu, noise, resolution, n_shapes, rng, error_estimate
        As in `probability_map`; the shapes are drawn once and shared by all centers.

    Returns
    -------
    tuple of GridMap
        One per center, in order.
    """
    c = np.asarray(centers, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 2 or not np.all(np.isfinite(c)):
        raise InputError(
            f"expected finite centers of shape (M, 2), got {c.shape}", source="centers"
        )
    mu = _mu(mu)
    noise = _noise(noise)
    k = _resolution(resolution, noise.gripper)
    drawn = _draw(shapes, n_shapes, rng)
    profiles = [shape_profile(s) for s, w in zip(drawn[0], drawn[1], strict=True) if w > 0]
    return tuple(_grid_map(drawn, profiles, x0, k, mu, noise, bool(error_estimate)) for x0 in c)


def probability_map(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    center: ArrayLike,
    *,
    mu: float = 1.0,
    noise: ExecutionNoise | None = None,
    resolution: int = 360,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    error_estimate: bool = True,
) -> GridMap:
    """Probability of force closure over all plans ``theta_k = 2 pi k / K`` at one center.

    Parameters
    ----------
    shapes : ShapeDistribution, ClosedBSpline or sequence of ClosedBSpline
        The shape uncertainty. A finite distribution is enumerated with its weights unless
        ``n_shapes`` is given; otherwise ``n_shapes`` shapes are drawn (default 100).
    center : (2,) array
        Approach center ``x0``.
    mu : float
        Coulomb friction coefficient, finite and > 0.
    noise : ExecutionNoise, optional
        Execution noise (default ``ExecutionNoise()``); ``center_sigma`` must be 0.
    resolution : int
        Number of directions ``K >= 8`` (even for the parallel jaw).
    n_shapes : int, optional
        Shapes to draw (with ``rng``); the map then carries their standard error.
    rng : Generator, int or None
        Seed for drawing shapes (unused for an enumerated set).
    error_estimate : bool
        Also compute the map on ``K/2`` directions to fill ``discretization_error`` (about
        +25% time); NaN when False.

    Returns
    -------
    GridMap
        ``probability`` of shape (K, K) (independent) or (K,) (parallel jaw).

    Raises
    ------
    InputError
        For a bad ``resolution``, ``mu``, ``noise`` (or ``center_sigma > 0``), ``center``,
        ``n_shapes`` or ``shapes``.

    Examples
    --------
    >>> from planargrasp.shape.spline import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> circle, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=32)
    >>> gm = probability_map(circle, [0.0, 0.0], resolution=36)
    >>> gm.probability.shape, bool(gm.at(0.0, np.pi) > gm.at(0.0, np.pi / 2))
    ((36, 36), True)
    """
    return probability_maps(
        shapes, _center(center)[None], mu=mu, noise=noise, resolution=resolution,
        n_shapes=n_shapes, rng=rng, error_estimate=error_estimate,
    )[0]  # fmt: skip


def _estimate(
    p: np.ndarray, se: np.ndarray, n: int, confidence: float, extra: dict[str, object]
) -> Estimate:
    z = norm.ppf(0.5 + _confidence(confidence) / 2)
    lower = np.where(se > 0, np.clip(p - z * se, 0.0, 1.0), p)
    upper = np.where(se > 0, np.clip(p + z * se, 0.0, 1.0), p)
    return Estimate(p, se, lower, upper, int(n), "grid", confidence, extra)


def estimate_grid(
    shapes: ShapeDistribution | ClosedBSpline | Sequence[ClosedBSpline],
    center: ArrayLike,
    theta1: ArrayLike,
    theta2: ArrayLike,
    *,
    mu: float = 1.0,
    noise: ExecutionNoise | None = None,
    resolution: int = 360,
    n_shapes: int | None = None,
    rng: np.random.Generator | int | None = None,
    confidence: float = 0.95,
) -> Estimate:
    """Grid estimate of the probability of force closure of arbitrary plans.

    The call and the result match `planargrasp.estimators.mc.estimate_mc` (less ``n_samples``, plus
    ``resolution``): one `probability_map` per distinct center, interpolated at the plans.

    Parameters
    ----------
    shapes, mu, noise, resolution, n_shapes, rng
        As in `probability_map` (the shapes are drawn once for all centers).
    center : (2,) or (*plan, 2) array
        Approach centers.
    theta1, theta2 : (*plan) arrays
        Planned directions; the plan shape is the broadcast of ``center[..., 0]``, ``theta1``
        and ``theta2``. The parallel jaw ignores the values of ``theta2``.
    confidence : float
        Level of ``lower``/``upper``: ``probability -+ z * std_error``, clipped to [0, 1].

    Returns
    -------
    Estimate
        ``method="grid"``; ``std_error`` is the shape-sampling error (0 for an enumerated finite
        set, then ``lower == upper == probability``); ``n_samples`` the number of shapes.
        ``extra``: ``resolution``, ``discretization_error`` and ``discretization_rms`` (plan
        shape: those of the map each plan was read from), ``interpolation`` (``"bilinear"``)
        and ``maps`` (the `GridMap` objects).

    Examples
    --------
    >>> from planargrasp.shape.spline import fit_closed_spline
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> circle, _ = fit_closed_spline(np.c_[np.cos(t), np.sin(t)], n_ctrl=32)
    >>> est = estimate_grid(circle, [0.0, 0.0], 0.0, [np.pi, np.pi / 2], resolution=72)
    >>> est.probability.shape, bool(est.probability[0] > est.probability[1])
    ((2,), True)
    """
    _, centers, t1, t2, plan_shape = check_plans(center, theta1, theta2)
    confidence = _confidence(confidence)
    unique, group = np.unique(centers, axis=0, return_inverse=True)
    maps = probability_maps(
        shapes, unique, mu=mu, noise=noise, resolution=resolution, n_shapes=n_shapes, rng=rng
    )
    group = group.reshape(-1)
    p, se = np.empty(t1.size), np.empty(t1.size)
    err, rms = np.empty(t1.size), np.empty(t1.size)
    for g, gm in enumerate(maps):
        rows = group == g
        p[rows] = gm.at(t1[rows], t2[rows])
        se[rows] = _periodic_interp(gm.std_error, t1[rows], t2[rows])
        err[rows], rms[rows] = gm.discretization_error, gm.discretization_rms
    extra = {
        "resolution": maps[0].resolution,
        "discretization_error": err.reshape(plan_shape),
        "discretization_rms": rms.reshape(plan_shape),
        "interpolation": "bilinear",
        "maps": maps,
    }
    return _estimate(
        np.clip(p, 0.0, 1.0).reshape(plan_shape), se.reshape(plan_shape), maps[0].n_shapes,
        confidence, extra,
    )  # fmt: skip
