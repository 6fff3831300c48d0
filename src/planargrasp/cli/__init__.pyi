"""The public names of `planargrasp.cli`, imported on first use (see `__init__.py`).

`main` is not re-exported here: the name would hide the module ``cli.main``
(``import planargrasp.cli.main as m`` and ``mock.patch("planargrasp.cli.main.X")`` would find
the function); ``from planargrasp.cli.main import main`` calls the command in-process.
"""

from .main import build_parser, run

__all__ = [
    "build_parser",
    "run",
]
