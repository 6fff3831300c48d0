"""Benchmark: ``batch --plan`` with the epsilon-optimal screen against the exhaustive planner,
in the same run (issue 24).

Run:  .venv/bin/python benchmarks/bench_batch_epsilon.py [--data DIR] [--every 15]
      [--classes a,b,...] [--resolution 360] [--epsilon 0.002] [--workers 2]

Work: a subset of the MPEG-7 classes (every ``--every``-th in name order, or ``--classes``),
all their images, 11 centers (c = -1 .. 1), both grippers at K = ``--resolution``, with the
planner (``plan=True``: maps and one `plan_grasps` per class and gripper), on a local cluster
of ``--workers`` workers (`planargrasp.batch.engine.run_batch`: cluster start, warm-up and store
writes included). Four runs in the order exhaustive, screened, screened, exhaustive (so a drift
of the machine's load weighs on both alike); the figures are the sums over each setting's two
runs. The rank-1 plans of the two settings are compared (after refinement and the Monte Carlo
check: informative only, the guarantee is on the lattice search; ``bench_epsilon_planner.py``
checks it). The 60-class figure is an extrapolation: the subset's time per class times 60.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import default_data_dir
from planargrasp.batch.engine import run_batch
from planargrasp.batch.settings import batch_settings, discover_classes
from planargrasp.batch.store import BatchStore
from planargrasp.planning.centers import WIDE_OFFSETS


def run(settings: dict, workers: int) -> tuple[float, dict[str, tuple[float, int, int]]]:
    """Wall seconds, and per plan piece its rank-1 P, centers pruned, candidates."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        report = run_batch(settings, Path(tmp) / "store", workers=workers)
        wall = time.perf_counter() - t0
        if report.failed_classes:
            raise SystemExit(f"failed classes: {report.failed_classes}")
        store = BatchStore.open(Path(tmp) / "store")
        plans = {}
        for piece in store.pieces("plans"):
            ds = store.load_piece(piece)
            pruned = int(ds.attrs.get("centers_pruned", 0))
            plans[piece] = (float(ds["probability"].values[0]), pruned, int(ds.attrs["n_centers"]))
    return wall, plans


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=default_data_dir())
    ap.add_argument("--every", type=int, default=15, help="every N-th class in name order")
    ap.add_argument("--classes", default=None, help="comma-separated names (instead of --every)")
    ap.add_argument("--resolution", type=int, default=360)
    ap.add_argument("--epsilon", type=float, default=0.002)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    every = discover_classes(args.data)
    classes = args.classes.split(",") if args.classes else every[:: args.every]
    print(f"command: {' '.join(sys.argv)}")
    print(
        f"{len(classes)} of {len(every)} classes ({', '.join(classes)}), 11 centers, both "
        f"grippers, K = {args.resolution}, {args.workers} workers, epsilon = {args.epsilon}",
        flush=True,
    )
    settings = {
        eps: batch_settings(
            args.data,
            classes=classes,
            center=WIDE_OFFSETS.tolist(),
            resolution=args.resolution,
            plan=True,
            epsilon=eps,
            fit={},
        )
        for eps in (0.0, args.epsilon)
    }
    walls: dict[float, list[float]] = {0.0: [], args.epsilon: []}
    plans = {}
    for eps in (0.0, args.epsilon, args.epsilon, 0.0):
        wall, plans[eps] = run(settings[eps], args.workers)
        walls[eps].append(wall)
        print(f"batch --plan, epsilon {eps:g}: {wall:.1f} s", flush=True)
    exh, scr = sum(walls[0.0]), sum(walls[args.epsilon])
    gaps = []
    for piece, (p, _, _) in plans[0.0].items():
        q, pruned, n = plans[args.epsilon][piece]
        gaps.append(p - q)
        print(f"  {piece}: rank-1 P exhaustive {p:.6f}, screened {q:.6f}, {pruned} of {n} pruned")
    n = len(classes)
    print(
        f"exhaustive {exh / 2:.1f} s, screened {scr / 2:.1f} s per run (mean of 2), ratio "
        f"{exh / scr:.2f}x; rank-1 P gap (exhaustive - screened) largest {max(gaps):+.2e}, "
        f"smallest {min(gaps):+.2e}; extrapolation to {len(every)} classes (time per class x "
        f"{len(every)}, not measured): exhaustive {exh / 2 / n * len(every):.0f} s, screened "
        f"{scr / 2 / n * len(every):.0f} s"
    )
    return 0 if np.isfinite(exh) else 1


if __name__ == "__main__":
    raise SystemExit(main())
