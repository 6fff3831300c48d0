"""Named grippers from the vendors' datasheets, and custom grippers from a small TOML file.

A preset is a real jaw gripper: its kind, its fingertip radius and its opening range, lengths in
millimetres (`PRESETS`; each value's source is in ``docs/grippers.md``). A flat fingertip pad is
modelled by the disc of half the pad's width: that disc cannot enter a slot narrower than the pad,
and it touches a convex part where the pad's middle would.

A gripper file is a TOML table (Python's `tomllib`) of these keys, each optional::

    name = "my jaw"            # a label for the outputs
    preset = "robotiq-2f-85"   # start from a preset (its lengths in mm), the other keys change it
    kind = "parallel"          # or "independent" (default: the preset's, else "independent")
    variance = 0.05            # finger-direction noise, rad^2 (default 0.05)
    units = "mm"               # of the lengths below: "mm" or "px" (pixels of the images)
    finger_radius = 11.0       # fingertip radius >= 0
    opening = [0.0, 85.0]      # [w_min, w_max], 0 <= w_min <= w_max

``units`` is required when the file gives a length. Lengths become the shapes' source units (see
`Gripper.from_file`): millimetres need the images' pixel size in mm (``pixel_size``, the command
line's ``--pixel-size``); pixels are scaled by the pixel size when there is one.

This module holds the data and reads the files; `Gripper.from_preset` and `Gripper.from_file`
build the `~planargrasp.grasp.gripper.Gripper` (so that this module needs not import it).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import Any, Literal

from planargrasp.defaults import DEFAULT_VARIANCE
from planargrasp.errors import InputError

__all__ = [
    "GRIPPER_FILE_KEYS",
    "GRIPPER_UNITS",
    "PRESETS",
    "GripperFile",
    "GripperPreset",
    "gripper_file_from_table",
    "gripper_preset",
    "read_gripper_file",
]

GRIPPER_UNITS: tuple[str, ...] = ("mm", "px")
GRIPPER_FILE_KEYS: tuple[str, ...] = (
    "name",
    "preset",
    "kind",
    "variance",
    "units",
    "finger_radius",
    "opening",
)
MAX_FILE_BYTES = 64 * 1024  # a gripper file is a few lines
_KINDS = ("independent", "parallel")  # planargrasp.grasp.gripper.GRIPPER_KINDS


@dataclass(frozen=True)
class GripperPreset:
    """A named gripper of a vendor's datasheet, lengths in millimetres.

    Attributes
    ----------
    name : str
        The preset's name (``"robotiq-2f-85"``), as `Gripper.from_preset` and ``--gripper`` take it.
    model : str
        The vendor and model, as the datasheet names it.
    kind : {"independent", "parallel"}
    finger_radius : float
        Fingertip radius, mm (half the width of a flat pad).
    opening : (float, float)
        The stroke: smallest and largest distance between the fingertips, mm.
    source : str
        Where the values come from (the full citation is in ``docs/grippers.md``).
    """

    name: str
    model: str
    kind: Literal["independent", "parallel"]
    finger_radius: float
    opening: tuple[float, float]
    source: str


PRESETS: dict[str, GripperPreset] = {
    p.name: p
    for p in (
        GripperPreset(
            "robotiq-2f-85",
            "Robotiq 2F-85 Adaptive Gripper",
            "parallel",
            11.0,
            (0.0, 85.0),
            "stroke 85 mm: Robotiq 2F-85 & 2F-140 instruction manual, specifications; pad 22 mm "
            "wide: inner finger pad 0.022 x 0.00635 x 0.0375 m of Robotiq's ROS-Industrial "
            "description (robotiq_arg2f_85_model_macro.xacro)",
        ),
        GripperPreset(
            "robotiq-2f-140",
            "Robotiq 2F-140 Adaptive Gripper",
            "parallel",
            13.5,
            (0.0, 140.0),
            "stroke 140 mm: Robotiq 2F-85 & 2F-140 instruction manual, specifications; pad 27 mm "
            "wide: inner finger pad 0.027 x 0.065 x 0.0075 m of Robotiq's ROS-Industrial "
            "description (robotiq_arg2f_140_model_macro.xacro)",
        ),
        GripperPreset(
            "franka-hand",
            "Franka Hand (Franka Robotics, formerly Franka Emika)",
            "parallel",
            9.0,
            (0.0, 80.0),
            "stroke 80 mm (40 mm per finger): Franka Hand product data, libfranka "
            "GripperState::max_width; fingertip 18 mm wide: an estimate of the standard "
            "fingers' contact face, not a datasheet figure (measure yours)",
        ),
    )
}


def gripper_preset(name: str) -> GripperPreset:
    """The preset ``name`` of `PRESETS` (`Gripper.from_preset` makes its `Gripper`).

    Parameters
    ----------
    name : str
        A key of `PRESETS`, e.g. ``"robotiq-2f-85"``.

    Returns
    -------
    GripperPreset

    Raises
    ------
    InputError
        An unknown name (the message lists the presets).

    Examples
    --------
    >>> gripper_preset("robotiq-2f-85").opening
    (0.0, 85.0)
    """
    preset = PRESETS.get(name) if isinstance(name, str) else None
    if preset is None:
        raise InputError(
            f"expected one of {', '.join(PRESETS)}, got {name!r}", source="gripper preset"
        )
    return preset


@dataclass(frozen=True)
class GripperFile:
    """A gripper as a TOML file describes it (`read_gripper_file`); lengths in ``units``.

    Attributes
    ----------
    kind : {"independent", "parallel"}
    variance : float
        Finger-direction noise variance, rad**2.
    finger_radius : float
    opening : (float, float)
        ``(w_min, w_max)``; ``w_max`` may be infinite.
    units : {"mm", "px"}
        The units of the file's lengths (``"mm"`` for a preset).
    path : str
        The file.
    name : str or None
        The file's ``name``, else its ``preset``.
    given : frozenset of str
        The keys the file sets (so that a command line can tell its own options from them).
    """

    kind: Literal["independent", "parallel"]
    variance: float
    finger_radius: float
    opening: tuple[float, float]
    units: Literal["mm", "px"]
    path: str
    name: str | None
    given: frozenset[str]

    @property
    def is_metric(self) -> bool:
        """Whether the lengths are in mm and not all zero or unlimited (need a pixel size)."""
        return self.units == "mm" and (self.finger_radius > 0 or self.opening != (0.0, math.inf))

    def lengths(self, pixel_size: float | None) -> tuple[float, tuple[float, float]]:
        """``(finger_radius, opening)`` in the source units of shapes loaded with ``pixel_size``.

        Parameters
        ----------
        pixel_size : float or None
            The images' pixel size in mm (the shapes' source unit is then the mm); None: loaded
            without one (the source unit is the pixel).

        Raises
        ------
        InputError
            Lengths in mm without a pixel size.
        """
        if pixel_size is None and self.is_metric:
            raise InputError(
                "the gripper's lengths are in mm, but the images have no pixel size: give "
                "the pixel size in mm (pixel_size=, on the command line --pixel-size), or "
                'the lengths in pixels (units = "px")',
                source=self.path,
            )
        factor = pixel_size if self.units == "px" and pixel_size is not None else 1.0
        lo, hi = self.opening
        return self.finger_radius * factor, (lo * factor, hi * factor)


def _number(path: str, key: str, value: object, *, infinite: bool = False) -> float:
    ok = isinstance(value, Real) and not isinstance(value, bool) and not math.isnan(value)
    if not ok or value < 0 or (math.isinf(value) and not infinite):  # type: ignore[operator]
        what = "a number >= 0 (inf allowed)" if infinite else "a finite number >= 0"
        raise InputError(f"key {key!r}: expected {what}, got {value!r}", source=path)
    return float(value)  # type: ignore[arg-type]


def _choice(path: str, key: str, value: object, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise InputError(
            f"key {key!r}: expected one of {', '.join(map(repr, choices))}, got {value!r}",
            source=path,
        )
    return value


def _table(path: str) -> dict[str, Any]:
    """The TOML table of ``path``, or an `InputError` naming it (missing, not a file, bad TOML)."""
    p = Path(path)
    if not p.exists():
        raise InputError("expected a gripper file (TOML), got no such file", source=path)
    if not p.is_file():
        raise InputError(
            "expected a gripper file (TOML), got something that is not a file", source=path
        )
    if os.path.getsize(p) > MAX_FILE_BYTES:
        raise InputError(
            f"expected a gripper file of at most {MAX_FILE_BYTES // 1024} KiB, got "
            f"{os.path.getsize(p)} bytes",
            source=path,
        )
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("expected a UTF-8 TOML text, got undecodable bytes", source=path) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"expected a TOML file, got a syntax error: {exc}", source=path) from None


def read_gripper_file(path: str | os.PathLike[str]) -> GripperFile:
    """Read a gripper from a TOML file (keys in `GRIPPER_FILE_KEYS`, format in the module doc).

    Parameters
    ----------
    path : path
        The TOML file.

    Returns
    -------
    GripperFile
        The gripper's fields in the file's units, with the units and the keys the file sets.

    Raises
    ------
    InputError
        Naming the file (and the key): missing or unreadable file, bad TOML, an unknown key, a
        bad value, a length without ``units``, a preset with lengths in pixels.
    """
    path = os.fspath(path)
    return gripper_file_from_table(_table(path), source=path)


def gripper_file_from_table(table: dict[str, Any], *, source: str) -> GripperFile:
    """`read_gripper_file` of a TOML table already read (a cell file's ``[gripper]``).

    Parameters
    ----------
    table : dict
        The gripper file's keys (``preset``, ``kind``, ``finger_radius``, ``opening``,
        ``units``, ``variance``, ``name``).
    source : str
        The file (and table) named in the errors.

    Returns
    -------
    GripperFile
        As `read_gripper_file` returns it.

    Raises
    ------
    InputError
        Naming ``source`` and the key: an unknown key, a bad value or unit.
    """
    path = source
    unknown = sorted(set(table) - set(GRIPPER_FILE_KEYS))
    if unknown:
        raise InputError(
            f"unknown key {unknown[0]!r} (expected keys: {', '.join(GRIPPER_FILE_KEYS)})",
            source=path,
        )
    name = table.get("name")
    if name is not None and not isinstance(name, str):
        raise InputError(f"key 'name': expected a string, got {name!r}", source=path)
    kind, radius, opening = "independent", 0.0, [0.0, math.inf]
    units: str | None = None
    if "preset" in table:
        preset = PRESETS[_choice(path, "preset", table["preset"], tuple(PRESETS))]
        kind, radius, opening, units = preset.kind, preset.finger_radius, list(preset.opening), "mm"
        name = name or preset.name
    lengths = {"finger_radius", "opening"} & set(table)
    if "units" in table:
        given_units = _choice(path, "units", table["units"], GRIPPER_UNITS)
        if units == "mm" and given_units != "mm":
            raise InputError(
                f"key 'units': a preset's lengths are in mm, got units = {given_units!r} "
                "(give the lengths in mm, or leave out the preset)",
                source=path,
            )
        units = given_units
    elif lengths and units is None:
        raise InputError(
            f"key 'units': expected 'mm' or 'px' for the lengths ({', '.join(sorted(lengths))}), "
            "got none",
            source=path,
        )
    kind = _choice(path, "kind", table.get("kind", kind), _KINDS)
    variance = _number(path, "variance", table.get("variance", DEFAULT_VARIANCE))
    radius = _number(path, "finger_radius", table.get("finger_radius", radius))
    opening = table.get("opening", opening)
    if not isinstance(opening, list) or len(opening) != 2:
        raise InputError(
            f"key 'opening': expected [w_min, w_max] (two numbers), got {opening!r}", source=path
        )
    lo = _number(path, "opening", opening[0])
    hi = _number(path, "opening", opening[1], infinite=True)
    if lo > hi:
        raise InputError(
            f"key 'opening': expected w_min <= w_max, got [{lo:g}, {hi:g}]", source=path
        )
    return GripperFile(
        kind,  # type: ignore[arg-type]
        variance,
        radius,
        (lo, hi),
        units or "px",  # type: ignore[arg-type]
        path,
        name,
        frozenset(table),
    )
