"""Safe outputs: a command's outputs change only as a group, and only when it succeeded.

Rules (every subcommand follows them):

* Targets are checked before any work and without touching them (`check_output`): the folder
  must exist and be writable, an existing target must be a regular file (not a folder, device,
  pipe or socket) that is writable and is not one of the command's inputs (compared by
  ``st_dev``/``st_ino``, so through symbolic and hard links; `input_files` lists the inputs
  of a command: images, ``--shapes``, ``--target``, ``--affine-cov``, ...), and the suffix
  must name a format the writer knows (plots: `PLOT_SUFFIXES`).
* One transaction per command (`OutputGroup`): each output is written to a temporary
  ``.planargrasp-<pid>.<start>-<random>.tmp`` beside its target, flushed and fsynced, given
  the target's permission bits (a new file gets ``0o666 & ~umask``). Only when every output
  is complete is the group committed: a journal (``.planargrasp-commit-*.json``, see
  `planargrasp.cli._journal`) is written beside the targets, the temporaries are renamed onto
  them with `os.replace`, the folders fsynced and the journal removed. A symbolic link is
  followed: the file it points to is replaced, the link stays.
* A failure before the commit (an `OSError` while writing, a full disk, an exception, a
  signal) removes every temporary: no target is touched, and the message says so. A run
  killed during the commit (SIGKILL, power loss) leaves its journal: the next run into the
  same place, or ``planargrasp doctor``, finishes it (roll forward). The temporaries of a run
  killed before its commit are removed by the next run (roll back).
* Signals: the CLI (`handle_signals`) turns SIGINT, SIGTERM and SIGHUP into `Terminated`, a
  `KeyboardInterrupt`, so every ``finally`` and ``except KeyboardInterrupt`` unwinds the same
  way for all three. A signal during a commit or a clean-up is held until it is over (the
  commit finishes); after any signal no new commit starts. `outcome` says what was and was
  not replaced, for the message.
* A folder of outputs (``reproduce --out``, `atomic_folder`) is locked while a run writes it
  (``.planargrasp.lock``: pid, start time, host; a stale lock is taken over with a message).
  The run writes into a temporary folder inside it; on success its files replace the folder's
  planargrasp outputs as a whole, in one journaled commit: the files of the earlier run (those
  listed in its ``results.json``) that the new run did not write are removed, so old and new
  results are never mixed. Every target is checked before the first rename (a folder where a
  file goes fails the run with nothing replaced). Other files in the folder are left alone. A
  failed run leaves the folder as it was (and removes it if the run created it).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import signal
import stat
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import BinaryIO

from planargrasp.cli import _journal
from planargrasp.cli._journal import LOCK_NAME, TEMP_PREFIX
from planargrasp.errors import InputError

__all__ = [
    "INTERRUPTED",
    "LOCK_NAME",
    "PLOT_SUFFIXES",
    "TEMP_PREFIX",
    "OutputGroup",
    "Terminated",
    "atomic_folder",
    "atomic_output",
    "check_output",
    "deferred_signals",
    "handle_signals",
    "input_files",
    "outcome",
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


# The files an option names that a command reads: never an output of the same command.
_INPUT_OPTIONS = ("images", "shapes", "target", "affine_cov", "store")


def input_files(args: argparse.Namespace) -> list[str]:
    """Every file ``args`` names as an input (images, ``--shapes``, ``--target``,
    ``--affine-cov``, a store), for the ``inputs`` of `check_output` and `OutputGroup`."""
    found: list[str] = []
    for name in _INPUT_OPTIONS:
        value = getattr(args, name, None)
        values = value if isinstance(value, list | tuple) else [value]
        found += [os.fspath(v) for v in values if v is not None and os.fspath(v)]
    return found


# ---------------------------------------------------------------------------------- signals


class Terminated(KeyboardInterrupt):
    """Raised by the CLI's handler of SIGINT, SIGTERM and SIGHUP (`handle_signals`).

    A subclass of `KeyboardInterrupt`, so code that cleans up after Ctrl-C (``finally``,
    ``except KeyboardInterrupt``: the outputs here, the batch's store and cluster) does the same
    for ``timeout``, systemd, Docker or SLURM stopping the run, or a closed terminal. Code that
    catches it and cannot stop at once should re-raise it when it can; the CLI also refuses to
    commit any output once a signal came (`INTERRUPTED`).

    Attributes
    ----------
    signum : int
        The signal: `signal.SIGINT`, `signal.SIGTERM` or `signal.SIGHUP`.
    exit_status : int
        ``128 + signum``: 130 (SIGINT), 143 (SIGTERM), 129 (SIGHUP), the shells' convention.
    """

    def __init__(self, signum: int = signal.SIGINT) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
INTERRUPTED = threading.Event()
"""Set by the CLI's signal handler: no output is committed after a signal, even one whose
exception a library swallowed (a KeyboardInterrupt raised inside a finalizer is only
printed)."""
_SIGNALS = {"last": signal.SIGINT, "held": None, "depth": 0}


def last_signal() -> int:
    """The last signal the handler saw (SIGINT if none)."""
    return int(_SIGNALS["last"])


def _handler(signum: int, frame) -> None:
    INTERRUPTED.set()
    _SIGNALS["last"] = signum
    if _SIGNALS["depth"]:
        _SIGNALS["held"] = signum  # a commit or clean-up is running: raised when it is done
        return
    raise Terminated(signum)


class deferred_signals:  # noqa: N801 (used as a context manager, like contextlib's)
    """Hold the signals of `handle_signals` while the block runs (a commit, a clean-up).

    A signal that arrives meanwhile is raised as `Terminated` when the outermost block ends,
    unless an exception is already on its way out.
    """

    def __enter__(self) -> None:
        _SIGNALS["depth"] += 1

    def __exit__(self, kind, value, tb) -> None:
        _SIGNALS["depth"] -= 1
        held = _SIGNALS["held"]
        if _SIGNALS["depth"] == 0 and held is not None:
            _SIGNALS["held"] = None
            if kind is None:
                raise Terminated(held)


def handle_signals() -> Callable[[], None]:
    """Install the handler of SIGINT, SIGTERM and SIGHUP (main thread only); returns the undo.

    Also resets what `outcome` reports. Each signal raises `Terminated`, except during a commit
    or clean-up (`deferred_signals`).
    """
    INTERRUPTED.clear()
    _SIGNALS.update(last=signal.SIGINT, held=None, depth=0)
    _LEDGER.clear()
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = {s: signal.signal(s, _handler) for s in HANDLED_SIGNALS}

    def unraisable(info, default=sys.unraisablehook):  # one raised inside a finalizer
        if not issubclass(info.exc_type, KeyboardInterrupt):
            default(info)

    sys.unraisablehook = unraisable

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)
        sys.unraisablehook = sys.__unraisablehook__

    return restore


def _check_not_interrupted() -> None:
    if INTERRUPTED.is_set():
        raise Terminated(last_signal())


# ---------------------------------------------------------------------------------- writing


def _fault(step: str) -> None:
    """A named step of writing or committing (the fault-injection tests patch it)."""


def _write(fd: int, data: memoryview) -> int:
    """The low-level write of every output file (the fault-injection tests patch it)."""
    return os.write(fd, data)


class _OutputFile(io.RawIOBase):
    """The raw file under a temporary output: every write goes through `_write`."""

    def __init__(self, fd: int) -> None:
        self._fd = fd

    def fileno(self) -> int:
        return self._fd

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def write(self, data) -> int:
        _fault("write")
        return _write(self._fd, memoryview(data).cast("B"))

    def seek(self, offset: int, whence: int = 0) -> int:
        return os.lseek(self._fd, offset, whence)

    def tell(self) -> int:
        return os.lseek(self._fd, 0, os.SEEK_CUR)

    def close(self) -> None:
        if not self.closed:
            with contextlib.suppress(OSError):
                os.close(self._fd)
        super().close()


_LEDGER: list = []  # the OutputGroups of this command, for `outcome`


def _names(paths: list[str]) -> str:
    return ", ".join(paths)


class OutputGroup:
    """The outputs of one command, committed together (see the module docstring).

    Parameters
    ----------
    inputs : sequence of paths
        The command's input files (`input_files`): none may be an output.

    Examples
    --------
    >>> with OutputGroup(inputs=images) as outputs:          # doctest: +SKIP
    ...     outputs.add(args.out, option="--out")             # checked before the work
    ...     outputs.add(args.plot, option="--plot", suffixes=PLOT_SUFFIXES)
    ...     result = work()
    ...     with outputs.write("--out") as f:
    ...         save(result, f)
    ...     with outputs.write("--plot") as f:
    ...         draw(result, f)
    ... # committed here: both replaced, or (on any failure or signal) neither
    """

    def __init__(self, *, inputs: Sequence[str | os.PathLike[str]] = ()) -> None:
        self._inputs = list(inputs)
        self._targets: dict[str, dict] = {}
        self.state = "open"  # -> "committed", "aborted" or "partial"
        self.journals: list[Path] = []
        _LEDGER.append(self)

    def add(
        self,
        path: str | os.PathLike[str] | None,
        *,
        option: str | None = None,
        suffixes: Sequence[str] | None = None,
    ) -> None:
        """Check the output ``path`` (`check_output`) and make it part of the group.

        ``None`` or ``""`` (an option not given) is ignored. Before anything is written there,
        an interrupted commit of a killed run is finished and its temporaries removed.
        """
        if path is None or not os.fspath(path):
            return
        target = check_output(path, inputs=self._inputs, suffixes=suffixes, option=option)
        for other in self._targets.values():
            same = (
                _same_file(target, other["target"])
                if target.exists()
                else os.path.abspath(target) == os.path.abspath(other["target"])
            )
            if same:
                raise InputError(
                    f"expected two different files, got {os.fspath(path)} twice",
                    source=_label(path, option),
                )
        _journal.prepare(target.parent)
        self._targets[option or os.fspath(path)] = {
            "shown": os.fspath(path),
            "label": _label(path, option),
            "option": option,
            "suffixes": suffixes,
            "path": path,
            "target": target,
            "tmp": None,
            "replaced": False,
        }

    def __contains__(self, key: str) -> bool:
        return key in self._targets

    @contextlib.contextmanager
    def write(self, key: str) -> Iterator[BinaryIO]:
        """Yield a binary file for the output ``key`` (its option, or its path if none).

        The data goes to a temporary file, flushed and fsynced at the end of the block. If the
        block raises, or writing fails (an `OSError` becomes an `InputError` naming the target),
        the whole group is given up: every temporary is removed, no target is touched.
        """
        t = self._targets[key]
        try:
            mode = stat.S_IMODE(os.stat(t["target"]).st_mode)
        except FileNotFoundError:
            mode = 0o666 & ~_umask()
        try:
            tmp = t["target"].parent / _journal.temp_name(".tmp")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            t["tmp"] = tmp
            with io.BufferedWriter(_OutputFile(fd)) as file:
                yield file
                file.flush()
                _fault("fsync")
                os.fsync(file.fileno())
            os.chmod(tmp, mode)
        except OSError as exc:
            self.abort()
            raise InputError(
                f"cannot write the output ({exc.strerror or exc}); {self.summary()}",
                source=t["label"],
            ) from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Give the group up: remove every temporary (signals held meanwhile)."""
        with deferred_signals():
            for t in self._targets.values():
                if t["tmp"] is not None and not t["replaced"]:
                    with contextlib.suppress(OSError):
                        os.unlink(t["tmp"])
                    t["tmp"] = None
            if self.state == "open":
                self.state = "aborted"

    def commit(self) -> None:
        """Replace every written target, as one journaled sequence of renames.

        Outputs added but never written (``fit --plot`` when no file could be fitted) are
        left as they are. Signals are held until the commit is over.
        """
        if self.state != "open":
            return
        written = [t for t in self._targets.values() if t["tmp"] is not None]
        try:
            _check_not_interrupted()
        except BaseException:
            self.abort()
            raise
        with deferred_signals():
            for t in written:  # the targets may have changed during the work
                try:
                    t["target"] = check_output(
                        t["path"], inputs=self._inputs, suffixes=t["suffixes"], option=t["option"]
                    )
                except InputError as exc:
                    self.abort()
                    raise InputError(f"{exc}; {self.summary()}") from None
            try:
                pairs = [(t["tmp"], t["target"]) for t in written]
                if len(pairs) > 1:
                    _fault("journal")
                    self.journals = _journal.write_journal(pairs)
                for t in written:
                    _fault("rename")
                    os.replace(t["tmp"], t["target"])
                    t["replaced"] = True
                for folder in {str(t["target"].parent) for t in written}:
                    _journal.fsync_folder(Path(folder))
                _fault("renamed")
                for journal in self.journals:
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(journal)
                self.state = "committed"
            except OSError as exc:
                self._failed(exc, written)

    def _failed(self, exc: OSError, written: list[dict]) -> None:
        where = exc.filename or "the outputs"
        if not any(t["replaced"] for t in written) and not self.journals:
            self.abort()
        elif not any(t["replaced"] for t in written):
            with contextlib.suppress(OSError):
                for journal in self.journals:
                    os.unlink(journal)
            self.abort()
        else:
            self.state = "partial"
            folders = " ".join(sorted({str(j.parent) for j in self.journals}))
            raise InputError(
                f"cannot finish replacing the outputs ({exc.strerror or exc} at {where}); "
                f"{self.summary()}; the new files wait beside their targets: run "
                f"'planargrasp doctor {folders}' to finish",
                source=written[0]["label"],
            ) from None
        raise InputError(
            f"cannot replace the output ({exc.strerror or exc} at {where}); {self.summary()}",
            source=written[0]["label"] if written else None,
        ) from None

    def summary(self) -> str:
        """What the group did to its targets, in words (for the messages)."""
        done = [t["shown"] for t in self._targets.values() if t["replaced"]]
        kept = [t["shown"] for t in self._targets.values() if not t["replaced"]]
        if not done:
            return (
                f"nothing was written ({_names(kept)} left as they were)"
                if kept
                else ("nothing was written")
            )
        if not kept:
            return f"the outputs were written: {_names(done)} replaced"
        return f"replaced {_names(done)}; not replaced {_names(kept)}"

    def __enter__(self) -> OutputGroup:
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()


def outcome() -> str:
    """What this command's outputs are now, in words: for the message after a signal."""
    groups = [g for g in _LEDGER if g._targets or getattr(g, "shown", None)]
    if not groups:
        return "nothing was written"
    return "; ".join(g.summary() for g in groups)


@contextlib.contextmanager
def atomic_output(
    path: str | os.PathLike[str],
    *,
    inputs: Sequence[str | os.PathLike[str]] = (),
    suffixes: Sequence[str] | None = None,
    option: str | None = None,
) -> Iterator[BinaryIO]:
    """Yield a binary file that replaces ``path`` when the block succeeds.

    A group (`OutputGroup`) of one output; arguments as in `check_output`. If the block raises,
    or writing fails, the temporary file is removed and the target is untouched.

    Yields
    ------
    file object
        Open for binary writing.
    """
    with OutputGroup(inputs=inputs) as group:
        group.add(path, option=option, suffixes=suffixes)
        with group.write(option or os.fspath(path)) as file:
            yield file


# ---------------------------------------------------------------------------------- folders


def _earlier_outputs(folder: Path) -> set[str]:
    """Names of the files an earlier run listed in its ``results.json``."""
    try:
        files = json.loads((folder / _MANIFEST).read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {f for f in files if isinstance(f, str) and f and Path(f).name == f}


def _fsync_file(path: Path) -> None:
    _fault("fsync")
    with open(path, "rb+") as file:
        os.fsync(file.fileno())


class _FolderRecord:
    """The ledger entry of `atomic_folder`: what `outcome` says of the folder."""

    def __init__(self, shown: str) -> None:
        self.shown, self._targets, self.state = shown, {}, "open"

    def summary(self) -> str:
        if self.state == "committed":
            return f"the outputs were written: the planargrasp outputs in {self.shown} replaced"
        if self.state == "partial":
            return f"the outputs in {self.shown} were partly replaced (run planargrasp doctor)"
        return f"nothing was written ({self.shown} left as it was)"


def _check_folder_targets(tmp: Path, target: Path, names: list[str], label: str) -> None:
    """Refuse the commit before its first rename if a target is not a regular file."""
    for name in names:
        dest = target / name
        if (tmp / name).is_dir():
            raise InputError(f"expected files only, got the folder {name}", source=label)
        if dest.is_symlink() or (dest.exists() and not dest.is_file()):
            raise InputError(
                f"expected {dest} to be a regular file to replace, got "
                f"{'a link' if dest.is_symlink() else 'a folder or special file'}; nothing "
                f"was written ({target} left as it was)",
                source=label,
            )


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike[str], *, option: str | None = "--out") -> Iterator[Path]:
    """Yield a temporary folder whose files replace the planargrasp outputs in ``path``.

    See the module docstring: the folder is locked for the run, an earlier run's outputs are
    replaced as a whole on success (one journaled commit), a failure leaves the folder as it
    was.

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
    record = _FolderRecord(os.fspath(path))
    _LEDGER.append(record)
    created = False
    if not target.exists():
        try:
            target.mkdir()
        except OSError as exc:
            raise _write_error(exc, label) from None
        created = True
    elif not os.access(target, os.W_OK | os.X_OK):
        raise InputError("cannot write into this folder (permission denied)", source=label)
    lock, tmp = None, None
    try:
        lock = _journal.acquire_lock(target, label)
        _journal.prepare(target)
        tmp = target / _journal.temp_name(".d")
        tmp.mkdir()
        yield tmp
        new = sorted(p.name for p in tmp.iterdir())
        stale = sorted(_earlier_outputs(target) - set(new))
        for name in new:
            _fsync_file(tmp / name)
        _check_not_interrupted()
        with deferred_signals():
            _check_folder_targets(tmp, target, new, label)
            remove = [target / n for n in stale if (target / n).is_file()]
            _fault("journal")
            journals = _journal.write_journal(
                [(tmp / n, target / n) for n in new], remove=remove, cleanup=[tmp]
            )
            record.state = "partial"
            for name in new:
                _fault("rename")
                os.replace(tmp / name, target / name)
            for item in remove:
                _fault("remove")
                os.unlink(item)
            _journal.fsync_folder(target)
            _fault("renamed")
            for journal in journals:
                os.unlink(journal)
            record.state = "committed"
    except OSError as exc:
        if record.state == "partial":
            raise InputError(
                f"cannot finish replacing the outputs ({exc.strerror or exc}); they were "
                f"partly replaced: run 'planargrasp doctor {target}' to finish",
                source=label,
            ) from None
        raise _write_error(exc, label) from None
    finally:
        with deferred_signals():
            if tmp is not None and record.state != "partial":
                shutil.rmtree(tmp, ignore_errors=True)
            if lock is not None:
                _journal.release_lock(*lock)
            if created and record.state == "open":
                with contextlib.suppress(OSError):
                    target.rmdir()
            if record.state == "open":
                record.state = "aborted"
