"""Shape panels of the paper (Figs. 3, 4, 8, 12, 13): ``plot_*(..., ax=None)`` draws and returns.

Matplotlib is imported inside the functions (``pip install matplotlib``); with ``ax=None`` a new
figure is made with `matplotlib.pyplot.subplots`, nothing is shown or saved. Angles are in
radians, CCW from +x; shapes are drawn in their own (aligned) frame with equal axis scales.

The map panels are in `planargrasp.report.mapplot`, the composite ``figure_*`` functions and
`~planargrasp.report.figures.save_figure` (dpi, PNG/PDF/SVG) in `planargrasp.report.figures`.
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
from planargrasp.report._style import axes_or_new as _axes
from planargrasp.shape.spline import ClosedBSpline

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.axes import Axes

__all__ = [
    "plot_class",
    "plot_contacts",
    "plot_fit",
    "plot_integrated",
    "plot_partners",
    "plot_shape",
]


def _outline(spline: ClosedBSpline, n: int = 400) -> np.ndarray:
    p = spline.sample(n)
    return np.vstack([p, p[:1]])


def plot_shape(spline: ClosedBSpline, *, ax: Axes | None = None, **line_kw: Any) -> Axes:
    """Outline of one shape (closed), equal aspect.

    Parameters
    ----------
    spline : ClosedBSpline
        The shape.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    **line_kw
        Passed to ``ax.plot`` (default a thin black line).

    Returns
    -------
    matplotlib Axes
    """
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
        Ellipse(
            axis.center,
            2 * l1,
            2 * l2,
            angle=angle,
            fill=False,
            color="tab:blue",
            lw=1.5,
            label=r"second moment (semi-axes $\sqrt{\lambda_1}, \sqrt{\lambda_2}$)",
        )
    )
    for vec, half in ((axis.axis, l1), (axis.minor, l2)):
        ends = axis.center + np.outer([-1.2, 1.2], vec * half)
        ax.plot(ends[:, 0], ends[:, 1], "--", color="tab:blue", lw=0.8)
    c = np.atleast_1d(np.asarray(c, dtype=float))
    pts = axis.centers(c)
    marks = {
        0.0: ("*", "center of mass"),
        -0.5: ("^", r"$-\sqrt{\lambda_1}/2$"),
        0.5: ("p", r"$+\sqrt{\lambda_1}/2$"),
    }
    other = [i for i, v in enumerate(c) if not any(np.isclose(v, m) for m in marks)]
    if other:
        ax.plot(
            pts[other, 0],
            pts[other, 1],
            ".",
            color="tab:red",
            ms=5,
            label=f"approach centers ({len(c)})",
        )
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
    ax.legend(
        fontsize="x-small",
        loc="upper center",
        bbox_to_anchor=(0.5, offset),
        ncol=ncol,
        frameon=False,
    )


def plot_fit(
    image_mask: ArrayLike | None,
    contour: Any,
    spline: ClosedBSpline,
    *,
    pixel_size: float = 1.0,
    zoom: bool = True,
    ax: Axes | None = None,
) -> Axes:
    """A spline fit over its silhouette (Fig. 4): image, boundary chain, spline, zoom inset.

    The chain is drawn as black points, the spline as an orange line through them; an inset
    magnifies the part of the outline where the chain lies farthest from the spline.

    Parameters
    ----------
    image_mask : (H, W) array or None
        The silhouette (bool mask or gray image, row 0 at the top); None draws no image.
    contour : Contour or (N, 2) array
        Boundary chain in the shape frame, ``x = col * pixel_size``,
        ``y = (H - 1 - row) * pixel_size`` (black points).
    spline : ClosedBSpline
        The fit in the same frame (orange line).
    pixel_size : float
        Length of a pixel in the shape frame.
    zoom : bool
        Draw the inset (default True).
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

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
        _fit_image(ax, image, pixel_size)
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.08 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    curve = _outline(spline, 16 * spline.n_ctrl)
    _fit_lines(ax, points, curve, label=f"spline ({spline.n_ctrl} control points)")
    if zoom:
        # Inset on the chain point farthest from the (densely sampled) spline.
        worst = np.argmax([np.min(np.hypot(*(curve - q).T)) for q in points])
        half = 0.07 * float(np.max(hi - lo))
        inset = ax.inset_axes(_free_corner(ax, points))
        if image_mask is not None:
            _fit_image(inset, image, pixel_size)
        _fit_lines(inset, points, curve, ms=3.5, lw=2.0)
        inset.set_xlim(points[worst, 0] - half, points[worst, 0] + half)
        inset.set_ylim(points[worst, 1] - half, points[worst, 1] + half)
        inset.set_aspect("equal")
        inset.set_xticks([])
        inset.set_yticks([])
        inset.set_title("zoom: largest deviation", fontsize="xx-small", pad=2)
        ax.indicate_inset_zoom(inset, edgecolor="0.3")
    ax.set_aspect("equal")
    ax.set_xlabel("x (pixels)" if pixel_size == 1 else "x")
    ax.set_ylabel("y (pixels)" if pixel_size == 1 else "y")
    _legend_below(ax, offset=-0.2, ncol=2)
    return ax


def _free_corner(ax: Axes, points: np.ndarray) -> tuple[float, float, float, float]:
    """Inset bounds (axes fraction) in the corner that covers the fewest chain points."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u = (points - [x0, y0]) / [x1 - x0, y1 - y0]
    size = 0.36
    corners = [(a, b) for a in (0.01, 0.99 - size) for b in (0.01, 0.99 - size)]
    covered = [
        np.sum((u[:, 0] > a) & (u[:, 0] < a + size) & (u[:, 1] > b) & (u[:, 1] < b + size))
        for a, b in corners
    ]
    a, b = corners[int(np.argmin(covered))]
    return (a, b, size, size)


def _fit_image(ax: Axes, image: np.ndarray, pixel_size: float) -> None:
    h, w = image.shape
    extent = (-0.5 * pixel_size, (w - 0.5) * pixel_size, -0.5 * pixel_size, (h - 0.5) * pixel_size)
    ax.imshow(
        image,
        cmap="gray_r",
        vmin=0,
        vmax=max(1.0, image.max()) * 4.0,
        extent=extent,
        origin="upper",
        interpolation="nearest",
    )


def _fit_lines(
    ax: Axes,
    points: np.ndarray,
    curve: np.ndarray,
    *,
    ms: float = 1.0,
    lw: float = 1.6,
    label: str | None = None,
) -> None:
    ax.plot(curve[:, 0], curve[:, 1], "-", color="tab:orange", lw=lw, label=label, zorder=2)
    ax.plot(points[:, 0], points[:, 1], ".", color="k", ms=ms, label="boundary chain", zorder=3)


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
    the same label: only the pairs ``(i, i)`` are reachable by a parallel-jaw gripper. Labels
    that would crowd one another are left out (every contact is still drawn), so the numbers
    shown stay legible.

    Parameters
    ----------
    spline : ClosedBSpline
        The shape.
    center : (2,) array_like
        Approach center, the common origin of the rays.
    theta : (n,) array_like
        Finger directions in radians.
    parallel : bool
        Also draw the opposite jaw's contacts.
    annotate : bool
        Label the contacts with ``i + 1``.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib Axes
    """
    ax = plot_shape(spline, ax=ax)
    center = np.asarray(center, dtype=float)
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    sets = [(theta, "tab:green")] + ([(theta + np.pi, "tab:purple")] if parallel else [])
    size = float(np.max(np.ptp(spline.sample(200), axis=0)))
    placed: list[np.ndarray] = []
    for angles, color in sets:
        hit = contacts_from_rays(spline, center, angles)
        for i, (p, ok) in enumerate(zip(hit.point, hit.hit, strict=True)):
            if not ok:
                continue
            ax.plot([center[0], p[0]], [center[1], p[1]], color=color, lw=0.4, alpha=0.6)
            ax.plot(*p, "o", color=color, ms=3)
            spot = p + 0.07 * size * (p - center) / max(np.linalg.norm(p - center), 1e-12)
            if annotate and all(np.hypot(*(spot - q)) > 0.05 * size for q in placed):
                placed.append(spot)
                ax.annotate(str(i + 1), spot, fontsize=7, ha="center", va="center", color=color)
    ax.plot(*center, "*", color="tab:red", ms=10, mec="k")
    return ax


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
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib Axes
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
    ax.text(
        0.0,
        -0.2,
        "← wide end (key head, bottle base)",
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize="x-small",
        color="0.35",
    )
    ax.text(
        1.0,
        -0.2,
        "thin end (key teeth, bottle neck) →",
        transform=ax.transAxes,
        ha="right",
        va="top",
        fontsize="x-small",
        color="0.35",
    )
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

    Parameters
    ----------
    spline : ClosedBSpline
        The shape.
    center : (2,) array_like
        Approach center.
    theta1 : float
        First-finger direction in radians.
    theta2 : (n,) array_like
        Second-finger directions in radians.
    mu : float
        Coulomb friction coefficient.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.

    Returns
    -------
    matplotlib Axes
    """
    ax = plot_shape(spline, ax=ax)
    center = np.asarray(center, dtype=float)
    first, second, closes = closure_partners(spline, center, theta1, theta2, mu=mu)
    pts = second.point[second.hit]
    ax.plot(pts[:, 0], pts[:, 1], "o", color="tab:green", ms=3, label="approach contacts")
    good = second.point[closes]
    ax.plot(
        good[:, 0],
        good[:, 1],
        "^",
        color="tab:orange",
        mec="k",
        ms=7,
        label=f"force-closure partners ({int(closes.sum())})",
    )
    ax.plot(*first.point, "s", color="tab:red", mec="k", ms=9, label="first finger")
    ax.plot(*center, "*", color="k", ms=8, label="approach center")
    _legend_below(ax, offset=-0.08, ncol=4)
    return ax
