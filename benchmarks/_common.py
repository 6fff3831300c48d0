"""Shared helpers of the benchmark scripts (run as ``python benchmarks/bench_*.py``)."""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def median_time(fn: Callable[[], object], repeat: int) -> float:
    """Median wall time of ``repeat`` calls of ``fn``, in seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def default_data_dir() -> Path:
    """The MPEG-7 folder: env ``PLANARGRASP_DATA`` or ``<repo>/../shared/data/mpeg7``."""
    return Path(os.environ.get("PLANARGRASP_DATA") or REPO.parent / "shared" / "data" / "mpeg7")
