"""Benchmark: both grippers in one pass against two single-gripper passes, in the same run
(issue 24).

Run:  OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_both_grippers.py
      [--data DIR] [--resolution 180] [--threads 2] [--repeat 3] [--cli-repeat 3] [--no-cli]

On the 20 MPEG-7 bottles, the default search (>= 200 centers, refinement, 200 Monte Carlo
draws, top 5), K = ``--resolution``:

* lattice maps: `center_maps_pair` (both point grippers from one set of contacts per center)
  against `center_maps` for the independent fingers plus `center_maps` for the parallel jaw;
* in-process: `plan_grasps_both` against ``plan_grasps(gripper=independent)`` plus
  ``plan_grasps(gripper=parallel)`` (the results are checked equal, their JSON exactly);
* command line: ``planargrasp plan bottle-*.png --top 5 --gripper independent,parallel --json``
  against the two runs ``--gripper independent`` and ``--gripper parallel`` (fresh processes,
  warm numba cache).

The two ways alternate within each repeat, and each line gives the median of ``--repeat``
and the ratio one pass / two passes (below 1: the one pass is faster).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
import warnings

import numpy as np

from _common import REPO, default_data_dir
from planargrasp._process import tune_allocator_once
from planargrasp.estimators.multicenter import center_maps, center_maps_pair
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.planner import PlanSearch, plan_grasps, plan_grasps_both
from planargrasp.shape.classes import load_class

GRIPPERS = (Gripper.independent(), Gripper.parallel())


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _line(what: str, one: list[float], two: list[float]) -> None:
    a, b = statistics.median(one), statistics.median(two)
    print(
        f"{what:34s} one pass {a:7.2f} s   two passes {b:7.2f} s   ratio {a / b:.3f}"
        f"   (runs: {', '.join(f'{t:.2f}' for t in one)} | {', '.join(f'{t:.2f}' for t in two)})"
    )


def lattice_maps(bottles, k: int, threads: int, repeat: int) -> None:
    splines = [s.spline for s in bottles]
    w = np.full(len(splines), 1 / len(splines))
    c = class_lattice(splines, w, n_centers=200).centers
    kw = dict(resolution=k, mu=1.0, threads=threads)
    center_maps_pair(splines, w, c[:2], grippers=GRIPPERS, **kw)  # warm the kernels
    for g in GRIPPERS:
        center_maps(splines, w, c[:2], gripper=g, **kw)
    one, two = [], []
    for _ in range(repeat):
        t, pair = _timed(lambda: center_maps_pair(splines, w, c, grippers=GRIPPERS, **kw))
        one.append(t)
        t, single = _timed(lambda: [center_maps(splines, w, c, gripper=g, **kw) for g in GRIPPERS])
        two.append(t)
        for a, b in zip(pair, single, strict=True):
            assert np.array_equal(a.best, b.best) and np.array_equal(a.peak_value, b.peak_value)
    _line(f"lattice maps ({len(c)} centers)", one, two)


def in_process(bottles, k: int, threads: int, repeat: int) -> None:
    search = PlanSearch(threads=threads)
    kw = dict(top=5, rng=0, resolution=k, search=search)
    plan_grasps_both(bottles, grippers=GRIPPERS, **kw)  # warm
    one, two = [], []
    for _ in range(repeat):
        t, both = _timed(lambda: plan_grasps_both(bottles, grippers=GRIPPERS, **kw))
        one.append(t)
        t, single = _timed(lambda: [plan_grasps(bottles, gripper=g, **kw) for g in GRIPPERS])
        two.append(t)
        assert [r.to_json() for r in both] == [r.to_json() for r in single]
    _line("plan_grasps_both vs 2 x plan_grasps", one, two)


def command_line(files: list[str], k: int, repeat: int) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    base = [sys.executable, "-m", "planargrasp", "plan", *files, "--top", "5", "--json"]
    base += ["--resolution", str(k)]

    def run(gripper: str) -> float:
        t, done = _timed(
            lambda: subprocess.run(
                [*base, "--gripper", gripper], env=env, capture_output=True, text=True
            )
        )
        if done.returncode:
            raise SystemExit(done.stderr)
        return t

    run("independent,parallel")  # warm the numba cache and the file system
    one, two = [], []
    for _ in range(repeat):
        one.append(run("independent,parallel"))
        two.append(run("independent") + run("parallel"))
    _line("plan --gripper independent,parallel", one, two)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--resolution", type=int, default=180)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cli-repeat", type=int, default=3)
    ap.add_argument("--no-cli", action="store_true")
    args = ap.parse_args()
    tune_allocator_once()
    from pathlib import Path

    files = sorted(str(p) for p in Path(args.data).glob("bottle-*.png"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bottles = load_class(args.data, "bottle")
    print(f"command: {' '.join(sys.argv)}")
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (1 and 5 min)")
    print(f"{len(bottles)} bottles, K = {args.resolution}, threads = {args.threads}")
    lattice_maps(bottles, args.resolution, args.threads, args.repeat)
    in_process(bottles, args.resolution, args.threads, args.repeat)
    if not args.no_cli:
        command_line(files, args.resolution, args.cli_repeat)
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (1 and 5 min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
