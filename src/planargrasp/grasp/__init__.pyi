"""The public names of `planargrasp.grasp`, imported on first use (see `__init__.py`)."""

from .closure import closure_margin, force_closure, force_closure_unit
from .contacts import Contacts, contacts_from_rays, outermost_hit
from .friction import (
    FrictionLaw,
    LogNormal,
    PointMass,
    Tabulated,
    TruncatedNormal,
    Uniform,
    critical_friction,
    critical_friction_unit,
    parse_friction,
)
from .gripper import Gripper, wrapped_normal_cdf
from .metric import Metric
from .plans import check_plans
from .presets import (
    GripperFile,
    GripperPreset,
    gripper_file_from_table,
    gripper_preset,
    read_gripper_file,
)
from .quality import epsilon_quality, epsilon_unit, primitive_wrenches

__all__ = [
    "Contacts",
    "FrictionLaw",
    "Gripper",
    "GripperFile",
    "GripperPreset",
    "LogNormal",
    "Metric",
    "PointMass",
    "Tabulated",
    "TruncatedNormal",
    "Uniform",
    "check_plans",
    "closure_margin",
    "contacts_from_rays",
    "critical_friction",
    "critical_friction_unit",
    "epsilon_quality",
    "epsilon_unit",
    "force_closure",
    "force_closure_unit",
    "gripper_file_from_table",
    "gripper_preset",
    "outermost_hit",
    "parse_friction",
    "primitive_wrenches",
    "read_gripper_file",
    "wrapped_normal_cdf",
]
