"""``planargrasp batch``: maps (and plans) for every class of a folder, on Dask, resumable.

The store (``--out``) is a folder of NetCDF pieces (`planargrasp.batch.store`). A run that is
killed and started again with the same command computes only what is missing; a different
command into the same store is refused. A class that fails (unreadable image, no object) is
reported with its error and the others go on; the exit status is then 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planargrasp.cli._args import float_list_arg, int_arg
from planargrasp.cli._common import (
    MAX_CENTER,
    MAX_MAP_BYTES,
    STOPPED,
    add_fit_options,
    add_progress_option,
    fit_options,
)
from planargrasp.cli._metric_options import (
    add_metric_options,
    gripper_from_args,
    metric_from_args,
)
from planargrasp.cli._options import (
    add_mu_option,
    add_resolution_option,
    add_seed_option,
    add_top_option,
    add_variance_option,
)
from planargrasp.errors import InputError

__all__ = ["add_parser"]

_GRIPPERS = ("independent", "parallel")


def _grippers(text: str) -> list[str]:
    names = [g for g in text.replace(" ", "").split(",") if g]
    bad = [g for g in names if g not in _GRIPPERS]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"--grippers: expected a comma-separated list of {', '.join(_GRIPPERS)}, got {text!r}"
        )
    return list(dict.fromkeys(names))


class _Bar:
    """tqdm on stderr: tasks done (including those already in the store), failed, ETA."""

    def __init__(self) -> None:
        self._bar = None

    def __call__(self, done: int, failed: int, total: int) -> None:
        if self._bar is None:  # tasks found in the store do not count for the rate
            from tqdm import tqdm

            self._bar = tqdm(
                total=total,
                initial=done + failed,
                unit="task",
                file=sys.stderr,
                desc="batch",
                dynamic_ncols=True,
            )
        self._bar.set_postfix_str(f"failed={failed}", refresh=False)
        self._bar.update(done + failed - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _cmd_batch(args: argparse.Namespace) -> int:
    from planargrasp.batch.engine import DASK_MISSING, require_dask, run_batch
    from planargrasp.batch.settings import batch_settings
    from planargrasp.batch.tasks import planner_available

    try:
        require_dask()  # the batch extra: one line naming it, before anything is written
    except ImportError:
        raise InputError(DASK_MISSING, source="planargrasp batch") from None
    if args.plan and not planner_available():
        raise InputError(
            "the planner is not available (planargrasp.planning.planner cannot be imported)",
            source="--plan",
        )
    k = args.resolution
    need = 8 * 8 * k * k * len(args.center)  # one independent-finger piece, as `map` counts
    if "independent" in args.grippers and need > MAX_MAP_BYTES:
        raise InputError(
            f"expected maps of at most {MAX_MAP_BYTES / 2**30:.0f} GiB per class, got about "
            f"{need / 2**30:.1f} GiB ({len(args.center)} centers x {k} x {k} directions); use "
            "a lower --resolution or fewer centers",
            source="--resolution",
        )
    classes = None if args.classes == "all" else [c for c in args.classes.split(",") if c]
    settings = batch_settings(
        args.data,
        classes=classes,
        center=args.center,
        grippers=[gripper_from_args(args, kind) for kind in args.grippers],
        metric=metric_from_args(args),
        plan=args.plan,
        top=args.top,
        shape_model=args.shape_model,
        resolution=args.resolution,
        error_estimate=args.error_estimate,
        seed=args.seed,
        fit=fit_options(args),
    )
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = _Bar() if show else None
    try:
        report = run_batch(
            settings, args.out, scheduler=args.scheduler, workers=args.workers, progress=bar
        )
    finally:
        if bar is not None:
            bar.close()
    for name, error in report.failed_classes.items():
        print(f"planargrasp: error: class {name}: {error}", file=sys.stderr)
    print(
        f"batch: {report.n_tasks} tasks, {report.n_before + report.n_computed} done "
        f"({report.n_computed} computed, {report.n_before} already in the store), "
        f"{len(report.failures)} failed ({len(report.failed_classes)} classes) "
        f"in {report.seconds:.1f} s on {report.n_workers} workers; store {report.store}"
    )
    return report.exit_status


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "batch",
        help="maps (and plans) for every class of a folder, on Dask; resumable",
        description="Probability maps at the given centers for each gripper (and, with --plan, "
        "the planner's best plans) for every class of a folder of CLASS-<number>.png "
        "silhouettes, computed on a Dask cluster and written into one store (a folder of "
        "NetCDF pieces). Run the same command again to finish a killed run.",
        epilog="exit status: 0 every class done; 1 some classes failed (recorded in the store's "
        "manifest, the others done); 2 usage or input error; " + STOPPED,
    )
    p.add_argument("data", type=Path, help="folder of silhouettes CLASS-<number>.png")
    p.add_argument("--out", type=Path, required=True, metavar="STORE", help="store folder")
    p.add_argument("--classes", default="all", help="'all' or comma-separated class names")
    p.add_argument(
        "--center",
        type=float_list_arg("--center", bound=MAX_CENTER),
        default=[0.0],
        help="approach centers on each class's principal axis, in units of sqrt(lambda1) "
        f"(comma-separated, each within +-{MAX_CENTER:g}; 0 = center of mass; + toward the "
        "thin end)",
    )
    p.add_argument(
        "--grippers",
        type=_grippers,
        default=list(_GRIPPERS),
        help="the grippers, one map (and plan) piece each, comma-separated: independent, "
        "parallel (default: both)",
    )
    p.add_argument("--plan", action="store_true", help="also run the planner per class/gripper")
    add_top_option(p)
    p.add_argument(
        "--shape-model",
        choices=("class",),
        default="class",
        help="shape distribution (default class: the class's own shapes)",
    )
    add_mu_option(p)
    add_variance_option(p)
    add_resolution_option(p)
    p.add_argument(
        "--error-estimate",
        action="store_true",
        help="also store each map's discretization error (a map on K/2 directions: ~40%% more "
        "time)",
    )
    add_metric_options(p)
    add_seed_option(p)
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="existing Dask scheduler, tcp://host:port (default: a local cluster)",
    )
    p.add_argument(
        "--workers",
        type=int_arg("--workers"),
        default=None,
        help="local worker processes (default: one per core); with --scheduler, "
        "wait for this many workers",
    )
    add_progress_option(p)
    add_fit_options(p)
    p.set_defaults(func=_cmd_batch)
