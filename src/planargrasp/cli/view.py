"""``planargrasp view`` and the ``--html`` option of ``map``, ``plan`` and ``atlas``.

The page is `planargrasp.report.html_view`'s: one self-contained HTML file (data and script
inline, no network), written through the command's output transaction like every output.
``view`` makes it from a saved map file (``map --out``) or a recorded plan (``plan --json``),
loading the class again from the images the file names (or those given).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from planargrasp.cli._common import EXIT_STATUS_COMPUTE, add_fit_options, fit_options
from planargrasp.cli.outputs import OutputGroup
from planargrasp.errors import InputError

__all__ = [
    "HTML_SUFFIXES",
    "add_html_option",
    "add_parser",
    "command_line",
    "view_settings",
    "write_view",
]

HTML_SUFFIXES = (".html", ".htm")

# The options shown in the page's settings table, where the command has them.
_SETTINGS = (
    ("gripper", "gripper"),
    ("finger_radius", "finger radius"),
    ("opening", "opening"),
    ("variance", "finger-direction variance (rad^2)"),
    ("mu", "mu"),
    ("friction", "friction law"),
    ("metric", "metric"),
    ("epsilon0", "epsilon threshold"),
    ("rho", "torque scale rho"),
    ("epsilon_norm", "epsilon norm"),
    ("pose_sigma", "pose noise (translation)"),
    ("pose_rotation", "pose noise (rotation)"),
    ("shape_model", "shape model"),
    ("n_shapes", "shapes drawn"),
    ("estimator", "estimator"),
    ("resolution", "directions per finger"),
    ("n_samples", "Monte Carlo samples"),
    ("top", "plans"),
    ("n_centers", "least lattice centers"),
    ("check_samples", "Monte Carlo check samples"),
    ("optimality", "epsilon-optimal search (optimality)"),
    ("epsilon", "PAC epsilon"),
    ("delta", "PAC delta"),
    ("pixel_size", "pixel size"),
    ("seed", "seed"),
)


def add_html_option(p: argparse.ArgumentParser) -> None:
    """``--html FILE``: the interactive view (`planargrasp.report.html_view`)."""
    p.add_argument(
        "--html",
        metavar="FILE.html",
        help="write the interactive view: one self-contained HTML file, opens offline",
    )


def command_line(args: argparse.Namespace) -> str:
    """The command that made the file (``args.invocation``, set by `planargrasp.cli.main`)."""
    return str(getattr(args, "invocation", "") or "planargrasp")


def view_settings(args: argparse.Namespace, **more: Any) -> dict[str, Any]:
    """The settings table of the page: the command's options that are set, then ``more``."""
    out: dict[str, Any] = {}
    skip = set()
    if getattr(args, "metric", None) != "epsilon":
        skip |= {"epsilon0", "rho", "epsilon_norm"}
    if getattr(args, "shape_model", "class") == "class":
        skip |= {"epsilon", "delta", "n_shapes"}
    if getattr(args, "estimator", "grid") == "grid":
        skip.add("n_samples")
    if not getattr(args, "optimality", None):  # 0: the exhaustive search
        skip.add("optimality")
    for name, label in _SETTINGS:
        value = getattr(args, name, None)
        if value is None or value is False or name in skip:
            continue
        if isinstance(value, float) and not math.isfinite(value):
            value = "inf"
        out[label] = value
    n = len(getattr(args, "images", None) or [])
    if n:
        out["images"] = f"{n} image{'s' * (n != 1)}"
    return {**out, **more}


def write_view(
    outputs: OutputGroup, view: dict[str, Any], *, title: str, key: str = "--html"
) -> None:
    """Write ``view`` into the group's target ``key`` (its option)."""
    from planargrasp.report.html_view import write_html

    with outputs.write(key) as f:
        write_html(view, f, title=title)


def _read_source(path: Path) -> tuple[str, Any]:
    """``("maps", Dataset)`` or ``("plan", dict)`` from a map NetCDF or a plan JSON file."""
    if not path.is_file():
        raise InputError(
            "expected a map file (.nc) or a plan (.json), got no such file",
            source=str(path),
        )
    head = path.read_bytes()[:8]
    if head.startswith(b"\x89HDF"):
        from planargrasp.planning.maps import load_maps

        try:
            return "maps", load_maps(path)
        except (OSError, ValueError) as exc:
            raise InputError(
                f"expected a map file written by 'map --out', got {exc}", source=str(path)
            ) from exc
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(
            f"expected a map file (NetCDF, 'map --out') or a plan (JSON, 'plan --json'), got "
            f"neither ({exc})",
            source=str(path),
        ) from exc
    if not (
        isinstance(doc, dict)
        and doc.get("schema_version") in (1, 2)
        and "plans" in doc
        and isinstance(doc.get("settings"), dict)
        and "resolution" in doc["settings"]
    ):
        raise InputError(
            "expected the JSON of 'planargrasp plan --json' (schema 1 or 2), got another JSON "
            "document",
            source=str(path),
        )
    return "plan", doc


def _recorded_inputs(kind: str, data: Any, path: Path) -> tuple[list[str], str | None]:
    """The images (or saved class) the file was made from."""
    if kind == "maps":
        images = [s for s in str(data.attrs.get("images", "")).split(", ") if s]
        shapes = data.attrs.get("shapes_file")
    else:
        images = [str(s) for s in data["settings"].get("images") or []]
        shapes = data["settings"].get("shapes_file")
    if shapes is None and not images:
        raise InputError(
            "expected the images the file was made from: it names none; give them after the "
            "file (or --shapes FILE.npz)",
            source=str(path),
        )
    return images, None if shapes in (None, "none") else str(shapes)


def _shapes(args: argparse.Namespace, kind: str, data: Any) -> list:
    """The class, loaded again (the images on the command line, else those the file names)."""
    from planargrasp.shape.classes import load_class
    from planargrasp.uncertainty.store import load_shapes

    images, shapes_file = (
        (args.images, args.shapes)
        if (args.images or args.shapes)
        else (_recorded_inputs(kind, data, args.file))
    )
    if shapes_file and not images:
        stored = load_shapes(shapes_file)
        if not isinstance(stored, list):
            raise InputError(
                f"expected a saved class, got a saved {type(stored).__name__}", source=shapes_file
            )
        return stored
    missing = [p for p in images if not Path(p).is_file()]
    if missing:
        raise InputError(
            f"expected the class's images, got {len(missing)} missing (first: {missing[0]}); "
            "give them after the file",
            source=str(args.file),
        )
    options = fit_options(args)
    if kind == "plan" and args.pixel_size == 1.0:  # the default: the recorded one
        options["pixel_size"] = data["settings"].get("pixel_size")
    return load_class(None, "", files=[Path(p) for p in images], **options)


def _gripper(attrs: dict[str, Any]):
    from planargrasp.grasp.gripper import Gripper

    kind = str(attrs.get("gripper", "independent"))
    if kind not in ("independent", "parallel"):
        raise InputError(f"expected independent or parallel, got {kind!r}", source="gripper")
    radius = float(attrs.get("finger_radius", 0.0) or 0.0)  # where the file records one
    return Gripper(kind, float(attrs.get("variance", 0.05)), finger_radius=radius)


def _metric(attrs: dict[str, Any]):
    from planargrasp.grasp.metric import Metric

    kind = str(attrs.get("metric", "closure"))
    mu = float(attrs.get("mu", 1.0))
    if kind == "epsilon":
        return Metric.epsilon(mu)
    return Metric.closure(mu=mu)


def _cmd_view(args: argparse.Namespace) -> int:
    from planargrasp.report.html_view import maps_view, recorded_plan_view

    with OutputGroup(inputs=[str(args.file), *args.images, *filter(None, [args.shapes])]) as out:
        out.add(args.out, option="--out", suffixes=HTML_SUFFIXES)
        kind, data = _read_source(args.file)
        shapes = _shapes(args, kind, data)
        command = command_line(args)
        if kind == "maps":
            attrs = dict(data.attrs)
            settings = {
                k: v
                for k, v in attrs.items()
                if k
                in (
                    "gripper",
                    "mu",
                    "variance",
                    "metric",
                    "friction",
                    "estimator",
                    "resolution",
                    "shape_model",
                )
            }
            view = maps_view(
                data,
                shapes,
                gripper=_gripper(attrs),
                settings={**settings, "made from": str(args.file)},
                command=command,
            )
            what = f"maps at {data.sizes['center']} centers"
        else:
            s = data["settings"]
            target = next(
                (
                    a
                    for a in shapes
                    if s.get("target")
                    and a.source is not None
                    and Path(a.source).resolve() == Path(s["target"]).resolve()
                ),
                shapes[0],
            )
            drawn = [target] + [a for a in shapes if a is not target]
            settings = {
                k: v
                for k, v in s.items()
                if isinstance(v, str | int | float) and k not in ("images",)
            }
            view = recorded_plan_view(
                data,
                shapes,
                drawn,
                gripper=_gripper(s),
                metric=_metric(s),
                settings={**settings, "made from": str(args.file)},
                command=command,
            )
            what = f"{len(data['plans'])} plans"
        write_view(out, view, title=f"planargrasp view: {args.file.name}", key="--out")
    print(f"view of {what} of {len(shapes)} shapes in {args.out}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="interactive HTML view of saved maps or a recorded plan",
        description="One self-contained HTML file (no server, no network) of a map file "
        "('planargrasp map --out') or a recorded plan ('planargrasp plan --json > FILE'): the "
        "map next to the shape, each cell's grasp drawn on hover (rays, contacts on the typical "
        "shape and on every shape of the class, friction cones), the plans, the 'where to "
        "grasp' map, the settings and the command. The class is loaded again from the images "
        "the file names (or those given after it).",
        epilog=EXIT_STATUS_COMPUTE,
    )
    p.add_argument("file", type=Path, help="a map file (.nc) or a plan (.json)")
    p.add_argument("images", nargs="*", help="the class's images (default: those the file names)")
    p.add_argument("--shapes", metavar="FILE.npz", help="the class saved by 'fit --save' instead")
    p.add_argument("--out", metavar="FILE.html", required=True, help="the HTML file to write")
    add_fit_options(p)
    p.set_defaults(func=_cmd_view)
