"""The C heap of a batch worker: freed memory is reused by the next allocation, not unmapped.

Dask's nanny starts each worker with ``MALLOC_TRIM_THRESHOLD_=65536`` (its config
``distributed.nanny.pre-spawn-environ``) so that glibc returns freed memory to the system
early. Setting that variable also turns off glibc's adaptive mmap threshold: every allocation
over 128 KiB becomes a fresh ``mmap`` whose pages fault in on first touch, and ``munmap`` on
free. A (360, 360) float map then costs about 0.2 ms more to allocate (6-8x slower in a loop
of allocations), and a map allocates many such arrays (accumulators, FFT buffers, the K/2
check): tasks ran 10-25 % slower on a worker than in a plain process. `reuse_freed_memory`
sets glibc's two thresholds explicitly (``mallopt``): allocations under 32 MiB come from the
heap, which is trimmed once 256 MiB are free at its top. Where the C library is not glibc it
does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "reuse_freed_memory"]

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
