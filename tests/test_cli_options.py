"""Every subcommand and option of the CLI: help text, shown defaults, one flag per concept."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from planargrasp.cli.main import build_parser

# Names a concept must not use (the shared flag is on the right).
RETIRED = {
    "--centers": "--center",
    "--allow-border": "--strict-border",
    "--no-progress-bar": "--no-progress",
}
# Flags that mean the same in every subcommand that has them.
SHARED = (
    "--center",
    "--gripper",
    "--mu",
    "--variance",
    "--resolution",
    "--seed",
    "--json",
    "--plot",
    "--out",
    "--progress",
    "--pixel-size",
    "--strict-border",
    "--skip-bad",
    "--friction",
    "--metric",
    "--shape-model",
    "--shapes",
)


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


SUBCOMMANDS = _subcommands()


def _options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_every_option_has_help_and_shows_its_default(name):
    parser = SUBCOMMANDS[name]
    assert parser.description or parser.format_usage()
    text = parser.format_help()
    for action in _options(parser):
        flag = action.option_strings[-1] if action.option_strings else action.dest
        assert action.help, f"{name} {flag}: no help text"
        if action.option_strings and action.default not in (None, False, True, argparse.SUPPRESS):
            helptext = parser._get_formatter()._expand_help(action)
            assert "default" in helptext, f"{name} {flag}: default {action.default!r} not shown"
    assert "exit status" in text, f"{name}: the exit statuses are not in --help"


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_shared_flag_names(name):
    flags = {f for a in _options(SUBCOMMANDS[name]) for f in a.option_strings}
    for old, new in RETIRED.items():
        assert old not in flags, f"{name}: {old} is spelled {new} everywhere"


def test_shared_flags_mean_the_same_everywhere():
    for flag in SHARED:
        kinds = set()
        for parser in SUBCOMMANDS.values():
            for action in _options(parser):
                if flag in action.option_strings:
                    kinds.add((type(action).__name__, action.dest))
        assert len(kinds) <= 1, f"{flag} differs between subcommands: {kinds}"


def test_progress_is_on_a_terminal_and_off_otherwise():
    from planargrasp.cli._common import show_progress

    ns = argparse.Namespace(progress=None)
    assert show_progress(ns) is sys.stderr.isatty()
    assert show_progress(argparse.Namespace(progress=False)) is False
    assert show_progress(argparse.Namespace(progress=True)) is True
    for name in ("map", "best", "reproduce"):
        args = SUBCOMMANDS[name].parse_args(["--no-progress"])
        assert args.progress is False


def test_python_dash_m_runs_the_cli():
    done = subprocess.run(
        [sys.executable, "-m", "planargrasp", "--help"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0 and "usage: planargrasp" in done.stdout
    for name in SUBCOMMANDS:
        assert name in done.stdout
