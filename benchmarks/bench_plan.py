"""Benchmark: the grasp planner on the 20 MPEG-7 bottles (and keys), against the per-center loop.

Run:  .venv/bin/python benchmarks/bench_plan.py [--data DIR] [--threads 2] [--baseline 40]
      [--repeat 3]

* Exhaustive maps over the default lattice (>= 200 centers x 360 x 360 independent directions;
  360 jaw angles): `planargrasp.estimators.multicenter.center_maps` on ``--threads`` threads,
  against the baseline measured in the same run: `planargrasp.estimators.grid.grid_map`
  called once per center (as before the planner; with its default K/2 discretization check) on
  ``--baseline`` of the centers, per center.
* The whole `plan_grasps` (lattice, maps, suppression, refinement, Monte Carlo check, frames).
* The PAC search under an affine shape model is in `bench_pac.py`.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import default_data_dir
from planargrasp._process import tune_allocator_once
from planargrasp.estimators.grid import grid_map
from planargrasp.estimators.multicenter import center_maps
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class


def _load(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_class(folder, name)


RESOLUTION = 360  # the planner as timed in earlier rounds (its default is now 180)


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def exhaustive(bottles, threads: int, n_baseline: int, repeat: int) -> None:
    splines = [s.spline for s in bottles]
    w = np.full(len(splines), 1 / len(splines))
    lattice = class_lattice(splines, w)
    c = lattice.centers
    print(f"lattice: {len(c)} centers, spacing {lattice.spacing:.3f} (class units)")
    for gripper in ("independent", "parallel"):
        noise = Gripper.from_name(gripper, variance=0.05)
        center_maps(splines, w, c[:2], resolution=360, mu=1.0, gripper=noise, threads=threads)
        grid_map(splines, c[0], gripper=noise, resolution=360)  # warm both
        runs = [
            _timed(
                lambda noise=noise: center_maps(
                    splines, w, c, resolution=360, mu=1.0, gripper=noise, threads=threads
                )
            )
            for _ in range(repeat)
        ]
        times = sorted(t for t, _ in runs)
        t_new, cm = float(np.median(times)), runs[0][1]
        sub = c[:: max(1, len(c) // n_baseline)][:n_baseline]
        t_base, _ = _timed(
            lambda noise=noise, sub=sub: [
                grid_map(splines, x0, gripper=noise, resolution=360) for x0 in sub
            ]
        )
        per_base, per_new = t_base / len(sub), t_new / len(c)
        print(
            f"{gripper:11s}: multicenter {t_new:.2f} s (median of {repeat}; min "
            f"{times[0]:.2f}, max {times[-1]:.2f}) for {len(c)} centers "
            f"({1e3 * per_new:.1f} ms/center, {threads} threads); per-center loop "
            f"{1e3 * per_base:.1f} ms/center (on {len(sub)}; {per_base * len(c):.2f} s for "
            f"all) -> {per_base / per_new:.1f}x; best {cm.best.max():.4f}"
        )


def whole_planner(bottles, keys, threads: int) -> None:
    for name, shapes, gripper in (
        ("bottles", bottles, "independent"),
        ("bottles", bottles, "parallel"),
        ("keys", keys, "parallel"),
    ):
        t, res = _timed(
            lambda s=shapes, g=gripper: plan_grasps(
                s,
                gripper=Gripper.from_name(g),
                resolution=RESOLUTION,
                rng=0,
                search=PlanSearch(threads=threads),
            )
        )
        p = res.plans[0]
        print(
            f"plan_grasps {name} {gripper}: {t:.2f} s, best P = {p.probability:.4f} at "
            f"({p.center[0]:+.3f}, {p.center[1]:+.3f}), MC [{p.mc_lower:.4f}, "
            f"{p.mc_upper:.4f}]"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--baseline", type=int, default=40, help="centers timed in the baseline")
    ap.add_argument("--repeat", type=int, default=3, help="runs of the exhaustive maps")
    args = ap.parse_args()
    tune_allocator_once()  # the process edge, as the command line does
    bottles, keys = _load(args.data, "bottle"), _load(args.data, "key")
    exhaustive(bottles, args.threads, args.baseline, args.repeat)
    whole_planner(bottles, keys, args.threads)
    print(
        f"command: .venv/bin/python benchmarks/bench_plan.py --threads {args.threads} "
        f"--baseline {args.baseline} --repeat {args.repeat}"
    )


if __name__ == "__main__":
    main()
