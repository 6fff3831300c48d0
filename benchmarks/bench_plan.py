"""Benchmark: the grasp planner on the 20 MPEG-7 bottles (and keys), against the per-center loop.

Run:  .venv/bin/python benchmarks/bench_plan.py [--data DIR] [--threads 2] [--baseline 40]

* Exhaustive maps over the default lattice (>= 200 centers x 360 x 360 independent directions;
  360 jaw angles): `planargrasp.estimators.multicenter.center_maps` on ``--threads`` threads,
  against the baseline measured in the same run: `planargrasp.estimators.grid.probability_map`
  called once per center (as before the planner; with its default K/2 discretization check) on
  ``--baseline`` of the centers, per center.
* The whole `plan_grasps` (lattice, maps, suppression, refinement, Monte Carlo check, frames).
* PAC search under an affine shape model (keys, parallel jaw, 48 centers, K = 36): shape-center
  maps used by successive elimination against uniform allocation to the same (epsilon, delta)
  with the same bounds (every center sampled until the same stopping round) and against the
  fixed budget that certifies epsilon whatever the data (worst-case Chernoff width).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import default_data_dir
from planargrasp.estimators.grid import probability_map
from planargrasp.estimators.multicenter import center_maps
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.pac import kl_bounds
from planargrasp.planning.planner import plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.affine_space import AffineShapeSpace
from planargrasp.uncertainty.noise import ExecutionNoise


def _load(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_class(folder, name)


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def exhaustive(bottles, threads: int, n_baseline: int) -> None:
    splines = [s.spline for s in bottles]
    w = np.full(len(splines), 1 / len(splines))
    lattice = class_lattice(splines, w)
    c = lattice.centers
    print(f"lattice: {len(c)} centers, spacing {lattice.spacing:.3f} (class units)")
    for gripper in ("independent", "parallel"):
        noise = ExecutionNoise(variance=0.05, gripper=gripper)
        center_maps(splines, w, c[:2], resolution=360, mu=1.0, noise=noise, threads=threads)
        probability_map(splines, c[0], noise=noise)  # warm both
        t_new, cm = _timed(lambda noise=noise: center_maps(
            splines, w, c, resolution=360, mu=1.0, noise=noise, threads=threads))  # fmt: skip
        sub = c[:: max(1, len(c) // n_baseline)][:n_baseline]
        t_base, _ = _timed(lambda noise=noise, sub=sub: [
            probability_map(splines, x0, noise=noise) for x0 in sub])  # fmt: skip
        per_base, per_new = t_base / len(sub), t_new / len(c)
        print(f"{gripper:11s}: multicenter {t_new:.2f} s for {len(c)} centers "
              f"({1e3 * per_new:.1f} ms/center, {threads} threads); per-center loop "
              f"{1e3 * per_base:.1f} ms/center (on {len(sub)}; {per_base * len(c):.2f} s for "
              f"all) -> {per_base / per_new:.1f}x; best {cm.best.max():.4f}")  # fmt: skip


def whole_planner(bottles, keys, threads: int) -> None:
    for name, shapes, gripper in (("bottles", bottles, "independent"),
                                  ("bottles", bottles, "parallel"),
                                  ("keys", keys, "parallel")):  # fmt: skip
        t, res = _timed(lambda s=shapes, g=gripper: plan_grasps(s, gripper=g, rng=0,
                                                                 threads=threads))  # fmt: skip
        p = res.plans[0]
        print(f"plan_grasps {name} {gripper}: {t:.2f} s, best P = {p.probability:.4f} at "
              f"({p.center[0]:+.3f}, {p.center[1]:+.3f}), MC [{p.mc_lower:.4f}, "
              f"{p.mc_upper:.4f}]")  # fmt: skip


def pac(keys, threads: int, runs: int) -> None:
    model = AffineShapeSpace(keys[0].spline, cov=np.diag([0, 0, 0.01, 0.01, 0.004, 0.004, 0, 0]))
    xs = np.linspace(-1.4, 1.8, 16)
    centers = np.array([[x, y] for x in xs for y in (-0.15, 0.0, 0.15)])
    eps, delta, k = 0.1, 0.1, 36
    ratios, fixed = [], []
    for seed in range(runs):
        t, res = _timed(lambda seed=seed: plan_grasps(
            model, gripper="parallel", mu=0.5, centers=centers, resolution=k, top=1,
            epsilon=eps, delta=delta, rng=seed, mc_samples=20, threads=threads))  # fmt: skip
        n_arms = len(centers) * k
        # Fixed budget: the n at which the Chernoff-KL width at the worst mean (1/2) is eps/2.
        n = 1
        while True:
            level = np.log(np.pi**2 * n_arms * n**2 / (3 * delta))
            lo, up = kl_bounds(np.array([0.5]), n, level)
            if up[0] - lo[0] <= eps:
                break
            n = int(n * 1.1) + 1
        ratios.append(res.uniform_samples / res.shape_samples)
        fixed.append(len(centers) * n / res.shape_samples)
        print(f"PAC run {seed}: {t:.1f} s, {res.shape_samples} shape-center maps; uniform same "
              f"rule {res.uniform_samples} ({ratios[-1]:.1f}x), uniform fixed budget "
              f"{len(centers) * n} ({fixed[-1]:.1f}x); stopped {res.stopped}; plan at "
              f"({res.plans[0].center[0]:+.2f}, {res.plans[0].center[1]:+.2f}) P "
              f"{res.plans[0].probability:.4f} (lower {res.plans[0].pac_lower:.4f})")  # fmt: skip
    print(f"PAC: median ratio vs uniform (same rule) {np.median(ratios):.1f}x, vs fixed budget "
          f"{np.median(fixed):.1f}x over {runs} runs (epsilon {eps}, delta {delta})")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--baseline", type=int, default=40, help="centers timed in the baseline")
    ap.add_argument("--pac-runs", type=int, default=3)
    args = ap.parse_args()
    bottles, keys = _load(args.data, "bottle"), _load(args.data, "key")
    exhaustive(bottles, args.threads, args.baseline)
    whole_planner(bottles, keys, args.threads)
    pac(keys, args.threads, args.pac_runs)
    print(f"command: .venv/bin/python benchmarks/bench_plan.py --threads {args.threads} "
          f"--baseline {args.baseline} --pac-runs {args.pac_runs}")  # fmt: skip


if __name__ == "__main__":
    main()
