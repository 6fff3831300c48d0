"""Options, loading and progress shared by the subcommands."""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

from planargrasp.cli._args import float_arg, float_list_arg, int_arg
from planargrasp.cli._metric_options import add_metric_options
from planargrasp.errors import ShapeWarning

__all__ = [
    "POINT_SUFFIXES",
    "ProgressBar",
    "add_estimation_options",
    "add_fit_options",
    "jsonable",
    "load_images_as_class",
]

POINT_SUFFIXES = (".csv", ".npy", ".json")


def add_fit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--blur", type=int_arg("--blur", minimum=0), default=4, help="binomial blur order"
    )
    p.add_argument(
        "--n-ctrl",
        type=int_arg("--n-ctrl", minimum=4),
        default=None,
        help="control points (default: one per 4 boundary points)",
    )
    p.add_argument("--smoothing", type=float_arg("--smoothing", minimum=0.0), default=1e-3)
    p.add_argument(
        "--pixel-size",
        type=float_arg("--pixel-size", minimum=0.0, strict=True),
        default=1.0,
        help="length of one pixel in your units",
    )
    p.add_argument(
        "--allow-border",
        action="store_true",
        help="accept objects touching the image border (outside = background)",
    )


def load_images_as_class(args: argparse.Namespace) -> list:
    from planargrasp.shape.classes import load_class

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        return load_class(
            None,
            "",
            files=args.images,
            blur_order=args.blur,
            n_ctrl=args.n_ctrl,
            smoothing=args.smoothing,
            pixel_size=args.pixel_size,
            allow_border=args.allow_border,
        )


class ProgressBar:
    """A tqdm bar on stderr driven by ``progress(done, total)`` callbacks."""

    def __init__(self, total: int, unit: str) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=total, unit=unit, file=sys.stderr, leave=False)

    def __call__(self, done: int, total: int) -> None:
        self._bar.total = total
        self._bar.n = done
        self._bar.refresh()

    def close(self) -> None:
        self._bar.close()


def jsonable(value):
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def add_estimation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--center",
        type=float_list_arg("--center"),
        default=[0.0],
        help="approach centers on the class's principal axis, in units of sqrt(lambda1) "
        "(comma-separated; default 0 = center of mass; + toward the thin end)",
    )
    p.add_argument("--gripper", choices=("independent", "parallel"), default="independent")
    p.add_argument(
        "--mu",
        type=float_arg("--mu", minimum=0.0, strict=True),
        default=1.0,
        help="friction coefficient (default 1)",
    )
    p.add_argument(
        "--variance",
        type=float_arg("--variance", minimum=0.0),
        default=0.05,
        help="finger-direction noise variance, rad^2 (default 0.05)",
    )
    p.add_argument(
        "--resolution",
        type=int_arg("--resolution", minimum=8),
        default=None,
        help="finger directions per axis (default 180 grid, 21 mc)",
    )
    p.add_argument("--estimator", choices=("grid", "mc"), default="grid")
    p.add_argument(
        "--n-samples",
        type=int_arg("--n-samples"),
        default=100,
        help="noise samples per shape and plan (mc)",
    )
    p.add_argument("--seed", type=int_arg("--seed", minimum=0), default=0)
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    add_fit_options(p)
    add_metric_options(p)
