"""`GridMap`: a probability map on the grid of finger directions, with periodic interpolation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.estimators._grid_args import _confidence
from planargrasp.estimators.intervals import shape_sampling_interval
from planargrasp.estimators.result import Estimate

__all__ = ["GridMap"]


def _frozen(value: ArrayLike) -> NDArray[np.float64]:
    array = np.array(value, dtype=np.float64)
    array.flags.writeable = False
    return array


def periodic_interp(values: np.ndarray, theta1: ArrayLike, theta2: ArrayLike) -> np.ndarray:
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
    std_error : same shape; standard error of ``probability`` from sampling the shapes,
        ``sd / sqrt(n_shapes)`` of the per-shape maps (0 for an enumerated finite set;
        ``sqrt(p (1 - p))``, the largest possible, for one drawn shape).
    discretization_error, discretization_rms : max and RMS difference from the map on ``K/2``
        directions at the coarse grid points (NaN when not computed).
    gripper, mu, variance : the model (``variance`` in rad**2 per finger).
    center : (2,) approach center.
    resolution : ``K``.
    n_shapes : number of shapes averaged.
    sampled : whether the shapes were drawn (``std_error`` then measures that sampling).
    quadrature_error, quadrature_rms : with pose noise, max and RMS difference from the map
        with the lower-order pose quadrature (`planargrasp.estimators._pose_quadrature`);
        NaN without pose noise or when not computed.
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
    quadrature_error: float = float("nan")
    quadrature_rms: float = float("nan")

    def __post_init__(self) -> None:
        for name in ("theta", "probability", "raw", "std_error", "center"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def __repr__(self) -> str:
        return (
            f"GridMap({self.gripper}, K={self.resolution}, mu={self.mu:g},"
            f" variance={self.variance:g}, {self.n_shapes} shapes)"
        )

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
        return np.asarray(periodic_interp(self.probability, theta1, theta2))

    def to_estimate(self, *, confidence: float = 0.95) -> Estimate:
        """The map as an `Estimate` on its grid (plan shape ``probability.shape``).

        Parameters
        ----------
        confidence : float
            Level of the interval: over the drawn shapes (``interval="cluster-t"``)
            or zero width for an enumerated set (``"exact"``); see `_estimate`.

        Returns
        -------
        Estimate
        """
        return _estimate(
            self.probability,
            self.std_error,
            self.n_shapes,
            confidence,
            {
                "resolution": self.resolution,
                "discretization_error": self.discretization_error,
                "discretization_rms": self.discretization_rms,
            },
            sampled=self.sampled,
        )


def _estimate(
    p: np.ndarray,
    se: np.ndarray,
    n: int,
    confidence: float,
    extra: dict[str, object],
    *,
    sampled: bool | None = None,
) -> Estimate:
    """A grid `Estimate` with its interval.

    Drawn shapes (``sampled``; None: wherever ``se > 0`` somewhere): the Student-t interval of
    `planargrasp.estimators.intervals.shape_sampling_interval` over ``n`` shapes
    (``interval="cluster-t"``). An enumerated set: the exact value, zero width (``"exact"``).
    """
    confidence = _confidence(confidence)
    p, se = np.asarray(p, dtype=np.float64), np.asarray(se, dtype=np.float64)
    if sampled is None:
        sampled = bool(np.any(se > 0))
    if not sampled:
        return Estimate(p, se, p, p, int(n), "grid", confidence, extra, interval="exact")
    lower, upper = shape_sampling_interval(p, se, int(n), confidence=confidence)
    return Estimate(p, se, lower, upper, int(n), "grid", confidence, extra, interval="cluster-t")
