"""Execution noise ``P(g_e | g_plan)`` of a two-finger approach (paper Eqs. 14-16).

A plan is a pair of finger directions ``theta1, theta2`` (radians, CCW from +x) whose lines meet at
an approach ``center``. `ExecutionNoise` draws executed approaches from it:

* ``"independent"`` (Eq. 15): each finger has its own actuator,
  ``theta_i_e = theta_i + eps_i`` with independent ``eps_i ~ N(0, variance)``.
* ``"parallel"`` (Eq. 16): one actuator drives both jaws in opposite directions,
  ``theta1_e = theta1 + eps`` and ``theta2_e = theta1_e + pi``; the plan's ``theta2`` is ignored.

Optionally the center itself is perturbed by isotropic Gaussian noise of standard deviation
``center_sigma`` (shape units). `wrapped_normal_cdf` gives the closed-form law of an angle error
modulo ``2 pi``, for checking estimators against exact answers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from planargrasp.errors import InputError

__all__ = ["GRIPPERS", "ExecutionNoise", "wrapped_normal_cdf"]

GRIPPERS: tuple[str, ...] = ("independent", "parallel")


def _nonnegative(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise InputError(f"expected a finite real number >= 0, got {value!r}", source=name)
    if value < 0:
        raise InputError(f"expected a finite real number >= 0, got {value!r}", source=name)
    return float(value)


@dataclass(frozen=True)
class ExecutionNoise:
    """Gaussian noise on the executed finger directions and approach center.

    Parameters
    ----------
    variance
        Variance of each angle error in rad**2 (the paper uses 0.05); finite and >= 0.
    gripper
        ``"independent"`` (Eq. 15: one actuator per finger) or ``"parallel"`` (Eq. 16: a parallel
        jaw gripper, ``theta2_e = theta1_e + pi``).
    center_sigma
        Standard deviation of the isotropic Gaussian noise on each coordinate of the approach
        center, in shape units; finite and >= 0 (0: the center is executed exactly).

    Examples
    --------
    >>> noise = ExecutionNoise(variance=0.05, gripper="parallel")
    >>> t1, t2, c = noise.sample(0.0, 0.0, [0.0, 0.0], n_samples=4, rng=0)
    >>> t1.shape, c.shape
    ((4,), (4, 2))
    >>> bool(np.all(t2 == t1 + np.pi))
    True
    """

    variance: float = 0.05
    gripper: Literal["independent", "parallel"] = "independent"
    center_sigma: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "variance", _nonnegative("variance", self.variance))
        object.__setattr__(self, "center_sigma", _nonnegative("center_sigma", self.center_sigma))
        if self.gripper not in GRIPPERS:
            raise InputError(
                f"expected one of {', '.join(map(repr, GRIPPERS))}, got {self.gripper!r}",
                source="gripper",
            )

    @property
    def sigma(self) -> float:
        """Standard deviation of each angle error, ``sqrt(variance)`` (rad)."""
        return math.sqrt(self.variance)

    def sample(
        self,
        theta1: ArrayLike,
        theta2: ArrayLike,
        center: ArrayLike,
        *,
        n_samples: int,
        rng: np.random.Generator | int | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Draw executed approaches for each planned one.

        Parameters
        ----------
        theta1, theta2
            Planned finger directions (radians, CCW from +x), broadcastable arrays. For the
            ``"parallel"`` gripper the values of ``theta2`` are ignored (``theta2_e`` follows
            ``theta1_e + pi``); its shape still joins the broadcast.
        center
            Planned approach center, shape ``(..., 2)``.
        n_samples
            Number of executed approaches per plan, an integer >= 1.
        rng
            Seed or `numpy.random.Generator`, passed to `numpy.random.default_rng`.

        Returns
        -------
        theta1_e, theta2_e : ndarray, shape ``(*plan_shape, n_samples)``
            Executed directions, not wrapped (``theta + error``; wrap with ``np.mod`` if needed).
            ``plan_shape`` is the broadcast of ``theta1``, ``theta2`` and ``center[..., 0]``.
        center_e : ndarray, shape ``(*plan_shape, n_samples, 2)``
            Executed approach centers.

        Raises
        ------
        InputError
            If ``center`` does not end in an axis of length 2, the shapes do not broadcast or
            ``n_samples`` is not a positive integer.
        """
        if isinstance(n_samples, bool) or not isinstance(n_samples, Integral) or n_samples < 1:
            raise InputError(f"expected an integer >= 1, got {n_samples!r}", source="n_samples")
        theta1 = np.asarray(theta1, dtype=np.float64)
        theta2 = np.asarray(theta2, dtype=np.float64)
        center = np.asarray(center, dtype=np.float64)
        if center.ndim == 0 or center.shape[-1] != 2:
            raise InputError(f"expected shape (..., 2), got {center.shape}", source="center")
        try:
            plan_shape = np.broadcast_shapes(theta1.shape, theta2.shape, center.shape[:-1])
        except ValueError:
            raise InputError(
                f"expected broadcastable plan shapes, got theta1 {theta1.shape}, "
                f"theta2 {theta2.shape} and center {center.shape}",
                source="theta1, theta2, center",
            ) from None
        rng = np.random.default_rng(rng)
        shape = (*plan_shape, int(n_samples))
        theta1_e = np.broadcast_to(theta1[..., None], shape) + rng.normal(0.0, self.sigma, shape)
        if self.gripper == "parallel":
            theta2_e = theta1_e + np.pi
        else:
            theta2_e = np.broadcast_to(theta2[..., None], shape) + rng.normal(0, self.sigma, shape)
        center_e = np.broadcast_to(center[..., None, :], (*shape, 2)).copy()
        if self.center_sigma > 0:
            center_e += rng.normal(0.0, self.center_sigma, center_e.shape)
        return theta1_e, theta2_e, center_e


_FOURIER_SIGMA = math.pi  # above it the Fourier series needs <= 3 terms, the images >= 6


def wrapped_normal_cdf(x: ArrayLike, *, sigma: float) -> NDArray[np.float64]:
    """CDF of a zero-mean normal angle error wrapped to ``[-pi, pi)``.

    ``P(wrap(eps) <= x)`` for ``eps ~ N(0, sigma**2)`` and ``wrap(a) = (a + pi) mod 2 pi - pi``,
    by the method of images: ``sum_k Phi((x + 2 pi k) / sigma) - Phi((2 pi k - pi) / sigma)``,
    with enough terms ``k`` for double precision; for ``sigma > pi`` by the Fourier series
    ``(x + pi) / (2 pi) + sum_n exp(-n**2 sigma**2 / 2) sin(n x) / (pi n)`` (terms while
    ``n sigma <= 9``, so any finite ``sigma`` costs a few terms: a huge one is uniform).

    Parameters
    ----------
    x
        Angles in radians, any shape; 0 below ``-pi`` and 1 from ``pi`` on.
    sigma
        Standard deviation of the unwrapped error (rad), finite and >= 0; 0 gives a unit step at 0.

    Returns
    -------
    cdf : ndarray of float, shape of ``x``

    Examples
    --------
    >>> round(float(wrapped_normal_cdf(0.0, sigma=1.0)), 12)
    0.5
    """
    sigma = _nonnegative("sigma", sigma)
    x = np.asarray(x, dtype=np.float64)
    inside = np.clip(x, -np.pi, np.pi)
    if sigma == 0:
        cdf = (inside >= 0).astype(np.float64)
    elif sigma > _FOURIER_SIGMA:  # the Fourier series: a few terms (none for sigma > 9)
        n = np.arange(1, math.ceil(9.0 / sigma) + 1)
        weight = np.exp(-0.5 * (n * sigma) ** 2) / (np.pi * n)
        cdf = (inside + np.pi) / (2 * np.pi) + np.sum(weight * np.sin(inside[..., None] * n), -1)
    else:
        k_max = math.ceil(9 * sigma / (2 * np.pi)) + 1
        k = np.arange(-k_max, k_max + 1)
        shifts = 2 * np.pi * k
        cdf = np.sum(
            ndtr((inside[..., None] + shifts) / sigma) - ndtr((shifts - np.pi) / sigma), axis=-1
        )
    cdf = np.where(x < -np.pi, 0.0, np.where(x >= np.pi, 1.0, np.clip(cdf, 0.0, 1.0)))
    return np.asarray(np.where(np.isnan(x), np.nan, cdf))
