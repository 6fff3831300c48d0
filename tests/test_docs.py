"""The documentation site builds with warnings as errors, and its gallery runs every example."""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NEEDED = ("sphinx", "numpydoc", "sphinx_gallery", "myst_parser")
MISSING = [name for name in NEEDED if importlib.util.find_spec(name) is None]


@pytest.mark.slow
def test_docs_build_with_warnings_as_errors(tmp_path):
    if MISSING:
        if os.environ.get("CI") == "true":
            pytest.fail(
                f"the docs extra is not installed ({', '.join(MISSING)}): pip install -e .[docs]"
            )
        pytest.skip(f"needs the docs extra: pip install -e .[docs] (missing {', '.join(MISSING)})")
    # Build a fresh copy of docs/, so that the gallery runs every example (no cached results).
    source = tmp_path / "docs"
    shutil.copytree(
        ROOT / "docs",
        source,
        ignore=shutil.ignore_patterns(
            "auto_examples", "generated", "sg_execution_times.rst", "_build"
        ),
    )
    # The examples read PLANARGRASP_DATA or ../shared/data/mpeg7 and fall back to synthetic classes.
    env = {
        **os.environ,
        "PLANARGRASP_ROOT": str(ROOT),
        "PLANARGRASP_EXAMPLES_OUT": str(tmp_path),
        "MPLBACKEND": "Agg",
    }
    out = tmp_path / "html"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            str(source),
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-8000:]
    for page in ("index", "api", "conventions", "force_closure", "auto_examples/index"):
        assert (out / f"{page}.html").is_file(), page
    examples = sorted(p.stem for p in (ROOT / "examples").glob("plot_*.py"))
    assert examples
    for stem in examples:  # every example ran and its figure is on its page
        assert list((out / "_images").glob(f"sphx_glr_{stem}_00*.png")), stem
        assert "sphx-glr-single-img" in (out / "auto_examples" / f"{stem}.html").read_text()
    api = (out / "api.html").read_text()
    assert "estimate_grid" in api and "ShapeSet" in api
    generated = (out / "generated" / "planargrasp.estimators.grid.html").read_text()
    assert "Parameters" in generated and "Returns" in generated  # numpydoc rendered the sections
