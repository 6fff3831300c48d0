"""The lock of a batch store: one run at a time, taken before the run decides anything.

A run takes the lock of its store folder (``STORE/.lock``) before it decides whether the store
is new or resumed, so two runs started together into one new store cannot both decide "new
store": the second is refused (`StoreLock.acquire` raises `InputError`) and leaves the folder
alone.

The lock file is created exclusively and complete: its JSON (``pid``, ``start`` (the process's
start time in clock ticks since boot, field 22 of ``/proc/<pid>/stat``), ``host``, ``boot``
(the kernel's boot id) and a random ``token``) is written to a temporary file, fsynced, and
hard-linked onto ``.lock``; `os.link` fails when ``.lock`` exists, as ``O_CREAT | O_EXCL``
does, and no run ever sees a half-written lock. (Where the file system has no hard links, the
lock is made with ``O_CREAT | O_EXCL`` and then written.)

A lock left by a run that is gone is taken over with a notice: its pid is dead, or alive but a
different process (another start time: the pid was reused, or another boot), or the file is
not a lock this module wrote (empty, garbage, or the empty ``.lock`` of an older store). A lock
of another host cannot be checked and is never taken over: the message names the host and
pid, and says to remove the file if that run is gone. The take-over is itself exclusive (a
``.lock.break`` guard made with ``O_EXCL``, and the stale lock is removed only while its
content is still the one found stale), so two runs that find one stale lock do not both take
it.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from planargrasp._processes import pid_alive as _pid_alive
from planargrasp._processes import start_time
from planargrasp.errors import InputError

__all__ = ["LOCK_NAME", "StoreLock"]

LOCK_NAME = ".lock"
_GUARD_NAME = ".lock.break"
_GUARD_STALE_SECONDS = 30.0  # a take-over guard older than this was left by a killed run

Notice = Callable[[str], None]


def _boot_id() -> str | None:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return None


def _holder(data: bytes) -> dict[str, Any] | None:
    """The lock's record, or None when it is not a lock this module wrote."""
    try:
        record = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    if not isinstance(record, dict):
        return None
    pid, start = record.get("pid"), record.get("start")
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return None
    if start is not None and not isinstance(start, int):
        return None
    if not isinstance(record.get("host"), str) or not isinstance(record.get("token"), str):
        return None
    return record


def _describe(record: dict[str, Any]) -> str:
    since = record.get("time")
    when = (
        time.strftime(" since %Y-%m-%d %H:%M:%S", time.localtime(since))
        if isinstance(since, int | float)
        else ""
    )
    return f"pid {record['pid']} on {record['host']}{when}"


class StoreLock:
    """The lock of one store folder (see the module docstring).

    Parameters
    ----------
    folder : path
        The store's folder (it must exist).

    Attributes
    ----------
    path : Path
        The lock file, ``folder / ".lock"``.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.path = Path(folder) / LOCK_NAME
        self._content: bytes | None = None

    def _record(self) -> bytes:
        pid = os.getpid()
        record = {
            "pid": pid,
            "start": start_time(pid),
            "host": socket.gethostname(),
            "boot": _boot_id(),
            "time": round(time.time(), 3),
            "token": uuid.uuid4().hex,
        }
        return (json.dumps(record) + "\n").encode()

    def _create(self, content: bytes) -> bool:
        """Make the lock file with ``content``; False when it exists."""
        tmp = self.path.with_name(f"{LOCK_NAME}.tmp-{uuid.uuid4().hex}")
        fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        try:
            os.write(fd, content)
            os.fsync(fd)
        finally:
            os.close(fd)
        try:
            os.link(tmp, self.path)
        except FileExistsError:
            return False
        except OSError:  # no hard links here: exclusive create, then write
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                return False
            try:
                os.write(fd, content)
                os.fsync(fd)
            finally:
                os.close(fd)
        finally:
            os.unlink(tmp)
        return True

    def _stale(self, data: bytes) -> str | None:
        """Why the lock with ``data`` is stale, or None when its run may be alive.

        Raises
        ------
        InputError
            The lock is held by a live run, or by a run on another host.
        """
        record = _holder(data)
        if record is None:
            return "it is not a lock of a planargrasp run (empty or unreadable)"
        if record["host"] != socket.gethostname():
            raise InputError(
                f"the store is in use by another run ({_describe(record)}; {self.path} exists); "
                f"wait for it to finish, or remove {self.path} if that run is gone",
                source=str(self.path.parent),
            )
        pid, start = record["pid"], record.get("start")
        boot = record.get("boot")
        if boot is not None and _boot_id() not in (None, boot):
            return f"its run ({_describe(record)}) was before the last reboot"
        if not _pid_alive(pid):
            return f"its run ({_describe(record)}) is gone"
        now = start_time(pid)
        if start is not None and now is not None and now != start:
            return f"its run ({_describe(record)}) is gone (pid {pid} is now another process)"
        raise InputError(
            f"the store is in use by another run ({_describe(record)}); wait for it to finish "
            "or use another --out",
            source=str(self.path.parent),
        )

    def _break(self, data: bytes) -> None:
        """Remove the stale lock whose content is ``data``, unless another run is doing so."""
        guard = self.path.with_name(_GUARD_NAME)
        try:
            fd = os.open(guard, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            with contextlib.suppress(OSError):
                if time.time() - guard.stat().st_mtime > _GUARD_STALE_SECONDS:
                    guard.unlink()  # left by a run killed while taking over
            return
        try:
            with contextlib.suppress(FileNotFoundError):
                if self.path.read_bytes() == data:  # still the lock found stale
                    self.path.unlink()
        finally:
            os.close(fd)
            guard.unlink(missing_ok=True)

    def acquire(self, *, notice: Notice | None = None) -> None:
        """Take the lock, taking over a stale one (with a notice).

        Parameters
        ----------
        notice : callable, optional
            Called with a sentence when a stale lock is taken over.

        Raises
        ------
        InputError
            Another run holds the lock.
        """
        content = self._record()
        for _ in range(5):  # bounded: each round either takes the lock or removes a stale one
            if self._create(content):
                self._content = content
                return
            try:
                data = self.path.read_bytes()
            except FileNotFoundError:
                continue  # released meanwhile
            why = self._stale(data)
            self._break(data)
            if notice is not None and why is not None:
                notice(f"took over the lock {self.path}: {why}")
                notice = None  # once
            time.sleep(0.01)
        raise InputError(
            f"cannot take the lock {self.path} (other runs keep taking it); try again",
            source=str(self.path.parent),
        )

    def release(self) -> None:
        """Remove the lock if it is still this run's (a no-op when not held)."""
        if self._content is None:
            return
        with contextlib.suppress(FileNotFoundError):
            if self.path.read_bytes() == self._content:
                self.path.unlink()
        self._content = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._content is not None
