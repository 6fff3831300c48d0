"""The grasp atlas of a batch store: a per-class table and a gallery of best grasps.

For every class of a `planargrasp.batch.store.BatchStore`: the number of shapes, the map mean
(integrated probability, paper Fig. 12) at each center for each gripper, and the best plan of
each gripper with its probability: the planner's rank-1 plan where the store has plans
(``--plan``), else the best cell of the maps over all centers (fingers exchangeable). The
gallery draws each class's typical shape (its medoid,
`planargrasp.planning.centers.typical_shape`) in the class frame with both best grasps.
Angles are radians in the CSV and degrees in the Markdown table (stated in its header). A store
of another metric (``--friction``, ``--metric``) says what its numbers are: in the Markdown
header and in a last CSV column ``metric``.
"""

from __future__ import annotations

import csv
import io
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from planargrasp.batch._metric import is_default_metric, metric_label
from planargrasp.batch.settings import gripper_note
from planargrasp.batch.store import BatchStore
from planargrasp.errors import InputError

__all__ = ["atlas_rows", "figure_gallery", "markdown_table", "write_atlas"]

_GRIPPERS = ("independent", "parallel")
_GALLERY_TITLE = "Grasp atlas: each class's typical shape and its most probable grasps"
_MIN_WIDTH = 5.2  # inches: the legend's two entries and a two-line title fit


def _best_from_maps(ds: Any) -> dict[str, float]:
    """The most probable cell over all centers (fingers exchangeable: theta1 < theta2, or
    theta1 < pi for parallel jaws; ties keep the grid order)."""
    prob = ds["probability"].values.astype(np.float64)
    theta = ds["theta1"].values
    if "theta2" in ds["probability"].dims:
        allowed = theta[:, None] < ds["theta2"].values[None, :]
    else:
        allowed = theta < np.pi
    key = np.where(allowed & np.isfinite(prob), prob, -np.inf)
    i, *cell = np.unravel_index(int(np.argmax(key)), key.shape)
    t1 = theta[cell[0]]
    t2 = ds["theta2"].values[cell[1]] if len(cell) == 2 else np.mod(t1 + np.pi, 2 * np.pi)
    return {
        "c": float(ds["center"].values[i]),
        "x": float(ds["center_x"].values[i]),
        "y": float(ds["center_y"].values[i]),
        "theta1": float(t1),
        "theta2": float(t2),
        "probability": float(prob[(i, *cell)]),
        "source": "maps",
    }


def _best_from_plans(ds: Any) -> dict[str, float]:
    p = ds.isel(rank=0)
    return {
        "c": float("nan"),
        "x": float(p["center_x"]),
        "y": float(p["center_y"]),
        "theta1": float(p["theta1"]),
        "theta2": float(p["theta2"]),
        "probability": float(p["probability"]),
        "source": "planner",
    }


def _guarantee(ds: Any) -> dict[str, Any]:
    """A plan piece's search guarantee (`planargrasp.batch.tasks.plan_guarantee`); a piece of a
    store written before ``--epsilon`` was exhaustive."""
    a = ds.attrs
    out = {
        "epsilon": float(a.get("epsilon", 0.0)),
        "screened": bool(a.get("screened", 0)),
        "n_centers": int(a["n_centers"]) if "n_centers" in a else None,
    }
    for key in ("centers_at_k", "centers_pruned"):
        out[key] = int(a[key]) if out["screened"] and key in a else None
    return out


def atlas_rows(store: BatchStore) -> list[dict[str, Any]]:
    """One row per class of the store's settings, in the run's order.

    Parameters
    ----------
    store : BatchStore

    Returns
    -------
    list of dict
        ``class``, ``status`` ("ok" or the error), ``n_shapes``, ``centers`` (offsets),
        ``mean`` (gripper -> list per center), ``best`` (gripper -> dict with ``c``, ``x``,
        ``y``, ``theta1``, ``theta2``, ``probability``, ``source``), ``guarantee`` (gripper ->
        the plan search's guarantee where the store has plans: ``epsilon``, ``screened``,
        ``n_centers``, ``centers_at_k``, ``centers_pruned``; ``batch --epsilon``) and
        ``typical`` (coef, period) for drawing; ``typical`` is None where no maps are stored.

    Raises
    ------
    InputError
        A damaged store file: ``settings.json`` or ``manifest.json`` (named), or a piece that
        cannot be read, has another form, or differs from its recorded checksum (the piece is
        named; running the batch command again recomputes it).
    """
    settings = store.settings
    manifest = store.manifest().get("tasks", {})
    sums = store.checksums()
    rows = []
    for name in settings["classes"]:
        row: dict[str, Any] = {
            "class": name,
            "status": "ok",
            "n_shapes": 0,
            "mean": {},
            "best": {},
            "guarantee": {},
            "typical": None,
            "centers": settings["center"],
        }
        errors = [e["error"] for k, e in manifest.items() if e["class"] == name and e["error"]]
        for gripper in settings["gripper"]:
            piece = f"maps/{name}--{gripper}.nc"
            if not store.is_done(piece):
                continue
            ds = store.checked_piece(piece, expected=sums.get(piece))
            dims = [d for d in ("theta1", "theta2") if d in ds["probability"].dims]
            row["mean"][gripper] = ds["probability"].astype(np.float64).mean(dims).values.tolist()
            row["best"][gripper] = _best_from_maps(ds)
            row["n_shapes"] = int(ds.attrs["n_shapes"])
            row["typical"] = (ds["typical_coef"].values, float(ds.attrs["typical_period"]))
            plans = f"plans/{name}--{gripper}.nc"
            if store.is_done(plans):
                found = store.checked_piece(plans, expected=sums.get(plans))
                row["best"][gripper] = _best_from_plans(found)
                row["guarantee"][gripper] = _guarantee(found)
        if errors or len(row["mean"]) < len(settings["gripper"]):
            row["status"] = errors[0] if errors else "missing (run the batch command again)"
        rows.append(row)
    return rows


_GUARANTEE_COLUMNS = ("epsilon", "screened", "n_centers", "centers_at_k", "centers_pruned")


def _guarantee_cells(g: dict[str, Any] | None) -> list[str]:
    if g is None:
        return [""] * len(_GUARANTEE_COLUMNS)
    cells = [f"{g['epsilon']:g}", "yes" if g["screened"] else "no"]
    return cells + ["" if g[k] is None else str(g[k]) for k in _GUARANTEE_COLUMNS[2:]]


def _csv_text(rows: list[dict[str, Any]], label: str | None = None, *, plans: bool = False) -> str:
    """The atlas as CSV; ``label`` (a store of another metric than closure at a fixed ``mu``)
    adds a last column ``metric`` saying what the means and best values are; ``plans`` (a
    store with plans) adds, per gripper, the plan search's guarantee ``plan_<gripper>_epsilon``,
    ``_screened`` (yes, no), ``_n_centers``, ``_centers_at_k``, ``_centers_pruned``."""
    centers = rows[0]["centers"] if rows else []
    header = ["class", "status", "n_shapes"]
    for g in _GRIPPERS:
        header += [f"mean_{g}_c{c:+.2f}" for c in centers]
    for g in _GRIPPERS:
        header += [
            f"best_{g}_{k}"
            for k in ("c", "x", "y", "theta1_rad", "theta2_rad", "probability", "source")
        ]
    if plans:
        header += [f"plan_{g}_{k}" for g in _GRIPPERS for k in _GUARANTEE_COLUMNS]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header + (["metric"] if label else []))
    for r in rows:
        line: list[Any] = [r["class"], r["status"], r["n_shapes"]]
        for g in _GRIPPERS:
            line += [f"{v:.6f}" for v in r["mean"].get(g, [])] or [""] * len(centers)
        for g in _GRIPPERS:
            b = r["best"].get(g)
            keys = ("c", "x", "y", "theta1", "theta2", "probability")
            line += (
                [("" if np.isnan(b[k]) else f"{b[k]:.6f}") for k in keys] + [b["source"]]
                if b
                else [""] * 7
            )
        if plans:
            for g in _GRIPPERS:
                line += _guarantee_cells(r.get("guarantee", {}).get(g))
        writer.writerow(line + ([label] if label else []))
    return buf.getvalue()


def _plan_text(b: dict[str, Any] | None, parallel: bool) -> str:
    if b is None:
        return "-"
    where = f"c={b['c']:+.1f}" if np.isfinite(b["c"]) else f"({b['x']:+.2f}, {b['y']:+.2f})"
    angles = f"{np.degrees(b['theta1']):.0f}°"
    if not parallel:
        angles += f", {np.degrees(b['theta2']):.0f}°"
    return f"**{b['probability']:.3f}** at {where}, {angles}"


def _search_note(rows: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The plans' search and guarantee, one paragraph: exhaustive, or epsilon-optimal with the
    classes and grippers the screen ran for and the centers it pruned."""
    eps = float(settings.get("epsilon", 0.0))
    found = [(r["class"], g, v) for r in rows for g, v in r.get("guarantee", {}).items()]
    if not eps:
        return (
            "Best plans: the planner's rank-1 plan, exhaustive search (every candidate center "
            "at K; `batch --epsilon` 0)."
        )
    screened = [v for _, _, v in found if v["screened"]]
    pruned = sum(v["centers_pruned"] or 0 for v in screened)
    total = sum(v["n_centers"] or 0 for v in screened)
    exhaustive = [f"{c} ({g})" for c, g, v in found if not v["screened"]]
    note = (
        f"Best plans: the planner's rank-1 plan, epsilon-optimal search (`batch --epsilon "
        f"{eps:g}`): each screened class's top plan is within {eps:g} of the exhaustive "
        f"search's best center at K. Screened: {len(screened)} of {len(found)} class and "
        f"gripper plans, {pruned} of {total} candidate centers pruned at K/2 (per class: "
        "`atlas.csv`, `plan_<gripper>_*`)."
    )
    if exhaustive:
        note += " Searched exhaustively (the screen does not cover them): " + ", ".join(exhaustive)
    return note + ("." if exhaustive else "")


def markdown_table(rows: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The atlas as Markdown: one row per class, failed classes listed below the table.

    Parameters
    ----------
    rows : list of dict
        `atlas_rows`.
    settings : dict
        The store's settings (``data``, ``center``, ``resolution``, ``mu``, ``variance``,
        ``shape_model``).

    Returns
    -------
    str
        Markdown text: map means of the independent gripper per center, best plans in degrees.
    """
    centers = settings["center"]
    lines = [
        "# Grasp atlas",
        "",
        f"Data: `{Path(settings['data']).name}`, {len(rows)} classes; centers c on each "
        f"class's principal axis (units of sqrt(lambda1), + toward the thin end); "
        f"K = {settings['resolution']} finger directions, mu = {settings['mu']:g}, "
        f"variance = {settings['variance']:g} rad^2{gripper_note(settings)}, shape model: "
        f"{settings['shape_model']}. "
        f"Map mean = {metric_label(settings)}, averaged over all finger directions (independent "
        "fingers); best plans over all centers, angles in degrees (CCW from +x of the "
        "aligned class frame). Full numbers: `atlas.csv` (radians).",
        "",
    ]
    if settings.get("plan"):
        lines += [_search_note(rows, settings), ""]
    head = ["class", "shapes"] + [f"c={c:+.1f}" for c in centers]
    head += ["best parallel jaw", "best independent"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    failed = []
    for r in rows:
        if "independent" not in r["mean"] and "parallel" not in r["mean"]:
            failed.append(r)
            continue
        means = [f"{v:.2f}" for v in r["mean"].get("independent", [])] or ["-"] * len(centers)
        cells = [r["class"], str(r["n_shapes"]), *means]
        cells += [
            _plan_text(r["best"].get("parallel"), True),
            _plan_text(r["best"].get("independent"), False),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if failed:
        lines += ["", "Classes without results:", ""]
        prefix = str(Path(settings["data"])) + "/"
        lines += [f"- {r['class']}: {r['status'].replace(prefix, '')}" for r in failed]
    return "\n".join(lines) + "\n"


def _finger(
    ax: Any, spline: Any, center: np.ndarray, theta: float, color: str, length: float
) -> None:
    from planargrasp.grasp.contacts import contacts_from_rays

    hit = contacts_from_rays(spline, center, np.array([theta]))
    if not bool(hit.hit[0]):
        return
    p = hit.point[0]
    u = np.array([np.cos(theta), np.sin(theta)])
    ax.annotate(
        "", xy=p, xytext=p + 0.9 * u, arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.6}
    )
    ax.plot(*p, "o", color=color, ms=3.5, zorder=5)


def figure_gallery(rows: list[dict[str, Any]], *, ncols: int = 10) -> Any:
    """Every class's typical shape with its best independent (blue) and parallel (red) grasp.

    The figure is at least 5.2 inches wide (the legend fits) and its title wraps to the width,
    with room kept above the panels for its lines: it is never cut, at any class count.

    Parameters
    ----------
    rows : list of dict
        `atlas_rows`.
    ncols : int
        Panels per row (at most the number of classes).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from planargrasp.shape.spline import ClosedBSpline

    n = max(len(rows), 1)
    ncols = min(ncols, n)
    nrows = -(-n // ncols)
    # At least as wide as the legend; the title wrapped to the width, with room for its lines.
    width = max(1.7 * ncols, _MIN_WIDTH)
    title = textwrap.wrap(_GALLERY_TITLE, width=max(16, int(width * 72 / (0.56 * 11))))
    top, bottom = 0.2 + 0.22 * len(title), 0.6  # inches above and below the panels
    height = 1.9 * nrows + top + bottom
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    colors = {"independent": "tab:blue", "parallel": "tab:red"}
    for ax, r in zip(axes.ravel(), rows, strict=False):
        ax.set_title(r["class"], fontsize=9, pad=2)
        if r["typical"] is None:
            word = "missing" if r["status"].startswith("missing") else "failed"
            ax.text(0.5, 0.5, word, ha="center", va="center", color="0.4", transform=ax.transAxes)
            continue
        spline = ClosedBSpline(*r["typical"])
        p = spline.sample(300)
        ax.fill(p[:, 0], p[:, 1], color="0.85", ec="k", lw=0.8)
        size = float(np.max(np.ptp(p, axis=0)))
        label = []
        for g in ("independent", "parallel"):
            b = r["best"].get(g)
            if b is None:
                continue
            center = np.array([b["x"], b["y"]])
            t2 = b["theta1"] + np.pi if g == "parallel" else b["theta2"]
            for theta in (b["theta1"], t2):
                _finger(ax, spline, center, theta, colors[g], 0.3 * size)
            ax.plot(*center, "+", color=colors[g], ms=5, mew=1.2)
            label.append(f"{'ind' if g == 'independent' else 'par'} {b['probability']:.2f}")
        ax.text(
            0.5,
            -0.02,
            "  ".join(label),
            ha="center",
            va="top",
            fontsize=7.5,
            transform=ax.transAxes,
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.margins(0.3)
    handles = [
        Line2D([], [], color=c, marker=">", lw=1.6, label=f"best {g} grasp (P)")
        for g, c in colors.items()
    ]
    fig.legend(handles=handles, loc="lower center", ncol=2, frameon=False, fontsize=9)
    fig.suptitle("\n".join(title), fontsize=11, y=1 - 0.08 / height, va="top")
    fig.tight_layout(rect=(0, bottom / height, 1, 1 - top / height))
    return fig


def write_atlas(
    store: BatchStore,
    out: str | Path,
    *,
    dpi: int = 100,
    rows: list[dict[str, Any]] | None = None,
) -> dict[str, Path]:
    """Write ``atlas.csv``, ``atlas.md`` and ``gallery.png`` into the folder ``out``.

    Parameters
    ----------
    store : BatchStore
    out : path
        An existing folder.
    dpi : int
        Resolution of ``gallery.png``.
    rows : list of dict, optional
        `atlas_rows` of ``store``, when read already (the command line reads and checks them
        before it touches its output folder).

    Returns
    -------
    dict
        ``"csv"``, ``"markdown"``, ``"gallery"`` -> path.

    Raises
    ------
    InputError
        When no class of the store has results yet (classes still missing or failed are
        listed in a partial atlas).
    """
    import matplotlib.pyplot as plt

    out = Path(out)
    rows = atlas_rows(store) if rows is None else rows
    if not any(r["status"] == "ok" for r in rows):
        raise InputError(
            f"expected a store with results, got none for its {len(rows)} classes (run the "
            "batch command first, or again to finish it)",
            source=str(store.path),
        )
    paths = {"csv": out / "atlas.csv", "markdown": out / "atlas.md", "gallery": out / "gallery.png"}
    settings = store.settings
    default = is_default_metric(settings)
    label = None if default else metric_label(settings)
    text = _csv_text(rows, label, plans=settings.get("plan", False))
    paths["csv"].write_text(text, encoding="utf-8")
    paths["markdown"].write_text(markdown_table(rows, store.settings), encoding="utf-8")
    fig = figure_gallery(rows)
    try:
        fig.savefig(paths["gallery"], dpi=dpi)
    finally:
        plt.close(fig)
    return paths
