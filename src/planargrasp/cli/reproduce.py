"""``planargrasp reproduce``: the paper's experiments end to end, with a report."""

from __future__ import annotations

import argparse
from pathlib import Path

from planargrasp.cli._args import float_arg, float_list_arg, int_arg
from planargrasp.cli.outputs import atomic_folder

__all__ = ["add_parser"]


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from planargrasp.report.reproduce import reproduce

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
            strict_border=args.strict_border,
        )
    source = args.data if args.data else "built-in synthetic classes"
    print(f"reproduce on {source}: report in {Path(args.out) / 'report.md'}")
    for claim in results["claims"]:
        mark = "holds" if claim["holds"] else "does not hold"
        print(f"  claim ({claim['id']}) {claim['class']}: {claim['claim']}: {mark}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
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
        "--strict-border",
        action="store_true",
        help="refuse objects touching the image border (default: accept them, outside ="
        " background, with a warning)",
    )
    p.set_defaults(func=_cmd_reproduce)
