"""The public names of `planargrasp.planning`, imported on first use (see `__init__.py`)."""

from .calibration import (
    Calibration,
    LensCalibration,
    LensDistortion,
    TablePose,
    calibration_from_dict,
    fit_homography,
    fit_homography_with_lens,
    image_frame,
    lens_from_dict,
    pose_noise_sigma,
    table_pose,
    with_lens,
)
from .centers import ClassAxis, approach_centers, class_axis, plan_grid, shape_set, typical_shape
from .frames import ImagePlan, plan_in_image
from .lattice import Lattice, class_lattice, inside_fraction
from .maps import (
    best_plans,
    integrated_score,
    load_maps,
    probability_maps,
    save_maps,
)
from .pac import ArmSearch, fixed_budget, kl_bounds, search_arms
from .partners import closure_partners, shape_scores
from .planner import PlanSearch, plan_grasps, plan_grasps_both
from .result import GraspPlan, PlanResult
from .scene import Clearance, SceneObject, ScenePlan, SceneResult, plan_scene
from .where import WhereValues, save_where

__all__ = [
    "ArmSearch",
    "Calibration",
    "ClassAxis",
    "Clearance",
    "GraspPlan",
    "ImagePlan",
    "Lattice",
    "LensCalibration",
    "LensDistortion",
    "PlanResult",
    "PlanSearch",
    "SceneObject",
    "ScenePlan",
    "SceneResult",
    "TablePose",
    "WhereValues",
    "approach_centers",
    "best_plans",
    "calibration_from_dict",
    "class_axis",
    "class_lattice",
    "closure_partners",
    "fit_homography",
    "fit_homography_with_lens",
    "fixed_budget",
    "image_frame",
    "inside_fraction",
    "integrated_score",
    "kl_bounds",
    "lens_from_dict",
    "load_maps",
    "plan_grasps",
    "plan_grasps_both",
    "plan_grid",
    "plan_in_image",
    "plan_scene",
    "pose_noise_sigma",
    "probability_maps",
    "save_maps",
    "save_where",
    "search_arms",
    "shape_scores",
    "shape_set",
    "table_pose",
    "typical_shape",
    "with_lens",
]
