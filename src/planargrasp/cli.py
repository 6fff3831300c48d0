"""Command-line interface: thin glue over the library, clear errors, exit status 2 on bad input.

Commands: ``fit`` (silhouettes to splines), ``map`` (probability maps), ``best`` (best approaches)
and ``reproduce`` (the paper's experiments end to end). Every error caused by the input is printed
as ``planargrasp: error: <message>`` without a traceback, and the command exits with status 2.
Output files are written to a temporary name and renamed at the end, so a failed run leaves
nothing half-written.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from planargrasp import __version__
from planargrasp.errors import InputError, ShapeWarning

__all__ = ["main"]

POINT_SUFFIXES = (".csv", ".npy", ".json")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors: status 2, no traceback
        self.exit(2, f"planargrasp: error: {message}\n")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` only on success."""
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(
            f"expected an existing folder for the output, got {parent}", source=str(path)
        )
    if not os.access(parent, os.W_OK):
        raise InputError(f"cannot write to folder {parent} (permission denied)", source=str(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}-", suffix=target.suffix, dir=parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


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
    p.add_argument("--blur", type=_nonneg_int("--blur"), default=4, help="binomial blur order")
    p.add_argument(
        "--n-ctrl",
        type=_pos_int("--n-ctrl", minimum=4),
        default=None,
        help="control points (default: one per 4 boundary points)",
    )
    p.add_argument("--smoothing", type=_float("--smoothing", minimum=0.0), default=1e-3)
    p.add_argument(
        "--pixel-size",
        type=_float("--pixel-size", minimum=0.0, strict=True),
        default=1.0,
        help="length of one pixel in your units",
    )
    p.add_argument(
        "--allow-border",
        action="store_true",
        help="accept objects touching the image border (outside = background)",
    )


def _float(name: str, *, minimum: float | None = None, strict: bool = False) -> Callable:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {text!r}") from None
        if not np.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name}: expected a finite number, got {text!r}")
        if minimum is not None and (value <= minimum if strict else value < minimum):
            op = ">" if strict else ">="
            raise argparse.ArgumentTypeError(
                f"{name}: expected a number {op} {minimum}, got {text}"
            )
        return value

    return parse


def _pos_int(name: str, *, minimum: int = 1) -> Callable:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(
                f"{name}: expected an integer >= {minimum}, got {text}"
            )
        return value

    return parse


def _nonneg_int(name: str) -> Callable:
    return _pos_int(name, minimum=0)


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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 bad input)."""
    parser = build_parser()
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
