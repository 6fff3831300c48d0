"""The options several subcommands share, each declared once: one flag, help text, range and
default (the defaults from `planargrasp.defaults`), so ``--mu`` means the same in ``map``,
``best``, ``plan``, ``batch`` and ``reproduce``.

`add_gripper_option` adds the gripper (``--gripper``, a kind or a preset, and its lengths
``--finger-radius``, ``--opening``, ``--gripper-file``; `add_gripper_length_options` the lengths
alone, for ``batch``); `planargrasp.cli._metric_options.gripper_request` builds them into the
`planargrasp.grasp.gripper.Gripper`. The other functions add one option each. `StoreGiven`
stores a value and notes that the option was given (`was_given`), where a given option must win
over a file's value or the default must be told apart from the same value typed.

A subcommand's own limits (the planner's fine maps, the report's halved grid) are checked
by the subcommand, with a message naming the option.
"""

from __future__ import annotations

import argparse
import math

from planargrasp.cli._args import float_arg, int_arg
from planargrasp.defaults import DEFAULT_MU, DEFAULT_RESOLUTION, DEFAULT_TOP, DEFAULT_VARIANCE

__all__ = [
    "DEFAULT_CHECK_SAMPLES",
    "DEFAULT_SAMPLES",
    "MAX_CHECK_SAMPLES",
    "MAX_RESOLUTION",
    "MAX_SAMPLES",
    "MAX_TOP",
    "MAX_VARIANCE",
    "PRESET_NAMES",
    "StoreGiven",
    "add_calibration_option",
    "add_cell_option",
    "add_check_samples_option",
    "add_csv_option",
    "add_frame_option",
    "add_gripper_length_options",
    "add_gripper_option",
    "add_mu_option",
    "add_optimality_option",
    "add_resolution_option",
    "add_samples_option",
    "add_seed_option",
    "add_top_option",
    "add_variance_option",
    "gripper_kinds",
    "gripper_list_arg",
    "opening_arg",
    "was_given",
]

GRIPPER_KINDS = ("independent", "parallel")  # planargrasp.grasp.gripper.GRIPPER_KINDS
PRESET_NAMES = ("robotiq-2f-85", "robotiq-2f-140", "franka-hand")  # planargrasp.grasp.presets
MAX_RESOLUTION = 4096  # finger directions per axis
MAX_VARIANCE = 100.0  # rad^2: the wrapped noise is uniform to ~1e-21 long before this
MAX_TOP = 1000
MAX_SAMPLES = 1_000_000  # Monte Carlo estimator draws per shape and plan
MAX_CHECK_SAMPLES = 100_000  # Monte Carlo check draws per shape and plan
MAX_OPTIMALITY = 0.5  # the epsilon-optimal screen's slack: beyond it the top plan means little
DEFAULT_SAMPLES = 100
DEFAULT_CHECK_SAMPLES = 200


class StoreGiven(argparse.Action):
    """Store the option's value and note that it was given on the command line (`was_given`)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: ANN001
        setattr(namespace, self.dest, values)
        given = getattr(namespace, "given_options", frozenset())
        namespace.given_options = given | {self.dest}


def was_given(args: argparse.Namespace, dest: str) -> bool:
    """Whether option ``dest`` (an `StoreGiven` option) was given, not left at its default."""
    return dest in getattr(args, "given_options", frozenset())


def opening_arg(text: str) -> tuple[float, float]:
    """argparse type of ``--opening``: ``MIN,MAX``, finite, ``0 <= MIN <= MAX``."""
    parts = [p.strip() for p in text.split(",")]
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected MIN,MAX (two numbers, e.g. 0,85), got {text!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise argparse.ArgumentTypeError(f"expected finite MIN,MAX, got {text!r}")
    if lo < 0 or lo > hi:
        raise argparse.ArgumentTypeError(f"expected 0 <= MIN <= MAX, got MIN {lo:g} and MAX {hi:g}")
    return lo, hi


def add_gripper_option(p: argparse.ArgumentParser, *, several: bool = False) -> None:
    """``--gripper KIND|PRESET`` and the lengths (`add_gripper_length_options`); ``several``
    (``plan``): also a comma-separated list of kinds (`gripper_list_arg`)."""
    what = (
        "; or a comma-separated list of kinds, e.g. independent,parallel: plans for each, "
        "their lattice maps computed in one pass (docs/schemas.md)"
        if several
        else ""
    )
    p.add_argument(
        "--gripper",
        choices=None if several else GRIPPER_KINDS + PRESET_NAMES,
        type=gripper_list_arg if several else None,
        metavar="{" + ",".join(GRIPPER_KINDS + PRESET_NAMES) + "}" if several else None,
        default="independent",
        action=StoreGiven,
        help="independent fingers (Eq. 15), a parallel jaw, the second finger opposite "
        "(Eq. 16), or a real jaw gripper by name, its fingertip radius and opening in mm "
        f"(needs --pixel-size; docs/grippers.md){what} (default independent)",
    )
    add_gripper_length_options(p)


def gripper_list_arg(text: str) -> str:
    """argparse type of ``plan --gripper``: a kind, a preset, or a comma-separated list of
    kinds (``independent,parallel``; a preset names one gripper, so it stands alone);
    returned with the spaces and repeats dropped (`gripper_kinds` splits it)."""
    names = list(dict.fromkeys(g.strip() for g in text.split(",")))
    if len(names) == 1 and names[0] in GRIPPER_KINDS + PRESET_NAMES:
        return names[0]
    if len(names) < 2 or any(g not in GRIPPER_KINDS for g in names):
        raise argparse.ArgumentTypeError(  # argparse's words for a name it does not know
            f"invalid choice: {text!r} (choose from {', '.join(GRIPPER_KINDS + PRESET_NAMES)}, "
            f"or a comma-separated list of {' and '.join(GRIPPER_KINDS)}: a preset stands alone)"
        )
    return ",".join(names)


def gripper_kinds(value: str) -> list[str]:
    """The grippers of a `gripper_list_arg` value: ``["independent", "parallel"]``, or the
    one kind or preset."""
    return value.split(",")


def add_gripper_length_options(p: argparse.ArgumentParser) -> None:
    """``--finger-radius``, ``--opening`` and ``--gripper-file``."""
    p.add_argument(
        "--finger-radius",
        type=float_arg("--finger-radius", minimum=0.0),
        default=None,
        metavar="R",
        help="fingertip radius >= 0: a disc that stops at first touch, in the unit of "
        "--pixel-size (without it in pixels of the images) (default: 0, point fingers, or "
        "the preset's or --gripper-file's)",
    )
    p.add_argument(
        "--opening",
        type=opening_arg,
        default=None,
        metavar="MIN,MAX",
        help="opening range of the fingertip centers, e.g. 0,85: a grasp wider or narrower "
        "fails, in mm with --pixel-size (without it in pixels) (default: unlimited, or "
        "the preset's or --gripper-file's)",
    )
    p.add_argument(
        "--gripper-file",
        metavar="FILE.toml",
        default=None,
        help="the gripper from a TOML file (kind, variance, units, finger_radius, opening; "
        "docs/grippers.md), in place of --gripper; --finger-radius, --opening and a given "
        "--variance override its values (default: none)",
    )


def add_mu_option(p: argparse.ArgumentParser) -> None:
    """``--mu``: the fixed friction coefficient."""
    p.add_argument(
        "--mu",
        type=float_arg("--mu", minimum=0.0, strict=True),
        default=DEFAULT_MU,
        action=StoreGiven,
        help=f"friction coefficient, any finite number > 0 (default {DEFAULT_MU:g}; very "
        "large: the friction cone is a half-plane)",
    )


def add_variance_option(p: argparse.ArgumentParser) -> None:
    """``--variance``: the finger-direction noise."""
    p.add_argument(
        "--variance",
        type=float_arg("--variance", minimum=0.0, maximum=MAX_VARIANCE),
        default=DEFAULT_VARIANCE,
        action=StoreGiven,
        help=f"finger-direction noise variance, rad^2, 0 to {MAX_VARIANCE:g} (default "
        f"{DEFAULT_VARIANCE:g}; at {MAX_VARIANCE:g} the wrapped noise is already uniform to "
        "double precision)",
    )


def add_resolution_option(p: argparse.ArgumentParser) -> None:
    """``--resolution``: finger directions per axis."""
    p.add_argument(
        "--resolution",
        type=int_arg("--resolution", minimum=8, maximum=MAX_RESOLUTION),
        default=DEFAULT_RESOLUTION,
        help=f"finger directions per axis, 8 to {MAX_RESOLUTION} (default {DEFAULT_RESOLUTION}, "
        "2-degree steps; the paper's Monte Carlo maps used 21)",
    )


def add_seed_option(p: argparse.ArgumentParser) -> None:
    """``--seed``."""
    p.add_argument(
        "--seed",
        type=int_arg("--seed", minimum=0),
        default=0,
        help="seed of the random draws, an integer >= 0 (default 0; same seed, same numbers)",
    )


def add_top_option(p: argparse.ArgumentParser) -> None:
    """``--top``: plans listed."""
    p.add_argument(
        "--top",
        type=int_arg("--top", maximum=MAX_TOP),
        default=DEFAULT_TOP,
        help=f"distinct plans listed (per center with 'best'), 1 to {MAX_TOP} (default "
        f"{DEFAULT_TOP})",
    )


def add_samples_option(p: argparse.ArgumentParser) -> None:
    """``--n-samples``: the Monte Carlo estimator's draws."""
    p.add_argument(
        "--n-samples",
        type=int_arg("--n-samples", maximum=MAX_SAMPLES),
        default=DEFAULT_SAMPLES,
        help=f"Monte Carlo estimator (--estimator mc): noise draws per shape and plan, 1 to "
        f"{MAX_SAMPLES} (default {DEFAULT_SAMPLES})",
    )


def add_check_samples_option(p: argparse.ArgumentParser) -> None:
    """``--check-samples``: the Monte Carlo check of the grid's plans."""
    p.add_argument(
        "--check-samples",
        type=int_arg("--check-samples", minimum=0, maximum=MAX_CHECK_SAMPLES),
        default=DEFAULT_CHECK_SAMPLES,
        help="Monte Carlo check of each plan with fresh draws: noise draws per shape and plan, "
        f"0 to {MAX_CHECK_SAMPLES} (default {DEFAULT_CHECK_SAMPLES}; 0: no check)",
    )


def add_optimality_option(p: argparse.ArgumentParser, *flags: str) -> None:
    """The epsilon-optimal screen of the planner's centers (`PlanSearch.optimality`, issue 24).

    ``plan`` spells it ``--optimality`` (its ``--epsilon`` is the PAC search's), ``batch``
    ``--epsilon`` and ``--optimality`` (a batch has no PAC search; the second spelling is
    ``plan``'s); all store ``args.optimality``. ``flags``: default ``--optimality``.
    """
    flags = flags or ("--optimality",)
    flag = flags[0]
    p.add_argument(
        *flags,
        dest="optimality",
        type=float_arg(flag, minimum=0.0, maximum=MAX_OPTIMALITY),
        default=0.0,
        metavar="EPS",
        help="the planner's epsilon-optimal search over the candidate centers (finite classes, "
        "closure at a fixed mu; docs/conventions.md): the top plan's center is within EPS of "
        "the exhaustive search's best, every center screened at a coarser grid (K/2 at "
        "K = 180, K/4 then K/2 at 360) and only those that can beat the best by EPS computed "
        f"at K; 0 to {MAX_OPTIMALITY:g}, for example 0.002 "
        "(default 0: exhaustive, every center at K)",
    )


def add_calibration_option(p: argparse.ArgumentParser) -> None:
    """``--calibration FILE``: the camera-to-table map (the file of ``scene --calibration``)."""
    p.add_argument(
        "--calibration",
        metavar="FILE",
        default=None,
        help='camera-to-table calibration, JSON: {"pixels": [[u, v], ...], "table": [[x, y], '
        '...]} (at least 4 pairs, u = column, v = row) or {"pixel_size": S, "origin": [x, y], '
        '"yaw": RAD}, with optional "units" (mm) and "frame_id" (table); the plans are then '
        "stated in the table frame (default: none)",
    )


def add_frame_option(p: argparse.ArgumentParser) -> None:
    """``--frame``: the frame of the robot's outputs (pose, CSV, text)."""
    p.add_argument(
        "--frame",
        choices=("image", "metric", "table"),
        default=None,
        help="frame of the printed plans, the JSON pose and the CSV: image (pixels, x = "
        "column, y up), metric (the image frame times --pixel-size) or table (the "
        "calibration's) (default: table with a calibration, else image)",
    )


def add_csv_option(p: argparse.ArgumentParser) -> None:
    """``--csv FILE``: the plans as a table, one per row."""
    p.add_argument(
        "--csv",
        metavar="FILE.csv",
        default=None,
        help="write the plans, one per row (rank, P, interval, x, y, yaw, width, opening, "
        "contacts, frame), in the --frame frame (default: none)",
    )


def add_cell_option(p: argparse.ArgumentParser) -> None:
    """``--cell FILE.toml``: gripper, calibration, noise, metric and output frame in one file."""
    p.add_argument(
        "--cell",
        metavar="FILE.toml",
        default=None,
        help="the work cell from one TOML file: [gripper], [calibration], [noise], [metric], "
        "[output] and pixel_size (docs/file-formats.md); an option given on the command line "
        "wins over the cell's value for it (default: none)",
    )
