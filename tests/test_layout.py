"""The package layout: small modules, and folders that match the README's pipeline table."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "planargrasp"
MAX_LINES = 400
# Issue 13: modules over the limit that other open changes split (spline, the grid kernels and
# nodes) or that grew past it with their numpydoc sections (planning/maps.py, whose owner splits
# it). The lead empties this set when those changes land.
MODULES = sorted(p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py"))


def _lines(relative: str) -> int:
    return len((PACKAGE / relative).read_text().splitlines())


@pytest.mark.parametrize("module", MODULES)
def test_module_is_small(module):
    assert _lines(module) <= MAX_LINES, f"{module}: {_lines(module)} lines > {MAX_LINES}"


def _readme_table() -> dict[str, set[str]]:
    """``{stage: {modules}}`` from the README's table rows ``| `stage/` | `a`, `b` | ... |``."""
    table = {}
    for line in (ROOT / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 2 and (m := re.fullmatch(r"`(\w+)/`", cells[0])):
            table[m.group(1)] = set(re.findall(r"`(\w+)`", cells[1]))
    return table


def test_subpackages_match_readme_table():
    table = _readme_table()
    folders = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert set(table) == folders
    for stage, listed in table.items():
        public = {
            p.stem
            for p in (PACKAGE / stage).glob("*.py")
            if not p.stem.startswith("_")  # private kernels and helpers are not stages
        }
        assert listed == public, stage


def test_readme_table_follows_the_data_flow():
    # The stages appear in pipeline order, the command line last.
    order = ["shape", "uncertainty", "grasp", "estimators", "planning", "report", "cli"]
    assert [s for s in _readme_table() if s in order] == order
