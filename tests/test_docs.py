"""The documentation site builds with warnings as errors, and its gallery runs every example."""

import html
import importlib.util
import os
import re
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
    _check_new_pages(out)
    examples = sorted(p.stem for p in (ROOT / "examples").glob("plot_*.py"))
    assert examples
    for stem in examples:  # every example ran and its figure is on its page
        assert list((out / "_images").glob(f"sphx_glr_{stem}_00*.png")), stem
        assert "sphx-glr-single-img" in (out / "auto_examples" / f"{stem}.html").read_text()
    api = (out / "api.html").read_text()
    assert "estimate_grid" in api and "ShapeSet" in api
    generated = (out / "generated" / "planargrasp.estimators.grid.html").read_text()
    assert "Parameters" in generated and "Returns" in generated  # numpydoc rendered the sections


def _text(page: Path) -> str:
    """The visible text of a rendered page (tags dropped, entities decoded, spaces collapsed)."""
    raw = re.sub(r"<(script|style)\b.*?</\1>", " ", page.read_text(), flags=re.S)
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", raw)).split())


def _options(parser) -> list[str]:
    return [s for a in parser._actions for s in a.option_strings]


def _check_new_pages(out: Path) -> None:
    """Issue 25's docs points, on the rendered site."""
    from planargrasp.cli.main import build_parser

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    from cli_reference import subcommands

    install = _text(out / "install.html")
    assert "pip install -e ." in install and "[batch]" in install and "PLANARGRASP_DATA" in install
    quick = _text(out / "quickstart.html")
    for step in (
        "1. One image",
        "2. A class of images",
        "3. Your gripper",
        "4. The same in Python",
    ):
        assert step in quick, step
    assert "planargrasp plan" in quick and "plan_grasps" in quick and "--plot plans.png" in quick
    # the CLI reference: every subcommand has its section, every option of each is listed
    cli = _text(out / "cli.html")
    parser = build_parser()
    subs = subcommands(parser)
    assert set(subs) >= {"fit", "map", "best", "plan", "reproduce", "batch", "atlas", "doctor"}
    sections = re.split(r"planargrasp (\w+) ¶", cli)
    found = dict(zip(sections[1::2], sections[2::2], strict=True))
    assert list(found) == list(subs), list(found)
    for name, sub in subs.items():
        for option in _options(sub):
            assert option in found[name], (name, option)
        for action in sub._actions:  # each option's help, as --help prints it
            if action.help and action.option_strings and action.nargs != 0:
                words = " ".join(action.help.split())[:40].split("%(")[0]
                assert words in found[name], (name, action.option_strings, words)
    # the schemas, and the README's pointer to planargrasp.cli.plan
    schemas = _text(out / "schemas.html")
    for word in ("plan --json", "schema_version", "pac_lower", "best --json", "NetCDF"):
        assert word in schemas, word
    assert "probability is the ranking key" in schemas  # cli.plan's docstring is on the page
    assert 'id="module-planargrasp.cli.plan"' in (out / "schemas.html").read_text()
    # the gallery: the planner and friction examples; the index is not raw Markdown
    gallery = _text(out / "auto_examples" / "index.html")
    assert "# Examples" not in gallery and "```" not in gallery
    for stem in ("plot_plan_grasps", "plot_friction_and_epsilon"):
        assert (out / "auto_examples" / f"{stem}.html").is_file(), stem
    assert "PlanResult(grid, parallel" in _text(out / "auto_examples" / "plot_plan_grasps.html")
    # API summaries are whole sentences, not cut after an abbreviation
    for page in [out / "api.html", *sorted((out / "generated").glob("*.html"))]:
        cells = re.findall(r"<td><p>(.*?)</p></td>", page.read_text(), flags=re.S)
        for cell in cells:
            summary = html.unescape(re.sub(r"<[^>]+>", "", cell)).strip()
            assert not re.search(r"\b(Eqs?|Figs?|Sec)\.$", summary), (page.name, summary)
    # a correct footer and a code column that scrolls instead of overflowing
    index = (out / "index.html").read_text()
    footer = _text(out / "index.html").rsplit("Quick search", 1)[-1]
    assert "2026, planargrasp developers" in footer and "©. |" not in footer
    assert "custom.css" in index
    css = (out / "_static" / "custom.css").read_text()
    assert "overflow-x: auto" in css


def test_cli_reference_lists_every_option():
    """The generator (docs/_ext/cli_reference.py) walks the real parser: nothing is left out."""
    if importlib.util.find_spec("sphinx") is None:
        pytest.skip("needs the docs extra (sphinx)")
    from planargrasp.cli.main import build_parser

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    from cli_reference import cli_reference_rst, subcommands

    parser = build_parser()
    text = cli_reference_rst(parser)
    for name, sub in subcommands(parser).items():
        assert f"planargrasp {name}\n" in text
        for option in _options(sub):
            assert f"``{option}" in text or f", {option}" in text, (name, option)


def test_quickstart_python_runs(mpeg7_dir, tmp_path):
    """The quickstart's Python block runs as written (data folder and outputs redirected)."""
    text = (ROOT / "docs" / "quickstart.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    code = blocks[0].replace('"../shared/data/mpeg7"', repr(str(mpeg7_dir)))
    code += "\nprint(text[:40])\n"
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT / "src")}
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    lines = result.stdout.splitlines()
    assert lines[0].startswith("PlanResult(grid, parallel, mu=1, variance=0.05, 3 plans over ")
    assert lines[1].strip().startswith("GraspPlan(#1 P=")
    assert (tmp_path / "plans.png").stat().st_size > 10_000
    assert '"schema_version": 2' in result.stdout
