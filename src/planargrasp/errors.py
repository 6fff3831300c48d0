"""Errors raised for bad user input.

`InputError` is a `ValueError` whose message names the file or parameter, what was expected and
what was received. The CLI prints it without a traceback and exits with status 2.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input: a file, an image, a point list or a parameter that cannot be used.

    Parameters
    ----------
    message
        What is wrong: expected vs. got.
    source
        The file name or parameter name the problem is about; prefixed to the message.
    """

    def __init__(self, message: str, *, source: str | None = None) -> None:
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


class ShapeWarning(UserWarning):
    """A silhouette was changed to be usable: extra components dropped or holes filled."""


__all__ += ["ShapeWarning"]
