"""The public names of `planargrasp.shape`, imported on first use (see `__init__.py`)."""

from .analytic import (
    circle_points,
    ellipse_area,
    ellipse_perimeter,
    ellipse_points,
    render_ellipse,
    rounded_rectangle_area,
    rounded_rectangle_perimeter,
    rounded_rectangle_points,
)
from .classes import (
    AlignedShape,
    align_spline,
    align_transform,
    class_files,
    fit_contour,
    load_class,
    n_ctrl_for_contour,
)
from .contour import (
    Contour,
    contour_from_file,
    contour_from_image,
    image_coords_from_points,
    points_from_image_coords,
)
from .fit import FitReport, fit_closed_spline
from .images import (
    MaskInfo,
    image_size,
    mask_from_file,
    mask_from_gray,
    max_image_bytes,
    max_image_pixels,
    open_image,
    read_mask,
)
from .inputs import from_mask, from_opencv_contour, from_polygon, from_svg_path
from .masks import (
    Silhouette,
    binomial_kernel,
    blur_mask,
    blur_order_for_size,
    border_sides,
    clean_mask,
)
from .outlines import contour_from_points, read_points
from .segment import Segmentation, implausible_object, segment_photo
from .spline import ClosedBSpline
from .synthetic import (
    bottle_mask,
    guitar_mask,
    key_mask,
    shape_class,
    synthetic_class,
    write_class,
)

__all__ = [
    "AlignedShape",
    "ClosedBSpline",
    "Contour",
    "FitReport",
    "MaskInfo",
    "Segmentation",
    "Silhouette",
    "align_spline",
    "align_transform",
    "binomial_kernel",
    "blur_mask",
    "blur_order_for_size",
    "border_sides",
    "bottle_mask",
    "circle_points",
    "class_files",
    "clean_mask",
    "contour_from_file",
    "contour_from_image",
    "contour_from_points",
    "ellipse_area",
    "ellipse_perimeter",
    "ellipse_points",
    "fit_closed_spline",
    "fit_contour",
    "from_mask",
    "from_opencv_contour",
    "from_polygon",
    "from_svg_path",
    "guitar_mask",
    "image_coords_from_points",
    "image_size",
    "implausible_object",
    "key_mask",
    "load_class",
    "mask_from_file",
    "mask_from_gray",
    "max_image_bytes",
    "max_image_pixels",
    "n_ctrl_for_contour",
    "open_image",
    "points_from_image_coords",
    "read_mask",
    "read_points",
    "render_ellipse",
    "rounded_rectangle_area",
    "rounded_rectangle_perimeter",
    "rounded_rectangle_points",
    "segment_photo",
    "shape_class",
    "synthetic_class",
    "write_class",
]
