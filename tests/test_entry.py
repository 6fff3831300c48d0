"""The console entry point ends the process with ``os._exit`` after flushing: what it printed is
complete and its status is the command's."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from planargrasp.shape.synthetic import write_class


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planargrasp", *args],
        capture_output=True,
        text=True,
        timeout=300,
        **kw,
    )


def test_output_is_complete_and_the_status_kept(tmp_path: Path):
    images = [str(p) for p in write_class(tmp_path, "bottle", n=12, rng=3, size=96)]
    done = _cli("fit", *images, "--json")
    assert done.returncode == 0, done.stderr
    records = json.loads(done.stdout)  # the whole document arrived
    assert len(records if isinstance(records, list) else records["records"]) == 12
    with open(tmp_path / "out.json", "w") as f:  # a file, fully buffered: flushed too
        code = subprocess.run(
            [sys.executable, "-m", "planargrasp", "fit", *images, "--json"], stdout=f, timeout=300
        ).returncode
    assert code == 0 and json.loads((tmp_path / "out.json").read_text()) == records
    bad = _cli("map", str(tmp_path / "missing.png"))
    assert bad.returncode == 2 and "planargrasp: error:" in bad.stderr
    assert _cli("--version").returncode == 0
