"""Command-line interface: thin glue over the library, clear errors, exit status 2 on bad input.

Commands: ``fit`` (silhouettes to splines), ``map`` (probability maps), ``best`` (best approaches)
and ``reproduce`` (the paper's experiments end to end). Every error caused by the input is printed
as ``planargrasp: error: <message>`` without a traceback, and the command exits with status 2.
Output files are written to a temporary name and renamed at the end, so a failed run leaves
nothing half-written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from planargrasp import __version__
from planargrasp.cli import atlas, batch, fit, maps, reproduce
from planargrasp.errors import InputError

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own errors: status 2, no traceback
        self.exit(2, f"planargrasp: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``planargrasp`` command."""
    parser = _Parser(
        prog="planargrasp",
        description="Probability of force closure for two-finger grasps of planar objects "
        "under shape and contact uncertainty (Christopoulos & Schrater 2007).",
    )
    parser.add_argument("--version", action="version", version=f"planargrasp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    fit.add_parser(sub)
    maps.add_map_parser(sub)
    maps.add_best_parser(sub)
    reproduce.add_parser(sub)
    batch.add_parser(sub)
    atlas.add_parser(sub)
    return parser


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--center -0.5,0`` -> ``--center=-0.5,0`` (argparse reads ``-0.5,0`` as an option)."""
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        arg = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if arg.startswith("--") and "=" not in arg and len(nxt) > 1 and nxt[0] == "-":
            if nxt[1].isdigit() or nxt[1] == ".":
                out.append(f"{arg}={nxt}")
                next(it, None)
                continue
        out.append(arg)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 bad input)."""
    parser = build_parser()
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error (status 2)
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"planargrasp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("planargrasp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
