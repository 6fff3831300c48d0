"""Plans as strict-JSON dictionaries and short text: `GraspPlan.to_dict`, `PlanResult.to_json`.

The schema is that of ``planargrasp plan --json`` (`planargrasp.cli.plan`, documented in
``docs/schemas.md``) for what a result knows: each plan's ``rank``, ``probability``,
``discretization_error``, ``check``, ``pac_lower`` (PAC search), ``ladder`` and ``mu_needed``
(min-friction), ``class``, and one ``image`` and ``metric`` block per target image (the CLI
writes one target, ``images`` here lists them all, the first also as ``image``). The command
line's settings that a result does not hold (the images, ``top``, the shape model) are left
out. Every number is finite or ``null``.

Schema 2 adds what a robot takes, in one output frame (`plan_to_dict`'s ``calibration`` and
``frame``): ``pose`` (``frame_id``, ``position`` ``{x, y, z}`` and ``orientation`` ``{x, y, z,
w}``, the quaternion of the yaw about the frame's z, as ``geometry_msgs/Pose``), ``yaw``,
``approach`` (unit vector), ``width``, ``opening``, ``contacts`` and ``probability_interval``.
`plan_csv_rows` gives the same numbers as rows for ``plan --csv``.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any

import numpy as np

from planargrasp._words import counted

__all__ = [
    "CSV_COLUMNS",
    "FRAMES",
    "OUTPUT_FRAMES",
    "SCHEMA_VERSION",
    "output_calibration",
    "plan_csv_rows",
    "plan_repr",
    "plan_to_dict",
    "result_repr",
    "result_to_dict",
]

SCHEMA_VERSION = 2  # 2: the robot's fields (pose, approach, width, probability_interval, ...)
UNITS = {"class": "sqrt(lambda1) of the shape", "image": "pixel", "angle": "rad"}
OUTPUT_FRAMES = ("image", "metric", "table")  # what ``--frame`` chooses
FRAMES = {
    "class": "aligned class frame: origin at the shape's area centroid, +x along the principal "
    "axis toward the thin end, +y by a proper rotation; unit sqrt(lambda1) of the shape",
    "image": "target image in pixels: x = col, y = H - 1 - row (x right, y up), origin at the "
    "center of the bottom-left pixel, z toward the camera; angles CCW from +x",
    "image_rc": "target image as (row, col): row down from the center of the top-left pixel",
    "metric": "the image frame times --pixel-size (user units)",
    "table": "the calibration's table frame (frame_id): x, y on the table in its units, z up "
    "out of the table (toward the camera); angles CCW from +x",
}
CSV_COLUMNS = (
    "rank",
    "probability",
    "lower",
    "upper",
    "confidence",
    "interval",
    "x",
    "y",
    "yaw_deg",
    "width",
    "opening",
    "contact1_x",
    "contact1_y",
    "contact2_x",
    "contact2_y",
    "frame_id",
    "units",
)


def _num(v: Any) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _xy(a: Any) -> list[float] | None:
    a = np.asarray(a, dtype=float)
    return [float(v) for v in a] if np.all(np.isfinite(a)) else None


def _value(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [_value(x) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [_value(x) for x in v]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    return None if v == "none" else v


def length_unit(pixel_size: float) -> str:
    """The unit of image-derived lengths: ``"pixel"``, or ``"mm"`` with a pixel size (the
    command line's ``--pixel-size`` is in mm per pixel, as the presets' lengths are)."""
    return "pixel" if pixel_size == 1.0 else "mm"


def _image(im: Any) -> tuple[dict, dict]:
    unit = length_unit(im.pixel_size)
    image = {
        "source": im.source,
        "center": _xy(im.center_xy),
        "center_rc": _xy(im.center_rc),
        "theta1": im.theta1,
        "theta2": im.theta2,
        "contacts": [_xy(c) for c in im.contact_xy],
        "contacts_rc": [_xy(c) for c in im.contact_rc],
        "normals": [_xy(n) for n in im.normal_xy],
        "fingertips": [_xy(c) for c in im.fingertip_xy],
        "finger_radius": im.finger_radius_xy,
        "opening": _num(im.opening_xy),
    }
    metric = {
        "center": _xy(im.center_metric),
        "contacts": [_xy(c) for c in im.contact_metric],
        "width": _num(im.width_metric),
        "fingertips": [_xy(c) for c in im.fingertip_metric],
        "finger_radius": im.finger_radius_metric,
        "opening": _num(im.opening_metric),
        "unit": unit,
    }
    return image, metric


def output_calibration(im: Any, *, calibration: Any = None, frame: str | None = None) -> Any:
    """The `~planargrasp.planning.calibration.Calibration` of the output ``frame``.

    ``frame`` is ``"table"`` (``calibration``, required), ``"metric"`` (the image frame times
    the target's pixel size), ``"image"`` (pixels, x right, y up) or None: ``"table"`` with a
    calibration, else ``"image"``. ``im`` is the plan's `ImagePlan` on the target.
    """
    from planargrasp.errors import InputError
    from planargrasp.planning.calibration import image_frame

    frame = frame or ("table" if calibration is not None else "image")
    if frame not in OUTPUT_FRAMES:
        raise InputError(
            f"expected one of {', '.join(OUTPUT_FRAMES)}, got {frame!r}", source="--frame"
        )
    if frame == "table":
        if calibration is None:
            raise InputError(
                "expected a calibration (--calibration FILE, or the cell's [calibration]) for "
                "the table frame, got none",
                source="--frame",
            )
        return calibration
    if frame == "metric":
        unit = length_unit(im.pixel_size)
        cal = image_frame(im.image_shape, pixel_size=im.pixel_size, units=unit)
        return replace(cal, frame_id="metric") if im.pixel_size == 1.0 else cal
    return image_frame(im.image_shape)


def _interval(plan: Any, confidence: float | None) -> dict:
    """P's interval: the Monte Carlo check's, else the grid's error bound or the PAC bound."""
    if plan.mc_samples and math.isfinite(plan.mc_lower) and math.isfinite(plan.mc_upper):
        return {
            "lower": float(plan.mc_lower),
            "upper": float(plan.mc_upper),
            **({} if confidence is None else {"confidence": confidence}),
            "method": f"check ({plan.mc_interval})",
        }
    if not math.isnan(plan.pac_lower):
        return {
            "lower": float(plan.pac_lower),
            "upper": _num(plan.probability),
            "confidence": None,
            "method": "pac lower bound",
        }
    error = plan.discretization_error if math.isfinite(plan.discretization_error) else 0.0
    return {
        "lower": max(0.0, float(plan.probability - error)),
        "upper": float(plan.probability + error),
        "confidence": None,
        "method": "grid error",
    }


def _robot(im: Any, calibration: Any) -> dict:
    """The robot's fields of one `ImagePlan` in the frame of ``calibration`` (schema 2)."""
    from planargrasp.planning.calibration import table_pose

    frame = {"frame_id": calibration.frame_id, "units": calibration.units}
    if not np.isfinite(im.contact_rc).all():  # a miss on the target: no pose
        return {
            "frame": frame,
            "pose": None,
            "yaw": None,
            "approach": None,
            "width": None,
            "opening": None,
            "contacts": [None, None],
        }
    pose = table_pose(calibration, im.contact_rc)
    tips = calibration.table_from_pixels(np.asarray(im.fingertip_rc, dtype=float)[:, ::-1])
    x, y = (float(v) for v in pose.position)
    qx, qy, qz, qw = (float(v) for v in pose.quaternion)
    ax, ay, az = (float(v) for v in pose.approach)
    return {
        "frame": frame,
        "pose": {
            "frame_id": calibration.frame_id,
            "position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
        "yaw": pose.yaw,
        "approach": {"x": ax, "y": ay, "z": az},
        "width": pose.width,
        "opening": _num(np.linalg.norm(tips[1] - tips[0])),
        "contacts": [_xy(c) for c in pose.contacts],
    }


def plan_to_dict(
    plan: Any,
    *,
    confidence: float | None = None,
    calibration: Any = None,
    frame: str | None = None,
) -> dict:
    """One `GraspPlan` in the ``plan --json`` schema (strict JSON values).

    Parameters
    ----------
    plan : GraspPlan
    confidence : float, optional
        The check's confidence level (`PlanResult.confidence`).
    calibration : Calibration, optional
        The camera-to-table map (`planargrasp.planning.calibration`).
    frame : {"image", "metric", "table"}, optional
        The frame of the robot's fields (`output_calibration`; default: ``"table"`` with a
        calibration, else ``"image"``). A plan without a target image has none of them.
    """
    out: dict[str, Any] = {
        "rank": plan.rank,
        "probability": _num(plan.probability),
        "discretization_error": _num(plan.discretization_error),
        "check": {
            "method": "mc",
            "probability": _num(plan.mc_probability),
            "lower": _num(plan.mc_lower),
            "upper": _num(plan.mc_upper),
            "n_samples": int(plan.mc_samples),
            **({} if confidence is None else {"confidence": confidence}),
            "interval": plan.mc_interval,
        },
    }
    if plan.ladder is not None:
        out["ladder"] = [float(v) for v in plan.ladder]
        out["mu_needed"] = _num(plan.mu_needed)
    if not math.isnan(plan.pac_lower):
        out["pac_lower"] = float(plan.pac_lower)
    out["class"] = {"center": _xy(plan.center), "theta1": plan.theta1, "theta2": plan.theta2}
    if plan.images:  # the first target's opening and fingertip radius, in class units
        im = plan.images[0]
        out["class"]["opening"] = _num(im.opening_metric / im.class_unit_metric)
        out["class"]["finger_radius"] = im.finger_radius_metric / im.class_unit_metric
    blocks = [_image(im) for im in plan.images]
    if blocks:
        out["image"], out["metric"] = blocks[0]
    out["images"] = [{**image, "metric": metric} for image, metric in blocks]
    if plan.images:
        out["probability_interval"] = _interval(plan, confidence)
        target = plan.images[0]
        out |= _robot(target, output_calibration(target, calibration=calibration, frame=frame))
    return out


def _cell(v: Any, digits: int = 6) -> str:
    """A CSV field: a finite number rounded to ``digits`` significant figures, else empty."""
    if v is None:
        return ""
    if isinstance(v, str):
        return v
    return f"{float(v):.{digits}g}" if math.isfinite(float(v)) else ""


def plan_csv_rows(plans: list[dict]) -> list[list[str]]:
    """`CSV_COLUMNS` rows of ``plan_to_dict`` records (a missing number is an empty field)."""
    rows = []
    for p in plans:
        iv = p["probability_interval"]
        pose = p["pose"]
        c1, c2 = (c or [None, None] for c in p["contacts"])
        rows.append(
            [
                str(p["rank"]),
                _cell(p["probability"]),
                _cell(iv["lower"]),
                _cell(iv["upper"]),
                _cell(iv.get("confidence")),
                iv["method"],
                _cell(None if pose is None else pose["position"]["x"], 9),
                _cell(None if pose is None else pose["position"]["y"], 9),
                _cell(None if p["yaw"] is None else math.degrees(p["yaw"]), 9),
                _cell(p["width"], 9),
                _cell(p["opening"], 9),
                *(_cell(v, 9) for v in (*c1, *c2)),
                p["frame"]["frame_id"],
                p["frame"]["units"],
            ]
        )
    return rows


def result_to_dict(result: Any) -> dict:
    """A `PlanResult`: ``schema_version``, ``settings``, ``units`` and ``plans``."""
    settings = {
        "gripper": result.gripper,
        "mu": result.mu,
        "variance": result.variance,
        "resolution": result.resolution,
        "confidence": result.confidence,
        "n_centers": len(result.centers),
        "spacing": _num(result.spacing),
        "method": result.method,
    }
    if result.method == "pac":
        settings |= {
            "shape_samples": int(result.shape_samples),
            "uniform_samples": int(result.uniform_samples),
            "stopped": bool(result.stopped),
        }
    settings |= {"friction": None} | {k: _value(v) for k, v in result.metric.items()}
    return {
        "schema_version": SCHEMA_VERSION,
        "settings": settings,
        "units": {**UNITS, "probability": "1"},
        "plans": [plan_to_dict(p, confidence=result.confidence) for p in result.plans],
    }


def to_json(doc: dict, indent: int | None) -> str:
    """Strict JSON text of ``doc`` (no NaN or Infinity: they are null already)."""
    return json.dumps(doc, indent=indent, allow_nan=False)


def _contacts(plan: Any) -> str:
    image = bool(plan.images)
    digits = 1 if image else 3
    pts = [
        f"({c[0]:.{digits}f}, {c[1]:.{digits}f})" if np.all(np.isfinite(c)) else "miss"
        for c in plan.contacts
    ]
    return f", contacts {pts[0]} {pts[1]}" + (" px" if image else " (class frame)")


def plan_repr(plan: Any) -> str:
    """One line: rank, P, the check and its interval, center, directions, image contacts."""
    check = (
        f", check {plan.mc_probability:.4f} [{plan.mc_lower:.4f}, {plan.mc_upper:.4f}]"
        if plan.mc_samples and math.isfinite(plan.mc_probability)
        else ""
    )
    return (
        f"GraspPlan(#{plan.rank} P={plan.probability:.4f}{check}, center ({plan.center[0]:+.3f}, "
        f"{plan.center[1]:+.3f}), theta ({plan.theta1:.3f}, {plan.theta2:.3f}){_contacts(plan)})"
    )


def result_repr(result: Any, top: int = 5) -> str:
    """A few lines: the settings, then the first ``top`` plans (never the lattice)."""
    law = result.metric.get("friction", f"mu={result.mu:g}")
    head = (
        f"PlanResult({result.method}, {result.gripper}, {law}, variance={result.variance:g}, "
        f"{counted(len(result.plans), 'plan')} over {counted(len(result.centers), 'center')}"
    )
    lines = [head + ")"] + [f"  {plan_repr(p)}" for p in result.plans[:top]]
    if len(result.plans) > top:
        lines.append(f"  ... {counted(len(result.plans) - top, 'more plan')}")
    return "\n".join(lines)
