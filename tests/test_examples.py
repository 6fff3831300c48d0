"""Every gallery script in examples/ runs and writes a PNG, with and without the MPEG-7 data."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


def _run(script: Path, tmp_path: Path, **env: str) -> None:
    env = {**os.environ, "PLANARGRASP_EXAMPLES_OUT": str(tmp_path), "MPLBACKEND": "Agg", **env}
    result = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert list(tmp_path.glob("*.png")), f"{script.name} wrote no PNG:\n{result.stdout}"
    assert result.stdout.strip(), f"{script.name} printed nothing"


def test_examples_found():
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    _run(script, tmp_path)


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_on_synthetic_classes(script, tmp_path):
    """A missing data folder falls back to the built-in seeded classes."""
    _run(script, tmp_path, PLANARGRASP_DATA=str(tmp_path / "no-such-folder"))
