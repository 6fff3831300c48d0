"""Figures of the paper (Figs. 3, 4, 8-14): ``plot_*(..., ax=None)`` draws and returns the artist.

Matplotlib is imported inside the functions (``pip install matplotlib``); with ``ax=None`` a new
figure is made with `matplotlib.pyplot.subplots`, nothing is shown or saved. Angles are in
radians, CCW from +x; shapes are drawn in their own (aligned) frame with equal axis scales.

The composite ``figure_*`` functions, built on these panels, live in `planargrasp.report.figures`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.planning.centers import ClassAxis, class_axis, shape_set
from planargrasp.planning.maps import integrated_score
from planargrasp.planning.partners import closure_partners
from planargrasp.shape.spline import ClosedBSpline

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.axes import Axes
    from matplotlib.collections import QuadMesh
    from matplotlib.image import AxesImage

__all__ = [
    "plot_class",
    "plot_contacts",
    "plot_fit",
    "plot_integrated",
    "plot_map",
    "plot_parallel",
    "plot_parallel_map",
    "plot_partners",
    "plot_shape",
]

_PI_TICKS = (np.arange(5) * np.pi / 2, ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])
_CMAP = "turbo"  # red = likely force closure, blue = unlikely, as in the paper's maps


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("plotting needs matplotlib: pip install matplotlib") from err
    return plt.subplots()[1]


def _radian_ticks(ax: Axes, which: str = "xy") -> None:
    if "x" in which:
        ax.set_xticks(*_PI_TICKS)
    if "y" in which:
        ax.set_yticks(*_PI_TICKS)


def _outline(spline: ClosedBSpline, n: int = 400) -> np.ndarray:
    p = spline.sample(n)
    return np.vstack([p, p[:1]])


def plot_shape(spline: ClosedBSpline, *, ax: Axes | None = None, **line_kw: Any) -> Axes:
    """Outline of one shape (closed), equal aspect; ``line_kw`` goes to ``ax.plot``."""
    ax = _axes(ax)
    p = _outline(spline)
    ax.plot(p[:, 0], p[:, 1], **{"color": "k", "lw": 1.0, **line_kw})
    ax.set_aspect("equal")
    return ax


def plot_class(
    shapes: Any,
    *,
    c: ArrayLike = (-0.5, 0.0, 0.5),
    highlight: int | None = None,
    axis: ClassAxis | None = None,
    ax: Axes | None = None,
) -> Axes:
    """The aligned class, its second-moment ellipse, principal axes and centers (Figs. 3, 9).

    Parameters
    ----------
    shapes : ShapeSet or sequence of ClosedBSpline / AlignedShape
        Aligned shapes, all drawn in light gray.
    c : (m,) array_like
        Approach-center offsets in units of ``sqrt(lambda1)``: 0 is drawn as the star (center of
        mass), ``-0.5`` as a triangle, ``+0.5`` as a pentagram (Fig. 9), others as dots.
    highlight : int, optional
        Index of a shape drawn in black (e.g. `planargrasp.planning.centers.typical_shape`).
    axis : ClassAxis, optional
        Default: `planargrasp.planning.centers.class_axis` of ``shapes``.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    from matplotlib.patches import Ellipse

    ax = _axes(ax)
    model = shape_set(shapes)
    axis = class_axis(model) if axis is None else axis
    splines = list(model.enumerate()[0])
    for i, s in enumerate(splines):
        p = _outline(s)
        if i != highlight:
            ax.plot(p[:, 0], p[:, 1], color="0.6", lw=0.6, alpha=0.7)
    if highlight is not None:
        p = _outline(splines[highlight])
        ax.plot(p[:, 0], p[:, 1], color="k", lw=1.2, label="typical shape")
    l1, l2 = np.sqrt(axis.eigenvalues)
    angle = np.degrees(np.arctan2(axis.axis[1], axis.axis[0]))
    ax.add_patch(
        Ellipse(axis.center, 2 * l1, 2 * l2, angle=angle, fill=False, color="tab:blue", lw=1.5,
                label=r"second moment (semi-axes $\sqrt{\lambda_1}, \sqrt{\lambda_2}$)")
    )  # fmt: skip
    for vec, half in ((axis.axis, l1), (axis.minor, l2)):
        ends = axis.center + np.outer([-1.2, 1.2], vec * half)
        ax.plot(ends[:, 0], ends[:, 1], "--", color="tab:blue", lw=0.8)
    c = np.atleast_1d(np.asarray(c, dtype=float))
    pts = axis.centers(c)
    marks = {0.0: ("*", "center of mass"), -0.5: ("^", r"$-\sqrt{\lambda_1}/2$"),
             0.5: ("p", r"$+\sqrt{\lambda_1}/2$")}  # fmt: skip
    other = [i for i, v in enumerate(c) if not any(np.isclose(v, m) for m in marks)]
    if other:
        ax.plot(pts[other, 0], pts[other, 1], ".", color="tab:red", ms=5,
                label=f"approach centers ({len(c)})")  # fmt: skip
    for value, (marker, label) in marks.items():
        hit = np.flatnonzero(np.isclose(c, value))
        if hit.size:
            ax.plot(*pts[hit[0]], marker, color="tab:red", ms=11, mec="k", label=label)
    ax.set_aspect("equal")
    ax.set_xlabel(r"x (aligned, units of $\sqrt{\lambda_1}$)")
    ax.set_ylabel("y")
    _legend_below(ax, offset=-0.3)
    return ax


def _legend_below(ax: Axes, *, offset: float = -0.12, ncol: int = 3) -> None:
    """A frameless legend under the axes, so it never hides the data."""
    ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, offset), ncol=ncol,
              frameon=False)  # fmt: skip


def plot_fit(
    image_mask: ArrayLike | None,
    contour: Any,
    spline: ClosedBSpline,
    *,
    pixel_size: float = 1.0,
    ax: Axes | None = None,
) -> Axes:
    """A spline fit over its silhouette (Fig. 4): image, boundary chain, spline.

    Parameters
    ----------
    image_mask : (H, W) array or None
        The silhouette (bool mask or gray image, row 0 at the top); None draws no image.
    contour : Contour or (N, 2) array
        Boundary chain in the shape frame, ``x = col * pixel_size``,
        ``y = (H - 1 - row) * pixel_size`` (blue dashed line).
    spline : ClosedBSpline
        The fit in the same frame (red line).
    pixel_size : float
        Length of a pixel in the shape frame.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    ax = _axes(ax)
    points = np.asarray(getattr(contour, "points", contour), dtype=float)
    if points.ndim != 2 or points.shape[-1] != 2:
        raise InputError(f"expected (N, 2) points, got shape {points.shape}", source="contour")
    if image_mask is not None:
        image = np.asarray(image_mask, dtype=float)
        if image.ndim != 2:
            raise InputError(f"expected a 2-D image, got shape {image.shape}", source="image_mask")
        h, w = image.shape
        extent = (-0.5 * pixel_size, (w - 0.5) * pixel_size, -0.5 * pixel_size,
                  (h - 0.5) * pixel_size)  # fmt: skip
        ax.imshow(image, cmap="gray_r", vmin=0, vmax=max(1.0, image.max()) * 2.5,
                  extent=extent, origin="upper", interpolation="nearest")  # fmt: skip
    closed = np.vstack([points, points[:1]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.08 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    p = _outline(spline, 4 * spline.n_ctrl)
    ax.plot(p[:, 0], p[:, 1], color="tab:red", lw=2.6, alpha=0.55,
            label=f"spline ({spline.n_ctrl} control points)")  # fmt: skip
    ax.plot(closed[:, 0], closed[:, 1], "--", color="tab:blue", lw=0.9, label="boundary chain")
    ax.set_aspect("equal")
    ax.set_xlabel("x (pixels)" if pixel_size == 1 else "x")
    ax.set_ylabel("y (pixels)" if pixel_size == 1 else "y")
    _legend_below(ax, offset=-0.2, ncol=2)
    return ax


def plot_contacts(
    spline: ClosedBSpline,
    center: ArrayLike,
    theta: ArrayLike,
    *,
    parallel: bool = False,
    annotate: bool = True,
    ax: Axes | None = None,
) -> Axes:
    """A shape with the contacts of the sampled finger directions (Figs. 10, 11, 14).

    Each direction ``theta[i]`` is drawn as a thin line from ``center`` to its contact, labelled
    ``i + 1``. With ``parallel`` the opposite jaw's contact (``theta[i] + pi``) is drawn too, with
    the same label: only the pairs ``(i, i)`` are reachable by a parallel-jaw gripper.
    """
    ax = plot_shape(spline, ax=ax)
    center = np.asarray(center, dtype=float)
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    sets = [(theta, "tab:green")] + ([(theta + np.pi, "tab:purple")] if parallel else [])
    for angles, color in sets:
        hit = contacts_from_rays(spline, center, angles)
        for i, (p, ok) in enumerate(zip(hit.point, hit.hit, strict=True)):
            if not ok:
                continue
            ax.plot([center[0], p[0]], [center[1], p[1]], color=color, lw=0.4, alpha=0.6)
            ax.plot(*p, "o", color=color, ms=3)
            if annotate:
                offset = 0.12 * (p - center) / max(np.linalg.norm(p - center), 1e-12)
                ax.annotate(str(i + 1), p + offset, fontsize=6, ha="center", va="center")
    ax.plot(*center, "*", color="tab:red", ms=10, mec="k")
    return ax


def plot_map(ds: xr.Dataset, *, center: float, ax: Axes | None = None) -> AxesImage:
    """The probability map at one center over ``(theta1, theta2)`` (Figs. 10, 11).

    Parameters
    ----------
    ds : xarray.Dataset
        Independent-gripper maps (`planargrasp.planning.maps.probability_maps`).
    center : float
        Offset ``c`` (units of sqrt(lambda1)); the nearest center of ``ds`` is drawn.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib AxesImage
        The image (``theta1`` along x, ``theta2`` along y, cells centred on the grid
        directions), with a colorbar beside ``ax``.
    """
    if "theta2" not in ds["probability"].dims:
        raise InputError("expected independent-gripper maps, got parallel-jaw maps", source="ds")
    ax = _axes(ax)
    sel = ds.sel(center=center, method="nearest")
    e1, e2 = _edges(ds["theta1"].values), _edges(ds["theta2"].values)
    image = ax.imshow(sel["probability"].values.T, origin="lower", cmap=_CMAP, vmin=0, vmax=1,
                      extent=(e1[0], e1[-1], e2[0], e2[-1]), interpolation="nearest")  # fmt: skip
    ax.figure.colorbar(image, ax=ax, label="P(force closure)")
    _radian_ticks(ax)
    ax.set_xlabel(r"$\theta_1$ (rad)")
    ax.set_ylabel(r"$\theta_2$ (rad)")
    ax.set_title(f"c = {float(sel['center']):+.2f}" + r" $\sqrt{\lambda_1}$", fontsize="small")
    return image


def _edges(theta: np.ndarray) -> np.ndarray:
    """Cell edges of a uniform periodic grid starting at 0 (cells centred on the angles)."""
    step = 2 * np.pi / theta.size
    return np.append(theta - step / 2, theta[-1] + step / 2)


def _mesh(ax: Axes, x: np.ndarray, y: np.ndarray, z: np.ndarray, **kw: Any) -> QuadMesh:
    """pcolormesh on cell edges, y edges periodic too unless given explicitly."""
    ye = kw.pop("y_edges", None)
    ye = _edges(y) if ye is None else ye
    return ax.pcolormesh(_edges(x), ye, z, cmap=_CMAP, vmin=0, vmax=1, shading="flat", **kw)


def plot_parallel(
    ds: xr.Dataset, *, centers: ArrayLike | None = None, ax: Axes | None = None
) -> Axes:
    """Parallel-jaw probability against the jaw direction ``theta1``, one curve per center.

    The ``lower``/``upper`` interval is shaded. ``centers`` are offsets ``c`` (nearest ones are
    drawn); default: all centers of ``ds``.
    """
    if "theta2" in ds["probability"].dims:
        raise InputError("expected parallel-jaw maps, got independent-gripper maps", source="ds")
    ax = _axes(ax)
    cs = ds["center"].values if centers is None else np.atleast_1d(centers)
    theta = ds["theta1"].values
    for value in cs:
        sel = ds.sel(center=value, method="nearest")
        (line,) = ax.plot(theta, sel["probability"], lw=1.2,
                          label=f"c = {float(sel['center']):+.2f}")  # fmt: skip
        ax.fill_between(theta, sel["lower"], sel["upper"], color=line.get_color(), alpha=0.15,
                        lw=0)  # fmt: skip
    _radian_ticks(ax, "x")
    ax.set_xlim(0, 2 * np.pi)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(r"jaw direction $\theta_1$ (rad; $\theta_2 = \theta_1 + \pi$)")
    ax.set_ylabel("P(force closure)")
    ax.legend(fontsize="x-small", title=r"center ($\sqrt{\lambda_1}$)", title_fontsize="x-small")
    ax.grid(alpha=0.3)
    return ax


def plot_parallel_map(ds: xr.Dataset, *, ax: Axes | None = None) -> QuadMesh:
    """Parallel-jaw probability over jaw direction and approach center (Fig. 14), with colorbar."""
    if "theta2" in ds["probability"].dims:
        raise InputError("expected parallel-jaw maps, got independent-gripper maps", source="ds")
    ax = _axes(ax)
    c = ds["center"].values
    if c.size > 1:
        mid = (c[1:] + c[:-1]) / 2
        c_edges = np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])
    else:
        c_edges = np.array([c[0] - 0.5, c[0] + 0.5])
    mesh = _mesh(ax, ds["theta1"].values, c, ds["probability"].values, y_edges=c_edges)
    ax.figure.colorbar(mesh, ax=ax, label="P(force closure)")
    _radian_ticks(ax, "x")
    ax.set_xlabel(r"jaw direction $\theta_1$ (rad)")
    ax.set_ylabel(r"approach center c ($\sqrt{\lambda_1}$)")
    return mesh


def plot_integrated(
    scores: Mapping[str, xr.DataArray | xr.Dataset],
    *,
    band: tuple[float, float] | None = (-0.2, 0.2),
    ax: Axes | None = None,
) -> Axes:
    """Integrated probability (map mean) against the approach center, per class (Fig. 12).

    Parameters
    ----------
    scores : mapping of label to DataArray or Dataset
        ``integrated_score`` curves (dim ``center``), or map datasets to reduce.
    band : (float, float), optional
        Offsets range to shade (default: the paper's Fig. 12 range, our reading).
    ax : matplotlib Axes, optional
    """
    ax = _axes(ax)
    if band is not None:
        ax.axvspan(
            *band, color="0.9", zorder=0, label=f"Fig. 12 range, c in [{band[0]:g}, {band[1]:g}]"
        )
    markers = iter("os^Dv<>")
    for label, curve in scores.items():
        if "probability" in getattr(curve, "data_vars", {}):
            curve = integrated_score(curve)
        ax.plot(curve["center"], curve, marker=next(markers, "o"), ms=4, label=label)
    ax.set_xlabel(r"approach center $c$ on the principal axis ($\sqrt{\lambda_1}$)")
    ax.set_ylabel("mean P(force closure) over directions")
    ax.text(0.0, -0.2, "← wide end (key head, bottle base)", transform=ax.transAxes,
            ha="left", va="top", fontsize="x-small", color="0.35")  # fmt: skip
    ax.text(1.0, -0.2, "thin end (key teeth, bottle neck) →", transform=ax.transAxes,
            ha="right", va="top", fontsize="x-small", color="0.35")  # fmt: skip
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return ax


def plot_partners(
    spline: ClosedBSpline,
    center: ArrayLike,
    theta1: float,
    theta2: Sequence[float] | np.ndarray,
    *,
    mu: float = 1.0,
    ax: Axes | None = None,
) -> Axes:
    """Second-finger contacts that close with a chosen first finger (Figs. 8, 13).

    The first finger's contact is the square, the contacts of all sampled second-finger
    directions are green points, those forming force closure with the first are triangles.
    """
    ax = plot_shape(spline, ax=ax)
    center = np.asarray(center, dtype=float)
    first, second, closes = closure_partners(spline, center, theta1, theta2, mu=mu)
    pts = second.point[second.hit]
    ax.plot(pts[:, 0], pts[:, 1], "o", color="tab:green", ms=3, label="approach contacts")
    good = second.point[closes]
    ax.plot(good[:, 0], good[:, 1], "^", color="tab:orange", mec="k", ms=7,
            label=f"force-closure partners ({int(closes.sum())})")  # fmt: skip
    ax.plot(*first.point, "s", color="tab:red", mec="k", ms=9, label="first finger")
    ax.plot(*center, "*", color="k", ms=8, label="approach center")
    _legend_below(ax, offset=-0.08, ncol=4)
    return ax
