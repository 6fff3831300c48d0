"""Dask is the ``batch`` extra: every other command works without it, and ``batch`` says which
extra to install (exit status 2, nothing written).

Each check runs in a child process where Dask cannot be imported: ``sys.modules["dask"]`` and
``sys.modules["distributed"]`` are None, which is how Python marks a module that must not load
(``import dask`` raises `ModuleNotFoundError`, ``importlib.util.find_spec`` answers None, as
for a package that is not installed), and the child calls `planargrasp.cli.main.main`.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planargrasp.shape.synthetic import write_class

_WITHOUT_DASK = """
import contextlib, io, json, sys
for name in ("dask", "distributed"):
    sys.modules[name] = None  # not importable, as when it is not installed
from planargrasp.cli.main import main

results = {}
for label, argv in json.loads(sys.argv[1]).items():
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    results[label] = {"code": code, "out": out.getvalue(), "err": err.getvalue()}
loaded = [m for m in sys.modules if m.split(".")[0] in ("dask", "distributed")]
print(json.dumps({"results": results, "dask_modules": [m for m in loaded if sys.modules[m]]}))
"""


def _without_dask(commands: dict[str, list[str]]) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _WITHOUT_DASK, json.dumps(commands)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def bottles(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("bottles")
    write_class(folder, "bottle", n=3, rng=1, size=96)
    return folder


def test_fit_map_and_plan_run_without_dask(bottles: Path, tmp_path: Path) -> None:
    images = [str(p) for p in sorted(bottles.glob("bottle-*.png"))]
    assert len(images) == 3
    maps = tmp_path / "maps.nc"
    got = _without_dask(
        {
            "fit": ["fit", "--json", *images],
            "map": ["map", *images, "--center", "0", "--resolution", "16", "--out", str(maps)],
            "plan": [
                "plan",
                *images,
                "--resolution",
                "16",
                "--n-centers",
                "12",
                "--check-samples",
                "16",
                "--top",
                "2",
                "--json",
            ],
        }
    )
    results = got["results"]
    for label, r in results.items():
        assert r["code"] == 0, (label, r["err"])
        assert "Traceback" not in r["err"]
    assert len(json.loads(results["fit"]["out"])) == 3
    assert maps.stat().st_size > 0
    assert 1 <= len(json.loads(results["plan"]["out"])["plans"]) <= 2
    assert got["dask_modules"] == []


def test_batch_without_dask_names_the_extra_and_writes_nothing(
    bottles: Path, tmp_path: Path
) -> None:
    store = tmp_path / "store"
    got = _without_dask({"batch": ["batch", str(bottles), "--out", str(store)]})
    r = got["results"]["batch"]
    assert r["code"] == 2
    lines = r["err"].splitlines()
    assert len(lines) == 1, r["err"]
    assert lines[0].startswith("planargrasp: error:")
    assert "pip install 'planargrasp[batch]'" in lines[0]
    assert "Traceback" not in r["err"] and r["out"] == ""
    assert not store.exists()
    assert list(tmp_path.iterdir()) == []


def test_the_batch_package_does_not_import_dask() -> None:
    """Dask is imported when a run starts, not by importing ``planargrasp.batch`` (nor the
    store, which ``atlas`` reads without Dask)."""
    code = (
        "import sys\n"
        "import planargrasp.batch, planargrasp.batch.engine, planargrasp.batch.tasks\n"
        "import planargrasp.batch.settings, planargrasp.batch.store, planargrasp.report.atlas\n"
        "import planargrasp.cli.main\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_run_batch_without_dask_raises_the_install_line(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "sys.modules['distributed'] = None\n"
        "from planargrasp.batch.engine import run_batch\n"
        "try:\n"
        "    run_batch({}, sys.argv[1])\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
    )
    store = tmp_path / "store"
    out = subprocess.run([sys.executable, "-c", code, str(store)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "pip install 'planargrasp[batch]'" in out.stdout
    assert not store.exists()
