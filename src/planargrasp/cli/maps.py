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
from planargrasp.cli._metric_options import metric_kwargs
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
            **metric_kwargs(args),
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


def _cmd_best(args: argparse.Namespace) -> int:
    from planargrasp.planning.maps import best_plans

    shapes = load_images_as_class(args)
    ds = _maps(args, shapes)
    best = best_plans(ds, k=args.top)
    if args.estimator == "grid" and args.check_samples and args.metric != "epsilon":
        best = _check_with_monte_carlo(best, shapes, args)
    rows = []
    for i, c in enumerate(best["center"].values):
        for r in range(best.sizes["rank"]):
            rows.append(
                {
                    "center": float(c),
                    "center_xy": [float(best["center_x"][i]), float(best["center_y"][i])],
                    "rank": r + 1,
                    "theta1": float(best["theta1"][i, r]),
                    "theta2": float(best["theta2"][i, r]),
                    "probability": float(best["probability"][i, r]),
                    "lower": float(best["lower"][i, r]),
                    "upper": float(best["upper"][i, r]),
                    "interval_from": best.attrs.get("interval_from", args.estimator),
                }
            )
            if "grid_probability" in best:
                rows[-1]["grid_probability"] = float(best["grid_probability"][i, r])
    if args.json:
        keys = ("mu", "variance", "gripper", "estimator", "metric", "friction", "rho", "epsilon0",
                "epsilon_norm", "metric_value")  # fmt: skip
        meta = {k: ds.attrs[k] for k in keys if k in ds.attrs}
        print(json.dumps({"settings": jsonable(meta), "plans": rows}, indent=2))
    else:
        level = int(round(100 * float(ds.attrs.get("confidence", 0.95))))
        print(f"best plans ({args.gripper} fingers, mu={args.mu:g}, variance={args.variance:g}); "
              f"P and {level}% interval from {rows[0]['interval_from']}")  # fmt: skip
        for row in rows:
            grid = f" (grid {row['grid_probability']:.4f})" if "grid_probability" in row else ""
            print(
                f"c={row['center']:+.3f} #{row['rank']}: theta1={row['theta1']:.3f} "
                f"theta2={row['theta2']:.3f} rad  P={row['probability']:.4f} "
                f"[{row['lower']:.4f}, {row['upper']:.4f}]{grid}"
            )
    return 0


def _check_with_monte_carlo(best, shapes: list, args: argparse.Namespace):
    """Re-estimate the grid's best plans by Monte Carlo: an independent P and a Wilson interval.

    The grid estimator is exact over the class's shapes, so its own interval has zero width;
    the Monte Carlo check at ``--check-samples`` noise draws per shape states how well the
    probability is pinned down by sampling and catches discretization error at the best plans.
    """
    from planargrasp.estimators.mc import estimate_mc
    from planargrasp.uncertainty.noise import ExecutionNoise
    from planargrasp.uncertainty.shapes import ShapeSet

    centers = np.stack([best["center_x"].values, best["center_y"].values], axis=-1)
    est = estimate_mc(
        ShapeSet.from_aligned(shapes),
        centers[:, None, :],
        best["theta1"].values,
        best["theta2"].values,
        mu=args.mu,
        noise=ExecutionNoise(variance=args.variance, gripper=args.gripper),
        n_samples=args.check_samples,
        rng=args.seed,
        friction=args.friction,
    )
    out = best.copy()
    out["grid_probability"] = best["probability"]
    for name in ("probability", "lower", "upper", "std_error"):
        out[name] = (best["probability"].dims, getattr(est, name))
    out.attrs["interval_from"] = (
        f"Monte Carlo check, {args.check_samples} noise samples x {len(shapes)} shapes per plan"
    )
    return out


def add_map_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="probability maps of force closure over finger directions")
    p.add_argument("images", nargs="+", help="silhouettes of one shape class")
    add_estimation_options(p)
    p.add_argument("--out", metavar="FILE.nc", help="write the maps as NetCDF")
    p.add_argument("--plot", metavar="FILE", help="draw the maps into FILE (PNG, PDF, SVG)")
    p.set_defaults(func=_cmd_map)


def add_best_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("best", help="the best approaches with probability and interval")
    p.add_argument("images", nargs="+", help="silhouettes of one shape class")
    add_estimation_options(p)
    p.add_argument("--top", type=int_arg("--top"), default=3, help="plans per center")
    p.add_argument(
        "--check-samples",
        type=int_arg("--check-samples", minimum=0),
        default=1000,
        help="grid estimator: re-estimate the best plans by Monte Carlo with this many noise "
        "samples per shape, for an independent probability and interval (0: off)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd_best)
