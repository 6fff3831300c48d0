"""Shared look of the figures: colormaps, tick labels, axes creation."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from planargrasp.errors import InputError

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["DEFAULT_CMAP", "PAPER_CMAP", "axes_or_new", "colormap", "radian_ticks"]

DEFAULT_CMAP = "viridis"
"""Perceptually uniform default for probability maps (dark = unlikely, yellow = likely)."""
PAPER_CMAP = "jet"
"""The paper's rainbow look (``cmap="paper"``): red = likely, blue = unlikely."""
_PI_TICKS = (np.arange(5) * np.pi / 2, ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])


def colormap(cmap: Any) -> Any:
    """A matplotlib colormap from ``None`` (default), ``"paper"``, a name or a Colormap."""
    import matplotlib as mpl

    if cmap is None:
        cmap = DEFAULT_CMAP
    elif isinstance(cmap, str) and cmap == "paper":
        cmap = PAPER_CMAP
    if isinstance(cmap, str):
        if cmap not in mpl.colormaps:
            raise InputError(
                f"expected 'paper' or a matplotlib colormap name, got {cmap!r}", source="cmap"
            )
        return mpl.colormaps[cmap]
    return cmap


def axes_or_new(ax: Axes | None) -> Axes:
    """``ax``, or the axes of a new pyplot figure."""
    if ax is not None:
        return ax
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("plotting needs matplotlib: pip install matplotlib") from err
    return plt.subplots()[1]


def radian_ticks(ax: Axes, which: str = "xy") -> None:
    """Ticks at multiples of pi/2 on the ``which`` axes."""
    if "x" in which:
        ax.set_xticks(*_PI_TICKS)
    if "y" in which:
        ax.set_yticks(*_PI_TICKS)
