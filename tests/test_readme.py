"""The README's Python example prints what its comments say (issue 25's README point).

The block after ``## Python`` is run as written (its data path pointed at the test data), and
each ``# ...`` comment line right below a ``print`` is compared with what that print wrote.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _python_block() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python", 1)[1]
    return re.search(r"```python\n(.*?)```", section, flags=re.S).group(1)


def _expected(block: str) -> list[str]:
    lines = block.splitlines()
    return [
        nxt[2:]
        for line, nxt in zip(lines, lines[1:], strict=False)
        if line.startswith("print(") and nxt.startswith("# ")
    ]


def test_the_readme_example_prints_its_comments(mpeg7_dir, tmp_path):
    block = _python_block().replace('"../shared/data/mpeg7"', repr(str(mpeg7_dir)))
    expected = _expected(block)
    assert len(expected) == 4  # every print has its output below it
    script = tmp_path / "readme_example.py"
    script.write_text(block)
    done = subprocess.run(
        [sys.executable, "-W", "ignore", str(script)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == expected
