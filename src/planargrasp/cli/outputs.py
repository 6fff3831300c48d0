"""Atomic outputs: files and folders appear whole or not at all.

Work is written to a temporary name beside the target and renamed into place only when it
succeeded, so a failed or interrupted run leaves nothing half-written. The target's folder is
checked first, so a bad output path fails before any work is done.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from planargrasp.errors import InputError

__all__ = ["atomic_folder", "atomic_output", "writable_target"]


def writable_target(path: str | os.PathLike[str], *, folder: bool = False) -> tuple[Path, Path]:
    """The output path and its parent folder, checked to exist and be writable."""
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if target.exists() and target.is_dir() != folder:
        kind = ("a folder", "a file") if folder else ("a file", "a folder")
        raise InputError(f"expected {kind[0]} for the output, got {kind[1]}", source=str(path))
    if not parent.is_dir():
        raise InputError(
            f"expected an existing folder for the output, got {parent}", source=str(path)
        )
    if not os.access(parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise InputError("cannot write there (permission denied)", source=str(path))
    return target, parent


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` only on success."""
    target, parent = writable_target(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}-", suffix=target.suffix, dir=parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; move its files into ``path`` only on success."""
    target, parent = writable_target(path, folder=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=parent))
    try:
        yield tmp
        target.mkdir(exist_ok=True)
        for item in tmp.iterdir():
            os.replace(item, target / item.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
