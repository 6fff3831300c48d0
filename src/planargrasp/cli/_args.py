"""Argument types for the CLI: numbers checked at parse time, with messages naming the option.

Each parser carries its ``bounds`` ``(minimum, maximum, strict)``, so a test can compare the
ranges of a flag that several subcommands share.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["float_list_arg", "float_arg", "int_arg"]


def float_arg(
    name: str,
    *,
    minimum: float | None = None,
    strict: bool = False,
    maximum: float | None = None,
) -> Callable:
    """A finite float, ``> minimum`` (``strict``) or ``>= minimum``, and ``<= maximum``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if minimum is not None and (value <= minimum if strict else value < minimum):
            op = ">" if strict else ">="
            raise argparse.ArgumentTypeError(f"expected a number {op} {minimum:g}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(
                f"expected a number <= {maximum:g} (the limit), got {text}"
            )
        return value

    parse.bounds = (minimum, maximum, strict)  # type: ignore[attr-defined]
    return parse


def int_arg(name: str, *, minimum: int = 1, maximum: int | None = None) -> Callable:
    """An integer ``>= minimum`` and ``<= maximum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(
                f"expected an integer <= {maximum} (the limit), got {text}"
            )
        return value

    parse.bounds = (minimum, maximum, False)  # type: ignore[attr-defined]
    return parse


def float_list_arg(name: str, *, bound: float | None = None) -> Callable:
    """Comma- or space-separated finite floats, each within ``[-bound, bound]``."""
    one = float_arg(name, minimum=None if bound is None else -bound, maximum=bound)

    def parse(text: str) -> list[float]:
        parts = [p for p in text.replace(",", " ").split() if p]
        if not parts:
            raise argparse.ArgumentTypeError(f"expected numbers, got {text!r}")
        return [one(p) for p in parts]

    return parse
