"""Benchmark: the batch runner over a whole dataset, 1 and 2 Dask workers, against a serial loop.

Run:  .venv/bin/python benchmarks/bench_batch.py [--data DIR] [--classes N] [--resolution 360]
      [--error-estimate] [--plan]

Work: every class of the folder (MPEG-7: 60 classes, 1200 images), 11 centers (c = -1 .. 1),
both grippers at K = ``--resolution``: per class, fitting its images and 22 maps (with
``--error-estimate``, each with its K/2 check, in the batch and the baseline alike). The baseline
measured in the same run is a serial loop in this process over `load_class` and
`probability_maps` (a class that fails is skipped, as the batch records it and goes on).
``--plan`` also times the batch with the planner's tasks (``plan=True``: one `plan_grasps` per
class and gripper on top of the maps) on 2 workers. The
batch figures include starting the local cluster, the workers' warm-up and writing the store.
Per-task overhead = (workers x wall of the task phase - worker time in tasks) / tasks: the time
a worker is not computing (scheduling, transfer, idle at the end).
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

from _common import default_data_dir
from planargrasp.batch.engine import run_batch
from planargrasp.batch.settings import batch_settings, discover_classes
from planargrasp.errors import InputError, ShapeWarning
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.centers import WIDE_OFFSETS
from planargrasp.planning.maps import probability_maps
from planargrasp.shape.classes import load_class


def serial(
    data: Path, classes: list[str], resolution: int, error_estimate: bool
) -> tuple[float, float, int]:
    """Seconds fitting, seconds of maps, classes failed."""
    fit = maps = 0.0
    failed = 0
    for name in classes:
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ShapeWarning)
                shapes = load_class(data, name)
        except InputError:
            failed += 1
            continue
        t1 = time.perf_counter()
        for gripper in ("independent", "parallel"):
            probability_maps(
                shapes,
                WIDE_OFFSETS,
                gripper=Gripper.from_name(gripper),
                resolution=resolution,
                error_estimate=error_estimate,
            )
        fit, maps = fit + t1 - t0, maps + time.perf_counter() - t1
    return fit, maps, failed


def batch(settings: dict, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        report = run_batch(settings, Path(tmp) / "store", workers=workers)
        wall = time.perf_counter() - t0
    phase = wall - report.warm_up_seconds
    return {
        "wall": wall,
        "warm": report.warm_up_seconds,
        "tasks": report.n_tasks,
        "failed": len(report.failed_classes),
        "overhead": (workers * phase - report.task_seconds) / max(report.n_computed, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--classes", type=int, default=None, help="first N classes (all)")
    parser.add_argument("--resolution", type=int, default=360)
    parser.add_argument("--error-estimate", action="store_true", help="maps with their K/2 check")
    parser.add_argument("--plan", action="store_true", help="also time the run with the planner")
    args = parser.parse_args()
    classes = discover_classes(args.data)[: args.classes]
    settings = batch_settings(
        args.data,
        classes=classes,
        center=WIDE_OFFSETS.tolist(),
        resolution=args.resolution,
        error_estimate=args.error_estimate,
        fit={},
    )
    probability_maps(load_class(args.data, classes[0]), [0.0], resolution=16)
    n_images = sum(1 for p in args.data.iterdir() if p.stem.rsplit("-", 1)[0] in classes)
    print(
        f"{len(classes)} classes ({n_images} images), 11 centers, 2 grippers, K = {args.resolution}"
        + (", with the K/2 error check" if args.error_estimate else "")
    )
    fit, maps, failed = serial(args.data, classes, args.resolution, args.error_estimate)
    print(
        f"serial loop (baseline): {fit + maps:.1f} s (fitting {fit:.1f} s, maps {maps:.1f} s), "
        f"{failed} classes failed"
    )
    runs = {w: batch(settings, w) for w in (2, 1)}
    for w, r in runs.items():
        print(
            f"batch, {w} worker(s): {r['wall']:.1f} s (warm-up {r['warm']:.1f} s), {r['tasks']} "
            f"tasks, {r['failed']} classes failed, per-task overhead {r['overhead']:.3f} s; "
            f"{(fit + maps) / r['wall']:.2f}x the serial loop"
        )
    print(f"speed-up of 2 workers over 1: {runs[1]['wall'] / runs[2]['wall']:.2f}x")
    if args.plan:
        r = batch({**settings, "plan": True}, 2)
        print(
            f"batch with the planner, 2 workers: {r['wall']:.1f} s (warm-up {r['warm']:.1f} s), "
            f"{r['tasks']} tasks, {r['failed']} classes failed, per-task overhead "
            f"{r['overhead']:.3f} s"
        )
    print(
        "command: .venv/bin/python benchmarks/bench_batch.py"
        + (f" --classes {args.classes}" if args.classes else "")
        + (" --error-estimate" if args.error_estimate else "")
        + (" --plan" if args.plan else "")
    )


if __name__ == "__main__":
    main()
