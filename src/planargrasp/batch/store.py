"""The batch store: a folder of NetCDF pieces, one per task, with settings, manifest and log.

Layout of a store ``STORE/``::

    settings.json      every setting that shapes the results (written once, checked on resume)
    manifest.json      one entry per task: status (done, failed, missing), file, error, seconds
    log.jsonl          one line per task computed, with the run it was computed in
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
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import xarray as xr

from planargrasp.errors import InputError

__all__ = [
    "SCHEMA_VERSION",
    "BatchStore",
    "atomic_write_bytes",
    "atomic_write_dataset",
    "settings_hash",
]

SCHEMA_VERSION = 1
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


def _json_bytes(value: Any) -> bytes:
    return (json.dumps(value, indent=2, allow_nan=False) + "\n").encode()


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

    @classmethod
    def create_or_resume(cls, path: str | os.PathLike[str], settings: dict[str, Any]) -> BatchStore:
        """Open the store at ``path`` for a run with ``settings``, creating it if needed.

        Raises
        ------
        InputError
            ``path`` is a file, its parent folder does not exist, or the store was made with
            other settings (the message lists the differences).
        """
        path = Path(path).absolute()
        if path.exists() and not path.is_dir():
            raise InputError("expected a store folder, got a file", source=str(path))
        if not path.parent.is_dir():
            raise InputError(f"expected an existing folder, got {path.parent}", source=str(path))
        store = cls(path)
        file = path / "settings.json"
        if path.is_dir() and file.exists():
            old = json.loads(file.read_text())
            diff = _differences(old.get("settings", {}), settings)
            if diff:
                raise InputError(
                    "this store was made with different settings, so it cannot be resumed "
                    "(use the same options, or a new --out): " + "; ".join(diff),
                    source=str(path),
                )
            return store
        if path.is_dir() and any(path.iterdir()):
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
        """Open an existing store for reading."""
        path = Path(path)
        if not (path / "settings.json").is_file():
            raise InputError("expected a batch store (no settings.json found)", source=str(path))
        return cls(path)

    @property
    def settings(self) -> dict[str, Any]:
        """The settings the store was made with."""
        return json.loads((self.path / "settings.json").read_text())["settings"]

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the store's lock (one run at a time); remove temporary files of killed runs."""
        fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise InputError(
                    "the store is in use by another run", source=str(self.path)
                ) from None
            for sub in ("maps", "plans"):
                for tmp in (self.path / sub).glob(f"{_TMP}*"):
                    tmp.unlink(missing_ok=True)
            yield
        finally:
            os.close(fd)

    def piece(self, relative: str) -> Path:
        """Absolute path of a piece given its path relative to the store."""
        return self.path / relative

    def is_done(self, relative: str) -> bool:
        """Whether the piece exists (written atomically, so it is complete)."""
        return (self.path / relative).is_file()

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        """Replace ``manifest.json`` atomically."""
        document = {"schema_version": SCHEMA_VERSION, **manifest}
        atomic_write_bytes(self.path / "manifest.json", _json_bytes(document))

    def manifest(self) -> dict[str, Any]:
        """The manifest (empty dict before the first run wrote one)."""
        file = self.path / "manifest.json"
        return json.loads(file.read_text()) if file.exists() else {}

    def append_log(self, record: dict[str, Any]) -> None:
        """Append one JSON line to ``log.jsonl`` and fsync it."""
        line = json.dumps(record, sort_keys=True, allow_nan=False) + "\n"
        with open(self.path / "log.jsonl", "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())

    def log(self) -> list[dict[str, Any]]:
        """The records of ``log.jsonl`` (a line cut short by a kill is skipped)."""
        file = self.path / "log.jsonl"
        if not file.exists():
            return []
        records = []
        for line in file.read_text(encoding="utf-8").splitlines():
            with contextlib.suppress(json.JSONDecodeError):
                records.append(json.loads(line))
        return records

    def load_piece(self, relative: str) -> xr.Dataset:
        """One piece, read into memory."""
        with xr.open_dataset(self.path / relative, engine="h5netcdf") as ds:
            return ds.load()

    def pieces(self, kind: str = "maps", gripper_kind: str | None = None) -> list[str]:
        """Relative paths of the stored pieces of one kind (and gripper kind), sorted."""
        folder = self.path / kind
        pattern = f"*--{gripper_kind}.nc" if gripper_kind else "*.nc"
        return sorted(
            f"{kind}/{p.name}" for p in folder.glob(pattern) if not p.name.startswith(_TMP)
        )

    def maps(self, gripper_kind: str) -> xr.Dataset:
        """The maps of every stored class for one gripper kind (``"independent"`` or
        ``"parallel"``), stacked along a ``class`` dim."""
        names = self.pieces("maps", gripper_kind)
        if not names:
            raise InputError(
                f"no maps for the {gripper_kind} gripper in the store", source=str(self.path)
            )
        parts = [self.load_piece(n) for n in names]
        parts = [p.drop_vars([v for v in p.data_vars if "typical" in v]) for p in parts]
        classes = [p.attrs["class_name"] for p in parts]
        out = xr.concat(parts, dim="class", combine_attrs="drop_conflicts")
        out = out.assign_coords({"class": ("class", classes)})
        return out
