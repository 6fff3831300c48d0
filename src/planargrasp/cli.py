"""Command-line interface: thin glue over the library, clear errors, exit status 2 on bad input.

Commands: ``fit`` (silhouettes to splines), ``map`` (probability maps), ``best`` (best approaches)
and ``reproduce`` (the paper's experiments end to end). Every error caused by the input is printed
as ``planargrasp: error: <message>`` without a traceback, and the command exits with status 2.
Output files are written to a temporary name and renamed at the end, so a failed run leaves
nothing half-written.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from planargrasp import __version__
from planargrasp._cli_args import float_arg, float_list_arg, int_arg
from planargrasp.errors import InputError, ShapeWarning
from planargrasp.outputs import atomic_folder, atomic_output

__all__ = ["main"]

POINT_SUFFIXES = (".csv", ".npy", ".json")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors: status 2, no traceback
        self.exit(2, f"planargrasp: error: {message}\n")


def _fit_one(path: str, args: argparse.Namespace) -> dict:
    from planargrasp.classes import align_transform, fit_contour
    from planargrasp.contour import contour_from_file

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ShapeWarning)
        if Path(path).suffix.lower() in POINT_SUFFIXES:
            from planargrasp.outlines import contour_from_points, read_points

            contour = contour_from_points(read_points(path), source=path)
        else:
            contour = contour_from_file(
                path,
                blur_order=args.blur,
                pixel_size=args.pixel_size,
                allow_border=args.allow_border,
            )
    spline, report = fit_contour(contour, n_ctrl=args.n_ctrl, smoothing=args.smoothing)
    evals, evecs = np.linalg.eigh(spline.second_moment)
    matrix, _ = align_transform(spline, scale="none")
    axis = matrix[0]
    return {
        "file": path,
        "n_ctrl": spline.n_ctrl,
        "max_error": report.max_error,
        "rms_error": report.rms_error,
        "area": spline.area,
        "perimeter": spline.length,
        "centroid": spline.centroid.tolist(),
        "principal_axis": axis.tolist(),
        "axis_angle": float(np.arctan2(axis[1], axis[0])),
        "second_moment_eigenvalues": evals[::-1].tolist(),
        "warnings": [str(w.message) for w in caught if issubclass(w.category, ShapeWarning)],
        "_contour": contour,
        "_spline": spline,
    }


def _cmd_fit(args: argparse.Namespace) -> int:
    results = [_fit_one(path, args) for path in args.images]
    if args.plot and any(Path(r["file"]).suffix.lower() in POINT_SUFFIXES for r in results):
        raise InputError(
            "--plot draws fits over images; point lists cannot be drawn", source="--plot"
        )
    if args.plot:
        from planargrasp.images import clean_mask, read_mask
        from planargrasp.plot import plot_fit

        with atomic_output(args.plot) as tmp:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            n = len(results)
            cols = min(n, 4)
            rows = -(-n // cols)
            fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4 * rows), squeeze=False)
            for ax, res in zip(axes.flat, results, strict=False):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ShapeWarning)
                    mask = clean_mask(
                        read_mask(res["file"]), source=res["file"], allow_border=args.allow_border
                    )
                plot_fit(mask, res["_contour"], res["_spline"], ax=ax, pixel_size=args.pixel_size)
                ax.set_title(Path(res["file"]).name)
            for ax in axes.flat[n:]:
                ax.set_axis_off()
            fig.tight_layout()
            fig.savefig(tmp, format=Path(args.plot).suffix.lstrip(".") or "png", dpi=100)
            plt.close(fig)
    public = [{k: v for k, v in r.items() if not k.startswith("_")} for r in results]
    if args.json:
        print(json.dumps(public, indent=2))
    else:
        for r in public:
            cx, cy = r["centroid"]
            ax_, ay = r["principal_axis"]
            print(
                f"{r['file']}: n_ctrl={r['n_ctrl']} fit max={r['max_error']:.3f} "
                f"rms={r['rms_error']:.3f} area={r['area']:.1f} centroid=({cx:.2f}, {cy:.2f}) "
                f"axis=({ax_:.3f}, {ay:.3f})"
            )
            for w in r["warnings"]:
                print(f"  warning: {w}")
    return 0


def _add_fit(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit", help="fit closed cubic B-splines to silhouette images")
    p.add_argument(
        "images",
        nargs="+",
        help="silhouette images (PNG, GIF, BMP, TIFF, JPEG) or closed point lists (CSV, NPY, JSON)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="FILE", help="draw the fits over the images into FILE")
    _add_fit_options(p)
    p.set_defaults(func=_cmd_fit)


def _add_fit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--blur", type=int_arg("--blur", minimum=0), default=4, help="binomial blur order"
    )
    p.add_argument(
        "--n-ctrl",
        type=int_arg("--n-ctrl", minimum=4),
        default=None,
        help="control points (default: one per 4 boundary points)",
    )
    p.add_argument("--smoothing", type=float_arg("--smoothing", minimum=0.0), default=1e-3)
    p.add_argument(
        "--pixel-size",
        type=float_arg("--pixel-size", minimum=0.0, strict=True),
        default=1.0,
        help="length of one pixel in your units",
    )
    p.add_argument(
        "--allow-border",
        action="store_true",
        help="accept objects touching the image border (outside = background)",
    )


def _load_images_as_class(args: argparse.Namespace) -> list:
    from planargrasp.classes import load_class

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        return load_class(
            None,
            "",
            files=args.images,
            blur_order=args.blur,
            n_ctrl=args.n_ctrl,
            smoothing=args.smoothing,
            pixel_size=args.pixel_size,
            allow_border=args.allow_border,
        )


def _maps(args: argparse.Namespace, shapes: list):
    from planargrasp.maps import probability_maps

    progress = _progress_bar(len(args.center), "centers") if args.progress else None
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


class _progress_bar:
    """A tqdm bar on stderr driven by ``progress(done, total)`` callbacks."""

    def __init__(self, total: int, unit: str) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=total, unit=unit, file=sys.stderr, leave=False)

    def __call__(self, done: int, total: int) -> None:
        self._bar.total = total
        self._bar.n = done
        self._bar.refresh()

    def close(self) -> None:
        self._bar.close()


def _cmd_map(args: argparse.Namespace) -> int:
    from planargrasp.maps import integrated_score, save_maps

    for target in (args.out, args.plot):
        if target:  # fail before the work if the output cannot be written
            with atomic_output(target):
                pass
    shapes = _load_images_as_class(args)
    ds = _maps(args, shapes)
    if args.out:
        with atomic_output(args.out) as tmp:
            save_maps(ds, tmp)
    if args.plot:
        from planargrasp.figures import figure_maps, figure_parallel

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
    from planargrasp.maps import best_plans

    shapes = _load_images_as_class(args)
    ds = _maps(args, shapes)
    best = best_plans(ds, k=args.top)
    if args.estimator == "grid" and args.check_samples:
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
        meta = {k: ds.attrs[k] for k in ("mu", "variance", "gripper", "estimator") if k in ds.attrs}
        print(json.dumps({"settings": _jsonable(meta), "plans": rows}, indent=2))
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
    from planargrasp.estimate import estimate_mc
    from planargrasp.noise import ExecutionNoise
    from planargrasp.shapes import ShapeSet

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
    )
    out = best.copy()
    out["grid_probability"] = best["probability"]
    for name in ("probability", "lower", "upper", "std_error"):
        out[name] = (best["probability"].dims, getattr(est, name))
    out.attrs["interval_from"] = (
        f"Monte Carlo check, {args.check_samples} noise samples x {len(shapes)} shapes per plan"
    )
    return out


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _add_estimation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--center",
        type=float_list_arg("--center"),
        default=[0.0],
        help="approach centers on the class's principal axis, in units of sqrt(lambda1) "
        "(comma-separated; default 0 = center of mass; + toward the thin end)",
    )
    p.add_argument("--gripper", choices=("independent", "parallel"), default="independent")
    p.add_argument(
        "--mu",
        type=float_arg("--mu", minimum=0.0, strict=True),
        default=1.0,
        help="friction coefficient (default 1)",
    )
    p.add_argument(
        "--variance",
        type=float_arg("--variance", minimum=0.0),
        default=0.05,
        help="finger-direction noise variance, rad^2 (default 0.05)",
    )
    p.add_argument(
        "--resolution",
        type=int_arg("--resolution", minimum=8),
        default=None,
        help="finger directions per axis (default 180 grid, 21 mc)",
    )
    p.add_argument("--estimator", choices=("grid", "mc"), default="grid")
    p.add_argument(
        "--n-samples",
        type=int_arg("--n-samples"),
        default=100,
        help="noise samples per shape and plan (mc)",
    )
    p.add_argument("--seed", type=int_arg("--seed", minimum=0), default=0)
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    _add_fit_options(p)


def _add_map(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="probability maps of force closure over finger directions")
    p.add_argument("images", nargs="+", help="silhouettes of one shape class")
    _add_estimation_options(p)
    p.add_argument("--out", metavar="FILE.nc", help="write the maps as NetCDF")
    p.add_argument("--plot", metavar="FILE", help="draw the maps into FILE (PNG, PDF, SVG)")
    p.set_defaults(func=_cmd_map)


def _add_best(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("best", help="the best approaches with probability and interval")
    p.add_argument("images", nargs="+", help="silhouettes of one shape class")
    _add_estimation_options(p)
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


# ---------------------------------------------------------------------- reproduce
def _cmd_reproduce(args: argparse.Namespace) -> int:
    from planargrasp.report import reproduce

    classes = [c for c in args.classes.split(",") if c]
    with atomic_folder(args.out) as tmp:
        results = reproduce(
            args.data,
            out=tmp,
            classes=classes,
            centers=args.centers,
            mu=args.mu,
            variance=args.variance,
            resolution=args.resolution,
            rng=args.seed,
            progress=not args.no_progress,
            netcdf=not args.no_netcdf,
            allow_border=args.allow_border,
        )
    source = args.data if args.data else "built-in synthetic classes"
    print(f"reproduce on {source}: report in {Path(args.out) / 'report.md'}")
    for claim in results["claims"]:
        mark = "holds" if claim["holds"] else "does not hold"
        print(f"  claim ({claim['id']}) {claim['class']}: {claim['claim']}: {mark}")
    return 0


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="the paper's experiments end to end, with a report")
    p.add_argument(
        "--data",
        type=Path,
        default=None,
        help="folder of MPEG-7 silhouettes (default: the built-in synthetic classes)",
    )
    p.add_argument("--classes", default="bottle,key", help="comma-separated class names")
    p.add_argument(
        "--centers",
        type=float_list_arg("--centers"),
        default=None,
        help="approach centers along the principal axis, units of sqrt(lambda1)",
    )
    p.add_argument("--out", type=Path, default=Path("reproduce-out"), help="output folder")
    p.add_argument("--mu", type=float_arg("--mu", minimum=0.0, strict=True), default=1.0)
    p.add_argument("--variance", type=float_arg("--variance", minimum=0.0), default=0.05)
    p.add_argument("--resolution", type=int_arg("--resolution", minimum=8), default=180)
    p.add_argument("--seed", type=int_arg("--seed", minimum=0), default=0)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-netcdf", action="store_true", help="do not write the maps as NetCDF")
    p.add_argument(
        "--allow-border",
        action="store_true",
        help="accept objects touching the image border (outside = background)",
    )
    p.set_defaults(func=_cmd_reproduce)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``planargrasp`` command."""
    parser = _Parser(
        prog="planargrasp",
        description="Probability of force closure for two-finger grasps of planar objects "
        "under shape and contact uncertainty (Christopoulos & Schrater 2007).",
    )
    parser.add_argument("--version", action="version", version=f"planargrasp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_fit(sub)
    _add_map(sub)
    _add_best(sub)
    _add_reproduce(sub)
    return parser


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--center -0.5,0`` -> ``--center=-0.5,0`` (argparse reads ``-0.5,0`` as an option)."""
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        arg = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if arg.startswith("--") and "=" not in arg and len(nxt) > 1 and nxt[0] == "-":
            if nxt[1].isdigit() or nxt[1] == ".":
                out.append(f"{arg}={nxt}")
                next(it, None)
                continue
        out.append(arg)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 bad input)."""
    parser = build_parser()
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error (status 2)
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"planargrasp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("planargrasp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
