"""Options, loading and progress shared by the subcommands."""

from __future__ import annotations

import argparse
import sys

from planargrasp.cli._args import float_arg, float_list_arg, int_arg
from planargrasp.cli._metric_options import add_metric_options
from planargrasp.cli._options import (
    MAX_RESOLUTION,
    MAX_VARIANCE,
    StoreGiven,
    add_gripper_option,
    add_mu_option,
    add_resolution_option,
    add_samples_option,
    add_seed_option,
    add_variance_option,
)
from planargrasp.errors import InputError, SkippedFileWarning, collect_shape_warnings

__all__ = [
    "add_progress_option",
    "show_progress",
    "EXIT_STATUS",
    "EXIT_STATUS_COMPUTE",
    "STOPPED",
    "MAX_CENTER",
    "MAX_RESOLUTION",
    "MAX_VARIANCE",
    "POINT_SUFFIXES",
    "ProgressBar",
    "add_estimation_options",
    "add_fit_options",
    "check_fit_limits",
    "check_image",
    "check_map_size",
    "compile_notice",
    "covered_uncertainty",
    "fit_options",
    "load_images_as_class",
    "load_images_with_skipped",
    "skipped_note",
]

POINT_SUFFIXES = (".csv", ".npy", ".json")
STOPPED = (
    "130, 143, 129 stopped by SIGINT (Ctrl-C), SIGTERM, SIGHUP (nothing half-written: the "
    "outputs are all old or, if the signal came during their commit, all new, as the message "
    "says)"
)
EXIT_STATUS = (
    "exit status: 0 success; 1 partial (fit and batch: some inputs failed, the others were "
    "done); 2 usage or input error (bad option, unreadable or unusable file, output that "
    "cannot be written); " + STOPPED
)
EXIT_STATUS_COMPUTE = (
    "exit status: 0 success (with --skip-bad, the images left out are listed as warnings); 2 "
    "usage or input error (bad option, unreadable or unusable image, output that cannot be "
    "written: nothing is written then); " + STOPPED
)


def add_fit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--blur",
        type=int_arg("--blur", minimum=0),
        default=None,
        help="binomial blur order in pixels (default: relative to the object's size,"
        " sigma = sqrt(object pixels) / 150 px, so results do not depend on the resolution)",
    )
    p.add_argument(
        "--n-ctrl",
        type=int_arg("--n-ctrl", minimum=4),
        default=None,
        help="control points (default: knots sqrt(area) / 20 apart but at least 4 boundary"
        " points, doubled until the fit is within one pixel)",
    )
    p.add_argument(
        "--smoothing",
        type=float_arg("--smoothing", minimum=0.0),
        default=1e-3,
        help="weight of the spline's second-difference penalty (larger: smoother outline)",
    )
    p.add_argument(
        "--pixel-size",
        type=float_arg("--pixel-size", minimum=0.0, strict=True),
        default=1.0,
        action=StoreGiven,  # given: the gripper's lengths are in its unit (mm for presets)
        help=(
            "length of one pixel in mm: every length given (--finger-radius, --opening, ...) "
            "or printed is then in mm"
        ),
    )
    p.add_argument(
        "--threshold",
        type=float_arg("--threshold"),
        default=None,
        help="gray level splitting object and background (default: midway for two-level"
        " masks, Otsu's threshold for photos)",
    )
    p.add_argument(
        "--polarity",
        choices=("auto", "bright", "dark"),
        default="auto",
        help="is the object the bright or the dark part? (default: auto, the background is"
        " the side covering most of the image border; inverting is reported)",
    )
    p.add_argument(
        "--strict-border",
        action="store_true",
        help="refuse objects touching the image border (default: accept them, outside ="
        " background, flagged in the output)",
    )


PIXEL_SIZE_RANGE = (1e-6, 1e6)  # lengths up to 1e6 * 8000 px stay far from overflow


def check_fit_limits(args: argparse.Namespace) -> None:
    """Refuse fit options whose results would overflow, before any work."""
    lo, hi = PIXEL_SIZE_RANGE
    if not lo <= args.pixel_size <= hi:
        raise InputError(
            f"expected a pixel size from {lo:g} to {hi:g} (choose the units so that it is), "
            f"got {args.pixel_size:g}",
            source="--pixel-size",
        )


def check_image(path: str) -> None:
    """Refuse an image the readers would refuse, from its header (nothing decoded).

    `planargrasp.shape.images.image_size` checks it: a folder, a FIFO or a device, a file over
    the byte limit or an image over the pixel limit (``PLANARGRASP_MAX_IMAGE_BYTES`` /
    ``PLANARGRASP_MAX_IMAGE_PIXELS`` raise them), a missing or non-image file, each with the
    message the reader would give. Point lists pass: their reader checks them.
    """
    import os

    from planargrasp.shape.images import image_size

    if os.path.isdir(path):
        raise InputError("expected an image file, got a folder", source=path)
    if os.path.splitext(path)[1].lower() not in POINT_SUFFIXES:
        image_size(path)


def fit_options(args: argparse.Namespace) -> dict:
    """The `add_fit_options` values as `planargrasp.shape.classes.load_class` keywords."""
    return {
        "blur_order": args.blur,
        "n_ctrl": args.n_ctrl,
        "smoothing": args.smoothing,
        "pixel_size": args.pixel_size,
        "threshold": args.threshold,
        "polarity": args.polarity,
        "strict_border": args.strict_border,
    }


def load_images_as_class(args: argparse.Namespace) -> list:
    """The aligned shapes of ``args.images`` (see `load_images_with_skipped`)."""
    return load_images_with_skipped(args)[0]


def load_images_with_skipped(
    args: argparse.Namespace,
) -> tuple[list, list[tuple[str, str]], list[str]]:
    """The aligned shapes of ``args.images``, the files skipped (``--skip-bad``) with why, and
    what the loading changed in the silhouettes (`planargrasp.cli._cleaning`).

    Without ``--skip-bad`` the first bad image raises its `InputError`; with it, bad images are
    dropped with a warning on stderr, and at least two good ones must remain. The changes
    (components dropped, holes filled, an object at the border) are told on stderr by
    `planargrasp.cli._cleaning.report_cleaning`; their messages are returned for the outputs,
    with the warning of `planargrasp.cli._class_check` when the images look like more than one
    class.
    """
    from planargrasp.cli._class_check import class_warning
    from planargrasp.cli._cleaning import report_cleaning
    from planargrasp.shape.classes import load_class

    check_fit_limits(args)
    skip = getattr(args, "skip_bad", False)
    files, skipped = [], []
    for path in args.images:
        try:
            check_image(str(path))
            files.append(path)
        except InputError as exc:
            if not skip:
                raise
            skipped.append((str(path), str(exc).removeprefix(f"{path}: ")))
    shapes, caught = collect_shape_warnings(
        lambda: load_class(
            None, "", files=files, on_error="skip" if skip else "raise", **fit_options(args)
        )
    )
    skipped += [(w.path, w.reason) for w in caught if isinstance(w, SkippedFileWarning)]
    cleaned = [w for w in caught if not isinstance(w, SkippedFileWarning)]
    for path, reason in skipped:
        print(f"planargrasp: warning: skipped {path}: {reason}", file=sys.stderr)
    if skip and not shapes:
        raise InputError(
            f"expected at least one usable image, got none of {len(args.images)} "
            "(every image was skipped)",
            source="images",
        )
    messages = report_cleaning(cleaned, len(files))
    mixed = class_warning(shapes)  # images of more than one class (planargrasp.cli._class_check)
    if mixed is not None:
        if getattr(args, "strict_class", False):
            raise InputError(
                f"expected images of one class (--strict-class): {mixed}", source="images"
            )
        print(f"planargrasp: warning: {mixed}", file=sys.stderr)
        messages.append(mixed)
    return shapes, skipped, messages


def skipped_note(skipped: list[tuple[str, str]]) -> str:
    """One line listing the skipped files and why (``""`` when none)."""
    return "; ".join(f"{path}: {reason}" for path, reason in skipped)


# Limits of the estimation options, stated in their help and in the errors.
MAX_CENTER = 100.0  # |c| in sqrt(lambda1): the object spans about |c| < 3
MAX_MAP_BYTES = 2 * 2**30  # the maps of one command (all centers), float64


def check_map_size(args: argparse.Namespace) -> None:
    """Refuse maps that would not fit in memory (``MAX_MAP_BYTES``), before any work."""
    k = args.resolution
    per_center = k * k if args.gripper == "independent" else k
    # probability, std_error, lower, upper, discretization error and the kernels' work arrays
    need = 8 * 8 * per_center * len(args.center)
    if need > MAX_MAP_BYTES:
        raise InputError(
            f"expected maps of at most {MAX_MAP_BYTES / 2**30:.0f} GiB, got about "
            f"{need / 2**30:.1f} GiB ({len(args.center)} centers x {k} x {k} directions); "
            "use a lower --resolution or fewer centers",
            source="--resolution",
        )
    if args.estimator == "mc":
        draws = args.n_samples * per_center * len(args.center)
        if draws > 2e9:
            raise InputError(
                f"expected at most 2e9 noise draws per shape, got {draws:.3g} "
                f"({args.n_samples} samples x {per_center} plans x {len(args.center)} centers)",
                source="--n-samples",
            )


class ProgressBar:
    """A tqdm bar on stderr driven by ``progress(done, total)`` callbacks.

    The bar starts at the first callback, after the first item: that one includes the kernels'
    compilation on a first run, which would make the rate (and the ETA) meaningless.
    """

    def __init__(self, total: int, unit: str) -> None:
        self._total, self._unit, self._bar = total, unit, None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total, initial=done, unit=self._unit, file=sys.stderr, leave=False
            )
            return
        self._bar.total = total
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


# Rough compile times (s) of each kernel module on an idle core, for the first-run notice.
_KERNEL_MODULES = {  # seconds of the first run's compilation (2 cores, split over 2 processes)
    "planargrasp.shape._mask_kernels": 1,
    "planargrasp.shape._marching": 1,
    "planargrasp.shape._fit_kernels": 1,
    "planargrasp.shape._kernels": 2,
    "planargrasp.estimators._node_kernels": 1,
    "planargrasp.estimators._grid_kernels": 3,
    "planargrasp.estimators._profiles": 1,
}
_PLANNER_MODULES = {"planargrasp.estimators._multi_kernels": 8}  # a plan's, besides a map's


_IMAGE_MODULES = ("planargrasp.shape._mask_kernels", "planargrasp.shape._marching")


def compile_notice(modules: tuple[str, ...] | None = None, *, planner: bool = False) -> bool:
    """Print a one-line notice on stderr if the Numba kernels of ``modules`` are not cached.

    A module counts as cold when none of its (non-inlined) kernels has a usable cache entry,
    as after a fresh install or an edit of its source. By default the modules are those of a
    map, without the image kernels unless ``PLANARGRASP_IMAGE_KERNELS=numba``: on a cold cache
    the images are read with SciPy instead (`planargrasp.shape._image_ops`) and the image
    kernels compile after the command, costing it nothing; ``planner`` adds the planner's
    (`planargrasp.cli.plan`). Returns whether the notice was printed.
    """
    import importlib

    if modules is None:
        from planargrasp.shape._image_ops import image_kernel_mode

        image = image_kernel_mode() == "numba"
        modules = tuple(m for m in _KERNEL_MODULES if image or m not in _IMAGE_MODULES)
        modules += tuple(_PLANNER_MODULES) * planner

    try:
        from numba.core.registry import CPUDispatcher
    except ImportError:  # pragma: no cover
        return False
    seconds = 0
    for name in modules:
        module = importlib.import_module(name)
        kernels = [
            obj
            for obj in vars(module).values()
            if isinstance(obj, CPUDispatcher) and obj.targetoptions.get("inline") != "always"
        ]
        try:
            cached = any(k._cache._cache_file._load_index() for k in kernels)
        except Exception:  # numba internals changed: say nothing rather than guess
            cached = True
        if kernels and not cached:
            seconds += {**_KERNEL_MODULES, **_PLANNER_MODULES}.get(name, 5)
    if seconds:
        print(
            f"planargrasp: compiling kernels (first run only, ~{seconds} s)...",
            file=sys.stderr,
            flush=True,
        )
    return bool(seconds)


def add_progress_option(p: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress``: a bar on stderr, on by default when it is a terminal."""
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: on when stderr is a terminal)",
    )


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to draw a progress bar: ``--progress``/``--no-progress``, else stderr a terminal."""
    if args.progress is not None:
        return bool(args.progress)
    return sys.stderr.isatty()


def add_estimation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--center",
        type=float_list_arg("--center", bound=MAX_CENTER),
        default=[0.0],
        help="approach centers on the class's principal axis, in units of sqrt(lambda1) "
        f"(comma-separated, each within +-{MAX_CENTER:g}; default 0 = center of mass; "
        "+ toward the thin end)",
    )
    add_gripper_option(p)
    add_mu_option(p)
    add_variance_option(p)
    add_resolution_option(p)
    p.add_argument(
        "--estimator",
        choices=("grid", "mc"),
        default="grid",
        help="grid: exact over a finite class, whole maps at once; mc: Monte Carlo (the paper's) "
        "(default grid)",
    )
    add_samples_option(p)
    add_seed_option(p)
    add_progress_option(p)
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="drop images that cannot be used (with a warning, listed in the outputs) instead "
        "of failing",
    )
    add_fit_options(p)
    add_metric_options(p)


def covered_uncertainty(
    args: argparse.Namespace, n_shapes: int, probabilities: list[float]
) -> tuple[list[str], list[str]]:
    """What a plan's P integrates over, in words, and the notes for a single image.

    One image under the class model has no shape spread: P covers the finger-direction noise
    only, and the notes say so (and, when every plan is at P = 1, what to add).
    """
    if args.shape_model != "class":
        shape = f"the {args.shape_model} shape model's spread"
    elif n_shapes == 1:
        shape = "no shape spread (one image)"
    else:
        shape = f"the spread of the class's {n_shapes} shapes"
    covers = [f"finger-direction noise (variance {args.variance:g} rad^2)", shape]
    notes = []
    if args.shape_model == "class" and n_shapes == 1:
        notes.append(
            "one image: P covers the finger-direction noise only; give more images of the "
            "class, or --shape-model affine, matching or pca, for shape uncertainty"
        )
        if probabilities and min(probabilities) >= 0.9999:
            notes.append(
                "every plan is at P = 1: the noise alone cannot tell them apart; a shape model "
                "(--shape-model) or a larger --variance ranks them"
            )
    return covers, notes
