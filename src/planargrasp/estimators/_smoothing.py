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
def _shifted_spectra(kc: int, variance: float, factor: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The ``K/F`` cells' kernels seen from the ``F`` phases of the ``K`` points (``K = F kc``),
    read-only: the full spectra (F, kc) and the half spectra (F, kc // 2 + 1) of ``W_p[n] =
    w[F n + p] + w[F n + p - 1] + ... + w[F n + p - F + 1]`` (``w`` the ``K`` cells' kernel
    `_kernel`; ``F = 2``: ``W_p[n] = w[2 n + p] + w[2 n + p - 1]``)."""
    k = factor * kc
    w = _kernel(k, math.sqrt(variance))
    n = factor * np.arange(kc)
    shifted = np.stack([sum(w[(n + p - q) % k] for q in range(factor)) for p in range(factor)])
    full, half = fft.fft(shifted, axis=-1), fft.rfft(shifted, axis=-1)
    full.flags.writeable = False
    half.flags.writeable = False
    return full, half


def smooth_upsampled(cell: np.ndarray, variance: float, *, factor: int = 2) -> np.ndarray:
    """The map of cell averages at ``K/F`` evaluated on the ``K`` grid (the screen's ``Q'``).

    Each ``K/F`` cell ``[M H, (M + 1) H]`` (``H = F h``, ``h = 2 pi / K``) is the union of the
    ``K`` cells ``F M`` to ``F M + F - 1``, so the smoothed ``K/F`` map at the ``K`` grid point
    ``j h``, ``sum_M D_M P(j h - eps in cell M)``, is at ``j = F J + p`` (phase ``p = 0 .. F -
    1``) the convolution of the cells with the kernel shifted by ``p`` fine cells, ``W_p[n] =
    P(eps in [(F n + p - F) h, (F n + p) h])``: at ``p = 0`` the ``K/F`` map itself
    (`smooth_cells`). That is ``F`` convolutions at ``K/F`` in 1-D, ``F**2`` in 2-D (the kernel
    is separable), from one transform of the cells. It is `smooth_cells` at ``K`` of the
    ``K/F`` averages repeated ``F`` times along each axis (to rounding), for less.

    Parameters
    ----------
    cell : (K/F,) or (K/F, K/F) array
        Cell averages on the ``K/F`` grid (symmetric in 2-D).
    variance : float
        The direction noise's variance (> 0).
    factor : int
        ``F >= 2``, the fine cells per coarse cell along each axis.

    Returns
    -------
    (K,) or (K, K) array
        In [0, 1].
    """
    kc, f = cell.shape[0], int(factor)
    full, half = _shifted_spectra(kc, float(variance), f)
    if cell.ndim == 1:
        spectrum = fft.rfft(cell)
        out = np.empty(f * kc)
        for p in range(f):
            out[p::f] = fft.irfft(spectrum * half[p], n=kc)
    else:
        spectrum = fft.rfft2(cell)
        out = np.empty((f * kc, f * kc))
        for p1 in range(f):  # the inverse along axis 0 once per row phase, then along axis 1
            rows = fft.ifft(spectrum * full[p1][:, None], axis=0, overwrite_x=True)
            for p2 in range(f):
                out[p1::f, p2::f] = fft.irfft(rows * half[p2][None, :], n=kc, axis=1)
    return np.clip(out, 0.0, 1.0)
