"""Safe outputs: a file or folder of the user's changes only when the command succeeded.

Rules (every subcommand follows them):

* Targets are checked before any work and without touching them (`check_output`): the folder
  must exist and be writable, an existing target must be a regular file (not a folder, device,
  pipe or socket) that is writable and is not one of the command's inputs, and the suffix must
  name a format the writer knows (plots: `PLOT_SUFFIXES`).
* A file is written to a temporary ``.planargrasp-*.tmp`` beside the target, flushed and
  fsynced, given the target's permission bits (a new file gets ``0o666 & ~umask``, as other
  tools do), then renamed onto the target with `os.replace` (`atomic_output`). A symbolic link
  is followed: the file it points to is replaced, the link stays.
* Any `OSError` while writing (a full disk, a quota, a vanished folder) becomes an `InputError`
  naming the target, and the temporary file is removed: nothing is left behind.
* A folder of outputs (``reproduce --out``, `atomic_folder`) is locked while a run writes it
  (``.planargrasp.lock``, created with ``O_EXCL``; a second run into the same folder is refused,
  a lock left by a dead process is taken over). The run writes into a temporary folder inside it;
  on success its files replace the folder's planargrasp outputs as a whole: the files of the
  earlier run (those listed in its ``results.json``) that the new run did not write are removed,
  so old and new results are never mixed. Other files in the folder are left alone. A failed
  run leaves the folder as it was (and removes it if the run created it).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import BinaryIO

from planargrasp.errors import InputError

__all__ = [
    "LOCK_NAME",
    "PLOT_SUFFIXES",
    "TEMP_PREFIX",
    "atomic_folder",
    "atomic_output",
    "check_output",
]

# The formats matplotlib's Agg, PDF, PS, SVG and PGF backends write (Figure.savefig).
PLOT_SUFFIXES = (
    ".avif",
    ".eps",
    ".gif",
    ".jpeg",
    ".jpg",
    ".pdf",
    ".pgf",
    ".png",
    ".ps",
    ".raw",
    ".rgba",
    ".svg",
    ".svgz",
    ".tif",
    ".tiff",
    ".webp",
)
TEMP_PREFIX = ".planargrasp-"
LOCK_NAME = ".planargrasp.lock"
_MANIFEST = "results.json"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _label(path: str | os.PathLike[str], option: str | None) -> str:
    return f"{option} {os.fspath(path)}" if option else os.fspath(path)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _check_parent(parent: Path, label: str) -> None:
    if not parent.is_dir():
        raise InputError(
            f"expected an existing folder for the output, got {parent} (no such folder)",
            source=label,
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write into the folder {parent} (permission denied)", source=label)


def check_output(
    path: str | os.PathLike[str],
    *,
    inputs: Sequence[str | os.PathLike[str]] = (),
    suffixes: Sequence[str] | None = None,
    option: str | None = None,
) -> Path:
    """Check that ``path`` can be written as an output, without touching it.

    Parameters
    ----------
    path : path
        The output file.
    inputs : sequence of paths
        The command's input files: the output may not be one of them.
    suffixes : sequence of str, optional
        Accepted suffixes (lower case, with the dot), e.g. `PLOT_SUFFIXES`.
    option : str, optional
        The option that named the file (``"--plot"``), for the messages.

    Returns
    -------
    Path
        The file that will be replaced: ``path``, or the file a symbolic link points to.

    Raises
    ------
    InputError
        Naming the option and file, if the output cannot or may not be written there.
    """
    label = _label(path, option)
    target = Path(path)
    if suffixes is not None and target.suffix.lower() not in suffixes:
        got = repr(target.suffix) if target.suffix else "no suffix"
        raise InputError(
            f"expected a file name ending in one of {', '.join(suffixes)}, got {got}",
            source=label,
        )
    if target.is_symlink():
        target = Path(os.path.realpath(target))
    _check_parent(target.parent if str(target.parent) else Path("."), label)
    try:
        info = os.stat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise InputError(f"cannot use this output: {exc.strerror}", source=label) from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError("expected a file name for the output, got a folder", source=label)
    if not stat.S_ISREG(info.st_mode):
        raise InputError(
            "expected a regular file for the output, got a device, pipe or socket "
            "(planargrasp replaces only regular files)",
            source=label,
        )
    if not os.access(target, os.W_OK):
        raise InputError("cannot replace this file (it is read-only)", source=label)
    for item in inputs:
        if _same_file(target, Path(item)):
            raise InputError(
                f"expected an output that is not one of the inputs, got the input {item}",
                source=label,
            )
    return target


def _write_error(exc: OSError, label: str) -> InputError:
    reason = exc.strerror or str(exc)
    return InputError(f"cannot write the output ({reason}); nothing was written", source=label)


INTERRUPTED = threading.Event()
"""Set by the CLI's SIGINT handler: no output is committed after an interrupt, even one that a
library swallowed (a KeyboardInterrupt raised inside a finalizer is only printed)."""


def _check_not_interrupted() -> None:
    if INTERRUPTED.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def atomic_output(
    path: str | os.PathLike[str],
    *,
    inputs: Sequence[str | os.PathLike[str]] = (),
    suffixes: Sequence[str] | None = None,
    option: str | None = None,
) -> Iterator[BinaryIO]:
    """Yield a binary file that replaces ``path`` when the block succeeds.

    The file is a temporary one beside the target (see the module docstring); if the block
    raises, or writing fails, it is removed and the target is untouched. Arguments as in
    `check_output`.

    Yields
    ------
    file object
        Open for binary writing.
    """
    label = _label(path, option)
    target = check_output(path, inputs=inputs, suffixes=suffixes, option=option)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    done = False
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=".tmp", dir=target.parent)
        with os.fdopen(fd, "wb") as file:
            yield file
            file.flush()
            os.fsync(file.fileno())
        os.chmod(tmp, mode)
        _check_not_interrupted()
        os.replace(tmp, target)
        done = True
    except OSError as exc:
        raise _write_error(exc, label) from None
    finally:
        if not done and tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True


def _lock(folder: Path, label: str) -> Path:
    """Create ``folder / LOCK_NAME`` exclusively; refuse if a live process holds it."""
    lock = folder / LOCK_NAME
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if pid > 0 and not _pid_alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    lock.unlink()  # left by a run that died
                continue
            raise InputError(
                f"another planargrasp run (pid {pid or 'unknown'}) is writing into this folder "
                f"({lock} exists); wait for it to finish or choose another folder",
                source=label,
            ) from None
        with os.fdopen(fd, "w") as file:
            file.write(f"{os.getpid()}\n")
        return lock
    raise InputError(f"cannot lock the folder ({lock})", source=label)


def _earlier_outputs(folder: Path) -> set[str]:
    """Names of the files an earlier run listed in its ``results.json``."""
    try:
        files = json.loads((folder / _MANIFEST).read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {f for f in files if isinstance(f, str) and f and Path(f).name == f}


def _fsync_file(path: Path) -> None:
    with open(path, "rb+") as file:
        os.fsync(file.fileno())


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike[str], *, option: str | None = "--out") -> Iterator[Path]:
    """Yield a temporary folder whose files replace the planargrasp outputs in ``path``.

    See the module docstring: the folder is locked for the run, an earlier run's outputs are
    replaced as a whole on success, a failure leaves the folder as it was.

    Yields
    ------
    Path
        An empty temporary folder inside ``path``.
    """
    label = _label(path, option)
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise InputError("expected a folder for the output, got a file", source=label)
    _check_parent(target.parent if str(target.parent) else Path("."), label)
    created = False
    if not target.exists():
        try:
            target.mkdir()
        except OSError as exc:
            raise _write_error(exc, label) from None
        created = True
    elif not os.access(target, os.W_OK | os.X_OK):
        raise InputError("cannot write into this folder (permission denied)", source=label)
    lock, tmp, done = None, None, False
    try:
        lock = _lock(target, label)
        tmp = Path(tempfile.mkdtemp(prefix=TEMP_PREFIX, dir=target))
        yield tmp
        new = sorted(p.name for p in tmp.iterdir())
        stale = _earlier_outputs(target) - set(new)
        for name in new:
            _fsync_file(tmp / name)
        _check_not_interrupted()
        for name in new:
            os.replace(tmp / name, target / name)
        for name in stale:
            if (target / name).is_file():
                os.unlink(target / name)
        done = True
    except OSError as exc:
        raise _write_error(exc, label) from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if lock is not None:
            with contextlib.suppress(OSError):
                lock.unlink()
        if created and not done:
            with contextlib.suppress(OSError):
                target.rmdir()
