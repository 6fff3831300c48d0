"""Process-wide settings made at the process edge: the C allocator and the thread limits.

Nothing in the library below `planargrasp.cli` and `planargrasp.batch` calls these: a library
call does not change the process it runs in. The command line (`planargrasp.cli.main.main`)
tunes the allocator once per process; every batch task (`planargrasp.batch.tasks`) runs
`set_up_worker` first, on its worker. A program that computes many maps can call
`tune_allocator_once` itself.

The allocator. A map computation allocates and frees many arrays of about a megabyte ((K, K)
accumulators, FFT buffers, mirrored and smoothed maps). glibc's malloc returns such blocks to
the system early: blocks over its mmap threshold are mapped and unmapped one by one, and freed
memory at the top of a heap (or of a thread's arena) is trimmed, so the next array faults its
pages in again. Two cases made that costly here:

* Dask's nanny starts workers with ``MALLOC_TRIM_THRESHOLD_=65536`` (its config
  ``distributed.nanny.pre-spawn-environ``), which also turns off glibc's adaptive mmap
  threshold: every array over 128 KiB becomes a fresh ``mmap``. A loop allocating and filling a
  (360, 360) float map took 1.18 s for 5000 maps against 0.16-0.20 s without the variable;
  batch tasks ran 10-25 % slower on a worker than in a plain process.
* The multi-center maps run in threads, whose arenas glibc trims when 2 x the mmap threshold
  is free: the planner's 209 centers of bottle maps (2 threads) took 1.99-2.03 s at best
  against 1.84-1.86 s with the settings below.

`tune_allocator` sets glibc's two thresholds explicitly (``mallopt``): allocations under
32 MiB come from the heap, which is trimmed once 256 MiB are free at its top, so a process keeps
up to that much freed memory for reuse. `tune_allocator_once` makes them once per process.
Where the C library is not glibc it does nothing.

The threads. A batch worker is one process per core running one task at a time:
`limit_threads` gives Numba one thread and sets the variables BLAS and OpenMP read when they
start (`THREAD_VARIABLES`, which the local cluster also sets for its workers).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

__all__ = [
    "MMAP_THRESHOLD",
    "THREAD_VARIABLES",
    "TRIM_THRESHOLD",
    "limit_threads",
    "set_up_worker",
    "tune_allocator",
    "tune_allocator_once",
]

MMAP_THRESHOLD = 32 << 20  # bytes: larger allocations are mapped (glibc's adaptive maximum)
TRIM_THRESHOLD = 256 << 20  # bytes free at the top of the heap before it is trimmed
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)

THREAD_VARIABLES = (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
)


def tune_allocator() -> bool:
    """Set glibc's mmap and trim thresholds for this process (see the module docstring).

    Returns
    -------
    bool
        Whether both were set (False without glibc).
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    mmap_ok = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
    trim_ok = mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
    return mmap_ok and trim_ok


_DONE: list[bool] = []


def tune_allocator_once() -> None:
    """`tune_allocator`, the first time this process calls it (later calls do nothing)."""
    if not _DONE:
        _DONE.append(tune_allocator())


def limit_threads() -> None:
    """One thread for Numba, and `THREAD_VARIABLES` set to 1 where they are not set yet.

    Returns
    -------
    None
    """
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


def set_up_worker() -> None:
    """What every batch task runs first: `tune_allocator_once`, then `limit_threads`.

    Returns
    -------
    None
    """
    tune_allocator_once()
    limit_threads()
