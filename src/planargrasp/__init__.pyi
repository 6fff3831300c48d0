"""The public names of `planargrasp`, imported on first use (see `__init__.py`)."""

from . import batch, cli, estimators, grasp, planning, report, shape, uncertainty
from .errors import InputError, ShapeWarning, collect_shape_warnings
from .estimators.grid import estimate_grid, grid_map, grid_maps
from .estimators.gridmap import GridMap
from .estimators.mc import estimate_mc
from .estimators.result import Estimate
from .grasp.closure import force_closure
from .grasp.contacts import Contacts, contacts_from_rays
from .grasp.gripper import Gripper
from .grasp.metric import Metric
from .planning.calibration import Calibration, fit_homography
from .planning.centers import approach_centers
from .planning.maps import best_plans, integrated_score, load_maps, probability_maps, save_maps
from .planning.planner import PlanSearch, plan_grasps, plan_grasps_both
from .planning.result import GraspPlan, PlanResult
from .planning.scene import Clearance, SceneResult, plan_scene
from .report.reproduce import reproduce
from .shape.classes import AlignedShape, fit_contour, load_class
from .shape.contour import Contour, contour_from_file, contour_from_image
from .shape.fit import fit_closed_spline
from .shape.inputs import from_mask, from_opencv_contour, from_polygon, from_svg_path
from .shape.outlines import contour_from_points, read_points
from .shape.segment import Segmentation, segment_photo
from .shape.spline import ClosedBSpline
from .shape.synthetic import synthetic_class
from .uncertainty.affine_space import AffineShapeSpace
from .uncertainty.matching import MatchingErrorModel
from .uncertainty.pca import PCAShapeModel
from .uncertainty.pose import PoseNoise
from .uncertainty.shapes import ShapeSet

__version__: str

__all__ = [
    "__version__",
    "AffineShapeSpace",
    "AlignedShape",
    "Calibration",
    "Clearance",
    "ClosedBSpline",
    "Contacts",
    "Contour",
    "Estimate",
    "GraspPlan",
    "GridMap",
    "Gripper",
    "InputError",
    "MatchingErrorModel",
    "Metric",
    "PCAShapeModel",
    "PlanResult",
    "PlanSearch",
    "PoseNoise",
    "SceneResult",
    "Segmentation",
    "ShapeSet",
    "ShapeWarning",
    "approach_centers",
    "batch",
    "best_plans",
    "cli",
    "collect_shape_warnings",
    "contacts_from_rays",
    "contour_from_file",
    "contour_from_image",
    "contour_from_points",
    "estimate_grid",
    "estimate_mc",
    "estimators",
    "fit_closed_spline",
    "fit_contour",
    "fit_homography",
    "force_closure",
    "from_mask",
    "from_opencv_contour",
    "from_polygon",
    "from_svg_path",
    "grasp",
    "grid_map",
    "grid_maps",
    "integrated_score",
    "load_class",
    "load_maps",
    "plan_grasps",
    "plan_grasps_both",
    "plan_scene",
    "planning",
    "probability_maps",
    "read_points",
    "report",
    "reproduce",
    "save_maps",
    "segment_photo",
    "shape",
    "synthetic_class",
    "uncertainty",
]
