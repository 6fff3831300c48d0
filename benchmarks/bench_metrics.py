"""Benchmark: grid maps under a friction law and epsilon maps, against the fixed-mu map.

Run:  .venv/bin/python benchmarks/bench_metrics.py [--data DIR] [--repeat N]

For the 20 MPEG-7 bottles and the 20 keys at the centroid, a 360 x 360 independent-finger map
(variance 0.05 rad^2, with the K/2 discretization check) at a fixed ``mu = 0.5`` (the baseline,
measured in the same run, interleaved), under ``normal:0.5,0.1`` and ``uniform:0.3,0.9``, and
the expected Ferrari-Canny epsilon (L1 and L-infinity) and ``P(epsilon >= 0.1)`` at
``mu = 0.5``. Median of ``repeat`` runs each; ratios to the baseline (targets: a law <= 1.5x,
an epsilon map <= 3x).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from _common import default_data_dir, median_time
from planargrasp.errors import ShapeWarning
from planargrasp.estimators.grid import grid_map
from planargrasp.grasp.metric import Metric
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.shapes import ShapeSet

CASES = (
    ("fixed mu = 0.5 (baseline)", Metric.closure(0.5)),
    ("friction normal:0.5,0.1", Metric.closure(friction="normal:0.5,0.1")),
    ("friction uniform:0.3,0.9", Metric.closure(friction="uniform:0.3,0.9")),
    ("expected epsilon, L1", Metric.epsilon(0.5)),
    ("expected epsilon, L-inf", Metric.epsilon(0.5, norm="linf")),
    ("P(epsilon >= 0.1), L1", Metric.epsilon(0.5, threshold=0.1)),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(default_data_dir()))
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--resolution", type=int, default=360)
    args = parser.parse_args()
    k = args.resolution
    print(f"command: .venv/bin/python benchmarks/bench_metrics.py --repeat {args.repeat}")
    for name in ("bottle", "key"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = ShapeSet.from_aligned(load_class(args.data, name))

        def make(kw, shapes=shapes):
            return lambda: grid_map(shapes, np.zeros(2), metric=kw, resolution=k)

        runs = {label: make(kw) for label, kw in CASES}
        for run in runs.values():  # compile and warm up
            run()
        times = {label: [] for label in runs}
        for _ in range(args.repeat):  # interleaved, so load changes hit every case alike
            for label, run in runs.items():
                times[label].append(median_time(run, 1))
        base = float(np.median(times[CASES[0][0]]))
        for label, _ in CASES:
            t = float(np.median(times[label]))
            print(f"20 {name}s, {k} x {k}: {label:28s} {t * 1e3:7.1f} ms  {t / base:5.2f}x")


if __name__ == "__main__":
    main()
