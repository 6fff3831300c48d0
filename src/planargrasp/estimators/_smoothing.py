"""Noise convolution of grid maps on the direction torus (cell-integrated wrapped normal)."""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import fft

from planargrasp.grasp.gripper import wrapped_normal_cdf


def _kernel(k: int, sigma: float) -> np.ndarray:
    """Cell-integrated wrapped normal: ``w[m] = P(eps mod 2 pi in [(m - 1) h, m h])``, (K,)."""
    edges = (2 * np.pi / k) * np.arange(-1, k)
    turns = np.floor((edges + np.pi) / (2 * np.pi))
    lifted = turns + wrapped_normal_cdf(edges - 2 * np.pi * turns, sigma=sigma)
    return np.diff(lifted)


@functools.lru_cache(maxsize=16)
def _spectra(k: int, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's half spectrum ``(K // 2 + 1,)`` and its 2-D separable product
    ``(K, K // 2 + 1)``, read-only (a planner smooths hundreds of maps with one kernel)."""
    w = _kernel(k, math.sqrt(variance))
    half = fft.rfft(w)
    both = fft.fft(w)[:, None] * half[None, :]
    half.flags.writeable = False
    both.flags.writeable = False
    return half, both


def smooth_cells(cell: np.ndarray, variance: float) -> np.ndarray:
    """Circular convolution of cell averages with the cell-integrated noise kernel."""
    k = cell.shape[0]
    half, both = _spectra(k, float(variance))
    if cell.ndim == 1:
        out = fft.irfft(fft.rfft(cell) * half, n=k)
    else:
        spectrum = fft.rfft2(cell)
        spectrum *= both
        # irfft2, in place: the complex inverse along axis 0, then the real one along axis 1.
        spectrum = fft.ifft(spectrum, axis=0, overwrite_x=True)
        out = fft.irfft(spectrum, n=k, axis=1, overwrite_x=True)
        out = 0.5 * (out + out.T)
    return np.clip(out, 0.0, 1.0)


def _mirror(upper: np.ndarray) -> np.ndarray:
    """The symmetric map from its upper triangle (diagonal included)."""
    full = upper + upper.T
    np.fill_diagonal(full, np.diagonal(upper))
    return full


@functools.lru_cache(maxsize=16)
def _shifted_spectra(k2: int, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """The ``K/2`` cells' kernels seen from the even and the odd ``K`` points, read-only: the
    full spectra (2, K/2) and the half spectra (2, K/2 // 2 + 1) of
    ``W_p[n] = w[2 n + p] + w[2 n + p - 1]`` (``w`` the ``K`` cells' kernel `_kernel`)."""
    k = 2 * k2
    w = _kernel(k, math.sqrt(variance))
    n = 2 * np.arange(k2)
    shifted = np.stack([w[(n + p) % k] + w[(n + p - 1) % k] for p in (0, 1)])
    full, half = fft.fft(shifted, axis=-1), fft.rfft(shifted, axis=-1)
    full.flags.writeable = False
    half.flags.writeable = False
    return full, half


def smooth_upsampled(cell: np.ndarray, variance: float) -> np.ndarray:
    """The map of cell averages at ``K/2`` evaluated on the ``K`` grid (the screen's ``Q'``).

    Each ``K/2`` cell ``[M H, (M + 1) H]`` (``H = 4 pi / K``) is the union of the ``K`` cells
    ``2 M`` and ``2 M + 1`` (``h = H / 2``), so the smoothed ``K/2`` map at the ``K`` grid point
    ``j h``, ``sum_M D_M P(j h - eps in cell M)``, is at an even ``j = 2 J`` the ``K/2`` map
    (`smooth_cells`, kernel ``W_0[n] = P(eps in [(2 n - 2) h, 2 n h])``) and at an odd ``j = 2 J
    + 1`` the convolution with the half-shifted kernel ``W_1[n] = P(eps in [(2 n - 1) h, (2 n +
    1) h])``: 2 convolutions at ``K/2`` in 1-D, 4 in 2-D (the kernel is separable), from one
    transform of the cells. It is `smooth_cells` at ``K`` of the ``K/2`` averages repeated
    twice along each axis (to rounding), for less.

    Parameters
    ----------
    cell : (K/2,) or (K/2, K/2) array
        Cell averages on the ``K/2`` grid (symmetric in 2-D).
    variance : float
        The direction noise's variance (> 0).

    Returns
    -------
    (K,) or (K, K) array
        In [0, 1].
    """
    k2 = cell.shape[0]
    full, half = _shifted_spectra(k2, float(variance))
    if cell.ndim == 1:
        spectrum = fft.rfft(cell)
        out = np.empty(2 * k2)
        for p in (0, 1):
            out[p::2] = fft.irfft(spectrum * half[p], n=k2)
    else:
        spectrum = fft.rfft2(cell)
        out = np.empty((2 * k2, 2 * k2))
        for p1 in (0, 1):  # the inverse along axis 0 once per row parity, then along axis 1
            rows = fft.ifft(spectrum * full[p1][:, None], axis=0, overwrite_x=True)
            for p2 in (0, 1):
                out[p1::2, p2::2] = fft.irfft(rows * half[p2][None, :], n=k2, axis=1)
    return np.clip(out, 0.0, 1.0)
