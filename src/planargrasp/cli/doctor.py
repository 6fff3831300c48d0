"""``planargrasp doctor``: finish or clean up what killed runs left beside their outputs.

For each folder (or the folder of each file) given: the commit journals of dead runs are
finished (roll forward, `planargrasp.cli._journal.recover`), their temporaries removed (roll
back, `planargrasp.cli._journal.sweep`, here without waiting `SWEEP_AGE_S`), and a stale lock
removed. Nothing of a live run is touched. Every other command does the same, silently but
for a note, in the folders it writes to; ``doctor`` is for a folder no run writes to again.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from planargrasp.cli import _journal
from planargrasp.cli._common import STOPPED
from planargrasp.errors import InputError

__all__ = ["add_parser"]


def _cmd_doctor(args: argparse.Namespace) -> int:
    folders = []
    for item in args.paths:
        path = Path(item)
        folder = path if path.is_dir() else path.parent
        if not folder.is_dir():
            raise InputError(f"expected a folder or a file in one, got {item}", source="doctor")
        folders.append(folder)
    for folder in folders:
        notes = _journal.recover(folder)
        swept = _journal.sweep(folder, now=time.time() + _journal.SWEEP_AGE_S)
        lock = folder / _journal.LOCK_NAME
        try:
            why = _journal.stale_reason(lock.read_bytes())
        except OSError:
            why = None
        else:
            if why is not None:
                lock.unlink(missing_ok=True)
                notes.append(f"removed the stale lock {lock} ({why})")
        if swept:
            notes.append(f"removed the temporaries of dead runs: {', '.join(swept)}")
        for note in notes or ["nothing to do"]:
            print(f"{folder}: {note}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "doctor",
        help="finish the commits of killed runs, remove their temporaries and stale locks",
        description="Finish the interrupted commits (.planargrasp-commit-*.json) of runs that "
        "were killed, so that their outputs are all new; remove the temporary files and "
        "folders (.planargrasp-*) of dead runs and stale locks (.planargrasp.lock). A live "
        "run's files are left alone.",
        epilog="exit status: 0 done (what was finished or removed is printed); 2 a path that "
        "is not a folder or a file in one; " + STOPPED,
    )
    p.add_argument("paths", nargs="*", default=["."], help="folders, or files in them (default: .)")
    p.set_defaults(func=_cmd_doctor)
