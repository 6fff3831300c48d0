"""Benchmark: load, fit and align a 20-image class; outermost-hit queries per second.

Run:  .venv/bin/python benchmarks/bench_fit.py [--data DIR] [--repeat N] [--baseline-src SRC]

Loading: images/s of ``load_class`` (read, clean, blur, trace, fit, align) on the 20 MPEG-7 keys
and bottles, idle and with the other core busy (a busy-loop process), the median of ``--repeat``
rounds that alternate idle and busy; the baseline in the same run is the same pipeline with the
previous dense spline fit (a dense N x n design matrix, a dense solve and NumPy closest-point
steps per iteration, kept below as ``_dense_fit``). Contacts: the baseline is a pure-NumPy
outermost hit against the spline sampled as a dense polyline (the brute force the tests check
against); the figure of merit is the ratio. ``--baseline-src`` (another checkout's ``src``, e.g.
of ``main``) adds idle rows timing ``load_class`` there and here, in fresh processes alternately.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import subprocess
import sys
import time
import warnings
from contextlib import contextmanager, nullcontext
from pathlib import Path
from unittest import mock

import numpy as np

from _common import default_data_dir, median_time
from planargrasp.errors import ShapeWarning
from planargrasp.grasp.contacts import contacts_from_rays, outermost_hit
from planargrasp.shape import classes
from planargrasp.shape.classes import load_class
from planargrasp.shape.fit import FitReport
from planargrasp.shape.spline import ClosedBSpline, _local_basis


def _project(spline, pts, u, steps=4):
    """The previous closest-point Newton steps, in NumPy (part of the baseline)."""
    h = spline.knot_spacing
    for _ in range(steps):
        x = np.mod(u, spline.period) / h
        i = np.minimum(x.astype(np.intp), spline.n_ctrl - 1)
        c0, c1, c2, c3 = spline.polys[i].transpose(1, 0, 2)
        t = (x - i)[:, None]
        r = c0 + t * (c1 + t * (c2 + t * c3)) - pts
        d1 = (c1 + t * (2 * c2 + 3 * t * c3)) / h
        d2 = (2 * c2 + 6 * t * c3) / (h * h)
        g = np.einsum("nd,nd->n", r, d1)
        hess = np.einsum("nd,nd->n", d1, d1) + np.einsum("nd,nd->n", r, d2)
        step = np.where(hess > 0, g / np.where(hess > 0, hess, 1.0), 0.0)
        u = u - np.clip(step, -h, h)
    return np.mod(u, spline.period)


def _dense_fit(points, *, n_ctrl=None, smoothing=1e-3, n_iter=2, source=None):
    """The previous fit (dense design matrix, dense solve per iteration): the baseline."""
    pts = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0, append=pts[:1]), axis=1)
    length, n_pts = float(seg.sum()), len(pts)
    n = n_ctrl or int(np.clip(round(n_pts / 4), 8, 2000))
    u = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    h = length / n
    d2 = np.roll(np.eye(n), -1, axis=1) - 2 * np.eye(n) + np.roll(np.eye(n), 1, axis=1)
    penalty = smoothing * (n_pts / n) * (d2.T @ d2)
    for _ in range(n_iter + 1):
        i = np.minimum(np.floor(u / h).astype(np.intp), n - 1)
        a = np.zeros((n_pts, n))
        rows = np.arange(n_pts)[:, None]
        np.add.at(a, (rows, (i[:, None] + np.arange(4)) % n), _local_basis(u / h - i, 0))
        spline = ClosedBSpline(np.linalg.solve(a.T @ a + penalty, a.T @ pts), length)
        u = _project(spline, pts, u)
    dist = np.linalg.norm(spline.evaluate(u) - pts, axis=1)
    return spline, FitReport(float(dist.max()), float(np.sqrt(np.mean(dist**2))), n, n_pts)


def _spin() -> None:
    while True:
        pass


@contextmanager
def _other_core_busy():
    proc = multiprocessing.Process(target=_spin, daemon=True)
    proc.start()
    time.sleep(0.05)  # let it start spinning
    try:
        yield
    finally:
        proc.terminate()
        proc.join()


def _loading_rows(data: Path, repeat: int) -> list[tuple[str, str, str]]:
    rows = []
    for name in ("key", "bottle"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            load_class(data, name)  # warm caches (imports, compiled kernels)
            samples = {(k, busy): [] for k in ("new", "old", "cpu") for busy in (False, True)}
            # Idle and busy rounds alternate, so that a change in the machine's other load
            # reaches both sides of the ratio.
            for _ in range(repeat):
                for busy in (False, True):
                    with _other_core_busy() if busy else nullcontext():
                        cpu = time.process_time()
                        new = median_time(lambda n=name: load_class(data, n), 1)
                        samples["new", busy].append(new)
                        samples["cpu", busy].append(time.process_time() - cpu)
                        with mock.patch.object(classes, "fit_closed_spline", _dense_fit):
                            old = median_time(lambda n=name: load_class(data, n), 1)
                        samples["old", busy].append(old)
                        time.sleep(0.3)  # BLAS threads of the dense solve stop spinning
        times = {key: statistics.median(values) for key, values in samples.items()}
        for busy in (False, True):
            t, t_old = times["new", busy], times["old", busy]
            what = f"load + fit + align 20 {name}s" + (", other core busy" if busy else "")
            rate, old = f"{t:.3f} s = {20 / t:.0f} images/s", f"{20 / t_old:.0f} images/s"
            rows.append((what, rate, f"{t_old / t:.1f}x the dense fit ({old})"))
        slow = times["new", True] / times["new", False]
        slow_old = times["old", True] / times["old", False]
        rows.append(
            (f"slowdown, other core busy, {name}s", f"{slow:.2f}x", f"dense: {slow_old:.2f}x")
        )
        # CPU time of this process (all its threads) per load: the same idle and busy, and
        # equal to the wall time when idle, means one thread and no spinning thread pools, so
        # that a wall-time slowdown is the machine's other load, not ours.
        cpu_idle, cpu_busy = times["cpu", False], times["cpu", True]
        rows.append(
            (
                f"CPU time per load, {name}s (idle / busy)",
                f"{cpu_idle:.3f} s / {cpu_busy:.3f} s",
                f"{cpu_busy / cpu_idle:.2f}x; CPU / wall idle {cpu_idle / times['new', False]:.2f}",
            )
        )
    return rows


_TIME_LOADS = """
import statistics, sys, time, warnings
warnings.simplefilter("ignore")
from planargrasp.shape.classes import load_class
data, name, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
load_class(data, name)
times = []
for _ in range(n):
    t = time.perf_counter()
    load_class(data, name)
    times.append(time.perf_counter() - t)
print(statistics.median(times))
"""


def _checkout_rows(data: Path, source: Path, repeat: int) -> list[tuple[str, str, str]]:
    """Idle ``load_class`` here against another checkout's ``src``: fresh processes, alternating."""
    here = Path(__file__).resolve().parents[1] / "src"
    rows = []
    for name in ("key", "bottle"):
        times = {here: [], source: []}
        for _ in range(repeat):
            for src in (source, here):
                env = {**os.environ, "PYTHONPATH": str(src)}
                cmd = [sys.executable, "-c", _TIME_LOADS, str(data), name, "5"]
                out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
                times[src].append(float(out.stdout))
        t_new, t_old = statistics.median(times[here]), statistics.median(times[source])
        rows.append(
            (
                f"load + fit + align 20 {name}s, this checkout vs {source}",
                f"{t_new:.3f} s vs {t_old:.3f} s",
                f"{t_old / t_new:.1f}x ({20 / t_new:.0f} vs {20 / t_old:.0f} images/s)",
            )
        )
    return rows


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
    parser.add_argument(
        "--baseline-src",
        type=Path,
        help="also time load_class idle from this other checkout's src folder (e.g. main's)",
    )
    args = parser.parse_args()

    rows = _loading_rows(args.data, args.repeat)
    if args.baseline_src is not None:
        rows += _checkout_rows(args.data, args.baseline_src.resolve(), args.repeat)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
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
    extra = "" if args.baseline_src is None else f" --baseline-src {args.baseline_src}"
    print(
        f"\nreproduce: .venv/bin/python benchmarks/bench_fit.py --data {args.data}"
        f" --repeat {args.repeat}{extra}"
    )


if __name__ == "__main__":
    main()
