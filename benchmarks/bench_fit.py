"""Benchmark: load, fit and align a 20-image class; outermost-hit queries per second.

Run:  .venv/bin/python benchmarks/bench_fit.py [--data DIR]

The baseline measured in the same run is a pure-NumPy outermost hit against the spline sampled
as a dense polyline (the brute force the tests check against); the figure of merit is the ratio.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from _common import default_data_dir, median_time
from planargrasp.errors import ShapeWarning
from planargrasp.grasp.contacts import contacts_from_rays, outermost_hit
from planargrasp.shape.classes import load_class


def brute_outermost(poly: np.ndarray, origin: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Outermost crossing of each ray with a closed polyline, pure NumPy (the baseline)."""
    a, e = poly, np.roll(poly, -1, axis=0) - poly
    u = np.stack([np.cos(theta), np.sin(theta)], -1)[:, None, :]
    w = a - origin
    den = u[..., 0] * e[..., 1] - u[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / den
        mu = (w[..., 0] * u[..., 1] - w[..., 1] * u[..., 0]) / den
    ok = (mu >= 0) & (mu < 1) & (lam > 0)
    return np.where(ok, lam, -np.inf).max(axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    rows = []
    for name in ("bottle", "key"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            load_class(args.data, name)  # warm caches (numba, imports)
            t = median_time(lambda n=name: load_class(args.data, n), args.repeat)
        rows.append((f"load + fit + align 20 {name}s", f"{t:.2f} s", f"{20 / t:.1f} images/s"))

    spline = load_class(args.data, "bottle")[0].spline
    rng = np.random.default_rng(0)
    n = 2_000_000
    theta = rng.uniform(0, 2 * np.pi, n)
    center = np.zeros(2)
    contacts_from_rays(spline, center, theta[:10])
    t_shared = median_time(lambda: contacts_from_rays(spline, center, theta), args.repeat)
    origins = rng.normal(scale=0.05, size=(n, 2))
    outermost_hit(spline, origins[:10], theta[:10])
    t_general = median_time(lambda: outermost_hit(spline, origins, theta), args.repeat)
    poly = spline.sample(20 * spline.n_ctrl)  # 20 segments per span: chord error ~1e-4
    m = 2000
    t_brute = median_time(lambda: brute_outermost(poly, center, theta[:m]), args.repeat) * n / m
    rows += [
        (
            "contacts, shared center (fast path)",
            f"{n / t_shared / 1e6:.2f} M/s",
            f"{t_brute / t_shared:.0f}x NumPy polyline",
        ),
        (
            "outermost hits, per-ray origins",
            f"{n / t_general / 1e6:.2f} M/s",
            f"{t_brute / t_general:.0f}x NumPy polyline",
        ),
        ("baseline: NumPy polyline outermost hit", f"{n / t_brute / 1e6:.3f} M/s", "1x"),
    ]
    print(f"bottle-01 spline: {spline.n_ctrl} control points; {n} rays; median of {args.repeat}")
    print("| what | time / rate | ratio |\n|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print(f"\nreproduce: .venv/bin/python benchmarks/bench_fit.py --data {args.data}")


if __name__ == "__main__":
    main()
