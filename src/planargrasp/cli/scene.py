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

Each object's shape uncertainty is its own outline (the finger noise only), ``--shape-model
affine|matching`` built around its own outline (the options of ``plan --shape-model``, lengths in
units of the object's sqrt(lambda1)), or ``--class [NAME=]FOLDER_OR_GLOB``: a class of images of
the object's kind, aligned to each object as ``plan --target`` aligns its target (with
``--shape-model`` affine, matching or pca built from that class, as ``plan`` builds them). One
``--class`` applies to every object; with several, each object takes the class whose medoid's
radial profile is nearest to its own (the class check's distance, docs/class-check.md), named in
the JSON. A continuous model is drawn ``--n-shapes`` times per object.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

from planargrasp.cli._args import int_arg
from planargrasp.cli._cell import read_calibration
from planargrasp.cli._common import STOPPED
from planargrasp.cli._options import (
    add_gripper_option,
    add_seed_option,
    add_top_option,
    add_variance_option,
)
from planargrasp.cli._shape_options import add_model_options, shape_distribution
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


def _class_files(spec: str) -> tuple[str, list[str]]:
    """``[NAME=]FOLDER_OR_GLOB`` -> (name, image files)."""
    import glob

    from planargrasp.shape.classes import IMAGE_SUFFIXES

    name, sep, where = spec.partition("=")
    if not sep or os.path.exists(spec):
        name, where = "", spec
    if os.path.isdir(where):
        files = [os.path.join(where, f) for f in os.listdir(where)]
    else:
        files = glob.glob(where)
    files = sorted(f for f in files if f.lower().endswith(IMAGE_SUFFIXES) and os.path.isfile(f))
    if not files:
        raise InputError(
            f"expected a folder or glob of class images ({', '.join(IMAGE_SUFFIXES)}), got no"
            " image",
            source=f"--class {spec}",
        )
    if not name:  # the folder's name (a glob's folder)
        folder = where if os.path.isdir(where) else os.path.dirname(where) or "."
        name = os.path.basename(os.path.abspath(folder))
    return name, files


def _classes(args: argparse.Namespace) -> list[tuple[str, list]]:
    """Each ``--class`` loaded, fitted and aligned (as ``plan`` loads its images)."""
    from planargrasp.cli._class_check import class_warning
    from planargrasp.shape.classes import load_class

    out = []
    for spec in args.classes or []:
        name, files = _class_files(spec)
        aligned = load_class(None, "", files=files)
        note = class_warning(aligned)
        if note is not None and args.strict_class:
            raise InputError(note + " (--strict-class)", source=f"--class {spec}")
        if note is not None:
            print(f"planargrasp: warning: --class {spec}: {note}", file=sys.stderr)
        out.append((name, aligned))
    return out


def _shapes_option(args: argparse.Namespace, classes: list[tuple[str, list]], chosen: dict):
    """What `plan_scene` takes as ``shapes``; ``chosen`` gets each object's class name."""
    from planargrasp.cli._class_check import profile_distances, radial_profiles
    from planargrasp.planning.centers import typical_shape

    if not classes:
        if args.shape_model == "class":
            return None
        return lambda own: shape_distribution(args, [own])
    models = [(name, shape_distribution(args, aligned)) for name, aligned in classes]
    if len(models) == 1:
        return models[0][1]
    medoids = [a[typical_shape(a)] if len(a) > 1 else a[0] for _, a in classes]

    def nearest(own):
        d = profile_distances(radial_profiles([s.spline for s in medoids] + [own.spline]))
        i = int(np.argmin(d[-1, :-1]))
        chosen[own.source] = models[i][0]
        return models[i][1]

    return nearest


def _cmd_scene(args: argparse.Namespace) -> int:
    from planargrasp.cli import outputs
    from planargrasp.cli._json import dumps_strict
    from planargrasp.cli._metric_options import gripper_request
    from planargrasp.planning.scene import Clearance, plan_scene

    if args.out is not None:
        outputs.check_output(args.out, inputs=[args.image], option="--out")
    image = _read_image(args.image, args)
    calibration = None if args.calibration is None else read_calibration(args.calibration)
    clearance = Clearance(args.finger_width, args.finger_depth, args.border)
    classes, chosen = _classes(args), {}
    shapes = _shapes_option(args, classes, chosen)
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
        shapes=shapes,
        n_shapes=args.n_shapes,
    )
    record = result.as_json()
    record["image"] = os.path.abspath(args.image)
    record["shape_uncertainty"].update(_shape_record(args, classes))
    for obj in record["objects"]:
        if len(classes) == 1:
            obj["class"] = classes[0][0]
        elif classes:
            obj["class"] = chosen[f"object {obj['label']}"]
    text = dumps_strict(record)
    if args.out is not None:
        with outputs.atomic_output(args.out, inputs=[args.image], option="--out") as f:
            f.write(text.encode() + b"\n")
    if args.json:
        print(text)
    else:
        _print_text(result)
    return 0


def _shape_record(args: argparse.Namespace, classes: list[tuple[str, list]]) -> dict:
    """The shape options as given (the model's parameters that apply to it)."""
    options: dict[str, object] = {"shape_model_option": args.shape_model}
    if args.shape_model == "affine":
        options.update(affine_sigma=args.affine_sigma, affine_shift=args.affine_shift)
        if args.affine_cov:
            options["affine_cov"] = os.path.abspath(args.affine_cov)
    elif args.shape_model == "matching":
        options.update(keypoint_noise=args.keypoint_noise, n_keypoints=args.n_keypoints)
    elif args.shape_model == "pca":
        options.update(pca_modes=args.pca_modes, pca_scale=args.pca_scale)
    options["classes"] = [
        {"name": name, "images": [os.path.abspath(str(s.source)) for s in aligned]}
        for name, aligned in classes
    ]
    options["units"] = "lengths in units of sqrt(lambda1) of the class (or of the object)"
    return options


def _print_text(result) -> None:
    cal = result.calibration
    print(
        "frame: image pixels, x = column, y = (H - 1) - row (y up), angles CCW from +x"
        + (f"; table frame {cal.frame_id!r} in {cal.units}" if cal else "")
    )
    if result.shape_model != "outline":
        n = sorted({o.n_shapes for o in result.objects})
        print(f"shape uncertainty: {result.shape_model}, {'/'.join(map(str, n))} shape(s)")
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
    p.add_argument(
        "--class",
        dest="classes",
        metavar="[NAME=]FOLDER_OR_GLOB",
        action="append",
        default=None,
        help="images of the objects' kind, aligned to each object (repeat for several kinds: "
        "each object takes the nearest; default: none, each object its own outline)",
    )
    add_model_options(p)
    from planargrasp.planning.scene import DEFAULT_SCENE_SHAPES

    p.add_argument(
        "--n-shapes",
        metavar="N",
        type=int_arg("--n-shapes"),
        default=None,
        help=f"shapes drawn per object from a continuous model (default: {DEFAULT_SCENE_SHAPES}"
        "; a class is enumerated)",
    )
    add_seed_option(p)
    p.add_argument("--json", action="store_true", help="print the JSON record")
    p.add_argument("--out", metavar="FILE", default=None, help="write the JSON record here")
    p.set_defaults(func=_cmd_scene)
