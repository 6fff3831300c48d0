"""Benchmark: PAC search (KL-LUCB) on MPEG-7 bottles and keys under the affine shape model.

Run:  .venv/bin/python benchmarks/bench_pac.py [--data DIR] [--runs 10] [--reference 1000]

For each class: the affine shape space (`planargrasp.uncertainty.affine_space`) around the
class's typical shape (its medoid, `planargrasp.planning.centers.typical_shape`), ``q`` Gaussian
with mean the identity and ``cov = diag(0, 0, 0.01, 0.01, 0.004, 0.004, 0, 0)`` (scale sd 0.1,
shear sd 0.063, no translation: centers stay meaningful in the class frame); the candidates
are the lattice of at least 48 centers inside the typical shape (`class_lattice`), parallel jaw
(``--gripper``), K = 36 directions (18 distinct jaw angles per center), mu = 0.5, variance
0.05, epsilon = 0.1, delta = 0.1. ``--runs`` seeded runs (seed r = 0, 1, ...) of

* the planner's PAC search (`plan_grasps` on the model: KL-LUCB), its returned plan;
* uniform allocation to the same (epsilon, delta): `search_arms` with ``allocation="uniform"``
  (the same KL bounds and stopping rule, every center sampled every round), run until it stops,
  the shapes drawn from the same seed family (``default_rng(r).spawn(1)[0]``);
* the non-adaptive fixed budget (`fixed_budget`: Hoeffding, every arm within epsilon / 2 with
  probability 1 - delta), computed.

Cost unit: shape-center maps (one drawn shape's exact grid at one center). A plan is "within
epsilon" when its value in an independent reference sample (``--reference`` shapes at every
center, seed 10**6) is at least the reference best minus epsilon; the reference's standard
errors are printed. Counts, not times, are the results (times are printed for information only:
the machine is shared).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import default_data_dir
from planargrasp._process import tune_allocator_once
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.centers import typical_shape
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.pac import arm_sampler, fixed_budget, search_arms
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.affine_space import AffineShapeSpace

COV = np.diag([0, 0, 0.01, 0.01, 0.004, 0.004, 0, 0])
K, EPS, DELTA, N_CENTERS = 36, 0.1, 0.1, 48


def _reference(sample, n_centers: int, n_shapes: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error of every arm over ``n_shapes`` fresh shapes, (C, A) each."""
    s = s2 = 0.0
    for lo in range(0, n_shapes, 100):
        x = sample(np.arange(n_centers), min(100, n_shapes - lo))
        s, s2 = s + x.sum(axis=1), s2 + (x**2).sum(axis=1)
    mean = s / n_shapes
    var = np.maximum(s2 / n_shapes - mean**2, 0.0) * n_shapes / (n_shapes - 1)
    return mean, np.sqrt(var / n_shapes)


def one_class(folder, name: str, args) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shapes = load_class(folder, name)
    base = shapes[typical_shape(shapes)]
    model = AffineShapeSpace(base.spline, cov=COV)
    centers = class_lattice([base.spline], np.ones(1), n_centers=N_CENTERS).centers
    noise = Gripper.from_name(args.gripper, variance=0.05)
    kw = dict(resolution=K, mu=args.mu, gripper=noise, threads=args.threads)
    t0 = time.perf_counter()
    ref_sample, theta = arm_sampler(model, centers, rng=np.random.default_rng(10**6), **kw)
    ref, se = _reference(ref_sample, len(centers), args.reference)
    c0, a0 = np.unravel_index(int(np.argmax(ref)), ref.shape)
    best = float(ref[c0, a0])
    n_arms = ref.size
    print(
        f"{name}: {str(base.source).split('/')[-1]} (typical), {len(centers)} centers x "
        f"{theta.shape[0]} arms; reference best {best:.4f} (SE {se[c0, a0]:.4f}, "
        f"max SE {se.max():.4f}, {args.reference} shapes, {time.perf_counter() - t0:.0f} s) "
        f"at ({centers[c0][0]:+.2f}, {centers[c0][1]:+.2f}); arms within epsilon "
        f"{int((ref >= best - EPS).sum())}, centers within epsilon "
        f"{int((ref.max(axis=1) >= best - EPS).sum())}"
    )
    rows = []
    for seed in range(args.runs):
        t0 = time.perf_counter()
        res = plan_grasps(
            model,
            gripper=noise,
            metric=Metric.closure(args.mu),
            centers=centers,
            resolution=K,
            top=1,
            rng=seed,
            search=PlanSearch(epsilon=EPS, delta=DELTA, mc_samples=20, threads=args.threads),
        )
        t_lucb = time.perf_counter() - t0
        p = res.plans[0]
        c = int(np.argmin(np.linalg.norm(centers - p.center, axis=1)))
        a = int(
            np.argmin(
                np.abs(np.exp(1j * theta[:, 0]) - np.exp(1j * p.theta1))
                + np.abs(np.exp(1j * theta[:, 1]) - np.exp(1j * p.theta2))
            )
        )
        t0 = time.perf_counter()
        sample, _ = arm_sampler(model, centers, rng=np.random.default_rng(seed).spawn(1)[0], **kw)
        uni = search_arms(
            sample, len(centers), theta.shape[0], epsilon=EPS, delta=DELTA, allocation="uniform"
        )
        t_uni = time.perf_counter() - t0
        row = dict(
            lucb=res.shape_samples,
            uniform=uni.samples,
            stopped=res.stopped and uni.stopped,
            ok=bool(ref[c, a] >= best - EPS),
            value=float(ref[c, a]),
            ok_uniform=bool(ref[uni.center, uni.cell] >= best - EPS),
        )
        rows.append(row)
        print(
            f"  run {seed}: LUCB {row['lucb']} maps ({t_lucb:.0f} s), plan at "
            f"({p.center[0]:+.2f}, {p.center[1]:+.2f}) reference {row['value']:.4f} "
            f"(lower bound {p.pac_lower:.4f}) within epsilon {row['ok']}; uniform same rule "
            f"{row['uniform']} ({t_uni:.0f} s, within epsilon {row['ok_uniform']}) -> "
            f"{row['uniform'] / row['lucb']:.1f}x; stopped {row['stopped']}"
        )
    fixed = len(centers) * fixed_budget(n_arms, EPS, DELTA)
    lucb = np.array([r["lucb"] for r in rows])
    uniform = np.array([r["uniform"] for r in rows])
    return dict(
        name=name,
        centers=len(centers),
        arms=n_arms,
        best=best,
        se=float(se[c0, a0]),
        ok=sum(r["ok"] for r in rows),
        ok_uniform=sum(r["ok_uniform"] for r in rows),
        runs=len(rows),
        stopped=all(r["stopped"] for r in rows),
        lucb=lucb,
        uniform=uniform,
        ratio=uniform / lucb,
        fixed=fixed,
        ratio_fixed=fixed / lucb,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--runs", type=int, default=10, help="seeded runs per class")
    ap.add_argument("--reference", type=int, default=1000, help="shapes of the reference")
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--gripper", default="parallel", choices=("parallel", "independent"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--classes", nargs="+", default=["bottle", "key"])
    args = ap.parse_args()
    tune_allocator_once()  # the process edge, as the command line does
    out = [one_class(args.data, name, args) for name in args.classes]
    print(
        f"\n{args.gripper} jaw, mu = {args.mu}, K = {K}, epsilon = {EPS}, delta = {DELTA}, "
        f"{args.runs} runs per class; counts are shape-center maps\n"
    )
    print(
        "| class | centers x arms | reference best (SE) | LUCB within epsilon | uniform within "
        "epsilon | LUCB maps, median (min-max) | uniform same rule, median | ratio, median "
        "(min) | fixed budget | ratio to fixed, median (min) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in out:
        print(
            f"| {r['name']} | {r['centers']} x {r['arms'] // r['centers']} | {r['best']:.4f} "
            f"({r['se']:.4f}) | {r['ok']}/{r['runs']} | {r['ok_uniform']}/{r['runs']} | "
            f"{np.median(r['lucb']):.0f} ({r['lucb'].min()}-{r['lucb'].max()}) | "
            f"{np.median(r['uniform']):.0f} | **{np.median(r['ratio']):.1f}x** "
            f"({r['ratio'].min():.1f}x) | {r['fixed']} | {np.median(r['ratio_fixed']):.1f}x "
            f"({r['ratio_fixed'].min():.1f}x) |"
        )
    print(f"\nall runs stopped by the rule: {all(r['stopped'] for r in out)}")
    print(
        f"command: .venv/bin/python benchmarks/bench_pac.py --runs {args.runs} --reference "
        f"{args.reference} --mu {args.mu} --gripper {args.gripper} --threads {args.threads} "
        f"--classes {' '.join(args.classes)}"
    )


if __name__ == "__main__":
    main()
