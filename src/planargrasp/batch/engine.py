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
"""

from __future__ import annotations

import logging
import os
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planargrasp._process import THREAD_VARIABLES
from planargrasp.batch.store import BatchStore
from planargrasp.batch.tasks import Task, compute_piece, fit_class, task_list, warm_up
from planargrasp.errors import InputError

__all__ = ["DASK_MISSING", "BatchReport", "require_dask", "run_batch"]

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

    def __init__(self, store: BatchStore, tasks: list[Task], progress: ProgressCallback | None):
        self.store, self.tasks, self.progress = store, tasks, progress
        self.run_id = uuid.uuid4().hex[:12]
        self.entries = {t.key: self._entry(t) for t in tasks}
        self.failures: dict[str, str] = {}
        self.fit_seconds: dict[str, float] = {}
        self.task_seconds = 0.0
        self.computed = 0
        self._last_write = 0.0

    def _entry(self, t: Task) -> dict[str, Any]:
        done = self.store.is_done(t.piece)
        return {
            "index": t.index,
            "class": t.class_name,
            "kind": t.kind,
            "gripper": t.gripper,
            "file": t.piece,
            "status": "done" if done else "missing",
            "error": None,
        }

    def done(self) -> int:
        return sum(e["status"] == "done" for e in self.entries.values())

    def record(self, rec: dict[str, Any]) -> None:
        entry = self.entries[rec["task"]]
        entry.update(
            status="done" if rec["ok"] else "failed",
            error=rec["error"],
            seconds=round(rec["seconds"], 4),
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


def _client(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="30s")
        except OSError as exc:
            raise InputError(
                f"cannot connect to the scheduler ({exc})", source="--scheduler"
            ) from None
        client.wait_for_workers(workers or 1, timeout=120)
        return client, None
    cluster = LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
        env={name: "1" for name in THREAD_VARIABLES},
    )
    return Client(cluster), cluster


def run_batch(
    settings: dict[str, Any],
    store: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: ProgressCallback | None = None,
) -> BatchReport:
    """Compute every task of ``settings`` that is not in ``store`` yet.

    Parameters
    ----------
    settings : dict
        From `batch_settings`.
    store : path
        The store folder (created if missing; resumed if made with the same settings).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``); default a local cluster.
    workers : int, optional
        Local cluster: number of worker processes (default one per core). Existing cluster:
        wait for this many workers before starting.
    progress : callable, optional
        Called as ``progress(done, failed, total)`` after each task; nothing is printed here.

    Returns
    -------
    BatchReport

    Raises
    ------
    ImportError
        Without ``dask.distributed`` (the ``batch`` extra), before anything is written.
    """
    require_dask()  # before the store is made: a run without Dask leaves nothing behind
    start = time.perf_counter()
    path = Path(store).absolute()
    before = set(path.iterdir()) if path.is_dir() else None  # what a new store leaves alone
    new = not (path / "settings.json").exists()
    bstore = BatchStore.create_or_resume(store, settings)
    tasks = task_list(settings["classes"], grippers=settings["gripper"], plan=settings["plan"])
    run = None
    try:
        with bstore.locked():
            run = _Run(bstore, tasks, progress)
            todo = [t for t in tasks if run.entries[t.key]["status"] != "done"]
            n_before = len(tasks) - len(todo)
            run.write_manifest()
            run.report_progress()
            warm, n_workers = 0.0, 0
            if todo:
                warm, n_workers = _compute(run, todo, settings, bstore, scheduler, workers)
            run.write_manifest()
    except BaseException:
        # A new store that got no result (no cluster, interrupted during the warm-up) is
        # removed: the folder is as it was. A store with results stays, to be resumed.
        if new and (run is None or run.computed == 0):
            _remove_new_store(path, before)
        raise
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


def _remove_new_store(path: Path, before: set[Path] | None) -> None:
    """Undo `BatchStore.create_or_resume` of a new store (``before``: the folder's entries then,
    None when the run created the folder)."""
    import shutil

    for entry in list(path.iterdir()) if path.is_dir() else []:
        if before is None or entry not in before:
            shutil.rmtree(entry) if entry.is_dir() else entry.unlink(missing_ok=True)
    if before is None and path.is_dir():
        path.rmdir()


def _compute(
    run: _Run,
    todo: list[Task],
    settings: dict[str, Any],
    store: BatchStore,
    scheduler: str | None,
    workers: int | None,
) -> tuple[float, int]:
    from distributed import as_completed

    client, cluster = _client(scheduler, workers)
    try:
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
        return warm, len(addresses)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
