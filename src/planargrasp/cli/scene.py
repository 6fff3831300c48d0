"""``planargrasp scene``: plan every object of a top-down image, its neighbours as obstacles.

The image is a mask (two gray levels, or a ``.npy`` boolean mask or label image from any
segmenter) or a photo of objects on a table (segmented by
`planargrasp.shape.segment.segment_photo`, which refuses an implausible segmentation). Each
object's plans are ranked by P(closure and clear) (`planargrasp.planning.scene`). With
``--calibration FILE`` (JSON: ``{"pixels": [[u, v], ...], "table": [[x, y], ...], "units":
"mm", "frame_id": "table"}`` with at least 4 pairs, or ``{"pixel_size": 0.5, "origin": [x, y],
"yaw": 0.0}``, either optionally with ``"lens": {"fx": .., "fy": .., "cx": .., "cy": .., "k1":
.., "k2": .., "p1": .., "p2": .., "k3": ..}``, OpenCV's distortion model: pixels are undistorted
before the homography, see docs/scenes.md), every plan is also stated in the table frame. The
text output uses one frame, named: image pixels, x = column, y up; the table frame in its units
when calibrated.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from planargrasp.cli._common import STOPPED
from planargrasp.cli._options import (
    add_gripper_option,
    add_seed_option,
    add_top_option,
    add_variance_option,
)
from planargrasp.errors import InputError

__all__ = ["add_parser"]


def _read_image(path: str, args: argparse.Namespace) -> np.ndarray:
    from planargrasp.shape.images import mask_from_file, open_image

    if path.lower().endswith(".npy"):
        if not os.path.isfile(path):
            raise InputError("file not found (expected a .npy mask or label image)", source=path)
        try:
            a = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as exc:
            raise InputError(f"cannot read .npy file ({exc})", source=path) from None
        if a.ndim != 2 or a.dtype.kind not in "biu":
            raise InputError(
                f"expected a 2-D boolean mask or integer label image, got shape {a.shape} dtype"
                f" {a.dtype}",
                source=path,
            )
        return a.astype(bool) if a.dtype.kind == "b" or a.max() <= 1 else a.astype(np.int32)
    with open_image(path) as img:
        img.load()
        gray = np.asarray(img.convert("L"), dtype=float)
    levels = np.unique(gray)
    if levels.size <= 2 and args.threshold is None:
        return mask_from_file(path, polarity=args.polarity)[0]
    return gray


def _read_calibration(path: str):
    from planargrasp.planning.calibration import (
        Calibration,
        fit_homography_with_lens,
        lens_from_dict,
        with_lens,
    )

    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except FileNotFoundError:
        raise InputError("file not found (expected a calibration JSON file)", source=path) from None
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read calibration JSON ({exc})", source=path) from None
    if not isinstance(data, dict):
        raise InputError("expected a JSON object with pixels/table or pixel_size", source=path)
    extra = {k: data[k] for k in ("frame_id", "units") if k in data}
    try:
        lens = lens_from_dict(data.get("lens"))
        if "pixels" in data or "table" in data:
            pixels, table = data.get("pixels", []), data.get("table", [])
            return fit_homography_with_lens(pixels, table, lens=lens, **extra)
        if "pixel_size" in data:
            cal = Calibration.from_pixel_size(
                float(data["pixel_size"]),
                origin=data.get("origin", (0.0, 0.0)),
                yaw=float(data.get("yaw", 0.0)),
                **extra,
            )
            return with_lens(cal, lens)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise InputError(str(exc), source=path) from None
        raise InputError(f"bad calibration values ({exc})", source=path) from None
    raise InputError(
        f'expected "pixels" and "table" point pairs or a "pixel_size", got keys {sorted(data)}',
        source=path,
    )


def _cmd_scene(args: argparse.Namespace) -> int:
    from planargrasp.cli import outputs
    from planargrasp.cli._json import dumps_strict
    from planargrasp.cli._metric_options import gripper_request
    from planargrasp.planning.scene import Clearance, plan_scene

    if args.out is not None:
        outputs.check_output(args.out, inputs=[args.image], option="--out")
    image = _read_image(args.image, args)
    calibration = None if args.calibration is None else _read_calibration(args.calibration)
    clearance = Clearance(args.finger_width, args.finger_depth, args.border)
    segment = {"polarity": args.polarity, "source": args.image}
    if args.threshold is not None:
        segment["threshold"] = args.threshold
    result = plan_scene(
        image,
        gripper=gripper_request(args).gripper,  # lengths in pixels of the image
        clearance=clearance,
        top=args.top,
        calibration=calibration,
        min_pixels=args.min_pixels,
        rng=args.seed,
        segment=segment,
    )
    record = result.as_json()
    record["image"] = os.path.abspath(args.image)
    text = dumps_strict(record)
    if args.out is not None:
        with outputs.atomic_output(args.out, inputs=[args.image], option="--out") as f:
            f.write(text.encode() + b"\n")
    if args.json:
        print(text)
    else:
        _print_text(result)
    return 0


def _print_text(result) -> None:
    cal = result.calibration
    print(
        "frame: image pixels, x = column, y = (H - 1) - row (y up), angles CCW from +x"
        + (f"; table frame {cal.frame_id!r} in {cal.units}" if cal else "")
    )
    for obj in result.objects:
        print(f"object {obj.label} ({obj.area} px): {len(obj.plans)} clear plan(s)")
        for p in obj.plans:
            c = p.contact_xy
            line = (
                f"  plan {p.rank}: P(closure and clear) = {p.probability:.4f}, P(closure) ="
                f" {p.closure:.4f}; contacts (x, y) = ({c[0, 0]:.1f}, {c[0, 1]:.1f}),"
                f" ({c[1, 0]:.1f}, {c[1, 1]:.1f}) px"
            )
            if p.table is not None:
                t = p.table
                line += (
                    f"; table: x = {t.position[0]:.1f}, y = {t.position[1]:.1f} {cal.units}, yaw ="
                    f" {math.degrees(t.yaw):.1f} deg, width = {t.width:.1f} {cal.units}"
                )
            print(line)
        for name in sorted({b for p in obj.blocked for b in p.blockers}):
            n = sum(name in p.blockers for p in obj.blocked)
            print(f"  {n} candidate(s) blocked by {name}")
    sys.stdout.flush()


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scene",
        help="plan every object of a top-down image, avoiding its neighbours",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        epilog="exit status: 0 success; 2 bad input (no object, an implausible segmentation, a"
        " bad calibration: nothing written); " + STOPPED,
    )
    p.add_argument("image", help="mask (PNG, .npy) or photo of the objects, seen from above")
    p.add_argument("--calibration", metavar="FILE", help="calibration JSON (see above)")
    p.add_argument("--finger-width", type=float, default=8.0, help="finger width, px")
    p.add_argument(
        "--finger-depth",
        type=float,
        default=None,
        help="finger depth behind the tip, px (default: the width)",
    )
    p.add_argument("--border", action="store_true", help="the image border is an obstacle")
    add_gripper_option(p)
    add_variance_option(p)
    add_top_option(p)
    p.add_argument("--min-pixels", type=int, default=64, help="smallest object planned, px")
    p.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="global gray threshold of a photo (default: background-corrected)",
    )
    p.add_argument(
        "--polarity",
        choices=("auto", "bright", "dark"),
        default="auto",
        help="the objects' tone against the table",
    )
    add_seed_option(p)
    p.add_argument("--json", action="store_true", help="print the JSON record")
    p.add_argument("--out", metavar="FILE", default=None, help="write the JSON record here")
    p.set_defaults(func=_cmd_scene)
