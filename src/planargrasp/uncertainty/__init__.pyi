"""The public names of `planargrasp.uncertainty`, imported on first use (see `__init__.py`)."""

from .affine_space import AffineShapeSpace
from .matching import MatchingErrorModel
from .noise import ExecutionNoise, wrapped_normal_cdf
from .pca import PCAShapeModel
from .pose import PoseNoise
from .shapes import ShapeDistribution, ShapeSet
from .store import load_shapes, save_shapes

__all__ = [
    "AffineShapeSpace",
    "ExecutionNoise",
    "MatchingErrorModel",
    "PCAShapeModel",
    "PoseNoise",
    "ShapeDistribution",
    "ShapeSet",
    "load_shapes",
    "save_shapes",
    "wrapped_normal_cdf",
]
