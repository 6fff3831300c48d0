"""End-to-end command-line timings: ``--help``, warm ``map`` and ``plan`` (20 bottles), a first run.

Each command runs as a fresh process (what a user waits for); the baselines ``python -c pass``
and ``python -c "import numpy"`` are measured in the same run, so the figures can be compared
across machines and loads as ratios. ``--busy`` keeps one other core busy (a spinning process)
during the warm ``map``; ``--cold N`` also times N first runs, each with an empty Numba cache
(``NUMBA_CACHE_DIR`` set to a fresh folder: what a fresh install sees), and reports their
median and slowest.

Run: ``python benchmarks/bench_cli.py [--data DIR] [--repeat 5] [--busy] [--cold 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import default_data_dir, median_time

SPIN = "import time\nt = time.time()\nwhile time.time() - t < 600: pass\n"


def _run(argv: list[str], env: dict[str, str] | None = None) -> None:
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--busy", action="store_true", help="also time map with a core busy")
    parser.add_argument(
        "--cold",
        type=int,
        nargs="?",
        const=1,
        default=0,
        metavar="N",
        help="also time N first runs (1 if N is omitted)",
    )
    args = parser.parse_args()
    py = sys.executable
    cli = [py, "-m", "planargrasp"]
    bottles = sorted(str(p) for p in args.data.glob("bottle-*.png"))
    if len(bottles) != 20:
        sys.exit(f"expected 20 bottle-*.png in {args.data}, got {len(bottles)}")
    mapping = [*cli, "map", *bottles]
    planning = [*cli, "plan", *bottles, "--top", "5"]
    _run(mapping)  # warm the Numba cache and the OS file cache
    _run(planning)
    rows = {
        "python -c pass": median_time(lambda: _run([py, "-c", "pass"]), args.repeat),
        "python -c 'import numpy'": median_time(
            lambda: _run([py, "-c", "import numpy"]), args.repeat
        ),
        "planargrasp --help": median_time(lambda: _run([*cli, "--help"]), args.repeat),
        "planargrasp map (20 bottles, warm)": median_time(lambda: _run(mapping), args.repeat),
        "planargrasp plan (20 bottles, --top 5, warm)": median_time(
            lambda: _run(planning), args.repeat
        ),
    }
    if args.busy:
        spinner = subprocess.Popen([py, "-c", SPIN])
        try:
            time.sleep(0.5)
            rows["planargrasp map (warm, one core busy)"] = median_time(
                lambda: _run(mapping), args.repeat
            )
        finally:
            spinner.kill()
    if args.cold:
        firsts = []
        for _ in range(args.cold):
            with tempfile.TemporaryDirectory(prefix="bench-cli-") as cache:
                env = {**os.environ, "NUMBA_CACHE_DIR": cache}
                firsts.append(median_time(lambda env=env: _run(mapping, env=env), 1))
        rows["planargrasp map (first run, empty cache)"] = statistics.median(firsts)
        rows[f"planargrasp map (slowest of {args.cold} first runs)"] = max(firsts)
    base = rows["python -c 'import numpy'"]
    print(f"{'command':42s} {'median s':>9s} {'/ import numpy':>15s}")
    for name, seconds in rows.items():
        print(f"{name:42s} {seconds:9.3f} {seconds / base:15.1f}")
    flags = " --busy" * args.busy + f" --cold {args.cold}" * (args.cold > 0)
    print(f"command: python benchmarks/bench_cli.py --repeat {args.repeat}{flags}")


if __name__ == "__main__":
    main()
