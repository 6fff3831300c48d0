"""Benchmark: the planner under a metric (friction law, epsilon) against closure at a fixed mu.

Run:  .venv/bin/python benchmarks/bench_plan_metrics.py [--data DIR] [--centers 40] [--k 360]

* Multi-center maps (`planargrasp.estimators.multicenter.center_maps`) of the 20 MPEG-7
  bottles at ``--centers`` lattice centers, ``--k`` directions: fixed ``mu = 0.5`` (the
  baseline, measured in the same run, on ``--threads`` center threads), the Dex-Net law
  ``normal:0.5,0.1``, the expected epsilon and ``P(epsilon >= 0.1)`` (the metric path: centers
  one at a time, the kernels on Numba's threads).
* The whole `plan_grasps` (``--plan-k`` directions, 100 lattice centers) under the same metrics.

Ratios are against the baseline of the same run; absolute times depend on the machine's load.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import default_data_dir
from planargrasp._process import tune_allocator_once
from planargrasp.estimators._multi_metrics import prepare
from planargrasp.estimators.metrics import Quality
from planargrasp.estimators.multicenter import center_maps, default_threads
from planargrasp.grasp.friction import parse_friction
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class

LAW = parse_friction("normal:0.5,0.1")
METRICS = {
    "fixed mu = 0.5": Metric.closure(0.5),
    "law normal:0.5,0.1": Metric.closure(friction=LAW),
    "expected epsilon": Metric.epsilon(0.5),
    "P(epsilon >= 0.1)": Metric.epsilon(0.5, threshold=0.1),
}
GRID = {
    "fixed mu = 0.5": (None, None),
    "law normal:0.5,0.1": (LAW, None),
    "expected epsilon": (None, Quality()),
    "P(epsilon >= 0.1)": (None, Quality(epsilon0=0.1)),
}


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def maps(splines, w, centers, k: int, threads: int) -> None:
    for gripper in ("independent", "parallel"):
        noise = Gripper.from_name(gripper, variance=0.05)
        base = None
        for name, (law, quality) in GRID.items():
            metric = prepare(law, quality, 0.5)

            def run(c=centers, metric=metric, noise=noise):
                return center_maps(
                    splines,
                    w,
                    c,
                    resolution=k,
                    mu=0.5,
                    gripper=noise,
                    threads=threads,
                    metric=metric,
                )

            center_maps(
                splines, w, centers[:1], resolution=16, mu=0.5, gripper=noise, metric=metric
            )  # compile / load the kernels
            t, cm = _timed(run)
            base = t if base is None else base
            print(
                f"center_maps {gripper:11s} {name:20s}: {t:7.2f} s for {len(centers)} "
                f"centers ({1e3 * t / len(centers):6.1f} ms/center) = {t / base:4.2f}x fixed; "
                f"best {cm.best.max():.4f}"
            )


def planner(bottles, k: int, threads: int) -> None:
    for gripper in ("independent", "parallel"):
        for options in METRICS.values():  # warm: compile or load every kernel the planner uses
            plan_grasps(
                bottles[:2],
                gripper=Gripper.from_name(gripper),
                metric=options,
                resolution=16,
                top=1,
                rng=0,
                search=PlanSearch(n_centers=4, mc_samples=2),
            )
        base = None
        for name, options in METRICS.items():
            t, res = _timed(
                lambda g=gripper, o=options: plan_grasps(
                    bottles,
                    gripper=Gripper.from_name(g),
                    metric=o,
                    resolution=k,
                    rng=0,
                    search=PlanSearch(n_centers=100, threads=threads),
                )
            )
            base = t if base is None else base
            p = res.plans[0]
            print(
                f"plan_grasps {gripper:11s} {name:20s}: {t:7.2f} s = {t / base:4.2f}x fixed; "
                f"best {p.probability:.4f}, MC [{p.mc_lower:.4f}, {p.mc_upper:.4f}] "
                f"({p.mc_interval})"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--centers", type=int, default=40)
    ap.add_argument("--k", type=int, default=360)
    ap.add_argument("--plan-k", type=int, default=180)
    ap.add_argument("--threads", type=int, default=default_threads())
    args = ap.parse_args()
    tune_allocator_once()  # the process edge, as the command line does
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bottles = load_class(args.data, "bottle")
    splines = [s.spline for s in bottles]
    w = np.full(len(splines), 1 / len(splines))
    lattice = class_lattice(splines, w)
    c = lattice.centers[:: max(1, len(lattice.centers) // args.centers)][: args.centers]
    print(
        f"20 bottles, {len(c)} centers, K = {args.k}, {args.threads} threads; command: "
        f"python benchmarks/bench_plan_metrics.py --centers {args.centers} --k {args.k} "
        f"--plan-k {args.plan_k} --threads {args.threads}"
    )
    maps(splines, w, c, args.k, args.threads)
    planner(bottles, args.plan_k, args.threads)


if __name__ == "__main__":
    main()
