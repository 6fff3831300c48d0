"""The package layout: folders that match the README's pipeline table, the formatter in charge.

Module length is a soft report (the terminal summary lists modules over 400 lines), never a
failure: a module grows until a second concept wants its own file.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "planargrasp"
SOFT_LINES = 400  # reported by the conftest's terminal summary, never a failure
MODULES = sorted(p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py"))
PY_TREES = [ROOT / d for d in ("src", "tests", "benchmarks", "examples", "docs")]
# `# fmt: skip` only with a reason on the same line (`# fmt: skip  # why`), and only a handful.
MAX_FMT_SKIPS = 5


def long_modules() -> list[tuple[str, int]]:
    """Modules over `SOFT_LINES` lines, longest first: a prompt to look for a second concept."""
    sizes = [(m, len((PACKAGE / m).read_text().splitlines())) for m in MODULES]
    return sorted(((m, n) for m, n in sizes if n > SOFT_LINES), key=lambda mn: -mn[1])


def test_formatter_is_not_bypassed_to_pack_lines():
    skips = [
        (p.relative_to(ROOT).as_posix(), i, line.strip())
        for tree in PY_TREES
        for p in tree.rglob("*.py")
        if ".venv" not in p.parts and "_build" not in p.parts
        for i, line in enumerate(p.read_text().splitlines(), start=1)
        if re.search(r"#\s*fmt:\s*(skip|off)", line)
    ]
    unexplained = [s for s in skips if not re.search(r"fmt: (skip|off)\s+#\s*\S", s[2])]
    assert not unexplained, unexplained
    assert len(skips) <= MAX_FMT_SKIPS, skips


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
