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
