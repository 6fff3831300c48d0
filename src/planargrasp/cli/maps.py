"""``planargrasp map`` and ``planargrasp best``: probability maps and the best approaches."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from planargrasp.cli._args import int_arg
from planargrasp.cli._common import (
    ProgressBar,
    add_estimation_options,
    jsonable,
    load_images_as_class,
)
from planargrasp.cli.outputs import atomic_output

__all__ = ["add_best_parser", "add_map_parser"]


def _maps(args: argparse.Namespace, shapes: list):
    from planargrasp.planning.maps import probability_maps

    progress = ProgressBar(len(args.center), "centers") if args.progress else None
    try:
        return probability_maps(
            shapes,
            args.center,
            mu=args.mu,
            variance=args.variance,
            gripper=args.gripper,
            estimator=args.estimator,
            resolution=args.resolution,
            n_samples=args.n_samples,
            rng=args.seed,
            attrs={"images": ", ".join(str(p) for p in args.images)},
            progress=progress,
        )
    finally:
        if progress is not None:
            progress.close()


def _cmd_map(args: argparse.Namespace) -> int:
    from planargrasp.planning.maps import integrated_score, save_maps

    for target in (args.out, args.plot):
        if target:  # fail before the work if the output cannot be written
            with atomic_output(target):
                pass
    shapes = load_images_as_class(args)
    ds = _maps(args, shapes)
    if args.out:
        with atomic_output(args.out) as tmp:
            save_maps(ds, tmp)
    if args.plot:
        from planargrasp.report.figures import figure_maps, figure_parallel

        with atomic_output(args.plot) as tmp:
            c = list(ds["center"].values)
            spline = shapes[0].spline
            if args.gripper == "parallel":
                fig = figure_parallel(ds, spline, c=c[: min(len(c), 5)])
            else:
                fig = figure_maps(ds, spline, c=c[: min(len(c), 4)])
            fig.savefig(tmp, format=Path(args.plot).suffix.lstrip(".") or "png", dpi=100)
    score = integrated_score(ds)
    for c, value in zip(ds["center"].values, score.values, strict=True):
        print(f"center c={c:+.3f}: integrated P(force closure) = {value:.4f}")
    return 0


def _planned_rows(args: argparse.Namespace, shapes: list) -> list[dict]:
    """`best` with the grid estimator: the planner at each ``--center``, one row per plan.

    The same plans, suppression and frames as ``planargrasp plan`` (``refine`` off: the plan
    stays at the asked center); rows are ranked by the ``probability`` they show.
    """
    from planargrasp.planning.centers import approach_centers
    from planargrasp.planning.planner import plan_grasps

    rows = []
    for c, x0 in zip(args.center, approach_centers(shapes, args.center), strict=True):
        res = plan_grasps(
            shapes, gripper=args.gripper, mu=args.mu, variance=args.variance,
            resolution=args.resolution or 180, top=args.top, centers=[x0], rng=args.seed,
            refine_plans=False, mc_samples=max(1, args.check_samples), targets=shapes[:1],
        )  # fmt: skip
        found = []
        for p in res.plans:
            im = p.images[0]
            checked = args.check_samples > 0
            found.append({
                "center": float(c), "center_xy": [float(v) for v in p.center],
                "theta1": p.theta1, "theta2": p.theta2,
                "probability": p.mc_probability if checked else p.probability,
                "lower": p.mc_lower if checked else p.probability,
                "upper": p.mc_upper if checked else p.probability,
                "grid_probability": p.probability,
                "interval_from": f"Monte Carlo check, {args.check_samples} noise samples x "
                f"{len(shapes)} shapes per plan" if checked else "grid",
                "image": {"source": im.source, "center_rc": [float(v) for v in im.center_rc],
                          "theta1": im.theta1, "theta2": im.theta2},
                "metric": {"center": [float(v) for v in im.center_metric],
                           "width": im.width_metric if np.isfinite(im.width_metric) else None},
            })  # fmt: skip
        found.sort(key=lambda r: -r["probability"])
        rows += [{**r, "rank": i + 1} for i, r in enumerate(found)]
    return rows


def _cmd_best(args: argparse.Namespace) -> int:
    """``best``: the planner (``plan``) at the given centers on the principal axis."""
    shapes = load_images_as_class(args)
    if args.estimator == "grid":
        rows = _planned_rows(args, shapes)
        meta = {"mu": args.mu, "variance": args.variance, "gripper": args.gripper,
                "estimator": "grid"}  # fmt: skip
    else:
        rows, meta = _mc_rows(args, shapes)
    if args.json:
        print(json.dumps({"settings": jsonable(meta), "plans": rows}, indent=2))
    else:
        print(f"best plans ({args.gripper} fingers, mu={args.mu:g}, variance={args.variance:g}); "
              f"P and interval from {rows[0]['interval_from'] if rows else '-'}")  # fmt: skip
        for row in rows:
            grid = f" (grid {row['grid_probability']:.4f})" if "grid_probability" in row else ""
            print(
                f"c={row['center']:+.3f} #{row['rank']}: theta1={row['theta1']:.3f} "
                f"theta2={row['theta2']:.3f} rad  P={row['probability']:.4f} "
                f"[{row['lower']:.4f}, {row['upper']:.4f}]{grid}"
            )
    return 0


def _mc_rows(args: argparse.Namespace, shapes: list) -> tuple[list[dict], dict]:
    """``best --estimator mc``: the best cells of Monte Carlo maps at each center."""
    from planargrasp.planning.maps import best_plans

    ds = _maps(args, shapes)
    best = best_plans(ds, k=args.top)
    rows = []
    for i, c in enumerate(best["center"].values):
        for r in range(best.sizes["rank"]):
            rows.append({
                "center": float(c),
                "center_xy": [float(best["center_x"][i]), float(best["center_y"][i])],
                "rank": r + 1, "theta1": float(best["theta1"][i, r]),
                "theta2": float(best["theta2"][i, r]),
                "probability": float(best["probability"][i, r]),
                "lower": float(best["lower"][i, r]), "upper": float(best["upper"][i, r]),
                "interval_from": "mc",
            })  # fmt: skip
    meta = {k: ds.attrs[k] for k in ("mu", "variance", "gripper", "estimator") if k in ds.attrs}
    return rows, meta


def add_map_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="probability maps of force closure over finger directions")
    p.add_argument("images", nargs="+", help="silhouettes of one shape class")
    add_estimation_options(p)
    p.add_argument("--out", metavar="FILE.nc", help="write the maps as NetCDF")
    p.add_argument("--plot", metavar="FILE", help="draw the maps into FILE (PNG, PDF, SVG)")
    p.set_defaults(func=_cmd_map)


def add_best_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "best", help="the planner (as 'plan') at given centers on the principal axis"
    )
    p.add_argument("images", nargs="+", help="silhouettes of one shape class")
    add_estimation_options(p)
    p.add_argument("--top", type=int_arg("--top"), default=3, help="plans per center")
    p.add_argument(
        "--check-samples",
        type=int_arg("--check-samples", minimum=0),
        default=1000,
        help="grid estimator: re-estimate the plans by Monte Carlo with this many noise "
        "samples per shape; P, its interval and the ranking are then the check's (0: the grid's)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd_best)
