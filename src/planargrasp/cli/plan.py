"""``planargrasp plan``: the best grasps of an object class, in the target image's own frames.

JSON output (``--json``, strict: every number finite, a missing contact is ``null``)::

    {"schema_version": 2,
     "settings": {"gripper", "gripper_name", "gripper_from", "finger_radius",
                  "opening": [w_min, w_max | null], "gripper_units",
                  "mu", "variance", "resolution", "top", "confidence",
                  "min_separation": [center (class units), directions (rad)], "n_centers",
                  "spacing" (class units), "images": [...], "target": ..., "pixel_size",
                  "metric", "metric_value", "friction" (law spec or null),
                  "friction_median", "rho", "epsilon_norm", "epsilon0", "torque_origin",
                  "mu_ladder",                       (the metric keys its metric has)
                  "shape_model", "method": "grid" | "pac",
                  "epsilon", "delta", "shape_samples", "uniform_samples", "stopped",  (pac)
                  "optimality" (--optimality, null: exhaustive),
                  "screen": {"screen_resolution", "screen_bound", "centers_at_k",
                             "centers_pruned"} | null,    (the epsilon-optimal screen)
                  "pose_noise", "pose_noise_from", "frame": "image" | "metric" | "table",
                  "calibration": {"frame_id", "units", "homography", "rms_error",
                                  "max_error", "n_points", ...} | null,
                  "cell": {"file", "text", "applied", "overridden", "rule"} | null},
     "frames": {"class": ..., "image": ..., "image_rc": ..., "metric": ...,
                "table": ...},                                          (descriptions)
     "output_frame": {"frame_id", "units", "axes"},       (the frame of the robot's fields)
     "units": {"class": ..., "image": "pixel", "metric": "mm" (with --pixel-size),
               "output": <output_frame.units>, "angle": "rad", "probability": "1"},
     "plans": [{"rank", "probability", "discretization_error",
                "check": {"method": "mc", "probability", "lower", "upper",
                          "confidence", "n_samples", "interval"},
                "ladder": [P at each mu_ladder value], "mu_needed",   (min-friction only)
                "pac_lower",   (pac only: the search's lower confidence bound of the plan)
                "class": {"center": [x, y], "theta1", "theta2",
                          "opening", "finger_radius"},        (the target's shape, class units)
                "image": {"source", "center": [x, y], "center_rc": [row, col], "theta1",
                          "theta2", "contacts": [...], "contacts_rc": [...],
                          "normals": [...], "fingertips": [[x, y] | null, ...],
                          "finger_radius", "opening"},           (pixels)
                "metric": {"center": [x, y], "contacts": [...], "width",
                           "fingertips": [...], "finger_radius", "opening",
                           "unit"},
                "images": [{...the image block, "metric": {...}}],   (one per target image)
                "probability_interval": {"lower", "upper", "confidence", "method"},
                "frame": {"frame_id", "units"},              (schema 2: the robot's fields)
                "pose": {"frame_id", "position": {"x", "y", "z"},
                         "orientation": {"x", "y", "z", "w"}} | null,
                "yaw", "approach": {"x", "y", "z"}, "width", "opening",
                "contacts": [[x, y], [x, y]]}, ...],
     "warnings": ["<image>: what the loading changed", ...]}   (`planargrasp.cli._cleaning`)

Several grippers (``--gripper independent,parallel``, a comma-separated list of kinds; a
preset or ``--gripper-file`` names one gripper): the plans of each, planned by
`planargrasp.planning.planner.plan_grasps_both` (the lattice's maps of the two point
grippers from one pass over the contacts; fingertips, an opening range, another metric or a
sampled model by separate passes), each exactly what ``plan --gripper KIND`` with the same
options gives; the JSON is then ``{"schema_version": 2, "grippers": [<document>, ...]}``, one
document as above per gripper, in the option's order (``settings.gripper_from`` is the whole
option), the text one block per gripper, separated by a blank line, and ``--csv`` each
gripper's rows in turn behind a first column ``gripper``. ``--out``, ``--plot`` and ``--html``
hold one gripper's map, figure or view: with several grippers they are refused (exit status 2,
before any work).

``settings.contact_separation`` is the fraction of the typical shape's diameter below which two
plans' contacts count as one grasp, ``settings.contact_distance`` that distance in class units
(`planargrasp.planning.planner.PlanSearch`). Each plan's fingertip circles are its
``fingertips`` (disc centers at contact, the contacts themselves for point fingers) with radius
``finger_radius``; ``opening`` is the distance between the two fingertip centers and ``width``
the distance between the two contacts (equal for point fingers).

``--optimality EPS`` (``settings.optimality``; default 0, exhaustive) runs the epsilon-optimal
screen of the candidate centers (`planargrasp.planning._screen`; ``docs/conventions.md``,
"Epsilon-optimal search"): the first plan's center is within EPS of the exhaustive search's
best center at ``K``; plans 2 and on carry no such guarantee. ``settings.screen`` says what the
screen did: the screening grid ``K/F`` (``K/2`` at K = 180, ``K/4`` at K = 360), the
coarse-to-fine bound, the centers computed at ``K`` and those pruned by the screen. It is
spelled ``--optimality`` because ``--epsilon`` is the PAC search's (``batch``, which has no PAC
search, spells it ``--epsilon`` or ``--optimality``).

``probability`` is the ranking key (the exact-grid value over the class's shapes of the metric
``settings.metric_value``: P(force closure) at ``--mu`` or under ``--friction``, the expected
epsilon, or P(epsilon >= ``--epsilon0``)); ``check`` is an independent Monte Carlo re-estimate
of the same quantity with fresh draws and its interval (``interval``: ``wilson``, or
``empirical-bernstein`` for the expected epsilon). Under ``--friction`` ``settings.mu`` is the
law's median.

Schema 2 (issue 23) adds, per plan, what a robot takes, in one output frame
(``settings.frame``, ``--frame``; default ``table`` with ``--calibration`` or a cell's
calibration, else ``image``): ``pose`` (the jaw centre, the midpoint of the two contacts, at
``z = 0`` on the table plane, and the quaternion ``(x, y, z, w)`` of ``yaw`` about the frame's
z axis, as ``geometry_msgs/Pose``, with the frame's ``frame_id``), ``yaw`` (radians in (-pi,
pi], CCW from +x, the closing axis from contact 1 to contact 2), ``approach`` (the unit vector
the jaw moves along, straight down: ``(0, 0, -1)``), ``width`` (between the contacts),
``opening`` (between the fingertip centres), ``contacts``, lengths in ``output_frame.units``;
a miss on the target gives ``null`` for all of them. The frames ``image`` (pixels, x = column,
y up, z toward the camera) and ``metric`` (times ``--pixel-size``) are right-handed with z
toward the camera, so for a top-down camera z is the table's normal in all three.
``probability_interval`` is the check's interval of the value (``method`` ``"check
(wilson)"``, at ``confidence``); without a check (``--check-samples 0``) the grid's error bound
``P -+ discretization_error`` (``"grid error"``, lower clipped at 0) or the PAC search's
``[pac_lower, P]`` (``"pac lower bound"``), with ``confidence`` null. The document is checked
against the JSON schema shipped as ``planargrasp/planning/plan.schema.json``
(``tests/test_cli_robot.py``). ``--csv FILE`` writes the same numbers, one plan per row
(`planargrasp.planning._export.CSV_COLUMNS`); ``--cell FILE.toml`` reads the gripper, the
calibration, the noise, the metric and the output frame from one file (`planargrasp.cli._cell`,
``docs/file-formats.md``), recorded in ``settings.cell`` and in ``--out``'s attributes.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from planargrasp._words import counted
from planargrasp.cli._args import float_arg, int_arg
from planargrasp.cli._common import (
    EXIT_STATUS_COMPUTE,
    add_fit_options,
    covered_uncertainty,
    fit_options,
)
from planargrasp.cli._json import dumps_strict
from planargrasp.cli._metric_options import (
    add_metric_options,
    gripper_request,
    metric_from_args,
)
from planargrasp.cli._options import (
    add_calibration_option,
    add_cell_option,
    add_check_samples_option,
    add_csv_option,
    add_frame_option,
    add_gripper_option,
    add_mu_option,
    add_optimality_option,
    add_resolution_option,
    add_seed_option,
    add_top_option,
    add_variance_option,
    gripper_kinds,
)
from planargrasp.cli._pose_options import add_pose_options, pose_from_args, pose_json
from planargrasp.cli._shape_options import add_model_options, stored_from_args
from planargrasp.cli.outputs import PLOT_SUFFIXES, OutputGroup, input_files
from planargrasp.cli.view import (
    HTML_SUFFIXES,
    add_html_option,
    command_line,
    view_settings,
    write_view,
)
from planargrasp.defaults import DEFAULT_CONTACT_SEPARATION
from planargrasp.errors import InputError, collect_shape_warnings
from planargrasp.planning._export import FRAMES, SCHEMA_VERSION, length_unit, plan_to_dict

__all__ = ["add_parser", "target_shape"]

# Upper limits of the planner's own options (memory and time stay bounded).
MAX_PLAN_RESOLUTION = 1440  # the fine maps: (2 K)**2 floats per kept plan
MAX_LATTICE = 10_000  # about 10 ms per center at K = 360 on 20 shapes


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def target_shape(args: argparse.Namespace, shapes: list, cleaned: list[str] | None = None):
    """The target AlignedShape: one of the inputs, or a new image checked to be of the class.

    What the loading changed in a new target image is told on stderr and added to ``cleaned``.
    """
    import numpy as np

    from planargrasp.cli._cleaning import report_cleaning
    from planargrasp.shape.classes import load_class

    target = Path(args.target)
    for s in shapes:
        if s.source is not None and Path(s.source).resolve() == target.resolve():
            return s, False
    loaded, caught = collect_shape_warnings(
        lambda: load_class(None, "", files=[target], **fit_options(args))
    )
    new = loaded[0]
    messages = report_cleaning(caught, 1)
    if cleaned is not None:
        cleaned += messages
    # Radial profiles from the centroid: the target must be as close to the class medoid as the
    # farthest class member is (times 1.5), or it is not of this class.
    from planargrasp.grasp.contacts import contacts_from_rays

    phi = 2 * np.pi * np.arange(180) / 180
    splines = [s.spline for s in shapes] + [new.spline]
    radii = np.nan_to_num(
        np.array([contacts_from_rays(s, np.zeros(2), phi).distance for s in splines])
    )
    d = np.sqrt(np.mean((radii[:, None] - radii[None]) ** 2, axis=-1))
    members = d[:-1, :-1]
    medoid = int(np.argmin(members.sum(axis=1)))
    limit = 1.5 * members[medoid].max() if len(shapes) > 1 else 0.25
    if d[-1, medoid] > limit:
        raise InputError(
            f"expected an image of the class ({counted(len(shapes), 'image')}), got a shape "
            f"whose profile differs from the class medoid by {d[-1, medoid]:.3f} (class spread "
            f"{members[medoid].max():.3f}, limit {limit:.3f})",
            source=str(args.target),
        )
    return new, True


def _outside_note(plan, pac: bool, confidence: float) -> str:
    """Why P lies outside the check's interval, when it does (``""`` otherwise)."""
    slack = 0.0 if pac else plan.discretization_error
    if plan.mc_lower - slack <= plan.probability <= plan.mc_upper + slack:
        return ""
    if pac:
        return "  (P outside the check's interval: P is over the search's few draws here)"
    return (
        "  (P outside the check's interval by more than its grid error: expected in about "
        f"{100 * (1 - confidence):.0f}% of checks)"
    )


def _needed(mu: float) -> str:
    return f"{mu:g}" if math.isfinite(mu) else "above the ladder"


def _metric_json(attrs: dict) -> dict:
    """The metric attributes of a plan result as strict JSON values (``"none"`` is null)."""
    import numpy as np

    out: dict = {"friction": None}
    for key, value in attrs.items():
        if isinstance(value, np.ndarray):
            value = value.tolist()
        elif isinstance(value, np.generic):
            value = value.item()
        out[key] = None if value == "none" else value
    return out


def _class_from_args(args: argparse.Namespace) -> tuple[list, list[str]]:
    """The class to plan for (images, or a class saved by ``fit --save``) and the cleaning
    messages of its images (``args.preloaded``: loaded once by ``planargrasp serve``)."""
    if getattr(args, "preloaded", None) is not None:
        return args.preloaded
    stored, _, _, cleaned = stored_from_args(args)
    if not isinstance(stored, list):
        raise InputError(
            f"expected a saved class (planargrasp fit --save), got a saved "
            f"{type(stored).__name__}: plan states its plans in the class's images, so give "
            "the images (and --shape-model for a sampled model)",
            source=args.shapes,
        )
    return stored, cleaned


def _pac_json(args: argparse.Namespace, result) -> dict:
    return {
        "epsilon": args.epsilon,
        "delta": args.delta,
        "shape_samples": int(result.shape_samples),
        "uniform_samples": int(result.uniform_samples),
        "stopped": bool(result.stopped),
    }


def _screen_json(args: argparse.Namespace, result) -> dict:
    """``optimality`` (``--optimality``, null: exhaustive) and ``screen``, what the epsilon-
    optimal screen did (`planargrasp.planning._screen.Screen.attrs`); ``screen`` is null where
    no screen ran: exhaustive, the PAC search, a metric or gripper noise it does not cover."""
    from planargrasp.planning._screen import SCREEN_KEYS

    attrs = getattr(getattr(result, "where_values", None), "attrs", None) or {}
    screen = {k: attrs[k] for k in SCREEN_KEYS} if "centers_at_k" in attrs else None
    return {"optimality": args.optimality or None, "screen": screen}


def _screen_line(args: argparse.Namespace, result) -> str | None:
    """The printed line on the search, where ``--optimality`` asked for the screen."""
    if not args.optimality:
        return None
    screen = _screen_json(args, result)["screen"]
    if screen is None:
        return (
            f"search: exhaustive (--optimality {args.optimality:g} needs a finite class, a "
            "closure metric and direction noise)"
        )
    n = screen["centers_at_k"] + screen["centers_pruned"]
    return (
        f"search: epsilon-optimal, the first plan's center within {args.optimality:g} of the "
        f"exhaustive search's best; {screen['centers_at_k']} of {n} centers at "
        f"K = {result.resolution}, {screen['centers_pruned']} pruned by the screen from "
        f"K/{result.resolution // screen['screen_resolution']} = "
        f"{screen['screen_resolution']} (bound {screen['screen_bound']:.4f})"
    )


def _requests(args: argparse.Namespace, shapes: object = None) -> list:
    """The `GripperRequest` of each gripper of ``--gripper`` (one, or a list of kinds: each
    with the same lengths, noise and file options, its ``gripper_from`` the whole option)."""
    from dataclasses import replace

    kinds = gripper_kinds(args.gripper)
    if len(kinds) == 1:
        return [gripper_request(args, shapes=shapes)]
    out = []
    for kind in kinds:
        one = gripper_request(argparse.Namespace(**{**vars(args), "gripper": kind}), shapes=shapes)
        whole = one.origin.replace(f"--gripper {kind}", f"--gripper {args.gripper}", 1)
        out.append(replace(one, origin=whole))
    return out


def _one_gripper_outputs(args: argparse.Namespace) -> None:
    """With several grippers, refuse the outputs that hold one gripper's plans (before work)."""
    if len(gripper_kinds(args.gripper)) == 1:
        return
    for option, value, what in (
        ("--out", args.out, "'where to grasp' map"),
        ("--plot", args.plot, "figure"),
        ("--html", args.html, "view"),
    ):
        if value:
            raise InputError(
                f"expected one gripper with {option} (it writes one gripper's {what}), got "
                f"--gripper {args.gripper}; run plan once per gripper for it",
                source=option,
            )


def _first_run_class(args: argparse.Namespace, metric) -> tuple[list, list[str]]:
    """`_class_from_args`; on a cold kernel cache (the notice printed) the plain planner's
    kernels compile meanwhile in a child process and here (`planargrasp.estimators._warm`)."""
    from planargrasp.cli._common import compile_notice

    grippers = [r.gripper for r in _requests(args)]
    plain = (
        args.shape_model == "class"
        and metric.kind == "closure"
        and metric.friction is None
        and all(g.is_point for g in grippers)
    )
    kind = grippers[0].kind  # with several, the others' own kernels compile on use
    if not (compile_notice(planner=True) and plain):
        return _class_from_args(args)
    from planargrasp.estimators._warm import compiling_in_parallel, parent_kernels

    with compiling_in_parallel(kind, planner=True):
        found = _class_from_args(args)
        parent_kernels(kind)
    return found


def _plan(args: argparse.Namespace, metric, outputs: OutputGroup):
    """The work of ``plan``: the class, the target, the plans, written into ``outputs``.

    Returns the results and the requests (one per gripper of ``--gripper``, in its order:
    several by `plan_grasps_both`, each result that of its own ``plan_grasps``), the class, the
    target and the cleaning messages.
    """
    from planargrasp.planning.planner import PlanSearch, plan_grasps, plan_grasps_both
    from planargrasp.planning.where import save_where

    shapes, cleaned = _first_run_class(args, metric)
    requests = _requests(args, shapes)  # lengths in the class's source units
    cell = args.cell_record
    if cell is not None and "[gripper]" in cell.applied:  # say where the gripper came from
        from dataclasses import replace

        requests = [replace(r, origin=f"{r.origin} (from --cell {cell.path})") for r in requests]
    target, _ = target_shape(args, shapes, cleaned) if args.target else (shapes[0], False)
    model = shapes  # the class, exact; a sampled model runs the PAC search
    if args.shape_model != "class":
        from planargrasp.cli._shape_options import shape_distribution

        model = shape_distribution(args, shapes)
    args.pose_noise_from = _pose_noise_from(args, target)
    args.pose = pose_from_args(args, target, sampled_model=args.shape_model != "class")
    options = dict(
        metric=metric,
        resolution=args.resolution,
        top=args.top,
        rng=args.seed,
        targets=[target],
        search=PlanSearch(
            n_centers=args.n_centers,
            mc_samples=args.check_samples,
            epsilon=args.epsilon,
            delta=args.delta,
            contact_separation=args.contact_separation,
            optimality=args.optimality,
        ),
        pose=args.pose,
    )
    if len(requests) > 1:  # the other outputs are refused (`_one_gripper_outputs`)
        grippers = [r.gripper for r in requests]
        return (
            list(plan_grasps_both(model, grippers=grippers, **options)),
            shapes,
            target,
            cleaned,
            requests,
        )
    request = requests[0]
    result = plan_grasps(model, gripper=request.gripper, **options)
    if args.plot:  # drawn first: a figure that fails costs no disk writes
        from planargrasp.report.plan_figure import figure_plans

        fig = figure_plans(result, target)
    page = _html_view(args, result, model, shapes, target, metric, request) if args.html else None
    try:
        if page is not None:
            write_view(outputs, page, title=f"planargrasp plan: {target.source}")
        if args.out:
            with outputs.write("--out") as f:
                save_where(_with_gripper_attrs(result, request, args), f)
        if args.plot:
            from planargrasp.report.figures import DEFAULT_DPI

            with outputs.write("--plot") as f:
                fmt = Path(args.plot).suffix.lstrip(".").lower()
                fig.savefig(f, format=fmt, dpi=getattr(args, "dpi", DEFAULT_DPI))
    finally:
        if args.plot:
            import matplotlib.pyplot as plt

            plt.close(fig)  # a long-lived caller of `main` keeps no figures
    return [result], shapes, target, cleaned, requests


def _with_gripper_attrs(result, request, args: argparse.Namespace | None = None):
    """``result`` whose "where to grasp" map records the whole gripper (`GripperRequest.attrs`),
    and the cell file, the calibration and the output frame when there are any."""
    import json
    from dataclasses import replace

    where = result.where_values
    more: dict = {}
    cell = getattr(args, "cell_record", None)
    if cell is not None:
        more |= cell.attrs()
    cal = getattr(args, "calibration_map", None)
    if cal is not None:
        more["calibration"] = json.dumps(cal.as_dict(), allow_nan=False)
    if cell is not None or cal is not None or getattr(args, "frame", None) is not None:
        more["output_frame"] = _frame_name(args)
    attrs = {**where.attrs, **request.attrs(), **more}
    return replace(result, where_values=replace(where, attrs=attrs))


def _frame_name(args: argparse.Namespace) -> str:
    """The output frame: ``--frame``, else ``table`` with a calibration, else ``image``."""
    if args.frame is not None:
        return args.frame
    return "table" if args.calibration_map is not None else "image"


def _pose_noise_from(args: argparse.Namespace, target) -> str:
    """Where the pose noise comes from; with a calibration and no pose-noise option, its
    reprojection error sets the default (`planargrasp.planning.calibration.pose_noise_sigma`:
    max(1 px, RMS / sqrt(2) in pixels at the target image's centre))."""
    from planargrasp.planning.calibration import pose_noise_sigma
    from planargrasp.uncertainty.pose import DEFAULT_IMAGE_POSE_SIGMA

    if args.no_pose_noise:
        return "none (--no-pose-noise)"
    if args.pose_noise or args.pose_covariance:
        return "options"
    cal, shape = args.calibration_map, getattr(target, "image_shape", None)
    if args.shape_model != "class":
        return "none (sampled shape model)"
    if cal is None or shape is None:
        return "default"
    uv = ((shape[1] - 1) / 2, (shape[0] - 1) / 2)
    sigma = pose_noise_sigma(cal, uv, floor=DEFAULT_IMAGE_POSE_SIGMA)
    if sigma <= DEFAULT_IMAGE_POSE_SIGMA:
        return f"default (calibration RMS {cal.rms_error:g} {cal.units} is under it)"
    args.pose_noise = repr(float(sigma) * float(target.pixel_size))
    return (
        f"calibration: RMS {cal.rms_error:g} {cal.units} / sqrt(2) = {sigma:.3g} px per axis at "
        "the image centre"
    )


def _html_view(
    args: argparse.Namespace, result, model, shapes: list, target, metric, request
) -> dict:
    """The ``--html`` page: the plans, the "where to grasp" map, the maps; target drawn first."""
    from planargrasp.report.html_view import plan_view

    drawn = [target] + [s for s in shapes if s is not target]
    robot: dict = {}  # the cell and the calibration, as the JSON and --out record them
    if args.cell_record is not None:
        robot["cell"] = args.cell_record.record()["file"]
        robot["cell_text"] = args.cell_record.text
    if args.calibration_map is not None:
        cal = args.calibration_map
        robot["calibration"] = (
            f"{cal.frame_id}, {cal.n_points} points, RMS {cal.rms_error:.3g} {cal.units}"
        )
    if robot or args.frame is not None:
        robot["frame"] = _frame_name(args)
    settings = view_settings(args, target=target.source, method=result.method, **robot)
    return plan_view(
        result,
        model,
        drawn,
        gripper=request.gripper,
        metric=metric,
        settings=settings,
        command=command_line(args),
    )


def _output_map(target, calibration, frame: str):
    """The `Calibration` of the output frame for ``target`` (`output_calibration`)."""
    from types import SimpleNamespace

    from planargrasp.planning._export import output_calibration

    shape = getattr(target, "image_shape", None) or (1, 1)
    im = SimpleNamespace(image_shape=shape, pixel_size=float(target.pixel_size))
    return output_calibration(im, calibration=calibration, frame=frame)


def _frame_record(cal, frame: str) -> dict:
    """``output_frame``: the frame the robot's fields are in, its unit and axes."""
    return {"frame_id": cal.frame_id, "units": cal.units, "axes": FRAMES[frame]}


def _write_csv(outputs: OutputGroup, plan_sets: list[list[dict]], kinds: list[str]) -> None:
    """``--csv``: the plans' rows; with several grippers each gripper's rows in turn, behind a
    first column ``gripper``."""
    import csv
    import io

    from planargrasp.planning._export import CSV_COLUMNS, plan_csv_rows

    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    several = len(plan_sets) > 1
    writer.writerow(("gripper", *CSV_COLUMNS) if several else CSV_COLUMNS)
    for kind, plans in zip(kinds, plan_sets, strict=True):
        writer.writerows([kind, *row] if several else row for row in plan_csv_rows(plans))
    with outputs.write("--csv") as f:
        f.write(text.getvalue().encode("utf-8"))


def _cmd_plan(args: argparse.Namespace) -> int:
    from planargrasp.cli._cell import apply_cell, calibration_from_args, read_cell

    args.cell_record = None if args.cell is None else read_cell(args.cell)  # first: all checked
    if args.cell_record is not None:
        apply_cell(args, args.cell_record)
    args.calibration_map = calibration_from_args(args, args.cell_record)
    if args.frame == "table" and args.calibration_map is None:
        raise InputError(
            "expected a calibration (--calibration FILE, or the cell's [calibration]) for the "
            "table frame, got none",
            source="--frame",
        )
    metric = metric_from_args(args)  # a bad combination fails before anything is read or written
    _requests(args)  # so does a bad gripper option or file (the mm check waits for --shapes)
    _one_gripper_outputs(args)
    if args.resolution > MAX_PLAN_RESOLUTION:
        raise InputError(
            f"expected at most {MAX_PLAN_RESOLUTION} directions for plan (each plan's fine map "
            f"has 2 to 4 times as many), got {args.resolution}",
            source="--resolution",
        )
    inputs = input_files(args) + [f for f in (args.cell, args.calibration) if f]
    with OutputGroup(inputs=inputs) as outputs:  # checked before the work
        outputs.add(args.out, option="--out")
        outputs.add(args.plot, option="--plot", suffixes=PLOT_SUFFIXES)
        outputs.add(args.html, option="--html", suffixes=HTML_SUFFIXES)
        outputs.add(args.csv, option="--csv", suffixes=(".csv",))
        results, shapes, target, cleaned, requests = _plan(args, metric, outputs)
        frame = _frame_name(args)
        plan_sets = [
            [
                plan_to_dict(
                    p, confidence=r.confidence, calibration=args.calibration_map, frame=frame
                )
                for p in r.plans
            ]
            for r in results
        ]
        if args.csv:
            _write_csv(outputs, plan_sets, [r.gripper for r in results])
    size = target.pixel_size  # --pixel-size, or the saved class's (--shapes)
    unit = length_unit(size)
    told: list[str] = []
    coverage = []
    for result, request in zip(results, requests, strict=True):
        covers, notes = _coverage(args, result, request, shapes, unit)
        coverage.append((covers, notes))
        told += [n for n in notes if n not in told]
    for note in told:
        print(f"planargrasp: warning: {note}", file=sys.stderr)
    cal = args.calibration_map
    out_frame = _frame_record(_output_map(target, cal, frame), frame)
    blocks = zip(results, requests, plan_sets, coverage, strict=True)
    if args.json:
        docs = [
            _document(args, r, q, plans, shapes, target, cleaned, covers, notes, out_frame)
            for r, q, plans, (covers, notes) in blocks
        ]
        # One gripper: its document, as ever; several: one document per gripper, in order.
        several = {"schema_version": SCHEMA_VERSION, "grippers": docs}
        print(dumps_strict(docs[0] if len(docs) == 1 else several))
        return 0
    for i, (r, q, plans, (covers, _)) in enumerate(blocks):
        if i:
            print()  # one block per gripper
        _print_plans(args, r, q, plans, shapes, target, covers, out_frame)
    return 0


def _coverage(args: argparse.Namespace, result, request, shapes: list, unit: str):
    """What a result's P covers, and the notes on what it does not (`covered_uncertainty`)."""
    covers, notes = covered_uncertainty(
        argparse.Namespace(**{**vars(args), "variance": request.gripper.variance}),
        len(shapes),
        [p.probability for p in result.plans],
    )
    if args.pose is not None:  # issue 22: the object's pose error
        c, rot = args.pose.covariance, args.pose.rotation
        sd = (0.5 * (c[0, 0] + c[1, 1])) ** 0.5
        covers.append(f"pose noise ({sd:g} {unit} translation, {math.degrees(rot):g} deg rotation)")
        notes = [
            n.replace("finger-direction noise only", "finger-direction and pose noise")
            for n in notes
        ]
    return covers, notes


def _document(
    args, result, request, plans, shapes, target, cleaned, covers, notes, out_frame
) -> dict:
    """One gripper's ``--json`` document (schema 2; the module's layout)."""
    size = target.pixel_size
    cal = args.calibration_map
    return {
        "schema_version": SCHEMA_VERSION,
        "settings": {
            **request.settings(),
            "gripper": result.gripper,
            "mu": result.mu,
            "variance": result.variance,
            "resolution": result.resolution,
            "top": args.top,
            "confidence": result.confidence,
            "n_centers": len(result.centers),
            "spacing": _num(result.spacing),
            "contact_separation": args.contact_separation,
            "contact_distance": result.contact_distance,
            "images": [str(p) for p in args.images] or [a.source for a in shapes],
            "shapes_file": args.shapes,
            "target": target.source,
            "pixel_size": size,
            "shape_model": args.shape_model,
            "method": result.method,
            "covers": covers,
            **pose_json(args.pose, length_unit(size), args.pose_point),
            "pose_noise_from": args.pose_noise_from,
            "calibration": None if cal is None else cal.as_dict(),
            "frame": _frame_name(args),
            "cell": None if args.cell_record is None else args.cell_record.record(),
            **_screen_json(args, result),
            **(_pac_json(args, result) if result.method == "pac" else {}),
            **_metric_json(result.metric),
        },
        "frames": FRAMES,
        "output_frame": out_frame,
        "units": {
            "class": "sqrt(lambda1) of the shape",
            "image": "pixel",
            "metric": length_unit(size),
            "output": out_frame["units"],
            "angle": "rad",
            "probability": "1",
        },
        "plans": plans,
        "warnings": cleaned + notes,
    }


def _print_plans(args, result, request, plans, shapes, target, covers, out_frame) -> None:
    """One gripper's plans as text: the settings' lines, then one line per plan."""
    level = int(round(100 * result.confidence))
    law = result.metric.get("friction", f"mu={result.mu:g}")
    pac = result.method == "pac"
    what = f"the {args.shape_model} shape model of" if pac else "the class of"
    print(
        f"best grasps ({result.gripper}, {law}, variance={result.variance:g}) of {what} "
        f"{counted(len(shapes), 'shape')}, {counted(len(result.centers), 'center')}; "
        f"target {target.source}"
    )
    if not request.gripper.is_point:
        print(f"gripper: {request.describe()}")
    print(f"P covers: {', '.join(covers)}")
    interval = result.plans[0].mc_interval if result.plans else "wilson"
    how = (
        f"PAC search, the mean over the shapes it drew at the plan's center (the first plan "
        f"within {args.epsilon:g} of the best candidate with probability >= "
        f"{1 - args.delta:g}; {counted(result.shape_samples, 'shape map')})"
        if pac
        else "exact grid over the class"
    )
    checked = args.check_samples > 0
    check = (
        f"Monte Carlo on fresh draws, {level}% {interval} interval of the check's value"
        if checked
        else "none (--check-samples 0)"
    )
    value = result.metric.get("metric_value", "P(force closure)")
    print(f"P = {value}: {how}; plans ranked by P; check: {check}")
    if pac:
        print(
            f"lower bound: P's lower confidence bound from the search's draws, holding with "
            f"probability >= {1 - args.delta:g}; loose where the search drew few shapes (it "
            "stops drawing at centers it has ruled out)"
        )
    searched = _screen_line(args, result)
    if searched is not None:
        print(searched)
    print(_frame_line(out_frame))
    for p, d in zip(result.plans, plans, strict=True):
        im = p.images[0]
        error = f"lower bound {p.pac_lower:.4f}" if pac else f"+-{p.discretization_error:.4f} grid"
        mc = f"{p.mc_probability:.4f} [{p.mc_lower:.4f}, {p.mc_upper:.4f}]" if checked else "-"
        scale = (d["opening"] or math.nan) / im.opening_metric if im.opening_metric else math.nan
        radius = im.finger_radius_metric * scale
        print(
            f"#{p.rank} P={p.probability:.4f} ({error}) check {mc}  "
            + _robot_text(d)
            + (f" fingertip r={radius:.4g}" if math.isfinite(radius) and radius else "")
            + ("" if p.ladder is None else f"  mu_needed={_needed(p.mu_needed)}")
            + (_outside_note(p, pac, result.confidence) if checked else "")
        )


def _frame_line(frame: dict) -> str:
    """The printed plans' frame, named: its id, axes and units."""
    return (
        f"frame {frame['frame_id']} ({frame['axes']}); lengths in {frame['units']}, yaw in "
        "degrees CCW from +x along contact 1 -> contact 2, (x, y) the jaw centre (the "
        "contacts' midpoint)"
    )


def _robot_text(d: dict) -> str:
    """A plan's pose, width, opening and contacts in the output frame (``-`` for a miss)."""
    if d["pose"] is None:
        return "(x, y)=- yaw=- width=- opening=- contacts miss"
    pos = d["pose"]["position"]
    c1, c2 = d["contacts"]
    return (
        f"(x, y)=({pos['x']:.2f}, {pos['y']:.2f}) yaw={math.degrees(d['yaw']):.2f} "
        f"width={d['width']:.2f} opening={d['opening']:.2f} contacts ({c1[0]:.2f}, "
        f"{c1[1]:.2f}) ({c2[0]:.2f}, {c2[1]:.2f})"
    )


def add_parser(sub: argparse._SubParsersAction, name: str = "plan") -> None:
    """Register ``plan`` (or its alias ``name``) on the subcommand parsers ``sub``."""
    p = sub.add_parser(
        name,
        help="the best grasps over the whole object, in image coordinates",
        description="The best distinct grasps of a class of silhouettes (or a saved class, or "
        "a shape model of one image) over the whole object: maps at a lattice of approach "
        "centers, the best plans refined, ranked by their exact-grid value (the PAC search "
        "for a sampled shape model), each re-checked by Monte Carlo, stated in the class "
        "frame, the target image's pixels and metric units. --out writes the 'where to "
        "grasp' map, --plot draws the plans, --html writes the interactive view (docs/view.md).",
        epilog=EXIT_STATUS_COMPUTE,
    )
    p.add_argument("images", nargs="*", help="silhouettes of one shape class")
    p.add_argument(
        "--shapes",
        metavar="FILE.npz",
        help="the class saved by 'planargrasp fit "
        "--save' instead of images (its images' frames are kept)",
    )
    p.add_argument(
        "--target",
        metavar="IMAGE",
        help="image to state the plans in (default: "
        "the first input; another image must be of the class)",
    )
    p.add_argument(
        "--scene",
        metavar="IMAGE",
        help="plan every object of one scene image instead: the same as 'planargrasp scene "
        "IMAGE' with its options (docs/scenes.md)",
    )
    add_gripper_option(p, several=True)
    add_mu_option(p)
    add_variance_option(p)
    add_resolution_option(p)
    add_top_option(p)
    p.add_argument(
        "--n-centers",
        type=int_arg("--n-centers", maximum=MAX_LATTICE),
        default=200,
        help=f"least lattice centers, 1 to {MAX_LATTICE} (default 200)",
    )
    p.add_argument(
        "--contact-separation",
        type=float_arg("--contact-separation", minimum=0.0, maximum=1.0),
        default=DEFAULT_CONTACT_SEPARATION,
        metavar="F",
        help=(
            "top plans are distinct when their contacts on the typical shape are more than F x "
            "its diameter apart (at least two fingertip radii); 0: by center and direction "
            f"only (default {DEFAULT_CONTACT_SEPARATION:g})"
        ),
    )
    add_check_samples_option(p)
    add_optimality_option(p)
    add_seed_option(p)
    add_metric_options(p)
    add_model_options(p)
    p.add_argument(
        "--epsilon",
        type=float_arg("--epsilon", minimum=0.0, maximum=1.0, strict=True),
        default=0.05,
        help="sampled models (PAC search): the first "
        "plan is within EPSILON of the best candidate (default 0.05)",
    )
    p.add_argument(
        "--delta",
        type=float_arg("--delta", minimum=0.0, maximum=1.0, strict=True),
        default=0.05,
        help="sampled models: ... with probability at least 1 - DELTA; each plan's printed "
        "'lower bound' (pac_lower in the JSON) is its P's lower confidence bound from the "
        "search's draws at that level, loose where the search drew few shapes (default 0.05)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output (schema 2)")
    p.add_argument("--out", metavar="FILE.nc", help="write the 'where to grasp' map (NetCDF)")
    p.add_argument("--plot", metavar="FILE", help="draw the plans and the map (PNG, PDF, SVG)")
    add_html_option(p)
    add_fit_options(p)
    add_pose_options(p)
    g = p.add_argument_group("robot cell (docs/file-formats.md)")
    add_cell_option(g)
    add_calibration_option(g)
    add_frame_option(g)
    add_csv_option(g)
    p.set_defaults(func=_cmd_plan)
