"""``planargrasp fit``: silhouettes or point lists to closed splines, with a summary per file."""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planargrasp.cli._common import POINT_SUFFIXES, add_fit_options
from planargrasp.cli.outputs import atomic_output, writable_target
from planargrasp.errors import InputError, ShapeWarning

if TYPE_CHECKING:
    from planargrasp.shape.images import MaskInfo

__all__ = ["add_parser"]


def _fit_one(path: str, args: argparse.Namespace) -> dict:
    from planargrasp.shape.classes import align_transform, fit_contour
    from planargrasp.shape.contour import contour_from_file

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ShapeWarning)
        if Path(path).suffix.lower() in POINT_SUFFIXES:
            from planargrasp.shape.outlines import contour_from_points, read_points

            contour = contour_from_points(read_points(path), source=path)
        else:
            contour = contour_from_file(
                path,
                blur_order=args.blur,
                threshold=args.threshold,
                polarity=args.polarity,
                pixel_size=args.pixel_size,
                strict_border=args.strict_border,
            )
    spline, report = fit_contour(
        contour, n_ctrl=args.n_ctrl, smoothing=args.smoothing, max_error=args.pixel_size
    )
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
        **_read_fields(contour.info),
        "warnings": [str(w.message) for w in caught if issubclass(w.category, ShapeWarning)],
        "_contour": contour,
        "_spline": spline,
        "_report": report,
    }


def _read_fields(info: MaskInfo | None) -> dict:
    """How an image was read (polarity, threshold, border); None values for point lists."""
    keys = ("polarity", "inverted", "threshold", "threshold_method", "border")
    fields = dict.fromkeys(keys) if info is None else {k: info.as_dict()[k] for k in keys}
    fields["touches_border"] = bool(fields["border"])
    return fields


def _cmd_fit(args: argparse.Namespace) -> int:
    if args.save:  # fail before the work if the output cannot be written
        writable_target(args.save)
    results = [_fit_one(path, args) for path in args.images]
    if args.save:
        from planargrasp.cli._shape_options import aligned_from_fits
        from planargrasp.uncertainty.store import save_shapes

        fits = [(r["file"], r["_spline"], r["_report"]) for r in results]
        with atomic_output(args.save) as tmp:
            save_shapes(aligned_from_fits(fits, args.pixel_size), tmp)
    if args.plot and any(Path(r["file"]).suffix.lower() in POINT_SUFFIXES for r in results):
        raise InputError(
            "--plot draws fits over images; point lists cannot be drawn", source="--plot"
        )
    if args.plot:
        from planargrasp.report.figures import DEFAULT_DPI
        from planargrasp.report.plot import plot_fit
        from planargrasp.shape.images import read_mask
        from planargrasp.shape.masks import clean_mask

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
                        read_mask(res["file"], threshold=args.threshold, polarity=args.polarity),
                        source=res["file"],
                    )
                plot_fit(mask, res["_contour"], res["_spline"], ax=ax, pixel_size=args.pixel_size)
                ax.set_title(Path(res["file"]).name)
            for ax in axes.flat[n:]:
                ax.set_axis_off()
            fig.tight_layout()
            fmt = Path(args.plot).suffix.lstrip(".") or "png"
            fig.savefig(tmp, format=fmt, dpi=getattr(args, "dpi", DEFAULT_DPI))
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


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit", help="fit closed cubic B-splines to silhouette images")
    p.add_argument(
        "images",
        nargs="+",
        help="silhouette images (PNG, GIF, BMP, TIFF, JPEG) or closed point lists (CSV, NPY, JSON)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="FILE", help="draw the fits over the images into FILE")
    p.add_argument(
        "--save",
        metavar="FILE.npz",
        help="save the aligned class (splines, maps to the images, fit reports) for "
        "'map --shapes FILE' and 'best --shapes FILE' (docs/file-formats.md)",
    )
    add_fit_options(p)
    p.set_defaults(func=_cmd_fit)
