"""Shared fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# The image passes run the compiled kernels in every test (and in the commands tests start),
# whatever the state of the Numba cache: a cold cache would otherwise switch them to SciPy's
# (`planargrasp.shape._image_ops`), and the kernels' tests would test SciPy against itself.
# tests/test_cold_start.py sets the other modes; PLANARGRASP_IMAGE_KERNELS=scipy runs the suite
# on the fallback.
os.environ.setdefault("PLANARGRASP_IMAGE_KERNELS", "numba")


@pytest.fixture(scope="session")
def mpeg7_dir() -> Path:
    """Folder of MPEG-7 silhouettes: env ``PLANARGRASP_DATA`` or ``<repo>/../shared/data/mpeg7``.

    Missing folder: the test fails on CI (env ``CI=true``) and is skipped elsewhere.
    """
    folder = Path(os.environ.get("PLANARGRASP_DATA") or REPO.parent / "shared" / "data" / "mpeg7")
    if not folder.is_dir():
        message = f"MPEG-7 data folder not found: {folder} (set PLANARGRASP_DATA)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return folder


# Hypothesis: on CI the examples are derived from each test (derandomize), so a run is
# repeatable; locally they are random, which keeps finding new cases.
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI") == "true":
    settings.load_profile("ci")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """A soft report of long modules (tests/test_layout.py): information, not a failure."""
    from test_layout import SOFT_LINES, long_modules

    long = long_modules()
    if long and config.option.verbose >= 0:
        terminalreporter.write_line(
            f"modules over {SOFT_LINES} lines (look for a second concept): "
            + ", ".join(f"{m} ({n})" for m, n in long[:8])
        )
