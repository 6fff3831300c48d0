"""The work cell of ``plan``: ``--cell FILE.toml`` and ``--calibration FILE``.

A cell file holds what stays fixed for a robot cell, one TOML table per concept::

    pixel_size = 0.5                  # the images' length per pixel (--pixel-size)

    [gripper]                         # the keys of a gripper file (docs/grippers.md)
    preset = "robotiq-2f-85"          #   preset, kind, name, units, finger_radius, opening

    [calibration]                     # the keys of a calibration file (plan --calibration),
    pixels = [[0, 0], [639, 0], [639, 479], [0, 479]]       # or a path: calibration = "c.json"
    table = [[100, 300], [420, 300], [420, 60], [100, 60]]
    units = "mm"
    frame_id = "table"

    [noise]
    variance = 0.05                   # finger-direction variance, rad^2 (--variance)
    pose_sigma = 1.0                  # translation sd per axis, images' unit (--pose-noise)
    pose_rotation_deg = 0.0           # rotation sd, degrees (--pose-noise SIGMA,DEG)
    pose_point = [120, 200]           # (row, col) the object turns about (--pose-point)
    no_pose_noise = false             # (--no-pose-noise)

    [metric]
    kind = "closure"                  # --metric: closure, epsilon, min-friction
    mu = 0.8                          # --mu
    friction = "normal:0.5,0.1"       # --friction
    epsilon0 = 0.1                    # --epsilon0
    rho = 1.0                         # --rho
    epsilon_norm = "l1"               # --epsilon-norm

    [output]
    frame = "table"                   # --frame: image, metric or table

The rule: each key is the default of the option it names, so an option given on the command
line wins over its key; ``--gripper`` or ``--gripper-file`` replaces the whole ``[gripper]``
table (``--finger-radius``, ``--opening`` and ``--variance`` only their own key), ``--pose-noise``,
``--pose-covariance`` or ``--no-pose-noise`` the whole pose noise, ``--calibration`` the
``[calibration]`` table. A relative path in the cell is relative to the cell file's folder.

`read_cell` reads and checks the whole file first (a bad cell: an `InputError` naming the file
and the key, before anything is read or written); `apply_cell` fills the options that were not
given; `Cell.record` is what the outputs record of it (the file's text, byte for byte, and the
options it set and those the command line overrode), so that a run can be repeated from its
output alone.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planargrasp.cli._options import MAX_VARIANCE, was_given
from planargrasp.errors import InputError

__all__ = ["Cell", "apply_cell", "calibration_from_args", "read_calibration", "read_cell"]

MAX_CELL_BYTES = 1 << 20
TABLES: dict[str, tuple[str, ...]] = {
    "gripper": ("preset", "kind", "name", "units", "finger_radius", "opening"),
    "noise": ("variance", "pose_sigma", "pose_rotation_deg", "pose_point", "no_pose_noise"),
    "metric": ("kind", "mu", "friction", "epsilon0", "rho", "epsilon_norm"),
    "output": ("frame",),
}
TOP_KEYS = ("pixel_size", "calibration", *TABLES)
FRAMES = ("image", "metric", "table")
METRICS = ("closure", "epsilon", "min-friction")


@dataclass(frozen=True)
class Cell:
    """A checked cell file.

    Attributes
    ----------
    path : the file as given.
    text : its text.
    table : the parsed TOML.
    calibration : the `Calibration` of ``[calibration]`` (or its file), or None.
    applied, overridden : the options the cell set, and those the command line gave instead
        (filled by `apply_cell`).
    """

    path: str
    text: str
    table: dict[str, Any]
    calibration: Any = None
    applied: list[str] = field(default_factory=list)
    overridden: list[str] = field(default_factory=list)

    def record(self) -> dict[str, Any]:
        """The ``settings.cell`` JSON record: the file, its text, what it set and what not."""
        return {
            "file": os.path.abspath(self.path),
            "text": self.text,
            "applied": list(self.applied),
            "overridden": list(self.overridden),
            "rule": "an option given on the command line wins over the cell's key for it",
        }

    def attrs(self) -> dict[str, str]:
        """NetCDF attributes of the cell (strings)."""
        return {
            "cell_file": os.path.abspath(self.path),
            "cell_text": self.text,
            "cell_applied": ", ".join(self.applied) or "none",
            "cell_overridden": ", ".join(self.overridden) or "none",
        }


def _bad(path: str, key: str, expected: str, value: object) -> InputError:
    return InputError(f"key {key!r}: expected {expected}, got {value!r}", source=path)


def _number(path: str, key: str, value: object, *, minimum: float = 0.0, strict: bool = False):
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < minimum or (strict and value == minimum):  # type: ignore[operator]
        what = f"a finite number {'>' if strict else '>='} {minimum:g}"
        raise _bad(path, key, what, value)
    return float(value)  # type: ignore[arg-type]


def _choice(path: str, key: str, value: object, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise _bad(path, key, f"one of {', '.join(map(repr, choices))}", value)
    return value


def _text(path: str) -> str:
    p = Path(path)
    if not p.is_file():
        what = "no such file" if not p.exists() else "something that is not a file"
        raise InputError(f"expected a cell file (TOML), got {what}", source=path)
    if p.stat().st_size > MAX_CELL_BYTES:
        raise InputError(
            f"expected a cell file of at most {MAX_CELL_BYTES >> 10} KiB, got "
            f"{p.stat().st_size} bytes",
            source=path,
        )
    try:
        return p.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("expected a UTF-8 TOML text, got undecodable bytes", source=path) from None
    except OSError as exc:
        raise InputError(f"cannot read the cell file ({exc.strerror})", source=path) from None


def read_calibration(path: str, *, source: str | None = None):
    """The `Calibration` of a calibration file (JSON, the format of ``scene --calibration``;
    ``.toml`` files are read as TOML with the same keys)."""
    from planargrasp.planning.calibration import calibration_from_dict

    label = source or path
    p = Path(path)
    if not p.is_file():
        what = "no such file" if not p.exists() else "something that is not a file"
        raise InputError(f"expected a calibration file (JSON), got {what}", source=label)
    try:
        text = p.read_text(encoding="utf-8")
        data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"cannot read the calibration ({exc})", source=label) from None
    return calibration_from_dict(data, source=label)


def _check_tables(path: str, table: dict[str, Any]) -> None:
    unknown = sorted(set(table) - set(TOP_KEYS))
    if unknown:
        raise InputError(
            f"unknown key {unknown[0]!r} (expected keys: {', '.join(TOP_KEYS)})", source=path
        )
    for name, keys in TABLES.items():
        if name not in table:
            continue
        sub = table[name]
        if not isinstance(sub, dict):
            raise _bad(path, name, "a table", sub)
        extra = sorted(set(sub) - set(keys) - ({"variance"} if name == "gripper" else set()))
        if extra:
            raise InputError(
                f"unknown key '{name}.{extra[0]}' (expected keys of [{name}]: {', '.join(keys)})",
                source=path,
            )
    if "variance" in table.get("gripper", {}):
        raise InputError(
            "key 'gripper.variance': the finger-direction variance is noise.variance in a cell "
            "file",
            source=path,
        )


def _check_values(path: str, table: dict[str, Any]) -> None:
    """Every value of the noise, metric and output tables (the gripper's are checked by the
    gripper file's reader, the calibration's by `calibration_from_dict`)."""
    from planargrasp.grasp.friction import parse_friction

    if "pixel_size" in table:
        _number(path, "pixel_size", table["pixel_size"], strict=True)
    noise = table.get("noise", {})
    if "variance" in noise:
        v = _number(path, "noise.variance", noise["variance"])
        if v > MAX_VARIANCE:
            raise _bad(path, "noise.variance", f"a variance of at most {MAX_VARIANCE:g}", v)
    for key in ("pose_sigma", "pose_rotation_deg"):
        if key in noise:
            _number(path, f"noise.{key}", noise[key])
    if "pose_point" in noise:
        pt = noise["pose_point"]
        if not (isinstance(pt, list) and len(pt) == 2):
            raise _bad(path, "noise.pose_point", "[row, col]", pt)
        for v in pt:
            _number(path, "noise.pose_point", v)
    if "no_pose_noise" in noise and not isinstance(noise["no_pose_noise"], bool):
        raise _bad(path, "noise.no_pose_noise", "true or false", noise["no_pose_noise"])
    if noise.get("no_pose_noise") and {"pose_sigma", "pose_rotation_deg", "pose_point"} & set(
        noise
    ):
        raise InputError(
            "key 'noise.no_pose_noise': expected either no_pose_noise or pose-noise values, got "
            "both",
            source=path,
        )
    metric = table.get("metric", {})
    if "kind" in metric:
        _choice(path, "metric.kind", metric["kind"], METRICS)
    if "mu" in metric:
        _number(path, "metric.mu", metric["mu"], strict=True)
    for key in ("epsilon0", "rho"):
        if key in metric:
            _number(path, f"metric.{key}", metric[key], strict=True)
    if "epsilon_norm" in metric:
        _choice(path, "metric.epsilon_norm", metric["epsilon_norm"], ("l1", "linf"))
    if "friction" in metric:
        law = metric["friction"]
        if not isinstance(law, str):
            raise _bad(path, "metric.friction", "a law such as 'normal:0.5,0.1'", law)
        try:
            parse_friction(law)
        except InputError as exc:
            message = str(exc).removeprefix("friction: ")
            raise InputError(f"key 'metric.friction': {message}", source=path) from None
    if "frame" in table.get("output", {}):
        _choice(path, "output.frame", table["output"]["frame"], FRAMES)


def _gripper(path: str, table: dict[str, Any]):
    from planargrasp.grasp.presets import gripper_file_from_table

    try:
        return gripper_file_from_table(dict(table), source=path)
    except InputError as exc:  # "key 'opening': ..." -> "key 'gripper.opening': ..."
        message = str(exc).removeprefix(f"{path}: ").replace("key '", "key 'gripper.", 1)
        raise InputError(message, source=path) from None


def read_cell(path: str) -> Cell:
    """Read and check a cell file (see the module docstring).

    Raises
    ------
    InputError
        Naming the file and the key: missing or unreadable file, bad TOML, an unknown table or
        key, a bad value, a calibration with too few, collinear or degenerate points.
    """
    from planargrasp.planning.calibration import calibration_from_dict

    path = os.fspath(path)
    text = _text(path)
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"expected a TOML file, got a syntax error: {exc}", source=path) from None
    _check_tables(path, table)
    _check_values(path, table)
    if "gripper" in table:
        _gripper(path, table["gripper"])
    calibration = None
    if "calibration" in table:
        cal = table["calibration"]
        if isinstance(cal, str):
            file = Path(path).parent / cal
            calibration = read_calibration(str(file), source=f"{path}: key 'calibration' ({file})")
        elif isinstance(cal, dict):
            try:
                calibration = calibration_from_dict(cal, source=path)
            except InputError as exc:
                message = str(exc).removeprefix(f"{path}: ")
                message = message.replace("key '", "key 'calibration.", 1)
                if not message.startswith("key "):
                    message = f"key 'calibration': {message}"
                raise InputError(message, source=path) from None
        else:
            raise _bad(path, "calibration", "a table or the path of a calibration file", cal)
    return Cell(path, text, table, calibration)


def _set(args: argparse.Namespace, cell: Cell, dest: str, value: Any, option: str) -> None:
    """Set option ``dest`` from the cell unless the command line gave it."""
    default = {"mu", "metric", "epsilon_norm", "variance", "pixel_size", "gripper"}
    if dest in default:  # options with a default value record whether they were given
        given = was_given(args, dest)
    else:  # the others are None (or False) unless given
        now = getattr(args, dest, None)
        given = now is not None and now is not False
    if given:
        cell.overridden.append(option)
        return
    setattr(args, dest, value)
    if dest in default:  # it now counts as given (the gripper's variance rule, the mm check)
        args.given_options = getattr(args, "given_options", frozenset()) | {dest}
    cell.applied.append(option)


def _apply_gripper(args: argparse.Namespace, cell: Cell, size: float | None) -> None:
    """``[gripper]``: a preset by name (as ``--gripper PRESET``), else its kind and lengths in
    the shapes' source units (as ``--gripper KIND --finger-radius R --opening MIN,MAX``)."""
    table = cell.table["gripper"]
    read = _gripper(cell.path, table)
    if was_given(args, "gripper") or args.gripper_file is not None:
        cell.overridden.append("[gripper]")
        return
    cell.applied.append("[gripper]")
    if "preset" in table and not ({"kind", "finger_radius", "opening"} & set(table)):
        args.gripper = table["preset"]
        return
    args.gripper = read.kind
    if read.units == "mm" and size is None:
        raise InputError(
            "key 'gripper.units': the gripper's lengths are in mm, but the cell gives no "
            "pixel_size (nor --pixel-size): give pixel_size in mm per pixel, or the lengths in "
            'pixels (units = "px")',
            source=cell.path,
        )
    factor = size if (read.units == "px" and size is not None) else 1.0
    lo, hi = read.opening
    _set(args, cell, "finger_radius", read.finger_radius * factor, "--finger-radius")
    _set(args, cell, "opening", (lo * factor, hi * factor), "--opening")


def apply_cell(args: argparse.Namespace, cell: Cell) -> None:
    """Fill the options of ``args`` that the command line did not give from ``cell``."""
    from planargrasp.grasp.friction import parse_friction

    t = cell.table
    if "pixel_size" in t:
        _set(args, cell, "pixel_size", float(t["pixel_size"]), "--pixel-size")
    size = float(args.pixel_size) if was_given(args, "pixel_size") else None
    if "gripper" in t:
        _apply_gripper(args, cell, size)
    noise = t.get("noise", {})
    if "variance" in noise:
        _set(args, cell, "variance", float(noise["variance"]), "--variance")
    pose_keys = {"pose_sigma", "pose_rotation_deg", "pose_point", "no_pose_noise"} & set(noise)
    if pose_keys:
        if args.pose_noise or args.pose_covariance or args.no_pose_noise:
            cell.overridden.append("[noise] pose")
        elif noise.get("no_pose_noise"):
            _set(args, cell, "no_pose_noise", True, "--no-pose-noise")
        else:
            if "pose_sigma" in noise or "pose_rotation_deg" in noise:
                sigma = noise.get("pose_sigma")
                if sigma is None:  # only a rotation: the default translation noise
                    from planargrasp.uncertainty.pose import DEFAULT_IMAGE_POSE_SIGMA

                    sigma = DEFAULT_IMAGE_POSE_SIGMA * (size or 1.0)
                text = f"{float(sigma)!r},{float(noise.get('pose_rotation_deg', 0.0))!r}"
                _set(args, cell, "pose_noise", text, "--pose-noise")
            if "pose_point" in noise:
                row, col = noise["pose_point"]
                _set(args, cell, "pose_point", f"{float(row)!r},{float(col)!r}", "--pose-point")
    metric = t.get("metric", {})
    for key, dest, option in (
        ("kind", "metric", "--metric"),
        ("mu", "mu", "--mu"),
        ("epsilon0", "epsilon0", "--epsilon0"),
        ("rho", "rho", "--rho"),
        ("epsilon_norm", "epsilon_norm", "--epsilon-norm"),
    ):
        if key in metric:
            value = metric[key]
            number = key in ("mu", "epsilon0", "rho")
            _set(args, cell, dest, float(value) if number else value, option)
    if "friction" in metric:
        _set(args, cell, "friction", parse_friction(metric["friction"]), "--friction")
    if "frame" in t.get("output", {}):
        _set(args, cell, "frame", t["output"]["frame"], "--frame")
    if "calibration" in t:
        if args.calibration is not None:
            cell.overridden.append("--calibration")
        else:
            cell.applied.append("[calibration]")


def calibration_from_args(args: argparse.Namespace, cell: Cell | None):
    """The calibration of ``--calibration`` (which wins), else the cell's, else None."""
    if args.calibration is not None:
        return read_calibration(args.calibration)
    return None if cell is None else cell.calibration
