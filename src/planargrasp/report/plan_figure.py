"""Figures of the grasp planner: plans on the target image and the "where to grasp" map."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from planargrasp.planning.frames import ImagePlan

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from planargrasp.planning.result import PlanResult
    from planargrasp.shape.classes import AlignedShape

__all__ = ["figure_plans", "plot_plans", "plot_where"]

_COLORS = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple")


def _image(shape: AlignedShape, ax: Axes) -> None:
    from planargrasp.shape.images import open_image

    with open_image(shape.source) as img:  # the limits of every image read
        ax.imshow(np.asarray(img.convert("L")), cmap="gray", alpha=0.35)
    rc = shape.to_image(shape.spline.sample(600))
    ax.plot(np.r_[rc[:, 1], rc[0, 1]], np.r_[rc[:, 0], rc[0, 0]], "k-", lw=1)
    h, w = shape.image_shape
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_autoscale_on(False)


def plot_plans(
    result: PlanResult, shape: AlignedShape, *, target: int = 0, ax: Axes | None = None
) -> Axes:
    """Draw the plans on the target image: approach center, finger lines, contacts, friction
    cones (half-angle ``atan(mu)`` around the inward normal), probability and interval.

    Parameters
    ----------
    result : PlanResult
    shape : AlignedShape
        The target (its image is drawn), the one of ``plan.images[target]``.
    target : int
        Index of the target in each plan's ``images``.
    ax : Axes, optional

    Returns
    -------
    Axes
    """
    import matplotlib.pyplot as plt

    ax = ax if ax is not None else plt.figure().add_subplot()
    _image(shape, ax)
    half = np.arctan(result.mu)
    scale = float(np.max(shape.image_shape)) / 12
    for p in reversed(result.plans):
        im: ImagePlan = p.images[target]
        color = _COLORS[(p.rank - 1) % len(_COLORS)]
        cr, cc = im.center_rc
        for f, th in enumerate((im.theta1, im.theta2)):
            u_rc = np.array([-np.sin(th), np.cos(th)])  # (row, col) of the direction
            hit = np.all(np.isfinite(im.contact_rc[f]))
            # The finger comes from outside along +u toward the center and stops at the contact.
            start = (im.contact_rc[f] if hit else im.center_rc) + 3 * scale * u_rc
            end = im.contact_rc[f] if hit else im.center_rc
            ax.plot([start[1], end[1]], [start[0], end[0]], "-", color=color, lw=2)
            if hit:
                n = im.normal_xy[f]
                ang = np.arctan2(n[1], n[0])
                for side in (-half, half):
                    d = np.array([-np.sin(ang + side), np.cos(ang + side)])
                    tip = im.contact_rc[f] + 0.6 * scale * d
                    ax.plot(
                        [im.contact_rc[f][1], tip[1]],
                        [im.contact_rc[f][0], tip[0]],
                        ":",
                        color=color,
                        lw=1.2,
                    )
                ax.plot(im.contact_rc[f][1], im.contact_rc[f][0], "o", color=color, ms=5)
        ax.plot(cc, cr, "+", color=color, ms=10, mew=2)
        ax.annotate(
            f"#{p.rank} P={p.probability:.3f}\n[{p.mc_lower:.3f}, {p.mc_upper:.3f}]",
            (cc, cr),
            xytext=(6, 6),
            textcoords="offset points",
            color=color,
            fontsize=7,
        )
    ax.set_aspect("equal")
    ax.set_title("top plans (P: grid; [MC interval])", fontsize=9)
    ax.set_xlabel("col (pixels)")
    ax.set_ylabel("row (pixels)")
    return ax


def plot_where(result: PlanResult, shape: AlignedShape, *, ax: Axes | None = None) -> Any:
    """The "where to grasp" map over the target image.

    Parameters
    ----------
    result : PlanResult
        From `planargrasp.planning.planner.plan_grasps`.
    shape : AlignedShape
        The target: its image is drawn and the class-frame centers are mapped onto it.
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new figure).

    Returns
    -------
    matplotlib.collections.PathCollection
        The scatter of candidate centers, colored by the best probability reachable from each.
    """
    import matplotlib.pyplot as plt

    ax = ax if ax is not None else plt.figure().add_subplot()
    _image(shape, ax)
    w = result.where
    if w.dims == ("y", "x"):
        xx, yy = np.meshgrid(w["x"].values, w["y"].values)
        pts, vals = np.stack([xx.ravel(), yy.ravel()], -1), w.values.ravel()
    else:
        pts, vals = np.stack([w["x"].values, w["y"].values], -1), w.values
    ok = np.isfinite(vals)
    rc = shape.to_image(pts[ok])
    size = (
        8.0 if not np.isfinite(result.spacing) else 2000 * result.spacing**2 / max(1, ok.sum()) * 4
    )
    value = getattr(result, "metric", {}).get("metric_value", "P(force closure)")
    top = (float(np.nanmax(vals)) or 1.0) if value == "expected epsilon" and ok.any() else 1.0
    art = ax.scatter(
        rc[:, 1],
        rc[:, 0],
        c=vals[ok],
        s=max(size, 6.0),
        marker="s",
        cmap="viridis",
        vmin=min(0.0, float(np.nanmin(vals))),
        vmax=top,
    )
    ax.figure.colorbar(art, ax=ax, label=f"best {value} from this center")
    ax.set_aspect("equal")
    ax.set_title("where to grasp", fontsize=9)
    ax.set_xlabel("col (pixels)")
    return art


def figure_plans(result: PlanResult, shape: AlignedShape) -> Figure:
    """Two panels: `plot_plans` and `plot_where` on the target image.

    Parameters
    ----------
    result : PlanResult
        From `planargrasp.planning.planner.plan_grasps`.
    shape : AlignedShape
        The target image's shape.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not registered with pyplot).
    """
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5.5))
    plot_plans(result, shape, ax=a)
    plot_where(result, shape, ax=b)
    fig.tight_layout()
    return fig
