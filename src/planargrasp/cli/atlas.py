"""``planargrasp atlas``: the per-class table and gallery of a batch store."""

from __future__ import annotations

import argparse
from pathlib import Path

from planargrasp.cli._args import int_arg
from planargrasp.cli._common import EXIT_STATUS
from planargrasp.cli.outputs import atomic_folder

__all__ = ["add_parser"]


def _cmd_atlas(args: argparse.Namespace) -> int:
    from planargrasp.batch.store import BatchStore
    from planargrasp.report.atlas import write_atlas

    store = BatchStore.open(args.store)
    with atomic_folder(args.out) as tmp:
        paths = write_atlas(store, tmp, dpi=args.dpi)
    names = ", ".join(p.name for p in paths.values())
    print(f"atlas of {len(store.settings['classes'])} classes: {names} in {args.out}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "atlas",
        help="per-class table (CSV, Markdown) and gallery figure of a batch store",
        epilog=EXIT_STATUS,
    )
    p.add_argument("store", type=Path, help="a store written by planargrasp batch")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--dpi", type=int_arg("--dpi", minimum=20), default=150, help="gallery dpi")
    p.set_defaults(func=_cmd_atlas)
