"""Composite figures of the paper (Figs. 8, 10, 11, 13, 14), built from `plot` panels.

Each ``figure_*(..., fig=None)`` fills a `matplotlib.figure.Figure` (a new one, not registered
with pyplot, unless ``fig`` is given) and returns it; nothing is shown or saved.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.planning.partners import closure_partners
from planargrasp.report.plot import (
    plot_contacts,
    plot_map,
    plot_parallel,
    plot_parallel_map,
    plot_partners,
)
from planargrasp.shape.spline import ClosedBSpline

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["figure_maps", "figure_parallel", "figure_partners"]


def _figure(fig: Any, figsize: tuple[float, float]) -> Any:
    """A new `matplotlib.figure.Figure` (not registered with pyplot) unless one is given."""
    if fig is not None:
        return fig
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def figure_maps(
    ds: xr.Dataset,
    spline: ClosedBSpline,
    *,
    c: Sequence[float] = (-0.5, 0.0, 0.5),
    n_directions: int = 21,
    title: str | None = None,
    fig: Any = None,
) -> Any:
    """Maps at a few centers beside a typical shape with the sampled contacts (Figs. 10, 11).

    Row ``r``: the shape with the contacts of ``n_directions`` directions ``2 pi k / n``
    (the paper: 21, about 0.3 rad) from center ``c[r]``, and the map at that center.

    Returns
    -------
    matplotlib Figure
    """
    fig = _figure(fig, (7.5, 3.0 * len(c)))
    axes = fig.subplots(len(c), 2, squeeze=False, width_ratios=[1, 1.15])
    theta = 2 * np.pi * np.arange(n_directions) / n_directions
    for row, value in zip(axes, c, strict=True):
        sel = ds.sel(center=value, method="nearest")
        center = (float(sel["center_x"]), float(sel["center_y"]))
        plot_contacts(spline, center, theta, ax=row[0])
        row[0].set_title(f"contacts from c = {float(sel['center']):+.2f}", fontsize="small")
        plot_map(ds, center=value, ax=row[1])
    if title:
        fig.suptitle(title)
    return fig


def figure_partners(
    spline: ClosedBSpline,
    center: ArrayLike,
    *,
    mu: float = 1.0,
    n_directions: int = 21,
    theta1: Sequence[float] | None = None,
    title: str | None = None,
    fig: Any = None,
) -> Any:
    """Case I / case II: two first-finger choices and their closing partners (Figs. 8, 13).

    By default case I is the first-finger direction (of ``n_directions``) with the most
    force-closure partners, case II the one with the fewest but at least one: both are
    feasible in a standard analysis, case I survives more perturbations.

    Returns
    -------
    matplotlib Figure
    """
    theta = 2 * np.pi * np.arange(n_directions) / n_directions
    if theta1 is None:
        counts = np.array([closure_partners(spline, center, t, theta, mu=mu)[2].sum()
                           for t in theta])  # fmt: skip
        feasible = np.flatnonzero(counts > 0)
        if feasible.size == 0:
            raise InputError("no first-finger direction has a force-closure partner", source="mu")
        theta1 = (theta[feasible[np.argmax(counts[feasible])]],
                  theta[feasible[np.argmin(counts[feasible])]])  # fmt: skip
    box = np.ptp(spline.sample(200), axis=0)
    fig = _figure(fig, (6.0, len(theta1) * (0.9 + 5.2 * float(box[1] / box[0]))))
    axes = fig.subplots(len(theta1), 1, squeeze=False)[:, 0]
    for k, (ax, t) in enumerate(zip(axes, theta1, strict=True)):
        plot_partners(spline, center, t, theta, mu=mu, ax=ax)
        ax.set_title(f"case {'I' * (k + 1)}: " + r"$\theta_1$" + f" = {t:.2f} rad",
                     fontsize="small")  # fmt: skip
    if title:
        fig.suptitle(title)
    return fig


def figure_parallel(
    ds: xr.Dataset,
    spline: ClosedBSpline,
    *,
    c: Sequence[float] = (-0.5, 0.0, 0.5),
    n_pairs: int = 11,
    title: str | None = None,
    fig: Any = None,
) -> Any:
    """Parallel-jaw results (Fig. 14): contact pairs, the map over (theta1, c), curves.

    The shape panel shows ``n_pairs`` jaw directions over ``[0, pi)`` (the paper: 11 pairs,
    0.2856 rad apart) from the center of mass; pair ``i`` is the contacts ``(i, i)``.

    Returns
    -------
    matplotlib Figure
    """
    fig = _figure(fig, (12.5, 3.8))
    axes = fig.subplots(1, 3, width_ratios=[0.8, 1.2, 1.2])
    sel = ds.sel(center=0.0, method="nearest")
    center = (float(sel["center_x"]), float(sel["center_y"]))
    plot_contacts(spline, center, np.pi * np.arange(n_pairs) / n_pairs, parallel=True, ax=axes[0])
    axes[0].set_title(f"{n_pairs} jaw pairs (i, i) from c = 0", fontsize="small")
    plot_parallel_map(ds, ax=axes[1])
    plot_parallel(ds, centers=c, ax=axes[2])
    if title:
        fig.suptitle(title)
    return fig
