"""``planargrasp reproduce``: the paper's experiments end to end, with a report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planargrasp.cli._args import float_list_arg
from planargrasp.cli._common import (
    MAX_CENTER,
    STOPPED,
    add_progress_option,
    compile_notice,
    show_progress,
)
from planargrasp.cli._options import (
    add_mu_option,
    add_resolution_option,
    add_seed_option,
    add_variance_option,
)
from planargrasp.cli.outputs import atomic_folder
from planargrasp.errors import InputError

MAX_REPORT_RESOLUTION = 1024  # 2 classes x 28 centers x K^2 maps: about 2 GB of float64


__all__ = ["add_parser"]


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from planargrasp.grasp.gripper import Gripper
    from planargrasp.grasp.metric import Metric
    from planargrasp.report.reproduce import reproduce

    k = args.resolution
    if k % 2 or not 16 <= k <= MAX_REPORT_RESOLUTION:
        raise InputError(
            f"expected an even number of directions from 16 to {MAX_REPORT_RESOLUTION} for the "
            f"report (its accuracy check halves them; its maps take about 2 GB at "
            f"{MAX_REPORT_RESOLUTION}), got {k}",
            source="--resolution",
        )
    classes = [c.strip() for c in args.classes.split(",") if c.strip()]
    if not classes:
        raise InputError(f"expected class names, got {args.classes!r}", source="--classes")
    if args.data is not None and not args.data.is_dir():
        raise InputError(
            f"expected a folder of images, got {args.data} (not a folder)", source="--data"
        )
    _first_run()  # on a cold cache: the notice, and the kernels compiled on both cores
    with atomic_folder(args.out) as tmp:
        results = reproduce(
            args.data,
            out=tmp,
            classes=classes,
            centers=args.center,
            grippers=(
                Gripper.independent(variance=args.variance),
                Gripper.parallel(variance=args.variance),
            ),
            metric=Metric.closure(args.mu),
            resolution=args.resolution,
            rng=args.seed,
            progress=show_progress(args),
            netcdf=not args.no_netcdf,
            strict_border=args.strict_border,
            on_error="skip" if args.skip_bad else "raise",
        )
    source = args.data if args.data else "built-in synthetic classes"
    for path, reason in results["config"].get("skipped", []):
        print(f"planargrasp: warning: skipped {path}: {reason}", file=sys.stderr)
    if args.json:
        from planargrasp.cli._json import dumps_strict

        print(
            dumps_strict(
                {
                    "schema_version": 1,
                    "report": str(Path(args.out) / "report.md"),
                    "results": str(Path(args.out) / "results.json"),
                    "claims": results["claims"],
                }
            )
        )
        return 0
    print(f"reproduce on {source}: report in {Path(args.out) / 'report.md'}")
    for claim in results["claims"]:
        mark = "holds" if claim["holds"] else "does not hold"
        print(f"  claim ({claim['id']}) {claim['class']}: {claim['claim']}: {mark}")
    return 0


def _first_run() -> None:
    """Before the maps: on a cold cache, the notice and the kernels compiled on both cores."""
    if compile_notice():
        from planargrasp.estimators._warm import compile_split

        compile_split("independent")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's experiments end to end, with a report",
        description="The paper's experiments on the built-in synthetic bottles and keys (or "
        "on a folder of MPEG-7 silhouettes): maps at centers along each class's axis for both "
        "grippers, the integrated curve, the parallel-jaw curves, the claims checked as "
        "numbers, written as report.md with its figures, results.json and the maps (NetCDF).",
        epilog="exit status: 0 the report was written (a failed claim is reported in it, not "
        "an error); 2 usage or input error (bad option, unusable image: nothing is replaced); "
        + STOPPED,
    )
    p.add_argument(
        "--data",
        type=Path,
        default=None,
        help="folder of MPEG-7 silhouettes (default: the built-in synthetic classes)",
    )
    p.add_argument("--classes", default="bottle,key", help="comma-separated class names")
    p.add_argument(
        "--center",
        type=float_list_arg("--center", bound=MAX_CENTER),
        default=None,
        help="approach centers along the principal axis, units of sqrt(lambda1), each within "
        f"+-{MAX_CENTER:g}",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("reproduce-out"),
        help="output folder; its planargrasp outputs are replaced as a whole when the run "
        "succeeds (other files are left alone); one run at a time per folder",
    )
    add_mu_option(p)
    add_variance_option(p)
    add_resolution_option(p)
    add_seed_option(p)
    add_progress_option(p)
    p.add_argument("--json", action="store_true", help="machine-readable summary (strict JSON)")
    p.add_argument("--no-netcdf", action="store_true", help="do not write the maps as NetCDF")
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="drop images that cannot be used (with a warning, listed in the report) instead "
        "of failing",
    )
    p.add_argument(
        "--strict-border",
        action="store_true",
        help="refuse objects touching the image border (default: accept them, outside ="
        " background, with a warning)",
    )
    p.set_defaults(func=_cmd_reproduce)
