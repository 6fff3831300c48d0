"""``planargrasp batch``: maps (and plans) for every class of a folder, on Dask, resumable.

The store (``--out``) is a folder of NetCDF pieces (`planargrasp.batch.store`). A run that is
killed and started again with the same command computes only what is missing; a different
command into the same store is refused, and so is a second run into a store in use (the
store's lock, `planargrasp.batch.lock`). A class that fails (unreadable image, no object) is
reported with its error and the others go on; the exit status is then 1.

Signals: SIGINT (Ctrl-C), SIGTERM (``timeout``, systemd, Docker, SLURM) and SIGHUP end the run
the same way: the cluster (its workers and their warm-up) is closed, a new store that got no
result is removed, a store with results is kept (finished pieces are complete; run the same
command again to finish it), and the exit status is 128 + the signal's number (130, 143, 129).
Where the process edge (`planargrasp.cli.main`) does not handle SIGTERM and SIGHUP itself, the
command turns them into an interruption for the time of the run.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

from planargrasp._words import counted
from planargrasp.cli._args import float_arg, float_list_arg, int_arg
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
    gripper_request,
    metric_from_args,
)
from planargrasp.cli._options import (
    add_gripper_length_options,
    add_mu_option,
    add_optimality_option,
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


class _Signalled(KeyboardInterrupt):
    """SIGTERM or SIGHUP during a run, where no handler of the process edge caught it."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP raise `_Signalled` (a KeyboardInterrupt with ``signum``) while the
    run lasts, unless a handler is installed already (then it is left alone)."""
    previous = {}
    if threading.current_thread() is threading.main_thread():

        def handler(signum: int, frame: object) -> None:
            raise _Signalled(signum)

        for signum in (signal.SIGTERM, signal.SIGHUP):
            if signal.getsignal(signum) is signal.SIG_DFL:
                previous[signum] = signal.signal(signum, handler)
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)


def _interrupted(out: Path, exc: KeyboardInterrupt) -> int:
    """Say what an interrupted run left in the store; the exit status 128 + signal."""
    from planargrasp.cli.outputs import INTERRUPTED

    signum = int(getattr(exc, "signum", signal.SIGINT))
    INTERRUPTED.clear()  # said here: the store is consistent, whatever was interrupted
    name = signal.Signals(signum).name if signum in signal.Signals._value2member_map_ else signum
    if not (out / "settings.json").is_file():
        kept = "the new store was removed (it had no result yet)"
    else:
        n = sum(1 for sub in ("maps", "plans") for p in (out / sub).glob("[!.]*.nc"))
        kept = f"the store {out} keeps {n} finished pieces; run the same command to finish it"
    print(f"planargrasp: interrupted ({name}); {kept}", file=sys.stderr)
    return 128 + signum


def _batch_grippers(args: argparse.Namespace) -> list:
    """The grippers of ``--grippers`` with the lengths of ``--gripper-file``, ``--finger-radius``
    and ``--opening`` (the same for all), in the source units (`gripper_request`): the
    settings store them as ``finger_radius`` and ``opening``, in pixels times ``fit.pixel_size``.

    A gripper file that names its kind runs that kind alone unless ``--grippers`` is given (it
    must then hold it).
    """
    from planargrasp.grasp.presets import read_gripper_file

    kinds = args.grippers
    if args.gripper_file is not None:
        try:
            read = read_gripper_file(args.gripper_file)
        except InputError as exc:
            raise InputError(str(exc), source="--gripper-file") from None
        if "kind" in read.given or "preset" in read.given:
            if kinds is None:
                kinds = [read.kind]
            elif read.kind not in kinds:
                raise InputError(
                    f"{args.gripper_file} is a {read.kind} gripper, --grippers asks for "
                    f"{','.join(kinds)}",
                    source="--gripper-file",
                )
    kinds = kinds or list(_GRIPPERS)
    return [gripper_request(args, kind).gripper for kind in kinds]


def _notice(text: str) -> None:
    print(f"planargrasp: note: {text}", file=sys.stderr)


def _cmd_batch(args: argparse.Namespace) -> int:
    from planargrasp.batch.engine import DASK_MISSING, require_dask, run_batch, scheduler_address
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
    if args.scheduler is not None:
        scheduler_address(args.scheduler)  # a bad address: said before any work
    grippers = _batch_grippers(args)  # a bad gripper option or file: before any work
    k = args.resolution
    need = 8 * 8 * k * k * len(args.center)  # one independent-finger piece, as `map` counts
    if any(not g.is_parallel for g in grippers) and need > MAX_MAP_BYTES:
        raise InputError(
            f"expected maps of at most {MAX_MAP_BYTES / 2**30:.0f} GiB per class, got about "
            f"{need / 2**30:.1f} GiB ({len(args.center)} centers x {k} x {k} directions); use "
            "a lower --resolution or fewer centers",
            source="--resolution",
        )
    if args.optimality and not args.plan:
        raise InputError(
            f"expected --plan with --epsilon (the planner's), got --epsilon {args.optimality:g} "
            "without it",
            source="--epsilon",
        )
    classes = None if args.classes == "all" else [c for c in args.classes.split(",") if c]
    settings = batch_settings(
        args.data,
        classes=classes,
        center=args.center,
        grippers=grippers,
        metric=metric_from_args(args),
        plan=args.plan,
        epsilon=args.optimality,
        top=args.top,
        resolution=args.resolution,
        error_estimate=args.error_estimate,
        seed=args.seed,
        fit=fit_options(args),
    )
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = _Bar() if show else None
    try:
        with _terminate_as_interrupt():
            report = run_batch(
                settings,
                args.out,
                scheduler=args.scheduler,
                workers=args.workers,
                progress=bar,
                connect_timeout=args.connect_timeout,
                notice=_notice,
            )
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.close()
            bar = None
        return _interrupted(args.out.absolute(), exc)
    finally:
        if bar is not None:
            bar.close()
    for name, error in report.failed_classes.items():
        print(f"planargrasp: error: class {name}: {error}", file=sys.stderr)
    print(
        f"batch: {counted(report.n_tasks, 'task')}, {report.n_before + report.n_computed} done "
        f"({report.n_computed} computed, {report.n_before} already in the store), "
        f"{len(report.failures)} failed ({counted(len(report.failed_classes), 'class', 'classes')})"
        f" in {report.seconds:.1f} s on {counted(report.n_workers, 'worker')}; store {report.store}"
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
        "manifest, the others done); 2 usage or input error (also: the store is in use by another "
        "run, or one of its files is damaged); " + STOPPED + " (a new store without results is "
        "removed, a store with results is kept)",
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
        default=None,
        help="the grippers, one map (and plan) piece each, comma-separated: independent, "
        "parallel (default: both, or the kind a --gripper-file names)",
    )
    add_gripper_length_options(p)
    p.add_argument("--plan", action="store_true", help="also run the planner per class/gripper")
    # plan's --optimality, also spelled so: batch has no PAC --epsilon
    add_optimality_option(p, "--epsilon", "--optimality")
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
        help="existing Dask scheduler, SCHEME://HOST:PORT with SCHEME tcp, tls, ws, wss or ucx, "
        "or HOST:PORT for tcp (default: a local cluster)",
    )
    p.add_argument(
        "--connect-timeout",
        type=float_arg("--connect-timeout", minimum=0.0, strict=True, maximum=3600.0),
        default=10.0,
        metavar="SECONDS",
        help="with --scheduler: seconds to wait for the scheduler to answer, > 0 and <= 3600; "
        "a port that is not a Dask scheduler fails after this (default 10)",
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
