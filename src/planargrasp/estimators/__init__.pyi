"""The public names of `planargrasp.estimators`, imported on first use (see `__init__.py`)."""

from .grid import estimate_grid, grid_map, grid_maps
from .gridmap import GridMap
from .intervals import estimate_from_clusters, shape_sampling_interval, t_wilson_interval
from .mc import estimate_mc
from .multicenter import default_threads
from .result import (
    Estimate,
    effective_sample_size,
    estimate_from_counts,
    estimate_from_proportion,
    wilson_interval,
)

__all__ = [
    "Estimate",
    "GridMap",
    "default_threads",
    "effective_sample_size",
    "estimate_from_clusters",
    "estimate_from_counts",
    "estimate_from_proportion",
    "estimate_grid",
    "estimate_mc",
    "grid_map",
    "grid_maps",
    "shape_sampling_interval",
    "t_wilson_interval",
    "wilson_interval",
]
