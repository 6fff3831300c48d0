"""Probability-map panels (Figs. 10, 11, 14): ``plot_*(ds, ..., ax=None)`` returns the artist.

Cells are drawn at their true positions with `matplotlib.axes.Axes.pcolormesh`: the direction
cells are centred on the grid's directions with edges halfway between neighbours (periodic), and
the approach centers of the parallel-jaw map, often unevenly spaced, are mesh rows at their own
offsets, shaded linearly between them, so that no edge is invented where the spacing changes.
The default colormap is perceptually uniform (viridis); ``cmap="paper"`` gives the paper's look.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.report._style import axes_or_new, colormap, radian_ticks

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.axes import Axes
    from matplotlib.collections import QuadMesh

__all__ = ["angle_edges", "plot_map", "plot_parallel", "plot_parallel_map"]


def angle_edges(theta: ArrayLike) -> np.ndarray:
    """Cell edges of a periodic grid of directions: halfway between neighbours, wrapping at 2 pi.

    Parameters
    ----------
    theta : (K,) array
        Increasing directions in radians, within one turn.

    Returns
    -------
    (K + 1,) array
        Edges; cell ``k`` is ``[edges[k], edges[k + 1]]`` and contains ``theta[k]``.
    """
    theta = np.asarray(theta, dtype=float)
    if theta.size == 1:
        return theta[0] + np.array([-np.pi, np.pi])
    gap = theta[0] + 2 * np.pi - theta[-1]
    mid = (theta[1:] + theta[:-1]) / 2
    return np.concatenate([[theta[0] - gap / 2], mid, [theta[-1] + gap / 2]])


def plot_map(
    ds: xr.Dataset, *, center: float, cmap: Any = None, ax: Axes | None = None
) -> QuadMesh:
    """The probability map at one center over ``(theta1, theta2)`` (Figs. 10, 11).

    Parameters
    ----------
    ds : xarray.Dataset
        Independent-gripper maps (`planargrasp.planning.maps.probability_maps`).
    center : float
        Offset ``c`` (units of sqrt(lambda1)); the nearest center of ``ds`` is drawn.
    cmap : str or Colormap, optional
        Default viridis; ``"paper"`` for the paper's rainbow.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib QuadMesh
        The cells (``theta1`` along x, ``theta2`` along y, centred on the grid directions),
        with a colorbar beside ``ax``.
    """
    if "theta2" not in ds["probability"].dims:
        raise InputError("expected independent-gripper maps, got parallel-jaw maps", source="ds")
    ax = axes_or_new(ax)
    sel = ds.sel(center=center, method="nearest")
    e1, e2 = angle_edges(ds["theta1"].values), angle_edges(ds["theta2"].values)
    z = sel["probability"].transpose("theta2", "theta1").values
    mesh = ax.pcolormesh(e1, e2, z, cmap=colormap(cmap), vmin=0, vmax=1, shading="flat")
    ax.figure.colorbar(mesh, ax=ax, label="P(force closure)")
    radian_ticks(ax)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$\theta_1$ (rad)")
    ax.set_ylabel(r"$\theta_2$ (rad)")
    ax.set_title(f"c = {float(sel['center']):+.2f}" + r" $\sqrt{\lambda_1}$", fontsize="small")
    return mesh


def _has_band(lower: np.ndarray, upper: np.ndarray) -> bool:
    width = np.asarray(upper) - np.asarray(lower)
    return bool(np.any(np.isfinite(width) & (width > 1e-9)))


def plot_parallel(
    ds: xr.Dataset, *, centers: ArrayLike | None = None, ax: Axes | None = None
) -> Axes:
    """Parallel-jaw probability against the jaw direction ``theta1``, one curve per center.

    The ``lower``/``upper`` interval is shaded where it has non-zero width; an exact grid map
    over a finite class has none, and the panel then says so instead of drawing an empty band.

    Parameters
    ----------
    ds : xarray.Dataset
        Parallel-jaw maps (dims ``center``, ``theta1``).
    centers : (m,) array_like, optional
        Offsets ``c`` to draw (the nearest ones of ``ds``); default all.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib Axes
    """
    if "theta2" in ds["probability"].dims:
        raise InputError("expected parallel-jaw maps, got independent-gripper maps", source="ds")
    ax = axes_or_new(ax)
    cs = ds["center"].values if centers is None else np.atleast_1d(centers)
    theta = ds["theta1"].values
    banded = False
    for value in cs:
        sel = ds.sel(center=value, method="nearest")
        (line,) = ax.plot(
            theta, sel["probability"], lw=1.4, label=f"c = {float(sel['center']):+.2f}"
        )
        if _has_band(sel["lower"].values, sel["upper"].values):
            banded = True
            ax.fill_between(
                theta, sel["lower"], sel["upper"], color=line.get_color(), alpha=0.2, lw=0
            )
    note = "shaded: confidence interval" if banded else "exact over the class (no interval)"
    ax.text(
        0.99,
        0.02,
        note,
        transform=ax.transAxes,
        ha="right",
        va="bottom",
        fontsize="x-small",
        color="0.35",
    )
    radian_ticks(ax, "x")
    ax.set_xlim(0, 2 * np.pi)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(r"jaw direction $\theta_1$ (rad; $\theta_2 = \theta_1 + \pi$)")
    ax.set_ylabel("P(force closure)")
    ax.legend(
        fontsize="x-small",
        title=r"center ($\sqrt{\lambda_1}$)",
        title_fontsize="x-small",
        loc="upper right",
    )
    ax.grid(alpha=0.3)
    return ax


def plot_parallel_map(ds: xr.Dataset, *, cmap: Any = None, ax: Axes | None = None) -> QuadMesh:
    """Parallel-jaw probability over jaw direction and approach center (Fig. 14), with colorbar.

    The rows of the mesh are the computed centers at their true offsets, shaded linearly in
    between (no blocks, no edge where the spacing of the centers changes); the centers are
    marked as ticks on the right edge.

    Parameters
    ----------
    ds : xarray.Dataset
        Parallel-jaw maps (dims ``center``, ``theta1``), at least two centers.
    cmap : str or Colormap, optional
        Default viridis; ``"paper"`` for the paper's rainbow.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib QuadMesh
    """
    if "theta2" in ds["probability"].dims:
        raise InputError("expected parallel-jaw maps, got independent-gripper maps", source="ds")
    c = ds["center"].values
    if c.size < 2:
        raise InputError(f"expected maps at >= 2 centers, got {c.size}", source="ds")
    ax = axes_or_new(ax)
    theta = ds["theta1"].values
    z = ds["probability"].transpose("center", "theta1").values
    # Periodic in theta: repeat the first column at theta + 2 pi.
    x = np.append(theta, theta[0] + 2 * np.pi)
    z = np.concatenate([z, z[:, :1]], axis=1)
    mesh = ax.pcolormesh(x, c, z, cmap=colormap(cmap), vmin=0, vmax=1, shading="gouraud")
    ax.figure.colorbar(mesh, ax=ax, label="P(force closure)")
    ax.plot(np.full(c.size, x[-1]), c, "_", color="k", ms=6, clip_on=False)
    radian_ticks(ax, "x")
    ax.set_xlim(theta[0], x[-1])
    ax.set_xlabel(r"jaw direction $\theta_1$ (rad)")
    ax.set_ylabel(r"approach center c ($\sqrt{\lambda_1}$)")
    return mesh
