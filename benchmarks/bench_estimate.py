"""Benchmark: the Monte Carlo estimator at the paper's setting on the MPEG-7 bottles and keys.

Run:  .venv/bin/python benchmarks/bench_estimate.py [--data DIR] [--repeat N]

Paper setting (Section VI): mu = 1, independent fingers with variance 0.05 rad^2, 21 x 21 plans
over [0, 2 pi)^2 at the centroid, 20 shapes, 100 noise samples per shape: 1 764 000 finger
contacts (2 per plan, shape and sample). The rate counts those logical contacts; on the grid the
estimator traces each distinct ray once (plans sharing a finger direction share its rays under
common random numbers), so a row with random plans (no sharing) is reported too.

Baselines measured in the same run: the same estimator with numba limited to one thread, and a
pure-NumPy Monte Carlo (outermost hit against the spline sampled as a dense polyline, polyline
normals, `force_closure`), timed on a subset and scaled per contact.
"""

from __future__ import annotations

import argparse
import os
import warnings
from pathlib import Path

import numba
import numpy as np

from _common import default_data_dir, median_time
from planargrasp.errors import ShapeWarning
from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.closure import force_closure
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.shapes import ShapeSet

NOISE = Gripper.independent(variance=0.05)


def polyline_contacts(poly: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outermost crossing of rays from the origin with a closed CCW polyline, and the inward
    normal of the crossed segment (pure NumPy, all segments tested), (R, 2) each."""
    a, e = poly, np.roll(poly, -1, axis=0) - poly
    u = np.stack([np.cos(theta), np.sin(theta)], -1)[:, None, :]
    den = u[..., 0] * e[..., 1] - u[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (a[..., 0] * e[..., 1] - a[..., 1] * e[..., 0]) / den
        mu = (a[..., 0] * u[..., 1] - a[..., 1] * u[..., 0]) / den
    lam = np.where((mu >= 0) & (mu < 1) & (lam > 0), lam, -np.inf)
    best = lam.argmax(axis=1)
    lam = lam[np.arange(len(theta)), best]
    point = np.where(np.isfinite(lam)[:, None], lam[:, None] * u[:, 0], np.nan)
    edge = e[best] / np.linalg.norm(e[best], axis=1, keepdims=True)
    return point, np.stack([-edge[:, 1], edge[:, 0]], axis=1)


def numpy_mc(splines, t1, t2, n_samples: int, rng) -> np.ndarray:
    """Brute-force Monte Carlo without ray sharing: closure counts per plan."""
    count = np.zeros(t1.size)
    for spline in splines:
        poly = spline.sample(20 * spline.n_ctrl)  # chord error ~1e-4 of the size
        e = rng.normal(0, NOISE.sigma, (2, n_samples))
        for j in range(t1.size):
            p1, n1 = polyline_contacts(poly, t1.flat[j] + e[0])
            p2, n2 = polyline_contacts(poly, t2.flat[j] + e[1])
            count[j] += force_closure(p1, n1, p2, n2, mu=1.0).sum()
    return count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    theta = np.arange(21) * 2 * np.pi / 21
    t1, t2 = np.meshgrid(theta, theta, indexing="ij")
    random_t1, random_t2 = np.random.default_rng(1).uniform(0, 2 * np.pi, (2, 21, 21))
    contacts = 2 * t1.size * 20 * 100
    rows = []
    for name in ("bottle", "key"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = ShapeSet.from_aligned(load_class(args.data, name))
        n_ctrl = int(np.median([s.n_ctrl for s in shapes.shapes]))

        def run(a=t1, b=t2, shapes=shapes):
            return estimate_mc(shapes, [0.0, 0.0], a, b, gripper=NOISE, rng=0)

        run()  # warm up numba
        t_grid = median_time(run, args.repeat)
        t_random = median_time(lambda a=random_t1, b=random_t2: run(a, b), args.repeat)
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            t_single = median_time(run, args.repeat)
        finally:
            numba.set_num_threads(threads)
        k_plans, k_shapes = 6, 2  # NumPy baseline on a subset, scaled per contact
        subset = (shapes.shapes[:k_shapes], random_t1.flat[:k_plans], random_t2.flat[:k_plans])
        t_np = median_time(
            lambda subset=subset: numpy_mc(*subset, 100, np.random.default_rng(0)),
            max(1, args.repeat // 2),
        ) * (contacts / (2 * k_plans * k_shapes * 100))
        label = f"{name}s (median {n_ctrl} ctrl pts)"
        rows += [
            (
                f"paper grid, 20 {label}",
                t_grid,
                f"{t_np / t_grid:.0f}x NumPy, {t_single / t_grid:.1f}x 1 thread",
            ),
            (f"random plans, 20 {label}", t_random, f"{t_np / t_random:.0f}x NumPy"),
            (f"same grid, numba 1 thread, {name}s", t_single, f"{t_np / t_single:.0f}x NumPy"),
            (f"baseline: NumPy polyline MC, {name}s (scaled)", t_np, "1x"),
        ]

    print(
        f"estimate_mc, 21 x 21 plans x 20 shapes x 100 samples = {contacts} contacts; "
        f"{os.cpu_count()} CPUs, numba {numba.get_num_threads()} threads; median of {args.repeat}"
    )
    print("| setting | time | contacts/s | ratio |\n|---|---|---|---|")
    for what, t, ratio in rows:
        print(f"| {what} | {t:.3f} s | {contacts / t / 1e6:.2f} M/s | {ratio} |")
    print(f"\nreproduce: .venv/bin/python benchmarks/bench_estimate.py --data {args.data}")


if __name__ == "__main__":
    main()
