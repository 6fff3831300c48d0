"""End-to-end command-line timings: ``--help``, warm ``map`` and ``plan`` (20 bottles), a first run.

The floor rows are a process that loads one cached Numba kernel, and the same with the SciPy
modules and PIL the maps import: no warm command can be faster (issue 24's 0.7 s and 1 s).

Each command runs as a fresh process (what a user waits for); the baselines ``python -c pass``
and ``python -c "import numpy"`` are measured in the same run, so the figures can be compared
across machines and loads as ratios. ``--busy`` keeps one other core busy (a spinning process)
during the warm ``map``; ``--cold N`` also times N first runs of ``map`` and of ``plan``, each
with an empty Numba cache (``NUMBA_CACHE_DIR`` set to a fresh folder: what a fresh install
sees), and reports their median and slowest wall time and the median CPU time of the command
and the children it waits for. After each first run it waits for the image kernels' background
compile (`planargrasp.shape._image_ops`, started as the command ends) to finish, so that it
does not run beside the next one. ``--against SRC`` times the first runs of another source tree
too (``PYTHONPATH=SRC``, e.g. main's, unpacked with ``git archive``), alternating with this one
in each round, and the warm ``map --out`` of both trees in turns with the floor;
``--cold-only`` skips the warm rows.

``--bytecode`` lets the commands keep Python's bytecode cache (``__pycache__/*.pyc``), as a
user's install does: this project's sandbox sets ``PYTHONDONTWRITEBYTECODE=1``, so without
the flag every run compiles planargrasp's modules from source (about 0.1 s of a ``map``; the
installed packages, NumPy, SciPy and Numba, have their bytecode from pip either way).

Run: ``python benchmarks/bench_cli.py [--data DIR] [--repeat 5] [--busy] [--cold 3]
[--against SRC] [--cold-only] [--bytecode]``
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

from _common import REPO, default_data_dir, median_time

LOCK_NAME = "planargrasp-image-kernels.lock"  # planargrasp.shape._image_ops.LOCK_NAME

SPIN = "import time\nt = time.time()\nwhile time.time() - t < 600: pass\n"

# The floor of any command that runs a Numba kernel: the interpreter, NumPy, Numba and one
# cached kernel's load (Numba's first call sets up its compiler's registries, which imports
# scipy.linalg), then the SciPy modules the maps need (scipy.special, scipy.fft). The warm
# commands cannot be faster than this.
FLOOR_KERNEL = (
    "import numpy as np\n"
    "from numba import njit\n"
    "@njit(cache=True)\n"
    "def f(x):\n"
    "    return np.sum(x) + 1.0\n"
    "f(np.ones(3))\n"
)
FLOOR_LIBRARIES = "import scipy.special, scipy.fft, PIL.Image\n"


def _run(argv: list[str], env: dict[str, str] | None = None) -> None:
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


def _wait_for_background(cache: str, timeout: float = 600.0) -> None:
    """Wait until no process holds the image kernels' compile lock in ``cache``."""
    import fcntl

    for lock in Path(cache).rglob(LOCK_NAME):
        with open(lock) as f:
            deadline = time.monotonic() + timeout
            while True:
                try:
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        break
                    time.sleep(0.1)


def _first_run(argv: list[str], src: Path) -> tuple[float, float]:
    """Wall and CPU time (this command and the children it waits for) of ``argv`` on an empty
    Numba cache, with the package from ``src``."""
    import resource

    with tempfile.TemporaryDirectory(prefix="bench-cli-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(src)}
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        _run(argv, env=env)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        _wait_for_background(cache)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu


def _cold_rows(args, commands: dict[str, list[str]]) -> dict[str, float]:
    """``--cold``: the first runs of each command, of this tree and of ``--against``, the trees
    alternating within each round."""
    trees = {"": REPO / "src"}
    if args.against:
        trees[" [--against]"] = args.against.resolve()
    runs: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for _ in range(args.cold):
        for name, argv in commands.items():
            for label, src in trees.items():
                runs.setdefault((name, label), []).append(_first_run(argv, src))
    rows = {}
    for (name, label), times in runs.items():
        walls = [w for w, _ in times]
        rows[f"{name} first run{label}, median of {args.cold}"] = statistics.median(walls)
        rows[f"{name} first run{label}, slowest"] = max(walls)
        rows[f"{name} first run{label}, CPU s"] = statistics.median(c for _, c in times)
    return rows


def _chosen(args, commands: dict[str, list[str]]) -> dict[str, list[str]]:
    names = [n.strip() for n in args.cold_commands.split(",")]
    if not names or any(n not in commands for n in names):
        sys.exit(f"expected --cold-commands among {','.join(commands)}, got {args.cold_commands}")
    return {n: commands[n] for n in names}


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
    parser.add_argument("--against", type=Path, help="another source tree for --cold and map --out")
    parser.add_argument("--cold-only", action="store_true", help="only the --cold rows")
    parser.add_argument(
        "--cold-commands", default="map,plan", help="the commands --cold times (map,plan)"
    )
    parser.add_argument(
        "--bytecode",
        action="store_true",
        help="let Python keep its bytecode cache of planargrasp's modules, as an installed "
        "package has it (unsets PYTHONDONTWRITEBYTECODE, which this project's sandbox sets: "
        "without it each run compiles the modules' sources again)",
    )
    args = parser.parse_args()
    if args.bytecode:
        os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # the warm-up runs write the cache
    py = sys.executable
    cli = [py, "-m", "planargrasp"]
    bottles = sorted(str(p) for p in args.data.glob("bottle-*.png"))
    if len(bottles) != 20:
        sys.exit(f"expected 20 bottle-*.png in {args.data}, got {len(bottles)}")
    mapping = [*cli, "map", *bottles]
    planning = [*cli, "plan", *bottles, "--top", "5"]
    rows = {
        "python -c pass": median_time(lambda: _run([py, "-c", "pass"]), args.repeat),
        "python -c 'import numpy'": median_time(
            lambda: _run([py, "-c", "import numpy"]), args.repeat
        ),
    }
    if args.cold_only:
        rows |= _cold_rows(args, _chosen(args, {"map": mapping, "plan": planning}))
        _print(rows, args)
        return
    _run(mapping)  # warm the Numba cache and the OS file cache
    _run(planning)
    floor = tempfile.TemporaryDirectory(prefix="bench-cli-floor-")
    kernel = Path(floor.name) / "floor_kernel.py"
    kernel.write_text(FLOOR_KERNEL)
    with_libraries = Path(floor.name) / "floor_libraries.py"
    with_libraries.write_text(FLOOR_KERNEL + FLOOR_LIBRARIES)
    _run([py, str(kernel)])  # its cache
    _run([py, str(with_libraries)])
    out = Path(floor.name) / "maps.nc"
    jaw = [*planning, "--gripper", "parallel"]
    rows |= {
        "floor: one cached Numba kernel": median_time(lambda: _run([py, str(kernel)]), args.repeat),
        "floor: ... and scipy.special, scipy.fft, PIL": median_time(
            lambda: _run([py, str(with_libraries)]), args.repeat
        ),
        "planargrasp --help": median_time(lambda: _run([*cli, "--help"]), args.repeat),
        "planargrasp map (20 bottles, warm)": median_time(lambda: _run(mapping), args.repeat),
        "planargrasp map --out maps.nc (warm)": median_time(
            lambda: _run([*mapping, "--out", str(out)]), args.repeat
        ),
        "planargrasp plan (20 bottles, --top 5, warm)": median_time(
            lambda: _run(planning), args.repeat
        ),
        "planargrasp plan --gripper parallel (warm)": median_time(lambda: _run(jaw), args.repeat),
    }
    if args.against:  # map --out of both trees in turns, with the floor between
        env = {**os.environ, "PYTHONPATH": str(args.against.resolve())}
        _run([*mapping, "--out", str(out)], env=env)  # its caches
        times: dict[str, list[float]] = {}
        for _ in range(args.repeat):
            for label, argv, run_env in (
                ("planargrasp map --out (warm), in turns", [*mapping, "--out", str(out)], None),
                ("... [--against], in turns", [*mapping, "--out", str(out)], env),
                ("... the floor with the libraries, in turns", [py, str(with_libraries)], None),
            ):
                t0 = time.perf_counter()
                _run(argv, env=run_env)
                times.setdefault(label, []).append(time.perf_counter() - t0)
        rows |= {label: statistics.median(t) for label, t in times.items()}
    floor.cleanup()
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
        rows |= _cold_rows(args, _chosen(args, {"map": mapping, "plan": planning}))
    _print(rows, args)


def _print(rows: dict[str, float], args) -> None:
    base = rows["python -c 'import numpy'"]
    print(f"{'command':46s} {'median s':>9s} {'/ import numpy':>15s}")
    for name, seconds in rows.items():
        print(f"{name:46s} {seconds:9.3f} {seconds / base:15.1f}")
    flags = " --busy" * args.busy + f" --cold {args.cold}" * (args.cold > 0)
    flags += f" --against {args.against}" * bool(args.against) + " --cold-only" * args.cold_only
    flags += f" --cold-commands {args.cold_commands}" * (args.cold_commands != "map,plan")
    flags += " --bytecode" * args.bytecode
    print(f"command: python benchmarks/bench_cli.py --repeat {args.repeat}{flags}")
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
