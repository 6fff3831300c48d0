"""Command-line interface: thin glue over the library, clear errors, exit status 2 on bad input.

Commands: ``fit`` (silhouettes to splines), ``map`` (probability maps), ``best`` (best approaches
at given centers), ``plan`` (the best grasps over the whole object, in image coordinates) and
``scene`` (every object of a top-down image, avoiding its neighbours), ``reproduce`` (the
paper's experiments end to end), ``batch`` and ``atlas`` (many classes),
``doctor`` (finish or clean up after a killed run), and ``serve`` (a warm planning service on
localhost). Every error caused by the input is printed
as ``planargrasp: error: <message>`` without a traceback. Exit status (``EXIT_STATUS`` in
`planargrasp.cli._common`): 0 success, 1 partial (``fit``: some files failed, the others
printed), 2 usage or input error, 130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM),
129 hung up (SIGHUP). Outputs follow `planargrasp.cli.outputs`: a command's outputs are
replaced as a group and only when it succeeded; a failed or interrupted run leaves nothing
half-written, and its message says what was and was not replaced.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import importlib
import os
import shlex
import signal
import sys
from collections.abc import Sequence

import planargrasp
from planargrasp.cli._common import EXIT_STATUS
from planargrasp.errors import InputError

__all__ = ["COMMANDS", "build_parser", "main", "run"]


class _HelpFormatter(argparse.HelpFormatter):
    """Help that shows every option's default (where it has one and the text does not), in
    plain words: a list as its comma-separated items, not as a Python list."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        shown = "default" in text or action.default in (None, False, True, argparse.SUPPRESS)
        if not shown and action.option_strings:
            text += " (default: %(default)s)"
        return text

    def _expand_help(self, action: argparse.Action) -> str:
        if isinstance(action.default, list | tuple):
            shown = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in action.default)
            action = copy.copy(action)
            action.default = shown
        return super()._expand_help(action)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # argparse's own errors: status 2, no traceback
        self.exit(2, f"planargrasp: error: {message}\n")


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked (about 40 ms)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS) -> None:
        super().__init__(
            option_strings,
            dest=dest,
            default=argparse.SUPPRESS,
            nargs=0,
            help="show the version and exit",
        )

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        parser.exit(message=f"planargrasp {planargrasp.__version__}\n")


# command -> (module of planargrasp.cli, its function that adds the command's parser), in the
# order of the help
COMMANDS = {
    "fit": ("fit", "add_parser"),
    "map": ("maps", "add_map_parser"),
    "best": ("maps", "add_best_parser"),
    "plan": ("plan", "add_parser"),
    "scene": ("scene", "add_parser"),
    "reproduce": ("reproduce", "add_parser"),
    "batch": ("batch", "add_parser"),
    "atlas": ("atlas", "add_parser"),
    "doctor": ("doctor", "add_parser"),
    "view": ("view", "add_parser"),
    "serve": ("serve", "add_parser"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``planargrasp`` command.

    Parameters
    ----------
    command : str, optional
        Only this command's parser (one of `COMMANDS`; `main` passes the command it was given):
        its module alone is imported, not the ten others (about 0.05 s at every start). None:
        every command (``planargrasp --help``, an unknown command).

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = _Parser(
        prog="planargrasp",
        description="Probability of force closure for two-finger grasps of planar objects "
        "under shape and contact uncertainty (Christopoulos & Schrater 2007).",
        epilog=EXIT_STATUS,
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (module, adder) in COMMANDS.items():
        if command is None or name == command:
            getattr(importlib.import_module(f"planargrasp.cli.{module}"), adder)(sub)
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


def _scene_alias(argv: list[str]) -> list[str]:
    """``plan --scene IMAGE [options]`` -> ``scene IMAGE [options]`` (the issue's spelling of
    the scene planner; its options are those of ``planargrasp scene``)."""
    if not argv or argv[0] != "plan":
        return argv
    rest = argv[1:]
    for i, arg in enumerate(rest):
        if arg == "--":
            break
        if arg.startswith("--scene="):
            return ["scene", arg.split("=", 1)[1], *rest[:i], *rest[i + 1 :]]
        if arg == "--scene" and i + 1 < len(rest):
            return ["scene", rest[i + 1], *rest[:i], *rest[i + 2 :]]
    return argv


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 1 partial, 2 bad input, 128 + signal)."""
    argv = _scene_alias(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error (status 2)
        return int(exc.code or 0)
    args.invocation = shlex.join(["planargrasp", *argv])  # the command, for the HTML view
    from planargrasp._process import tune_allocator_once
    from planargrasp.cli import outputs

    tune_allocator_once()  # the process edge: the maps' arrays reuse freed memory (_process)
    restore = outputs.handle_signals()
    try:
        status = int(args.func(args) or 0)
        if outputs.INTERRUPTED.is_set():  # swallowed somewhere below: nothing was committed
            raise outputs.Terminated(outputs.last_signal())
        return status
    except InputError as exc:
        print(f"planargrasp: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file the checks could not foresee (vanished, unreadable)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"planargrasp: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print(
            "planargrasp: error: out of memory; use a lower --resolution, fewer centers or "
            "fewer images",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt as exc:  # SIGINT, SIGTERM, SIGHUP (outputs.Terminated)
        signum = exc.signum if isinstance(exc, outputs.Terminated) else signal.SIGINT
        name = signal.Signals(signum).name
        with contextlib.suppress(OSError, ValueError):
            print(f"planargrasp: interrupted ({name}); {outputs.outcome()}", file=sys.stderr)
        return 128 + signum
    finally:
        restore()


def run() -> None:
    """The console entry point (``planargrasp``, ``python -m planargrasp``): `main`, then exit.

    When the command is over (its outputs written, fsynced and closed; a warm-up child waited
    for), the interpreter's teardown (clearing every module, Numba's and LLVM's state) takes
    0.2-0.3 s and does nothing for the user: once stdout and stderr are flushed the process
    ends with ``os._exit`` (after starting the image kernels' compile where the command read its
    images without them: `planargrasp.shape._image_ops.start_pending_compile`). It ends the
    normal way when a flush fails (a closed pipe: Python reports it as usual) or a child process
    of ``multiprocessing`` is still alive.
    """
    status = main()
    images = sys.modules.get("planargrasp.shape._image_ops")
    if images is not None:  # read with SciPy on a cold cache: compile for the next run, detached
        images.start_pending_compile()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        sys.exit(status)
    if "multiprocessing" in sys.modules and sys.modules["multiprocessing"].active_children():
        sys.exit(status)
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
