"""Benchmark: a batch's plan pieces for both grippers, two `plan_grasps` against one
`plan_grasps_both` per class (issue 24).

Run:  OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_batch_pairs.py \\
          [--data DIR] [--classes apple,brick,...] [--resolution 360] [--epsilon 0,0.002]
          [--repeat 1]

As a batch worker runs them (`planargrasp.batch.tasks.plan_piece`): one thread
(``PlanSearch(threads=1)``), the default search, ``top`` 5, closure at ``mu = 1``, point
fingers with the default noise, each class loaded once. Per class and ``epsilon`` (0:
exhaustive; else ``PlanSearch(optimality=epsilon)``) the two ways alternate within each repeat:
``plan_grasps(gripper=independent)`` then ``plan_grasps(gripper=parallel)``, and
``plan_grasps_both``; the results are checked equal (the lattice's best values bit for bit, the
plans' centers, directions and probabilities exactly). Times are CPU seconds of the process
(one thread: its wall time on an idle core), so a loaded machine shifts them less; the ratio is
one pass over two passes (below 1: the pair is faster), per class (the least time of each way
over the repeats, the order of the two ways alternating) and over all classes.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

from _common import default_data_dir
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.planner import PlanSearch, plan_grasps, plan_grasps_both
from planargrasp.shape.classes import load_class

CLASSES = "apple,brick,crown,device9,HCircle,spring"
GRIPPERS = (Gripper.independent(), Gripper.parallel())


def _cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def _same(a, b) -> bool:
    """Whether two `PlanResult` values have the same lattice values and plans."""
    if not np.array_equal(a.where_values.best, b.where_values.best):
        return False
    if len(a.plans) != len(b.plans):
        return False
    return all(
        np.array_equal(p.center, q.center)
        and (p.theta1, p.theta2, p.probability) == (q.theta1, q.theta2, q.probability)
        for p, q in zip(a.plans, b.plans, strict=True)
    )


def _warm_up(data: str, name: str) -> None:
    """Load the kernels (numba cache) and imports before the first timing: a small search."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shapes = load_class(data, name)[:3]
    for eps in (None, 0.01):
        search = PlanSearch(threads=1, n_centers=20, mc_samples=10, optimality=eps)
        for g in GRIPPERS:
            plan_grasps(shapes, gripper=g, resolution=32, top=2, rng=0, search=search)
        plan_grasps_both(shapes, grippers=GRIPPERS, resolution=32, top=2, rng=0, search=search)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--classes", default=CLASSES)
    ap.add_argument("--resolution", type=int, default=360)
    ap.add_argument("--epsilon", default="0,0.002")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    epsilons = [float(e) for e in args.epsilon.split(",")]
    totals = {e: [0.0, 0.0] for e in epsilons}
    _warm_up(args.data, args.classes.split(",")[0])
    for name in args.classes.split(","):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            shapes = load_class(args.data, name)
        for eps in epsilons:
            search = PlanSearch(threads=1, optimality=eps or None)
            kw = dict(resolution=args.resolution, top=5, search=search)
            one, two = [], []
            for r in range(args.repeat):

                def two_runs(r=r, s=shapes, kw=kw):
                    return [plan_grasps(s, gripper=g, rng=r, **kw) for g in GRIPPERS]

                def pair(r=r, s=shapes, kw=kw):
                    return plan_grasps_both(s, grippers=GRIPPERS, rng=r, **kw)

                if r % 2 == 0:  # the order alternates: neither way always runs second
                    (t_two, sep), (t_one, both) = _cpu(two_runs), _cpu(pair)
                else:
                    (t_one, both), (t_two, sep) = _cpu(pair), _cpu(two_runs)
                if not all(_same(a, b) for a, b in zip(sep, both, strict=True)):
                    raise SystemExit(f"{name}, epsilon {eps}: the pair's results differ")
                one.append(t_one)
                two.append(t_two)
            a, b = min(one), min(two)
            totals[eps][0] += a
            totals[eps][1] += b
            print(
                f"{name:16s} epsilon {eps:<6g} pair {a:7.2f} s  two runs {b:7.2f} s  "
                f"ratio {a / b:.3f}",
                flush=True,
            )
    for eps, (a, b) in totals.items():
        print(
            f"all classes, epsilon {eps:g}: pair {a:.1f} s, two runs {b:.1f} s, ratio {a / b:.3f}"
            f" (saves {100 * (1 - a / b):.1f} %)"
        )
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
