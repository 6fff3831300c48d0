"""Errors raised for bad user input, and warnings about inputs that were changed or left out.

`InputError` is a `ValueError` whose message names the file or parameter, what was expected and
what was received. The CLI prints it without a traceback and exits with status 2. A
`ShapeWarning` says that a silhouette was changed to be usable; its subclass
`SkippedFileWarning` says that a file was left out of a class
(``load_class(..., on_error="skip")``). `collect_shape_warnings` records both.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["InputError", "ShapeWarning", "SkippedFileWarning", "collect_shape_warnings"]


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


class SkippedFileWarning(ShapeWarning):
    """A file left out of a class because it cannot be used (``on_error="skip"`` of
    `planargrasp.shape.classes.load_class`).

    Parameters
    ----------
    path : str
        The file.
    reason : str
        Why: the message of the `InputError` (or `OSError`) it raised, without the file name.

    Attributes
    ----------
    path, reason : str
    """

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: skipped: {reason}")
        self.path, self.reason = path, reason

    def __reduce__(self):  # pickled with its fields (a warning crosses processes in a batch)
        return type(self), (self.path, self.reason)


def collect_shape_warnings(load: Callable[[], Any]) -> tuple[Any, list[ShapeWarning]]:
    """Run ``load()`` collecting its shape warnings (`ShapeWarning`); others go on as usual.

    Parameters
    ----------
    load : callable
        Called without arguments (a class's loading).

    Returns
    -------
    result, list of ShapeWarning
        What ``load()`` returned, and the shape warnings in the order they were raised
        (a `SkippedFileWarning` for each file a ``load_class(..., on_error="skip")`` left out).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ShapeWarning)
        result = load()
    for w in caught:
        if not isinstance(w.message, ShapeWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return result, [w.message for w in caught if isinstance(w.message, ShapeWarning)]
