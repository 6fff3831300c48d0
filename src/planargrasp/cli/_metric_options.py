"""Metric options shared by the estimating subcommands (``map``, ``best``, ``plan`` and
``batch``): ``--friction``, ``--metric``, ``--epsilon0``, ``--rho``, ``--epsilon-norm``.

`add_metric_options` adds them to a parser; `metric_from_args` turns the parsed namespace (with
``--mu``) into the `planargrasp.grasp.metric.Metric` every estimator takes, `gripper_request`
``--gripper`` (a kind or a preset), ``--gripper-file``, ``--finger-radius``, ``--opening`` and
``--variance`` into the `planargrasp.grasp.gripper.Gripper` (`gripper_from_args`) and what the
outputs record of it.

The units rule (``docs/grippers.md``): the gripper's lengths are in the shapes' source units,
the unit of ``--pixel-size`` when it is given (a saved class: its pixel size, when not 1), else
pixels of the images. ``--finger-radius`` and ``--opening`` are in those units; a preset's and a
``units = "mm"`` file's lengths are in mm and need ``--pixel-size`` (in mm per pixel); a
``units = "px"`` file's are scaled by the pixel size.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from planargrasp.cli._args import float_arg
from planargrasp.cli._options import PRESET_NAMES, StoreGiven, was_given
from planargrasp.errors import InputError

if TYPE_CHECKING:
    from planargrasp.grasp.gripper import Gripper
    from planargrasp.grasp.metric import Metric

__all__ = [
    "METRICS",
    "GripperRequest",
    "add_metric_options",
    "friction_arg",
    "gripper_from_args",
    "gripper_request",
    "metric_from_args",
]

METRICS = ("closure", "epsilon", "min-friction")  # planargrasp.grasp.metric.METRIC_KINDS


def friction_arg(text: str):
    """argparse type: a `planargrasp.grasp.friction.FrictionLaw` from its command-line form."""
    from planargrasp.grasp.friction import parse_friction

    try:
        return parse_friction(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("friction: ")) from None


def add_metric_options(p: argparse.ArgumentParser) -> None:
    """Add ``--friction``, ``--metric``, ``--epsilon0``, ``--rho`` and ``--epsilon-norm``."""
    p.add_argument(
        "--friction",
        type=friction_arg,
        default=None,
        metavar="LAW",
        help="friction coefficient law, replaces --mu: normal:MEAN,SD (truncated to mu > 0; "
        "Dex-Net: normal:0.5,0.1), uniform:LOW,HIGH, lognormal:MEDIAN,SIGMA, fixed:MU, "
        "table:MU:CDF,... (default: fixed at --mu)",
    )
    p.add_argument(
        "--metric",
        choices=METRICS,
        default="closure",
        action=StoreGiven,
        help="closure: P(force closure); epsilon: expected Ferrari-Canny epsilon, or "
        "P(epsilon >= --epsilon0); min-friction: also P(closure) at mu = 0.2, 0.4, ..., 1.2 and "
        "the smallest of them with P >= 0.5 (default closure)",
    )
    p.add_argument(
        "--epsilon0",
        type=float_arg("--epsilon0", minimum=0.0, strict=True),
        default=None,
        help="with --metric epsilon: P(epsilon >= EPSILON0) instead of the expectation "
        "(default: the expectation)",
    )
    p.add_argument(
        "--rho",
        type=float_arg("--rho", minimum=0.0, strict=True),
        default=None,
        help="torque scale of the wrenches (f_x, f_y, tau / rho), a length (default: the "
        "class's sqrt(lambda1))",
    )
    p.add_argument(
        "--epsilon-norm",
        choices=("l1", "linf"),
        default="l1",
        action=StoreGiven,
        help="epsilon's force bound: l1 (sum of normal forces <= 1) or linf (each <= 1) "
        "(default l1)",
    )


def metric_from_args(args: argparse.Namespace) -> Metric:
    """The `Metric` of ``--mu``, ``--friction``, ``--metric``, ``--epsilon0``, ``--rho`` and
    ``--epsilon-norm``."""
    from planargrasp.grasp.metric import Metric

    if args.epsilon0 is not None and args.metric != "epsilon":
        raise InputError(
            f"expected --metric epsilon, got --metric {args.metric}", source="--epsilon0"
        )
    if args.metric != "epsilon":  # --rho and --epsilon-norm only shape epsilon
        return Metric.from_name(args.metric, args.mu, friction=args.friction)
    return Metric.epsilon(
        args.mu,
        threshold=args.epsilon0,
        norm=args.epsilon_norm,
        rho=args.rho,
        friction=args.friction,
    )


@dataclass(frozen=True)
class GripperRequest:
    """The gripper the command line asks for, and what the outputs record of it.

    Attributes
    ----------
    gripper : Gripper
        Lengths in the shapes' source units (``unit``).
    name : str or None
        The preset's name, or the gripper file's ``name`` (or its preset).
    origin : str
        Where it came from: ``"--gripper parallel"``, ``"--gripper robotiq-2f-85"``,
        ``"--gripper-file FILE"`` (and the overriding options).
    unit : str
        The unit of its lengths: ``"pixel"``, or ``"mm"`` with ``--pixel-size`` (mm per pixel).
    """

    gripper: Gripper
    name: str | None
    origin: str
    unit: str

    def settings(self) -> dict[str, Any]:
        """JSON settings (strict: an unlimited ``w_max`` is null)."""
        lo, hi = self.gripper.opening
        return {
            "gripper": self.gripper.kind,
            "gripper_name": self.name,
            "gripper_from": self.origin,
            "variance": self.gripper.variance,
            "finger_radius": self.gripper.finger_radius,
            "opening": [lo, hi if math.isfinite(hi) else None],
            "gripper_units": self.unit,
        }

    def attrs(self) -> dict[str, Any]:
        """NetCDF attributes (an unlimited ``w_max`` and no name are ``"none"``)."""
        lo, hi = self.gripper.opening
        return {
            "gripper": self.gripper.kind,
            "gripper_name": self.name if self.name is not None else "none",
            "gripper_from": self.origin,
            "finger_radius": self.gripper.finger_radius,
            "opening_min": lo,
            "opening_max": hi if math.isfinite(hi) else "none",
            "gripper_units": self.unit,
        }

    def describe(self) -> str:
        """One line for the printed settings, e.g. ``parallel jaw robotiq-2f-85, fingertip
        radius 11 mm, opening 0 to 85 mm``."""
        g = self.gripper
        kind = "parallel jaw" if g.is_parallel else "independent fingers"
        unit = "px" if self.unit == "pixel" else self.unit
        lo, hi = g.opening
        tip = f"fingertip radius {g.finger_radius:g} {unit}" if g.finger_radius else "point fingers"
        span = (
            f"opening {lo:g} to {hi:g} {unit}" if math.isfinite(hi) else f"opening >= {lo:g} {unit}"
        )
        if not g.limits_opening:
            span = "opening unlimited"
        name = f" {self.name}" if self.name else ""
        return f"{kind}{name}, {tip}, {span}"


def _pixel_size(args: argparse.Namespace, shapes: object) -> tuple[float | None, bool]:
    """The shapes' pixel size (None: pixels) and whether it is known yet.

    Images: ``--pixel-size`` when given. A saved class (``--shapes``): its pixel size unless 1;
    unknown before it is loaded (``shapes`` None); a saved shape model has none.
    """
    if getattr(args, "shapes", None):
        if shapes is None:
            return None, False
        size = getattr(shapes[0], "pixel_size", 1.0) if isinstance(shapes, list) and shapes else 1.0
        return (None if size == 1.0 else float(size)), True
    return (float(args.pixel_size) if was_given(args, "pixel_size") else None), True


def _base(args: argparse.Namespace) -> tuple[Gripper, str, str | None, str, frozenset[str]]:
    """The gripper of ``--gripper-file`` or ``--gripper``: the gripper, the units of its
    lengths ("mm" or "px"), its name, where it came from and the file's keys."""
    from planargrasp.grasp.gripper import Gripper
    from planargrasp.grasp.presets import read_gripper_file

    if args.gripper_file is not None:
        if was_given(args, "gripper"):
            raise InputError(
                f"give --gripper or --gripper-file, not both (got --gripper {args.gripper})",
                source="--gripper-file",
            )
        try:
            read = read_gripper_file(args.gripper_file)
        except InputError as exc:
            raise InputError(str(exc), source="--gripper-file") from None
        origin = f"--gripper-file {args.gripper_file}"
        gripper = Gripper(read.kind, read.variance, read.finger_radius, read.opening)
        return gripper, read.units, read.name, origin, read.given
    name = getattr(args, "gripper", None) or "independent"
    if name in PRESET_NAMES:
        return Gripper.from_preset(name), "mm", name, f"--gripper {name}", frozenset()
    return Gripper.from_name(name), "px", None, f"--gripper {name}", frozenset()


def gripper_request(
    args: argparse.Namespace, kind: str | None = None, *, shapes: object = None
) -> GripperRequest:
    """The gripper of the command line (see the module's units rule) and its record.

    Parameters
    ----------
    args : argparse.Namespace
        ``--gripper`` (absent in ``batch``), ``--gripper-file``, ``--finger-radius``,
        ``--opening``, ``--variance``, ``--pixel-size`` (and ``--shapes``).
    kind : str, optional
        The kind to use instead of the one asked (``batch``: one gripper per ``--grippers``).
    shapes : list of AlignedShape, optional
        The loaded class, for a saved class's pixel size (``--shapes``; an empty list: a saved
        shape model, which keeps no pixel scale and takes point fingers only); before it is
        loaded the mm check waits.

    Raises
    ------
    InputError
        Naming the option: a bad gripper file, ``--gripper`` with ``--gripper-file``, lengths in
        mm without ``--pixel-size``.
    """
    from dataclasses import replace

    base, units, name, origin, keys = _base(args)
    radius, opening = args.finger_radius, args.opening
    overrides = [
        f for f, v in (("--finger-radius", radius), ("--opening", opening)) if v is not None
    ]
    pixel_size, known = _pixel_size(args, shapes)
    metric_left = units == "mm" and (
        (radius is None and base.finger_radius > 0) or (opening is None and base.limits_opening)
    )
    if metric_left and pixel_size is None and known:
        raise InputError(
            f"expected --pixel-size (the images' mm per pixel) with {origin}: its lengths are "
            "in mm; or give --finger-radius and --opening in pixels",
            source="--pixel-size",
        )
    if units == "px" and pixel_size is not None:  # pixels of the images -> the pixel-size unit
        lo, hi = base.opening
        base = replace(
            base,
            finger_radius=base.finger_radius * pixel_size,
            opening=(lo * pixel_size, hi * pixel_size),
        )
    variance = (
        base.variance if "variance" in keys and not was_given(args, "variance") else args.variance
    )
    gripper = replace(
        base,
        kind=kind or base.kind,
        variance=variance,
        finger_radius=base.finger_radius if radius is None else radius,
        opening=base.opening if opening is None else opening,
    )
    if pixel_size is None:
        unit = "pixel"
    else:  # a preset's or a mm file's: the pixel size is in mm, and so are the options
        unit = "mm"  # --pixel-size is in mm per pixel
    saved_model = getattr(args, "shapes", None) and shapes is not None and not shapes
    if saved_model and not gripper.is_point:  # its length_scale is not saved: no unit
        raise InputError(
            "expected a saved class (or the images) with fingertips or an opening range: a "
            "saved shape model does not keep the pixel scale of its images, so the gripper's "
            f"lengths have no unit on it (got {gripper!r})",
            source="--shapes",
        )
    origin += "".join(f" {f}" for f in overrides)
    return GripperRequest(gripper, name, origin, unit)


def gripper_from_args(
    args: argparse.Namespace, kind: str | None = None, *, shapes: object = None
) -> Gripper:
    """The `Gripper` of `gripper_request`."""
    return gripper_request(args, kind, shapes=shapes).gripper
