"""Fitting a class on a worker, with one thread and a heap that reuses freed memory.

`fit_class` loads, fits and aligns one class and returns a `FitResult` (the error, not an
exception, when the class cannot be used); `limit_threads` is what every task runs first.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from typing import Any

from planargrasp.errors import InputError, collect_shape_warnings

__all__ = ["THREAD_VARIABLES", "FitResult", "error_message", "fit_class", "limit_threads"]

THREAD_VARIABLES = (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
)


def limit_threads() -> None:
    """One thread per task for Numba (and the variables BLAS/OpenMP read when they start), and
    a C heap that reuses freed memory (`planargrasp._heap`).

    Returns
    -------
    None
    """
    from planargrasp._heap import reuse_freed_memory_once

    reuse_freed_memory_once()
    loaded = "numba" in sys.modules  # then NUMBA_NUM_THREADS must not change (numba refuses)
    for name in THREAD_VARIABLES:
        if not (loaded and name == "NUMBA_NUM_THREADS"):
            os.environ.setdefault(name, "1")
    import numba

    # Numba re-reads NUMBA_NUM_THREADS whenever it compiles and refuses a value other than the
    # one its thread pool started with (a cold cache in a worker whose main module imported
    # numba before the variable was set): keep the variable equal to that value.
    os.environ["NUMBA_NUM_THREADS"] = str(numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(1)


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fitted class, or the error that stopped it.

    Attributes
    ----------
    class_name : str
    shapes : list of AlignedShape, or None on error
    typical : int
        Index of the class's typical shape (`planargrasp.planning.centers.typical_shape`).
    error : str or None
    seconds : float
    cleaned : tuple of str
        What the loading changed in the class's images (`planargrasp.errors.ShapeWarning`
        messages: components dropped, holes filled, an object at the border), for the pieces'
        ``shape_warnings`` attribute.
    """

    class_name: str
    shapes: list | None
    typical: int
    error: str | None
    seconds: float
    cleaned: tuple[str, ...] = ()


def error_message(exc: BaseException) -> str:
    """An error as recorded in the store: an `InputError`'s message, else with its type.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
    """
    return str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"


def fit_class(data: str, class_name: str, fit: dict[str, Any]) -> FitResult:
    """Load, fit and align one class (on a worker); errors are returned, not raised.

    Parameters
    ----------
    data : str
        Folder of silhouettes.
    class_name : str
    fit : dict
        ``blur_order``, ``n_ctrl``, ``smoothing``, ``pixel_size``, ``threshold``, ``polarity``,
        ``strict_border`` (`planargrasp.shape.classes.load_class`).

    Returns
    -------
    FitResult
    """
    from planargrasp.planning.centers import typical_shape
    from planargrasp.shape.classes import load_class

    limit_threads()
    start = time.perf_counter()
    try:
        shapes, caught = collect_shape_warnings(lambda: load_class(data, class_name, **fit))
        typical = typical_shape(shapes)
    except Exception as exc:  # a bad image must not stop the other classes
        return FitResult(class_name, None, 0, error_message(exc), time.perf_counter() - start)
    cleaned = tuple(str(w) for w in caught)
    return FitResult(class_name, shapes, typical, None, time.perf_counter() - start, cleaned)
