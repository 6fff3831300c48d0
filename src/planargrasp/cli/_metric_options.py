"""Metric options shared by the estimating subcommands (``map``, ``best``, ``plan`` and
``batch``): ``--friction``, ``--metric``, ``--epsilon0``, ``--rho``, ``--epsilon-norm``.

`add_metric_options` adds them to a parser; `metric_from_args` turns the parsed namespace (with
``--mu``) into the `planargrasp.grasp.metric.Metric` every estimator takes, `gripper_from_args`
``--gripper`` and ``--variance`` into the `planargrasp.grasp.gripper.Gripper`.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from planargrasp.cli._args import float_arg
from planargrasp.errors import InputError

if TYPE_CHECKING:
    from planargrasp.grasp.gripper import Gripper
    from planargrasp.grasp.metric import Metric

__all__ = [
    "METRICS",
    "add_metric_options",
    "friction_arg",
    "gripper_from_args",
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


def gripper_from_args(args: argparse.Namespace, kind: str | None = None) -> Gripper:
    """The `Gripper` of ``--gripper`` (or ``kind``) and ``--variance``."""
    from planargrasp.grasp.gripper import Gripper

    return Gripper.from_name(kind or args.gripper, variance=args.variance)
