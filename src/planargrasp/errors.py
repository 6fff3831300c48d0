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
    """A silhouette was changed to be usable: extra components dropped or holes filled.

    Parameters
    ----------
    message : str
    share : float, optional
        The pixels changed over the object's pixels (a dropped component against the kept one,
        filled holes against the filled object); None where the change has no such size
        (an object at the image border). The command line names each change of
        ``share >= 0.05`` on its own line (`planargrasp.cli._common.report_cleaning`).
    """

    def __init__(self, message: str = "", *, share: float | None = None) -> None:
        super().__init__(message)
        self.share = share


__all__ += ["ShapeWarning"]
