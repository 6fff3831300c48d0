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
    "--finger-radius",
    "--opening",
    "--gripper-file",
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


# Flags declared once (planargrasp.cli._options, _metric_options): the same type, choices,
# default, range and help wherever they appear, and where they must appear.
DECLARED_ONCE = {
    "--gripper": {"map", "best", "scene"},  # plan's also takes a list: the test below
    "--finger-radius": {"map", "best", "plan", "batch", "scene"},
    "--opening": {"map", "best", "plan", "batch", "scene"},
    "--gripper-file": {"map", "best", "plan", "batch", "scene"},
    "--mu": {"map", "best", "plan", "batch", "reproduce"},
    "--variance": {"map", "best", "plan", "batch", "reproduce", "scene"},
    "--resolution": {"map", "best", "plan", "batch", "reproduce"},
    "--seed": {"map", "best", "plan", "batch", "reproduce", "scene"},
    "--top": {"best", "plan", "batch", "scene"},
    "--n-samples": {"map", "best"},
    "--check-samples": {"best", "plan"},
    "--friction": {"map", "best", "plan", "batch"},
    "--metric": {"map", "best", "plan", "batch"},
    "--epsilon0": {"map", "best", "plan", "batch"},
    "--rho": {"map", "best", "plan", "batch"},
    "--epsilon-norm": {"map", "best", "plan", "batch"},
    "--progress": {"map", "best", "reproduce", "batch"},
}
DECLARED_OWN = {("plan", "--gripper")}  # a shared flag a subcommand widens (tested on its own)


def _signature(action: argparse.Action) -> tuple:
    bounds = getattr(action.type, "bounds", None)
    default = tuple(action.default) if isinstance(action.default, list) else action.default
    choices = tuple(action.choices) if action.choices is not None else None
    return (type(action).__name__, action.dest, choices, default, bounds, action.help)


@pytest.mark.parametrize("flag", sorted(DECLARED_ONCE))
def test_shared_flags_are_declared_once(flag):
    found = {
        name: _signature(action)
        for name, parser in SUBCOMMANDS.items()
        for action in _options(parser)
        if flag in action.option_strings and (name, flag) not in DECLARED_OWN
    }
    assert set(found) == DECLARED_ONCE[flag], f"{flag} is in {sorted(found)}"
    assert len(set(found.values())) == 1, f"{flag} differs: {found}"


def test_plans_gripper_is_the_shared_one_and_lists_of_kinds():
    """``plan --gripper`` (`add_gripper_option(several=True)`) takes every name the shared one
    takes, with its default, and also ``independent,parallel`` (issue 24)."""
    (shared,) = [a for a in _options(SUBCOMMANDS["map"]) if "--gripper" in a.option_strings]
    (own,) = [a for a in _options(SUBCOMMANDS["plan"]) if "--gripper" in a.option_strings]
    assert (type(own), own.dest, own.default) == (type(shared), shared.dest, shared.default)
    assert [own.type(name) for name in shared.choices] == list(shared.choices)
    assert own.type(" parallel, independent,parallel") == "parallel,independent"
    for bad in ("parallel,robotiq-2f-85", "jaw", "independent,,parallel"):
        with pytest.raises(argparse.ArgumentTypeError, match="invalid choice"):
            own.type(bad)


def test_the_bounds_are_what_the_parsers_enforce():
    (resolution,) = [a for a in _options(SUBCOMMANDS["map"]) if a.dest == "resolution"]
    low, high, _ = resolution.type.bounds
    assert resolution.type(str(low)) == low and resolution.type(str(high)) == high
    for bad in (low - 1, high + 1):
        with pytest.raises(argparse.ArgumentTypeError):
            resolution.type(str(bad))
    (mu,) = [a for a in _options(SUBCOMMANDS["plan"]) if a.dest == "mu"]
    assert mu.type.bounds == (0.0, None, True)
    with pytest.raises(argparse.ArgumentTypeError):
        mu.type("0")


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_every_subcommand_describes_itself_and_its_own_exit_statuses(name):
    parser = SUBCOMMANDS[name]
    assert parser.description and len(parser.description) > 80, f"{name}: no description"
    assert parser.epilog.startswith("exit status: 0 ")
    others = {"fit", "batch", "atlas", "reproduce"} - {name}
    for other in others:  # an epilog speaks of its own command only
        assert f"{other}:" not in parser.epilog and f"({other}" not in parser.epilog, name


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_defaults_read_as_words_not_python(name):
    text = " ".join(SUBCOMMANDS[name].format_help().split())  # unwrapped
    for python in ("(default: [", "(default: (", "(default: None", "default: <", "PosixPath"):
        assert python not in text, f"{name}: {python}"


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
