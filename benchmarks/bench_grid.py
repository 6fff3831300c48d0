"""Benchmark: the exact-grid estimator on the 20 MPEG-7 bottles (and keys) at the centroid.

Run:  .venv/bin/python benchmarks/bench_grid.py [--data DIR] [--repeat N]

* Map time: a 360 x 360 independent-finger map and the 360-direction parallel-jaw map (mu = 1,
  variance 0.05 rad^2), with and without the K/2 discretization check, median of ``repeat``;
  with Numba's default threads and with one thread.
* Equal accuracy: Monte Carlo (`estimate_mc`) with 500 noise samples per shape (n = 10 000
  per plan: standard error <= 0.005) on a 6 x 6 plan grid; time per plan against the grid map's
  time per cell. The grid's own error at K = 360 (its discretization estimate) is below that.
* Memory at K = 1024 (independent fingers, with the check), in a fresh process: tracemalloc
  peak of NumPy allocations and the growth of the resident set (ru_maxrss).
* Kernel rate: pair tests per second of the all-pairs kernel, against a bare vectorized
  pair-test loop on the same contacts (the physical limit of this formulation).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numba
import numpy as np

from _common import default_data_dir, median_time
from planargrasp.errors import ShapeWarning
from planargrasp.estimators._accumulation import accumulate_independent
from planargrasp.estimators._cell_area import closes
from planargrasp.estimators._grid_nodes import grid_contacts, stacked
from planargrasp.estimators.grid import grid_map
from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.shapes import ShapeSet

INDEPENDENT = Gripper.independent(variance=0.05)
PARALLEL = Gripper.parallel(variance=0.05)
CENTER = np.zeros(2)  # the aligned centroid

MEMORY_SCRIPT = """
import resource, sys, tracemalloc, warnings
import numpy as np
from planargrasp.shape.classes import load_class
from planargrasp.estimators.grid import grid_map
from planargrasp.uncertainty.shapes import ShapeSet
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    shapes = ShapeSet.from_aligned(load_class(sys.argv[1], "bottle"))
grid_map(shapes, [0.0, 0.0], resolution=16)  # load the compiled kernels
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
tracemalloc.start()
grid_map(shapes, [0.0, 0.0], resolution=1024)
peak = tracemalloc.get_traced_memory()[1]
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(peak / 2**20, (after - before) / 2**10, after / 2**10)
"""


@numba.njit(cache=True)
def bare_pairs(pt: np.ndarray, nr: np.ndarray, mu: float, out: np.ndarray) -> None:
    """The pair test alone on the upper triangle of each shape (vectorized inner loop)."""
    for m in range(pt.shape[0]):
        px = np.ascontiguousarray(pt[m, :, 0])
        py = np.ascontiguousarray(pt[m, :, 1])
        nx = np.ascontiguousarray(nr[m, :, 0])
        ny = np.ascontiguousarray(nr[m, :, 1])
        k = px.size
        for i in range(k):
            row = out[i, i:]
            qx, qy, mx, my = px[i:], py[i:], nx[i:], ny[i:]
            for j in range(k - i):
                row[j] = closes(px[i], py[i], nx[i], ny[i], qx[j], qy[j], mx[j], my[j], mu)


def _maps(shapes: ShapeSet, repeat: int, resolution: int = 360) -> dict[str, float]:
    out = {}
    for check in (True, False):
        for label, noise in (("independent", INDEPENDENT), ("parallel", PARALLEL)):
            run = lambda noise=noise, check=check: grid_map(  # noqa: E731
                shapes, CENTER, gripper=noise, resolution=resolution, error_estimate=check
            )
            out[label, check] = median_time(run, repeat)
        both = lambda check=check: [  # noqa: E731
            grid_map(shapes, CENTER, gripper=n, resolution=resolution, error_estimate=check)
            for n in (INDEPENDENT, PARALLEL)
        ]
        out["both", check] = median_time(both, repeat)
    return out


def _class_rows(name: str, shapes: ShapeSet, repeat: int, k: int = 360) -> list[tuple]:
    rows = []
    for noise in (INDEPENDENT, PARALLEL):  # compile and warm up
        grid_map(shapes, CENTER, gripper=noise, resolution=k)
    gm = grid_map(shapes, CENTER, gripper=INDEPENDENT, resolution=k)
    default = _maps(shapes, repeat, k)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        single = _maps(shapes, repeat, k)
    finally:
        numba.set_num_threads(threads)
    for key, label in (
        (("independent", True), f"{k} x {k} map, independent"),
        (("parallel", True), f"{k} map, parallel jaw"),
        (("both", True), "both grippers"),
        (("both", False), "both grippers, no K/2 check"),
    ):
        rows.append(
            (
                f"20 {name}s: {label}",
                f"{default[key] * 1e3:.1f} ms",
                f"{single[key] * 1e3:.1f} ms on 1 thread",
            )
        )
    # Equal accuracy: Monte Carlo with standard error <= 0.005 per plan.
    theta = 2 * np.pi * np.arange(6) / 6 + 0.1
    t1, t2 = np.meshgrid(theta, theta, indexing="ij")

    def mc():
        return estimate_mc(shapes, CENTER, t1, t2, gripper=INDEPENDENT, n_samples=500, rng=0)

    mc()
    t_mc = median_time(mc, max(3, repeat // 2))
    est = mc()
    per_cell_mc = t_mc / t1.size
    per_cell_grid = default["independent", True] / k**2
    p = gm.at(t1, t2)
    z = np.abs(est.probability - p) / np.sqrt(np.maximum(p * (1 - p), 1e-4) / est.n_samples)
    rows += [
        (
            f"20 {name}s: MC, n = {est.n_samples}/plan, 6 x 6 plans",
            f"{t_mc * 1e3:.0f} ms = {per_cell_mc * 1e3:.2f} ms/plan",
            f"max SE {est.std_error.max():.4f}; max |MC - grid| "
            f"{np.abs(est.probability - p).max():.4f}, {np.mean(z > 2):.0%} of plans beyond 2 SE",
        ),
        (
            f"20 {name}s: grid per cell (with check)",
            f"{per_cell_grid * 1e6:.3f} us/cell",
            f"{per_cell_mc / per_cell_grid:,.0f}x MC per plan; grid error estimate "
            f"{gm.discretization_error:.4f} (max), {gm.discretization_rms:.5f} (RMS)",
        ),
    ]
    # Kernel rate against the bare pair test (one thread, K = 360, all shapes at once).
    splines, _ = shapes.enumerate()
    parts = [grid_contacts(s, CENTER, (k,), False)[0] for s in splines]
    pt, nr, nsub, start, qp, qn = stacked(parts)
    w = np.full(len(parts), 1 / len(parts))
    raw, cell, out = np.zeros((k, k)), np.zeros((k, k)), np.zeros((k, k), dtype=np.uint8)
    plain = (pt, nr, np.ones_like(nsub), np.full_like(start, -1), qp[:0], qn[:0], 1.0, w)
    full = (pt, nr, nsub, start, qp, qn, 1.0, w)
    accumulate_independent(*plain, raw, cell)
    bare_pairs(pt, nr, 1.0, out)
    numba.set_num_threads(1)
    try:
        t_bare = median_time(lambda: bare_pairs(pt, nr, 1.0, out), repeat)
        t_plain = median_time(lambda: accumulate_independent(*plain, raw, cell), repeat)
        t_full = median_time(lambda: accumulate_independent(*full, raw, cell), repeat)
    finally:
        numba.set_num_threads(threads)
    pairs = len(parts) * k * (k + 1) / 2
    nodes = np.mean([p.node_point.shape[0] for p in parts])
    rows += [
        (
            f"20 {name}s: bare pair test, K(K+1)/2 per shape",
            f"{t_bare * 1e3:.2f} ms",
            f"{pairs / t_bare / 1e9:.2f} G pairs/s (the limit)",
        ),
        (
            f"20 {name}s: kernel, cell averages without refinement",
            f"{t_plain * 1e3:.2f} ms",
            f"{pairs / t_plain / 1e9:.2f} G pairs/s",
        ),
        (
            f"20 {name}s: kernel, adaptive refinement (default)",
            f"{t_full * 1e3:.2f} ms",
            f"{pairs / t_full / 1e9:.2f} G pairs/s; {nodes:.0f} nodes/shape",
        ),
    ]
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()

    rows: list[tuple] = []
    for name in ("bottle", "key"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = ShapeSet.from_aligned(load_class(args.data, name))
        rows += _class_rows(name, shapes, args.repeat)

    memory = subprocess.run(
        [sys.executable, "-c", MEMORY_SCRIPT, str(args.data)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    peak, growth, total = (float(v) for v in memory)
    rows.append(
        (
            "20 bottles: 1024 x 1024 map, memory",
            f"{peak:.0f} MiB NumPy peak (tracemalloc)",
            f"+{growth:.0f} MiB resident ({total:.0f} MiB process)",
        )
    )

    print(
        f"grid estimator, mu = 1, variance 0.05 rad^2, center = aligned centroid; "
        f"{os.cpu_count()} CPUs, numba {numba.get_num_threads()} threads "
        f"({numba.threading_layer()}); median of {args.repeat}"
    )
    print("| what | time / size | notes |\n|---|---|---|")
    for what, value, note in rows:
        print(f"| {what} | {value} | {note} |")
    print(f"\nreproduce: .venv/bin/python benchmarks/bench_grid.py --data {args.data}")


if __name__ == "__main__":
    main()
