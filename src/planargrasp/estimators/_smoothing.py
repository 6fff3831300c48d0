"""Noise convolution of grid maps on the direction torus (cell-integrated wrapped normal)."""

from __future__ import annotations

import math

import numpy as np
from scipy import fft

from planargrasp.uncertainty.noise import wrapped_normal_cdf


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
