"""Whether the process that wrote a lock or a temporary file still runs.

A pid alone is not enough: pids are reused. The process's start time (field 22 of
``/proc/<pid>/stat``, clock ticks since boot; psutil's creation time in ms where there is no
``/proc``) tells a reused pid from the original owner. Shared by the command line's output
transactions (`planargrasp.cli._journal`) and the batch store's lock
(`planargrasp.batch.lock`).
"""

from __future__ import annotations

import os

__all__ = ["pid_alive", "start_time"]


def start_time(pid: int) -> int | None:
    """The start time of process ``pid`` (clock ticks since boot, or psutil's ms), or None
    when unknown or the process is gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as file:
            # the command name (field 2) is in parentheses and may hold spaces
            fields = file.read().rsplit(b")", 1)[1].split()
        return int(fields[19])  # field 22; fields[0] is field 3 (the state)
    except (OSError, IndexError, ValueError):
        pass
    try:
        import psutil
    except ImportError:
        return None
    try:
        return int(psutil.Process(pid).create_time() * 1000)
    except Exception:  # no such process, or access denied
        return None


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one we may not signal counts as alive)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True
