"""Dask preload of the local cluster's workers: the terminal's signals are the client's.

A Ctrl-C (or a hang-up) in a terminal goes to every process of the foreground group, and so to
the worker processes of a `distributed.LocalCluster`, which would each print a
``KeyboardInterrupt`` traceback. `dask_setup` (run by Dask in each worker's main thread as it
starts) makes the workers ignore SIGINT and SIGHUP: the client (`planargrasp.batch.engine`)
handles them and closes the cluster, whose nannies stop the workers (with SIGTERM, which the
workers keep).
"""

from __future__ import annotations

import contextlib
import signal
from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Ignore SIGINT and SIGHUP in this worker process (a Dask preload hook)."""
    for signum in (signal.SIGINT, signal.SIGHUP):
        with contextlib.suppress(ValueError, OSError):  # not the main thread: nothing to do
            signal.signal(signum, signal.SIG_IGN)
