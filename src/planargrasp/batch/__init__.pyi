"""The public names of `planargrasp.batch`, imported on first use (see `__init__.py`)."""

from .engine import BatchReport, run_batch
from .store import BatchStore

__all__ = [
    "BatchReport",
    "BatchStore",
    "run_batch",
]
