"""Composite figures of the paper (Figs. 8, 10, 11, 13, 14), built from the panels, and saving.

Each ``figure_*(..., fig=None)`` fills a `matplotlib.figure.Figure` (a new one, not registered
with pyplot, unless ``fig`` is given) and returns it; nothing is shown. `save_figure` writes
one at a stated resolution (default `DEFAULT_DPI`), as PNG or as vector PDF/SVG.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.planning.partners import closure_partners
from planargrasp.report.mapplot import plot_map, plot_parallel, plot_parallel_map
from planargrasp.report.plot import plot_contacts, plot_partners
from planargrasp.shape.spline import ClosedBSpline

if TYPE_CHECKING:
    import xarray as xr

__all__ = [
    "DEFAULT_DPI",
    "FIGURE_FORMATS",
    "figure_maps",
    "figure_parallel",
    "figure_partners",
    "save_figure",
    "settings_label",
]

DEFAULT_DPI = 150
"""Default resolution of raster figures (dots per inch), for print and the screen alike."""
FIGURE_FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
"""Formats `save_figure` writes: PNG (raster, ``dpi``) and the vector formats PDF and SVG."""


def save_figure(
    fig: Any,
    path: str | os.PathLike[str],
    *,
    dpi: int = DEFAULT_DPI,
    format: str | None = None,
) -> Path:
    """Write a figure as PNG (at ``dpi``) or as vector PDF or SVG.

    Parameters
    ----------
    fig : matplotlib Figure
        The figure.
    path : path
        Target file; its suffix gives the format unless ``format`` is given.
    dpi : int
        Dots per inch of raster output (and of images embedded in vector output), >= 30.
    format : {"png", "pdf", "svg"}, optional
        Output format.

    Returns
    -------
    Path
        The path written.
    """
    path = Path(path)
    fmt = (format or path.suffix.lstrip(".") or "png").lower()
    if fmt not in FIGURE_FORMATS:
        raise InputError(
            f"expected a figure format in {', '.join(FIGURE_FORMATS)}, got {fmt!r}",
            source=str(path),
        )
    if isinstance(dpi, bool) or not isinstance(dpi, int) or dpi < 30:
        raise InputError(f"expected an integer dpi >= 30, got {dpi!r}", source="dpi")
    fig.savefig(path, format=fmt, dpi=dpi)
    return path


def _figure(fig: Any, figsize: tuple[float, float]) -> Any:
    """A new `matplotlib.figure.Figure` (not registered with pyplot) unless one is given."""
    if fig is not None:
        return fig
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def settings_label(ds: xr.Dataset) -> str:
    """The settings of a map dataset in one line, for titles (from its attributes).

    Parameters
    ----------
    ds : xarray.Dataset
        Maps from `planargrasp.planning.maps.probability_maps`.

    Returns
    -------
    str
        E.g. ``"grid estimator, mu = 1, variance = 0.05 rad^2, 180 directions, 20 shapes"``;
        attributes that are missing are left out.
    """
    a = ds.attrs
    parts = [f"{a['estimator']} estimator"] if "estimator" in a else []
    parts += [f"mu = {a['mu']:g}"] if "mu" in a else []
    parts += [f"variance = {a['variance']:g} rad²"] if "variance" in a else []
    parts.append(f"{ds.sizes['theta1']} directions")
    if m := re.match(r"ShapeSet\((\d+) shapes", str(a.get("shape_model", ""))):
        parts.append(f"{m.group(1)} shapes")
    return ", ".join(parts)


def _title(fig: Any, title: str | None, ds: xr.Dataset) -> None:
    settings = settings_label(ds)
    fig.suptitle(f"{title}\n{settings}" if title else settings, fontsize="medium")


def figure_maps(
    ds: xr.Dataset,
    spline: ClosedBSpline,
    *,
    c: Sequence[float] = (-0.5, 0.0, 0.5),
    n_directions: int = 21,
    cmap: Any = None,
    title: str | None = None,
    fig: Any = None,
) -> Any:
    """Maps at a few centers beside a typical shape with the sampled contacts (Figs. 10, 11).

    Row ``r``: the shape with the contacts of ``n_directions`` directions ``2 pi k / n``
    (the paper: 21, about 0.3 rad) from center ``c[r]``, and the map at that center.

    Parameters
    ----------
    ds : xarray.Dataset
        Independent-gripper maps (`planargrasp.planning.maps.probability_maps`).
    spline : ClosedBSpline
        The shape drawn with its contacts (e.g. the class's typical shape).
    c : sequence of float
        Center offsets, one row each (the nearest centers of ``ds``).
    n_directions : int
        Directions whose contacts are drawn.
    cmap : str or Colormap, optional
        Map colormap: default viridis, ``"paper"`` for the paper's rainbow.
    title : str, optional
        Figure title (say the class); a second line states the settings (`settings_label`).
    fig : matplotlib Figure, optional
        Figure to fill; default a new one.

    Returns
    -------
    matplotlib Figure
    """
    fig = _figure(fig, (9.0, 0.6 + 4.0 * len(c)))
    axes = fig.subplots(len(c), 2, squeeze=False, width_ratios=[1.25, 1])
    theta = 2 * np.pi * np.arange(n_directions) / n_directions
    for row, value in zip(axes, c, strict=True):
        sel = ds.sel(center=value, method="nearest")
        center = (float(sel["center_x"]), float(sel["center_y"]))
        plot_contacts(spline, center, theta, ax=row[0])
        row[0].set_title(f"contacts from c = {float(sel['center']):+.2f}", fontsize="small")
        plot_map(ds, center=value, cmap=cmap, ax=row[1])
    _title(fig, title, ds)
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

    Parameters
    ----------
    spline : ClosedBSpline
        The shape.
    center : (2,) array_like
        Approach center.
    mu : float
        Coulomb friction coefficient.
    n_directions : int
        Sampled directions ``2 pi k / n`` of both fingers.
    theta1 : sequence of float, optional
        First-finger directions, one panel each; default case I and case II as above.
    title : str, optional
        Figure title (say the class); a second line states the settings.
    fig : matplotlib Figure, optional
        Figure to fill; default a new one.

    Returns
    -------
    matplotlib Figure
    """
    theta = 2 * np.pi * np.arange(n_directions) / n_directions
    if theta1 is None:
        counts = np.array(
            [closure_partners(spline, center, t, theta, mu=mu)[2].sum() for t in theta]
        )
        feasible = np.flatnonzero(counts > 0)
        if feasible.size == 0:
            raise InputError("no first-finger direction has a force-closure partner", source="mu")
        theta1 = (
            theta[feasible[np.argmax(counts[feasible])]],
            theta[feasible[np.argmin(counts[feasible])]],
        )
    box = np.ptp(spline.sample(200), axis=0)
    fig = _figure(fig, (6.0, len(theta1) * (0.9 + 5.2 * float(box[1] / box[0]))))
    axes = fig.subplots(len(theta1), 1, squeeze=False)[:, 0]
    for k, (ax, t) in enumerate(zip(axes, theta1, strict=True)):
        plot_partners(spline, center, t, theta, mu=mu, ax=ax)
        ax.set_title(
            f"case {'I' * (k + 1)}: " + r"$\theta_1$" + f" = {t:.2f} rad", fontsize="small"
        )
    settings = f"mu = {mu:g}, {n_directions} directions, no execution noise"
    fig.suptitle(f"{title}\n{settings}" if title else settings, fontsize="medium")
    return fig


def figure_parallel(
    ds: xr.Dataset,
    spline: ClosedBSpline,
    *,
    c: Sequence[float] = (-0.5, 0.0, 0.5),
    n_pairs: int = 11,
    cmap: Any = None,
    title: str | None = None,
    fig: Any = None,
) -> Any:
    """Parallel-jaw results (Fig. 14): contact pairs, the map over (theta1, c), curves.

    The shape panel shows ``n_pairs`` jaw directions over ``[0, pi)`` (the paper: 11 pairs,
    0.2856 rad apart) from the center of mass; pair ``i`` is the contacts ``(i, i)``.

    Parameters
    ----------
    ds : xarray.Dataset
        Parallel-jaw maps at several centers.
    spline : ClosedBSpline
        The shape drawn with its jaw contacts.
    c : sequence of float
        Centers whose curves are drawn.
    n_pairs : int
        Jaw directions drawn on the shape.
    cmap : str or Colormap, optional
        Map colormap: default viridis, ``"paper"`` for the paper's rainbow.
    title : str, optional
        Figure title (say the class); a second line states the settings (`settings_label`).
    fig : matplotlib Figure, optional
        Figure to fill; default a new one.

    Returns
    -------
    matplotlib Figure
    """
    fig = _figure(fig, (14.0, 4.4))
    axes = fig.subplots(1, 3, width_ratios=[1.1, 1.2, 1.2])
    sel = ds.sel(center=0.0, method="nearest")
    center = (float(sel["center_x"]), float(sel["center_y"]))
    plot_contacts(spline, center, np.pi * np.arange(n_pairs) / n_pairs, parallel=True, ax=axes[0])
    axes[0].set_title(f"{n_pairs} jaw pairs (i, i) from c = 0", fontsize="small")
    plot_parallel_map(ds, cmap=cmap, ax=axes[1])
    plot_parallel(ds, centers=c, ax=axes[2])
    _title(fig, title, ds)
    return fig
