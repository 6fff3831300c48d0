"""The C heap of a process that computes maps: freed memory is reused, not unmapped.

A map computation allocates and frees many arrays of about a megabyte ((K, K) accumulators,
FFT buffers, mirrored and smoothed maps). glibc's malloc returns such blocks to the system
early: blocks over its mmap threshold are mapped and unmapped one by one, and freed memory at
the top of a heap (or of a thread's arena) is trimmed, so the next array faults its pages in
again. Two cases made that costly here:

* Dask's nanny starts workers with ``MALLOC_TRIM_THRESHOLD_=65536`` (its config
  ``distributed.nanny.pre-spawn-environ``), which also turns off glibc's adaptive mmap
  threshold: every array over 128 KiB becomes a fresh ``mmap``. A loop allocating and filling a
  (360, 360) float map took 1.18 s for 5000 maps against 0.16-0.20 s without the variable;
  batch tasks ran 10-25 % slower on a worker than in a plain process.
* The multi-center maps run in threads, whose arenas glibc trims when 2 x the mmap threshold
  is free: the planner's 209 centers of bottle maps (2 threads) took 1.99-2.03 s at best
  against 1.84-1.86 s with the settings below.

`reuse_freed_memory` sets glibc's two thresholds explicitly (``mallopt``): allocations under
32 MiB come from the heap, which is trimmed once 256 MiB are free at its top, so a process keeps
up to that much freed memory for reuse. `reuse_freed_memory_once` makes them once per
process; the command line, every batch task and `planargrasp.estimators.multicenter.center_maps`
call it. Where the C library is not glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "reuse_freed_memory", "reuse_freed_memory_once"]

MMAP_THRESHOLD = 32 << 20  # bytes: larger allocations are mapped (glibc's adaptive maximum)
TRIM_THRESHOLD = 256 << 20  # bytes free at the top of the heap before it is trimmed
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


def reuse_freed_memory() -> bool:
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


def reuse_freed_memory_once() -> None:
    """`reuse_freed_memory`, the first time this process calls it (later calls do nothing)."""
    if not _DONE:
        _DONE.append(reuse_freed_memory())
