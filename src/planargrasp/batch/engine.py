"""Run the missing tasks of a batch store on a Dask cluster.

`run_batch` opens (or creates) the store, lists the run's tasks, skips those whose piece is
already in the store, and computes the rest on ``dask.distributed``: a `LocalCluster` by
default (processes, one per core, one thread each, BLAS/OpenMP/Numba limited to one thread),
or an existing cluster at ``scheduler`` (``tcp://host:port``; its workers must see the data
folder and the store at the same paths, e.g. a shared file system, and should be started with
``--nthreads 1`` and ``NUMBA_NUM_THREADS=1``). Before any task, every worker runs `warm_up`
once, so the Numba kernels are compiled (or loaded from their cache) once per worker and not
inside the first tasks. Each class is fitted once (a Dask task whose result feeds that class's
pieces); workers write the pieces themselves, atomically; the client keeps the manifest and the
log. Results do not depend on scheduling: every task has its own seed (`task_seed`).

Before anything else a run takes the store's lock (`planargrasp.batch.lock.StoreLock`), and
only then decides whether the store is new: a second run into the same store is refused. It then
checks every piece already stored (`BatchStore.verify_piece`: recorded checksum, or form): a
damaged piece is removed and computed again, with a notice.

An existing scheduler's address is checked before any connection (`scheduler_address`), and
the scheduler is probed within ``connect_timeout`` seconds: a closed port fails at once, a
port that answers but is not a Dask scheduler (a web server, say) within the timeout, each
with a message saying so. The timeout shapes no result and is stored nowhere.

An interrupted run (KeyboardInterrupt, which covers the CLI's SIGTERM and SIGHUP, see
`planargrasp.cli.batch`) closes the cluster quietly (Dask's own log messages of the shutdown
are silenced, and further signals wait until the cleanup is done), removes a new store that got
no result, releases the lock and re-raises. The local cluster's workers ignore the terminal's
SIGINT and SIGHUP (`planargrasp.batch._worker_setup`), so a Ctrl-C prints no traceback of
theirs.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planargrasp._process import THREAD_VARIABLES
from planargrasp.batch.lock import LOCK_NAME, StoreLock
from planargrasp.batch.store import BatchStore, file_sha256
from planargrasp.batch.tasks import Task, compute_piece, fit_class, task_list, warm_up
from planargrasp.errors import InputError

__all__ = [
    "CONNECT_TIMEOUT",
    "DASK_MISSING",
    "SCHEDULER_SCHEMES",
    "BatchReport",
    "require_dask",
    "run_batch",
    "scheduler_address",
]

CONNECT_TIMEOUT = 10.0
"""Seconds a run waits for an existing scheduler to answer (``--connect-timeout``)."""

WORKERS_TIMEOUT = 120.0
"""Seconds a run waits for the workers it asks of an existing scheduler."""

SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
"""The Dask comm schemes an address may name (``SCHEME://HOST:PORT``)."""

Notice = Callable[[str], None]

DASK_MISSING = "needs Dask, which is not installed: pip install 'planargrasp[batch]'"
"""What a run without ``dask.distributed`` says (Dask is the ``batch`` extra)."""

ProgressCallback = Callable[[int, int, int], None]


@dataclass(frozen=True)
class BatchReport:
    """What a run did.

    Attributes
    ----------
    store : Path
    n_tasks : int
        Tasks of the run.
    n_before : int
        Tasks whose piece was already in the store (not computed again).
    n_computed : int
        Tasks computed and written by this run.
    failures : dict
        Task key -> error, for the tasks that failed.
    failed_classes : dict
        Class -> first error, for the classes with a failed task.
    seconds : float
        Wall time of the run.
    warm_up_seconds : float
        Wall time of the workers' warm-up.
    task_seconds : float
        Time the workers spent on this run's tasks (fits counted once per class).
    n_workers : int
    """

    store: Path
    n_tasks: int
    n_before: int
    n_computed: int
    failures: dict[str, str] = field(default_factory=dict)
    failed_classes: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0
    warm_up_seconds: float = 0.0
    task_seconds: float = 0.0
    n_workers: int = 0

    @property
    def exit_status(self) -> int:
        """0 when every task is done, 1 when some failed."""
        return 1 if self.failures else 0


class _Run:
    """The client side of a run: manifest, log and progress."""

    def __init__(
        self,
        store: BatchStore,
        tasks: list[Task],
        progress: ProgressCallback | None,
        notice: Notice | None = None,
    ):
        self.store, self.tasks, self.progress, self.notice = store, tasks, progress, notice
        self.run_id = uuid.uuid4().hex[:12]
        self._settings = store.settings
        self._sums = store.checksums()
        self.entries = {t.key: self._entry(t) for t in tasks}
        self.failures: dict[str, str] = {}
        self.fit_seconds: dict[str, float] = {}
        self.task_seconds = 0.0
        self.computed = 0
        self._last_write = 0.0

    def _check(self, t: Task) -> str | None:
        """The stored piece's checksum when it is good; a damaged one is removed (notice)."""
        expected = self._sums.get(t.piece)
        file = self.store.piece(t.piece)
        if expected is not None and file.is_file() and file_sha256(file) == expected:
            return expected  # recorded when written and unchanged: a good piece
        sha, problem = self.store.verify_piece(t.piece, expected=expected, settings=self._settings)
        if problem is None:
            return sha
        if sha is not None:  # a damaged piece: computed again
            if self.notice is not None:
                self.notice(f"{self.store.piece(t.piece)}: {problem}; computing it again")
            self.store.piece(t.piece).unlink(missing_ok=True)
        return None

    def _entry(self, t: Task) -> dict[str, Any]:
        sha = self._check(t)
        done = sha is not None
        return {
            "index": t.index,
            "class": t.class_name,
            "kind": t.kind,
            "gripper": t.gripper,
            "file": t.piece,
            "status": "done" if done else "missing",
            "error": None,
            "sha256": sha,
        }

    def done(self) -> int:
        return sum(e["status"] == "done" for e in self.entries.values())

    def record(self, rec: dict[str, Any]) -> None:
        entry = self.entries[rec["task"]]
        entry.update(
            status="done" if rec["ok"] else "failed",
            error=rec["error"],
            seconds=round(rec["seconds"], 4),
            sha256=rec.get("sha256"),
        )
        if rec["ok"]:
            self.computed += 1
        else:
            self.failures[rec["task"]] = rec["error"]
        self.task_seconds += rec["seconds"]
        self.fit_seconds[rec["class_name"]] = rec.get("fit_seconds", 0.0)
        self.store.append_log(
            {
                "run": self.run_id,
                "task": rec["task"],
                "file": entry["file"],
                "sha256": rec.get("sha256"),
                "ok": rec["ok"],
                "seconds": round(rec["seconds"], 4),
                "time": time.time(),
            }
        )
        self.report_progress()
        if time.monotonic() - self._last_write > 1.0:
            self.write_manifest()

    def report_progress(self) -> None:
        if self.progress is not None:
            self.progress(self.done(), len(self.failures), len(self.tasks))

    def write_manifest(self) -> None:
        self._last_write = time.monotonic()
        failed = {}
        for key, error in self.failures.items():
            failed.setdefault(self.entries[key]["class"], error)
        self.store.write_manifest(
            {"run": self.run_id, "tasks": self.entries, "failed_classes": failed}
        )


def require_dask() -> None:
    """Check that ``dask.distributed`` can be imported (the ``batch`` extra).

    Raises
    ------
    ImportError
        Without it, with `DASK_MISSING` (the ``pip install`` line).
    """
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise ImportError(f"planargrasp.batch {DASK_MISSING} ({exc})") from None


def _bad_address(text: str, why: str) -> InputError:
    return InputError(
        f"expected a Dask scheduler address SCHEME://HOST:PORT (SCHEME one of "
        f"{', '.join(SCHEDULER_SCHEMES)}; e.g. tcp://127.0.0.1:8786), got {text!r}: {why}",
        source="--scheduler",
    )


def _address_parts(text: str) -> tuple[str, str, int]:
    scheme, sep, rest = text.strip().partition("://")
    if not sep:
        if "/" in text:
            raise _bad_address(text, "no scheme")
        scheme, rest = "tcp", text.strip()  # HOST:PORT is tcp, as Dask reads it
    scheme = scheme.lower()
    if scheme not in SCHEDULER_SCHEMES:
        raise _bad_address(text, f"unknown scheme {scheme!r}")
    rest = rest.rstrip("/")
    if rest.startswith("["):  # [IPv6]:PORT
        host, sep, port = rest[1:].partition("]")
        if not sep or not port.startswith(":"):
            raise _bad_address(text, "no port after the IPv6 host")
        port = port[1:]
    else:
        host, sep, port = rest.rpartition(":")
        if not sep:
            raise _bad_address(text, "no port" if rest else "no host and no port")
    if not host or any(c.isspace() or c in "/?#@[]" for c in host):
        raise _bad_address(text, "no host" if not host else f"bad host {host!r}")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise _bad_address(text, f"expected a port 1..65535, got {port!r}")
    return scheme, host, int(port)


def scheduler_address(text: str) -> str:
    """A Dask scheduler address, checked and normalised (before any connection).

    Parameters
    ----------
    text : str
        ``SCHEME://HOST:PORT`` with a scheme of `SCHEDULER_SCHEMES`, or ``HOST:PORT`` (tcp, as
        Dask reads it); an IPv6 host in brackets.

    Returns
    -------
    str
        ``scheme://host:port``.

    Raises
    ------
    InputError
        Naming ``--scheduler``: an unknown scheme, no host, no port or a port outside
        1..65535.

    Examples
    --------
    >>> scheduler_address("127.0.0.1:8786")
    'tcp://127.0.0.1:8786'
    """
    scheme, host, port = _address_parts(text)
    shown = f"[{host}]" if ":" in host else host
    return f"{scheme}://{shown}:{port}"


def _cannot(address: str, why: str) -> InputError:
    return InputError(f"cannot use the scheduler at {address}: {why}", source="--scheduler")


async def _identity(address: str, timeout: float) -> Any:
    from distributed.comm import connect
    from distributed.security import Security

    args = Security().get_connection_args("client")
    comm = await connect(address, timeout=timeout, **args)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _probe(address: str, timeout: float) -> None:
    """Check within ``timeout`` s that a Dask scheduler answers at ``address``.

    Raises
    ------
    InputError
        Nothing listens there (at once), no answer, or an answer that is not a Dask
        scheduler's.
    """
    import asyncio

    scheme, host, port = _address_parts(address)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except ConnectionRefusedError:
        raise _cannot(address, f"connection refused (nothing listens on port {port})") from None
    except socket.gaierror as exc:
        raise _cannot(address, f"unknown host {host!r} ({exc.strerror or exc})") from None
    except TimeoutError:
        raise _cannot(
            address, f"no answer within {timeout:g} s (--connect-timeout to wait longer)"
        ) from None
    except OSError as exc:
        raise _cannot(address, exc.strerror or str(exc)) from None
    if scheme == "ucx":  # no plain handshake to try without UCX itself
        return
    loop = asyncio.new_event_loop()
    try:
        reply = loop.run_until_complete(asyncio.wait_for(_identity(address, timeout), timeout))
    except TimeoutError:
        raise _cannot(
            address,
            f"it accepts connections but gave no Dask reply within {timeout:g} s: not a Dask "
            "scheduler? (--connect-timeout to wait longer)",
        ) from None
    except Exception as exc:  # noqa: BLE001 - a closed stream, garbage: not a scheduler
        raise _cannot(
            address, f"it is not a Dask scheduler ({type(exc).__name__}: {str(exc)[:160]})"
        ) from None
    finally:
        loop.close()
    kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
    if kind != "Scheduler":
        raise _cannot(address, f"it is not a Dask scheduler (it says it is a {kind})")


def _client(scheduler: str | None, workers: int | None, timeout: float) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        _probe(scheduler, timeout)
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except OSError as exc:
            raise _cannot(scheduler, str(exc)) from None
        try:
            client.wait_for_workers(workers or 1, timeout=WORKERS_TIMEOUT)
        except TimeoutError:
            have = len(client.scheduler_info().get("workers", {}))
            client.close()
            raise _cannot(
                scheduler,
                f"it has {have} workers after {WORKERS_TIMEOUT:g} s, expected {workers or 1} "
                "(start workers, or a lower --workers)",
            ) from None
        except BaseException:
            client.close()
            raise
        return client, None
    cluster = LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: no clash with another cluster (None is 8787)
        silence_logs=logging.CRITICAL,  # a task's errors come back in its record; the
        # workers' own log (a heartbeat failing as an interrupted run closes) is noise
        env={name: "1" for name in THREAD_VARIABLES},
        preload=["planargrasp.batch._worker_setup"],
    )
    return Client(cluster), cluster


@contextlib.contextmanager
def _signals_wait() -> Iterator[None]:
    """While cleaning up after an interruption: SIGINT, SIGTERM, SIGHUP do not interrupt the
    cleanup (the run is ending already)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        with contextlib.suppress(ValueError, OSError):
            previous[signum] = signal.signal(signum, lambda *_: None)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


class _HeldSignals:
    """Signals while the cluster starts (a cluster half made by an interrupted constructor
    could not be closed): SIGTERM and SIGHUP are held, and `deliver` then runs the handlers
    that were in place for them. SIGINT is ignored meanwhile: a starting worker process
    inherits that (a held or caught signal it does not), so a terminal's Ctrl-C that reaches
    the whole process group prints no worker traceback; a Ctrl-C during the start (a few
    seconds) is dropped, the next one ends the run."""

    def __init__(self) -> None:
        self.previous: dict[int, Any] = {}
        self.caught: list[int] = []

    def __enter__(self) -> _HeldSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                how = signal.SIG_IGN if signum == signal.SIGINT else self._note
                with contextlib.suppress(ValueError, OSError):
                    self.previous[signum] = signal.signal(signum, how)
        return self

    def _note(self, signum: int, frame: Any) -> None:
        self.caught.append(signum)

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)

    def deliver(self) -> None:
        """Act on the first signal held, as its handler would have (raise, as a rule)."""
        for signum in self.caught[:1]:
            handler = self.previous.get(signum)
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(signum)
        self.caught.clear()


def _close(client: Any, cluster: Any, *, quiet: bool) -> None:
    """Close the client and the local cluster; ``quiet`` (an interrupted run): no Dask log
    message, no error, no signal stops it."""
    if not quiet:
        client.close()
        if cluster is not None:
            cluster.close()
        return
    loggers = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    with _signals_wait():
        for lg in loggers:
            lg.setLevel(logging.CRITICAL + 1)
        try:
            for close in (client.close, getattr(cluster, "close", None)):
                if close is not None:
                    with contextlib.suppress(BaseException):
                        close()
        finally:
            for lg, level in zip(loggers, levels, strict=True):
                lg.setLevel(level)


def run_batch(
    settings: dict[str, Any],
    store: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: ProgressCallback | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
    notice: Notice | None = None,
) -> BatchReport:
    """Compute every task of ``settings`` that is not in ``store`` yet.

    Parameters
    ----------
    settings : dict
        From `batch_settings`.
    store : path
        The store folder (created if missing; resumed if made with the same settings).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``, see `scheduler_address`);
        default a local cluster.
    workers : int, optional
        Local cluster: number of worker processes (default one per core). Existing cluster:
        wait for this many workers before starting.
    progress : callable, optional
        Called as ``progress(done, failed, total)`` after each task; nothing is printed here.
    connect_timeout : float
        Seconds to wait for an existing scheduler to answer (not stored: it shapes no result).
    notice : callable, optional
        Called with a sentence for what the user should know: a stale lock taken over, a
        damaged piece computed again.

    Returns
    -------
    BatchReport

    Raises
    ------
    ImportError
        Without ``dask.distributed`` (the ``batch`` extra), before anything is written.
    InputError
        A bad scheduler address or timeout (before anything is written), a scheduler that
        cannot be used, a store in use by another run (the store is left alone), a store of
        other settings or with damaged files.
    """
    require_dask()  # before the store is made: a run without Dask leaves nothing behind
    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
    if not (isinstance(connect_timeout, int | float) and math.isfinite(connect_timeout)):
        raise InputError(
            f"expected a finite number of seconds, got {connect_timeout!r}",
            source="--connect-timeout",
        )
    if connect_timeout <= 0:
        raise InputError(
            f"expected a number of seconds > 0, got {connect_timeout!r}", source="--connect-timeout"
        )
    start = time.perf_counter()
    path = BatchStore.check_folder(store)
    try:
        path.mkdir()
        created = True
    except FileExistsError:
        created = False
    lock = StoreLock(path)
    try:
        lock.acquire(notice=notice)  # before the new-or-resumed decision
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                path.rmdir()  # empty unless the other run put its lock there
        raise
    run = None
    new = False
    before: set[Path] = set()
    removed = False
    try:
        before = {p for p in path.iterdir() if not p.name.startswith(LOCK_NAME)}
        new = not (path / "settings.json").exists()
        bstore = BatchStore.create_or_resume(path, settings)
        bstore.sweep()
        tasks = task_list(settings["classes"], grippers=settings["gripper"], plan=settings["plan"])
        run = _Run(bstore, tasks, progress, notice)
        todo = [t for t in tasks if run.entries[t.key]["status"] != "done"]
        n_before = len(tasks) - len(todo)
        run.write_manifest()
        run.report_progress()
        warm, n_workers = 0.0, 0
        if todo:
            warm, n_workers = _compute(
                run, todo, settings, bstore, scheduler, workers, connect_timeout
            )
        run.write_manifest()
    except BaseException:
        # A new store that got no result (no cluster, interrupted during the warm-up) is
        # removed: the folder is as it was. A store with results stays, to be resumed.
        if new and (run is None or run.computed == 0):
            with _signals_wait():
                _remove_new_store(path, before)
            removed = True
        raise
    finally:
        lock.release()
        if removed and created:
            with contextlib.suppress(OSError):
                path.rmdir()
    failed: dict[str, str] = {}
    for key, error in run.failures.items():
        failed.setdefault(run.entries[key]["class"], error)
    return BatchReport(
        store=bstore.path,
        n_tasks=len(tasks),
        n_before=n_before,
        n_computed=run.computed,
        failures=dict(run.failures),
        failed_classes=failed,
        seconds=time.perf_counter() - start,
        warm_up_seconds=warm,
        task_seconds=run.task_seconds + sum(run.fit_seconds.values()),
        n_workers=n_workers,
    )


def _remove_new_store(path: Path, before: set[Path]) -> None:
    """Undo `BatchStore.create_or_resume` of a new store (``before``: the folder's entries
    then); the lock stays until the run releases it, so no other run starts meanwhile."""
    import shutil

    for entry in list(path.iterdir()) if path.is_dir() else []:
        if entry not in before and not entry.name.startswith(LOCK_NAME):
            shutil.rmtree(entry) if entry.is_dir() else entry.unlink(missing_ok=True)


def _compute(
    run: _Run,
    todo: list[Task],
    settings: dict[str, Any],
    store: BatchStore,
    scheduler: str | None,
    workers: int | None,
    connect_timeout: float,
) -> tuple[float, int]:
    from distributed import as_completed

    with _HeldSignals() as held:
        client, cluster = _client(scheduler, workers, connect_timeout)
    try:
        held.deliver()
        addresses = list(client.scheduler_info()["workers"])
        t0 = time.perf_counter()
        client.gather(
            [
                client.submit(warm_up, pure=False, workers=[a], allow_other_workers=False)
                for a in addresses
            ]
        )
        warm = time.perf_counter() - t0
        # Class by class (a fit, then its pieces): Dask runs earlier submissions first, so
        # pieces are finished (and kept by a killed run) as early as possible.
        fits: dict[str, Any] = {}
        futures = {}
        for t in todo:
            if t.class_name not in fits:
                fits[t.class_name] = client.submit(
                    fit_class,
                    settings["data"],
                    t.class_name,
                    settings["fit"],
                    key=f"fit-{t.class_name}-{run.run_id}",
                )
            piece = client.submit(
                compute_piece,
                fits[t.class_name],
                t,
                settings,
                str(store.path),
                key=f"{t.key}-{run.run_id}",
            )
            futures[piece] = t
        del fits  # each fit is released once its class's pieces are done
        for future in as_completed(futures):
            task = futures[future]
            try:
                rec = future.result()
            except Exception as exc:  # a worker died, or the cluster went away
                rec = {
                    "task": task.key,
                    "index": task.index,
                    "class_name": task.class_name,
                    "ok": False,
                    "error": f"{type(exc).__name__}: {exc}",
                    "seconds": 0.0,
                }
            run.record(rec)
            future.release()
    except BaseException:  # interrupted, or the cluster failed: no Dask noise on the way out
        _close(client, cluster, quiet=True)
        raise
    _close(client, cluster, quiet=False)
    return warm, len(addresses)
