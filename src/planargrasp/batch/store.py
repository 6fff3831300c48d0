"""The batch store: a folder of NetCDF pieces, one per task, with settings, manifest and log.

Layout of a store ``STORE/``::

    settings.json      every setting that shapes the results (written once, checked on resume)
    manifest.json      one entry per task: status (done, failed, missing), file, error, seconds,
                       and the piece's ``sha256``
    log.jsonl          one line per task computed, with the run it was computed in and the
                       piece's ``sha256``
    .lock              the running run's lock (`planargrasp.batch.lock`)
    maps/CLASS--GRIPPER.nc    probability maps of one class for one gripper
    plans/CLASS--GRIPPER.nc   the planner's top plans (``--plan``)

Why a folder of NetCDF files and not one Zarr store: every task writes exactly one file, so a
piece is made atomic by writing a temporary file in the same folder, flushing and fsyncing it,
and `os.replace`-ing it onto its name: a file with a final name is complete, and the presence of
that file is the task's completion marker. Pieces need no coordination between workers (Zarr
would need region writes into shared arrays, and a killed writer can leave chunks of a region
half updated), each piece is a self-describing NetCDF-4 file that `xarray.open_dataset` (or any
NetCDF tool) reads alone, and h5netcdf is already a dependency. `BatchStore.maps` stacks the
pieces into one labelled dataset with dims ``(class, center, theta1[, theta2])``.

Maps are stored as float32 ``probability`` (the grid estimator is exact over a finite class, so
``lower = upper = probability`` and ``std_error = 0``; they are not repeated) and, with the
``error_estimate`` setting, the per-center ``discretization_error``; all settings are
attributes of each piece.

Every file of a store is checked when it is read. ``settings.json`` and ``manifest.json`` must
be JSON objects of the expected form (at most `MAX_JSON_BYTES`), else an `InputError` names the
file. Each piece's SHA-256 is computed by the worker that wrote it and recorded in the log and
the manifest; a piece is done only when it opens, has the variables and dims of its kind for the
store's settings (`piece_problem`), and matches its recorded checksum. A piece that fails these
checks (`BatchStore.verify_piece`) is recomputed by the next run and named by ``atlas``. A piece
with no recorded checksum (written by a run killed before the client heard of it, or by an
older version) is accepted when it opens and has the right form; its checksum is recorded then.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from planargrasp.batch.lock import LOCK_NAME, StoreLock
from planargrasp.errors import InputError

__all__ = [
    "MAX_JSON_BYTES",
    "SCHEMA_VERSION",
    "BatchStore",
    "atomic_write_bytes",
    "atomic_write_dataset",
    "file_sha256",
    "piece_problem",
    "settings_hash",
]

SCHEMA_VERSION = 1
MAX_JSON_BYTES = 64 << 20
"""The largest ``settings.json`` or ``manifest.json`` read (a store of 10^5 tasks is ~30 MB)."""
_TMP = ".tmp-"


def settings_hash(settings: dict[str, Any]) -> str:
    """A short stable hash of the settings (canonical JSON), stamped on every piece.

    Parameters
    ----------
    settings : dict
        JSON-ready settings (`planargrasp.batch.settings.batch_settings`).

    Returns
    -------
    str
        The first 16 hex digits of the SHA-256 of the sorted, compact JSON.
    """
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _fsync_folder(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def _atomic_path(path: Path) -> Iterator[Path]:
    """A temporary file beside ``path``; fsynced and renamed onto ``path`` on success."""
    fd, tmp = tempfile.mkstemp(prefix=f"{_TMP}{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
        _fsync_folder(path.parent)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, `os.replace`).

    Parameters
    ----------
    path : path
        Destination file; its folder must exist.
    data : bytes

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    with _atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def atomic_write_dataset(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write ``ds`` as NetCDF-4 (h5netcdf, zlib level 1 with shuffle) to ``path`` atomically.

    Boolean attributes are stored as int (NetCDF has no bool); ``ds`` itself is not changed.

    Parameters
    ----------
    ds : xarray.Dataset
    path : path
        Destination file; its folder must exist.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    ds = ds.copy()
    ds.attrs = {k: int(v) if isinstance(v, bool) else v for k, v in ds.attrs.items()}  # NetCDF
    encoding = {
        name: {"zlib": True, "complevel": 1, "shuffle": True}
        for name in ds.data_vars
        if ds[name].ndim >= 1
    }
    with _atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
    return path


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a file's bytes, as hex.

    Parameters
    ----------
    path : path

    Returns
    -------
    str
        64 hex digits.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _json_bytes(value: Any) -> bytes:
    return (json.dumps(value, indent=2, allow_nan=False) + "\n").encode()


def _damaged(file: Path, what: str) -> InputError:
    return InputError(f"damaged store file: expected {what}", source=str(file))


def _read_json(file: Path) -> dict[str, Any]:
    """A store's JSON file as a dict (`InputError` naming the file when it is not one)."""
    try:
        size = file.stat().st_size
        if size > MAX_JSON_BYTES:
            raise _damaged(file, f"at most {MAX_JSON_BYTES >> 20} MiB of JSON, got {size} bytes")
        value = json.loads(file.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        if isinstance(exc, InputError):
            raise
        reason = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise _damaged(file, f"a JSON object, got unreadable JSON ({reason})") from None
    if not isinstance(value, dict):
        raise _damaged(file, f"a JSON object, got a JSON {type(value).__name__}")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _str_list(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, str) for v in value)


_SETTINGS_CHECKS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "data": ("a folder name", lambda v: isinstance(v, str) and bool(v)),
    "classes": ("a list of class names", _str_list),
    "center": (
        "a list of numbers",
        lambda v: isinstance(v, list) and bool(v) and all(_is_number(c) for c in v),
    ),
    "gripper": (
        "a list of independent, parallel",
        lambda v: _str_list(v) and set(v) <= {"independent", "parallel"},
    ),
    "plan": ("true or false", lambda v: isinstance(v, bool)),
    "top": ("a positive integer", lambda v: isinstance(v, int) and not isinstance(v, bool)),
    "shape_model": ("a name", lambda v: isinstance(v, str)),
    "mu": ("a number", _is_number),
    "variance": ("a number", _is_number),
    "resolution": (
        "a positive integer",
        lambda v: isinstance(v, int) and not isinstance(v, bool) and v > 0,
    ),
    "seed": ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool)),
    "fit": ("an object", lambda v: isinstance(v, dict)),
}


def _settings_of(file: Path) -> dict[str, Any]:
    """The settings in ``settings.json``, checked (`InputError` naming the file)."""
    document = _read_json(file)
    settings = document.get("settings")
    if not isinstance(settings, dict):
        raise _damaged(file, "an object with the run's 'settings'")
    for key, (what, ok) in _SETTINGS_CHECKS.items():
        if key not in settings or not ok(settings[key]):
            got = repr(settings.get(key, "nothing"))[:80]
            raise _damaged(file, f"settings '{key}' to be {what}, got {got}")
    return settings


def _manifest_of(file: Path) -> dict[str, Any]:
    """``manifest.json``, checked (`InputError` naming the file)."""
    document = _read_json(file)
    tasks = document.get("tasks", {})
    if not isinstance(tasks, dict):
        raise _damaged(file, "'tasks' to be an object of task entries")
    for key, entry in tasks.items():
        ok = (
            isinstance(entry, dict)
            and isinstance(entry.get("class"), str)
            and isinstance(entry.get("error"), str | None)
            and isinstance(entry.get("sha256"), str | None)
        )
        if not ok:
            raise _damaged(file, f"task {key[:80]!r} to have a 'class', an 'error' and a 'sha256'")
    failed = document.get("failed_classes", {})
    if not isinstance(failed, dict):
        raise _damaged(file, "'failed_classes' to be an object")
    return document


def _kind_of(relative: str) -> tuple[str, str]:
    """``(folder, gripper)`` of a piece's relative path ``maps/CLASS--GRIPPER.nc``."""
    folder, _, name = relative.partition("/")
    return folder, name[: -len(".nc")].rpartition("--")[2]


def piece_problem(ds: xr.Dataset, relative: str, settings: dict[str, Any]) -> str | None:
    """What is wrong with a piece's form for the store's settings, or None.

    Parameters
    ----------
    ds : xarray.Dataset
        The piece, opened.
    relative : str
        Its path in the store (``maps/CLASS--GRIPPER.nc`` or ``plans/CLASS--GRIPPER.nc``),
        which says its kind and gripper.
    settings : dict
        The store's settings.

    Returns
    -------
    str or None
        E.g. ``"expected a variable 'probability' with dims (center, theta1), got dims (c,
        theta1)"``.
    """
    folder, gripper = _kind_of(relative)
    if folder == "maps":
        angles = ("theta1", "theta2") if gripper == "independent" else ("theta1",)
        need = {"probability": ("center", *angles), "typical_coef": ("ctrl", "xy")}
        sizes = {"center": len(settings["center"])}
        sizes.update({a: settings["resolution"] for a in angles})
        coords = ("center", "center_x", "center_y", *angles)
        attrs = ("n_shapes", "typical_period")
    else:
        need = {n: ("rank",) for n in ("center_x", "center_y", "theta1", "theta2")}
        need["probability"] = ("rank",)
        sizes, coords, attrs = {}, (), ()
    for name, dims in need.items():
        if name not in ds.variables:
            return f"expected a variable '{name}', got none"
        got = tuple(ds[name].dims)
        if got != dims:
            return (
                f"expected the variable '{name}' with dims ({', '.join(dims)}), got dims "
                f"({', '.join(map(str, got))})"
            )
        if not np.issubdtype(ds[name].dtype, np.number):
            return f"expected numbers in '{name}', got {ds[name].dtype}"
    for dim, size in sizes.items():
        if ds.sizes.get(dim) != size:
            return f"expected {size} values along '{dim}', got {ds.sizes.get(dim)}"
    for name in coords:
        if name not in ds.coords:
            return f"expected a coordinate '{name}', got none"
    for name in attrs:
        if name not in ds.attrs:
            return f"expected an attribute '{name}', got none"
    stamp = ds.attrs.get("batch_settings_hash")
    if stamp is not None and stamp != settings_hash(settings):
        return "expected a piece of this store's settings, got one of other settings"
    return None


def _differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    keys = sorted(set(old) | set(new))
    return [
        f"{k}: {old.get(k)!r} in the store, {new.get(k)!r} now"
        for k in keys
        if old.get(k) != new.get(k)
    ]


@dataclass(frozen=True)
class BatchStore:
    """A batch store folder (see the module docstring for its layout).

    Attributes
    ----------
    path : Path
        The store's folder.
    """

    path: Path

    @staticmethod
    def check_folder(path: str | os.PathLike[str]) -> Path:
        """The absolute store path, checked: not a file, its parent an existing folder.

        Raises
        ------
        InputError
        """
        path = Path(path).absolute()
        if path.exists() and not path.is_dir():
            raise InputError("expected a store folder, got a file", source=str(path))
        if not path.parent.is_dir():
            raise InputError(f"expected an existing folder, got {path.parent}", source=str(path))
        return path

    @classmethod
    def create_or_resume(cls, path: str | os.PathLike[str], settings: dict[str, Any]) -> BatchStore:
        """Open the store at ``path`` for a run with ``settings``, creating it if needed.

        This makes the new-or-resumed decision; a run makes it holding the store's lock
        (`planargrasp.batch.engine.run_batch` takes `StoreLock` first), so two runs cannot both
        decide "new store".

        Raises
        ------
        InputError
            ``path`` is a file, its parent folder does not exist, the store was made with
            other settings (the message lists the differences), or its ``settings.json`` is
            damaged (the message names it).
        """
        path = cls.check_folder(path)
        store = cls(path)
        file = path / "settings.json"
        if path.is_dir() and file.exists():
            diff = _differences(_settings_of(file), settings)
            if diff:
                raise InputError(
                    "this store was made with different settings, so it cannot be resumed "
                    "(use the same options, or a new --out): " + "; ".join(diff),
                    source=str(path),
                )
            if (path / "manifest.json").exists():
                _manifest_of(path / "manifest.json")  # a damaged manifest: named, not trusted
            return store
        if path.is_dir() and any(not p.name.startswith(LOCK_NAME) for p in path.iterdir()):
            raise InputError(
                "expected an empty or new folder for a new store (no settings.json here)",
                source=str(path),
            )
        for sub in ("", "maps", "plans"):
            (path / sub).mkdir(exist_ok=True)
        document = {"schema_version": SCHEMA_VERSION, "settings": settings}
        atomic_write_bytes(file, _json_bytes(document))
        return store

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> BatchStore:
        """Open an existing store for reading.

        Raises
        ------
        InputError
            No ``settings.json``, or a damaged one (the message names it).
        """
        path = Path(path)
        file = path / "settings.json"
        if not file.is_file():
            raise InputError("expected a batch store (no settings.json found)", source=str(path))
        _settings_of(file)
        return cls(path)

    @property
    def settings(self) -> dict[str, Any]:
        """The settings the store was made with (checked: `InputError` naming the file)."""
        return _settings_of(self.path / "settings.json")

    @contextlib.contextmanager
    def locked(self, *, notice: Callable[[str], None] | None = None) -> Iterator[None]:
        """Hold the store's lock (`StoreLock`); remove temporary files of killed runs.

        Parameters
        ----------
        notice : callable, optional
            Told when a stale lock is taken over.
        """
        lock = StoreLock(self.path)
        lock.acquire(notice=notice)
        try:
            self.sweep()
            yield
        finally:
            lock.release()

    def sweep(self) -> None:
        """Remove the temporary files of killed runs (call it holding the lock)."""
        for sub in ("maps", "plans"):
            for tmp in (self.path / sub).glob(f"{_TMP}*"):
                tmp.unlink(missing_ok=True)
        for tmp in self.path.glob(f"{_TMP}*"):
            if tmp.is_file():
                tmp.unlink(missing_ok=True)

    def piece(self, relative: str) -> Path:
        """Absolute path of a piece given its path relative to the store."""
        return self.path / relative

    def is_done(self, relative: str) -> bool:
        """Whether the piece exists (written atomically, so it is complete; `verify_piece`
        checks it)."""
        return (self.path / relative).is_file()

    def checksums(self) -> dict[str, str]:
        """The recorded SHA-256 of each piece (relative path -> hex): the manifest's, then the
        log's (later records win)."""
        out: dict[str, str] = {}
        file = self.path / "manifest.json"
        if file.exists():
            for entry in _manifest_of(file).get("tasks", {}).values():
                if entry.get("sha256") and isinstance(entry.get("file"), str):
                    out[entry["file"]] = entry["sha256"]
        for rec in self.log():
            if rec.get("ok") and isinstance(rec.get("sha256"), str):
                if isinstance(rec.get("file"), str):
                    out[rec["file"]] = rec["sha256"]
        return out

    def verify_piece(
        self, relative: str, *, expected: str | None = None, settings: dict[str, Any] | None = None
    ) -> tuple[str | None, str | None]:
        """Check one stored piece.

        Parameters
        ----------
        relative : str
            The piece's path in the store.
        expected : str, optional
            Its recorded SHA-256; None: not recorded (the form is checked alone).
        settings : dict, optional
            The store's settings (read when not given).

        Returns
        -------
        (sha256, problem)
            The piece's checksum (None when it is missing) and what is wrong with it (None
            when it is a good piece).
        """
        file = self.path / relative
        if not file.is_file():
            return None, "missing"
        sha = file_sha256(file)
        if expected is not None and sha != expected:
            return sha, "its checksum differs from the one recorded when it was written"
        try:
            with xr.open_dataset(file, engine="h5netcdf") as ds:
                problem = piece_problem(ds, relative, settings or self.settings)
        except Exception as exc:  # any failure to read it is a damaged piece
            problem = f"it cannot be read ({type(exc).__name__}: {str(exc)[:200]})"
        return sha, problem

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Replace ``manifest.json`` atomically."""
        document = {"schema_version": SCHEMA_VERSION, **manifest}
        atomic_write_bytes(self.path / "manifest.json", _json_bytes(document))

    def manifest(self) -> dict[str, Any]:
        """The manifest (empty dict before the first run wrote one; checked: `InputError`
        naming the file when damaged)."""
        file = self.path / "manifest.json"
        return _manifest_of(file) if file.exists() else {}

    def append_log(self, record: dict[str, Any]) -> None:
        """Append one JSON line to ``log.jsonl`` and fsync it."""
        line = json.dumps(record, sort_keys=True, allow_nan=False) + "\n"
        with open(self.path / "log.jsonl", "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())

    def log(self) -> list[dict[str, Any]]:
        """The records of ``log.jsonl`` (a line cut short by a kill, or not an object, is
        skipped)."""
        file = self.path / "log.jsonl"
        if not file.exists():
            return []
        records = []
        for line in file.read_text(encoding="utf-8", errors="replace").splitlines():
            with contextlib.suppress(ValueError, RecursionError):
                rec = json.loads(line)
                if isinstance(rec, dict):
                    records.append(rec)
        return records

    def load_piece(self, relative: str) -> xr.Dataset:
        """One piece, read into memory."""
        with xr.open_dataset(self.path / relative, engine="h5netcdf") as ds:
            return ds.load()

    def checked_piece(self, relative: str, *, expected: str | None = None) -> xr.Dataset:
        """One piece, verified (`verify_piece`) and read into memory.

        Raises
        ------
        InputError
            Naming the piece and what is wrong with it.
        """
        _, problem = self.verify_piece(relative, expected=expected)
        if problem is not None:
            raise InputError(
                f"damaged store piece: {problem}; run the batch command again to recompute it",
                source=str(self.path / relative),
            )
        try:
            return self.load_piece(relative)
        except Exception as exc:  # changed since it was checked
            raise InputError(
                f"damaged store piece: it cannot be read ({type(exc).__name__}: {exc})",
                source=str(self.path / relative),
            ) from None

    def pieces(self, kind: str = "maps", gripper_kind: str | None = None) -> list[str]:
        """Relative paths of the stored pieces of one kind (and gripper kind), sorted."""
        folder = self.path / kind
        pattern = f"*--{gripper_kind}.nc" if gripper_kind else "*.nc"
        return sorted(
            f"{kind}/{p.name}" for p in folder.glob(pattern) if not p.name.startswith(_TMP)
        )

    def maps(self, gripper_kind: str) -> xr.Dataset:
        """The maps of every stored class for one gripper kind (``"independent"`` or
        ``"parallel"``), stacked along a ``class`` dim (each piece verified)."""
        names = self.pieces("maps", gripper_kind)
        if not names:
            raise InputError(
                f"no maps for the {gripper_kind} gripper in the store", source=str(self.path)
            )
        sums = self.checksums()
        parts = [self.checked_piece(n, expected=sums.get(n)) for n in names]
        parts = [p.drop_vars([v for v in p.data_vars if "typical" in v]) for p in parts]
        classes = [p.attrs["class_name"] for p in parts]
        out = xr.concat(parts, dim="class", combine_attrs="drop_conflicts")
        out = out.assign_coords({"class": ("class", classes)})
        return out
