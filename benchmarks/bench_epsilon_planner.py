"""Benchmark: the epsilon-optimal planner against the exhaustive one, in the same run (issue 24).

Run:  .venv/bin/python benchmarks/bench_epsilon_planner.py [--data DIR] [--classes N]
      [--start S] [--resolution 360] [--epsilon 0.002] [--threads 2] [--repeat 2]
      [--timing-classes bottle,key] [--skip-bottles] [--no-guarantee] [--factors 2,4,4-2]

* Guarantee: for each MPEG-7 class (all its shapes, the default lattice of >= 200 centers) and
  both grippers, `plan_grasps` without refinement or Monte Carlo check, exhaustive
  (``PlanSearch(optimality=None)``) and screened (``optimality=epsilon``): the screened top
  plan's P (at K) must be >= the exhaustive top plan's P - epsilon. Prints each case (with
  the centers computed at K), the count that hold, the centers computed at K and the time
  ratio. ``--factors 2,4,4-2``: besides, per case, the screen's maps alone
  (`planargrasp.planning._screen.screened_maps`, the planner's lattice and inputs) with each
  of those screens (``F``: one level, the grid ``K/F``; ``4-2``: ``K/4``, then ``K/2`` for the
  survivors; default: the planner's `screen_levels` only, through `plan_grasps`), in turns,
  each checked against the exhaustive optimum, with the centers computed at K and the time.
* In-process planner for each of ``--timing-classes`` (default the 20 bottles) with the default
  search (refinement, 200 Monte Carlo draws, top 5), both ways, the median of ``--repeat`` warm
  calls taken in turns, and the top 5 P of each (``--no-guarantee``: this part only).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings

import numpy as np

from _common import default_data_dir
from planargrasp._process import tune_allocator_once
from planargrasp.defaults import DEFAULT_MU
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning._screen import screen_levels, screened_maps
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.shapes import ShapeSet, length_scales


def _load(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_class(folder, name)


def _classes(folder) -> list[str]:
    images = (p for p in folder.glob("*-*.*") if p.suffix.lower() in {".png", ".gif"})
    return sorted({p.name.rsplit("-", 1)[0] for p in images})


def _name(levels: tuple[int, ...]) -> str:
    return "-".join(map(str, levels))


def _screens(shapes, gripper, k, eps, factors, threads, best) -> dict[int, tuple]:
    """Per screen (its levels): (seconds, centers at K, the best value at K, within eps of
    ``best``)."""
    model = ShapeSet(shapes)
    splines, weights = model.enumerate()
    splines, weights = list(splines), np.asarray(weights, dtype=float)
    scales = length_scales(model, splines)
    centers = class_lattice(splines, weights, n_centers=PlanSearch().n_centers).centers
    out = {}
    for f in factors:
        t0 = time.perf_counter()
        _, screen = screened_maps(
            splines,
            weights,
            centers,
            epsilon=eps,
            resolution=k,
            mu=DEFAULT_MU,
            gripper=gripper,
            peaks=4,
            threads=threads,
            length_scale=scales,
            levels=f,
        )
        dt = time.perf_counter() - t0
        n_k = int(np.count_nonzero(screen.refined))
        out[f] = (dt, n_k, screen.best, screen.best >= best - eps)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(default_data_dir()))
    ap.add_argument("--classes", type=int, default=0, help="first N classes (0: all)")
    ap.add_argument("--start", type=int, default=0, help="skip the first S classes (name order)")
    ap.add_argument("--resolution", type=int, default=360)
    ap.add_argument("--epsilon", type=float, default=0.002)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--skip-bottles", action="store_true", help="no in-process timing")
    ap.add_argument("--timing-classes", default="bottle", help="classes of the timing part")
    ap.add_argument("--no-guarantee", action="store_true", help="the timing part only")
    ap.add_argument("--factors", default="", help="screen factors F to time apart, e.g. 2,4")
    args = ap.parse_args()
    tune_allocator_once()
    from pathlib import Path

    folder = Path(args.data)
    names = _classes(folder)
    names = names[args.start :]
    names = names[: args.classes] if args.classes else names
    k, eps = args.resolution, args.epsilon
    grippers = {"independent": Gripper.independent(), "parallel": Gripper.parallel()}
    print(f"command: {' '.join(sys.argv)}")
    factors = [tuple(int(x) for x in f.split("-")) for f in args.factors.split(",") if f]
    rule = {kind: screen_levels(k, g) for kind, g in grippers.items()}
    print(
        f"K = {k}, epsilon = {eps}, threads = {args.threads}, {len(names)} classes; the "
        f"planner's screen levels: {rule}; screens timed apart: {factors or 'none'}"
    )

    def search(opt, **kw):
        return PlanSearch(optimality=opt, threads=args.threads, **kw)

    warm = _load(folder, names[0])[:2]
    for g in grippers.values():  # compile K and K/2 outside the timings
        for opt in (None, eps):
            plan_grasps(warm, gripper=g, resolution=k, rng=0, search=search(opt, n_centers=8))
        if factors:
            _screens(warm, g, k, eps, factors, args.threads, 0.0)
    for name in [] if args.skip_bottles else args.timing_classes.split(","):
        shapes = _load(folder, name)
        for kind, g in grippers.items():
            t: dict = {None: [], eps: []}
            res = {}

            def run(opt, g=g, shapes=shapes):
                return plan_grasps(
                    shapes, gripper=g, top=5, resolution=k, rng=0, search=search(opt)
                )

            for opt in (None, eps):
                res[opt] = run(opt)  # warm
            for _ in range(args.repeat):  # alternating, so a drift of the load weighs alike
                for opt in (None, eps):
                    t0 = time.perf_counter()
                    run(opt)
                    t[opt].append(time.perf_counter() - t0)
            med = {o: statistics.median(v) for o, v in t.items()}
            top = {o: [round(p.probability, 4) for p in r.plans] for o, r in res.items()}
            print(
                f"{name}, {kind}, default search (refinement, MC check), top 5: exhaustive "
                f"{med[None]:.2f} s, epsilon {med[eps]:.2f} s, ratio {med[None] / med[eps]:.2f}x; "
                f"top P exhaustive {top[None]}, epsilon {top[eps]}",
                flush=True,
            )
    if args.no_guarantee:
        return 0
    held, cases, t_exh, t_eps, gaps, at_k, all_c = 0, 0, 0.0, 0.0, [], 0, 0
    per_f = {f: [0.0, 0, 0, 0.0] for f in factors}  # seconds, at K, held, largest gap
    for name in names:
        shapes = _load(folder, name)
        for kind, g in grippers.items():
            res, times = {}, {}
            for opt in (None, eps):
                t0 = time.perf_counter()
                res[opt] = plan_grasps(
                    shapes,
                    gripper=g,
                    top=1,
                    resolution=k,
                    rng=0,
                    search=search(opt, refine=False, mc_samples=0),
                )
                times[opt] = time.perf_counter() - t0
            best, got = res[None].plans[0].probability, res[eps].plans[0].probability
            ok = got >= best - eps
            held, cases = held + ok, cases + 1
            t_exh, t_eps = t_exh + times[None], t_eps + times[eps]
            gaps.append(best - got)
            n_c = len(res[None].centers)
            n_k = res[eps].where_values.attrs.get("centers_at_k", n_c)
            at_k, all_c = at_k + n_k, all_c + n_c
            turn = factors if cases % 2 else factors[::-1]  # alternating, as the load drifts
            extra = _screens(shapes, g, k, eps, turn, args.threads, best)
            for f, (dt, nk_f, top_f, ok_f) in extra.items():
                acc = per_f[f]
                acc[0], acc[1], acc[2] = acc[0] + dt, acc[1] + nk_f, acc[2] + ok_f
                acc[3] = max(acc[3], best - top_f)
            line = "".join(
                f"  F={_name(f)}: {dt:.2f} s, {nk_f} at K{'' if ok_f else ' MISS'}"
                for f, (dt, nk_f, _, ok_f) in sorted(extra.items())
            )
            print(
                f"{name:15s} {kind:11s} exhaustive P {best:.6f}  epsilon P {got:.6f}  "
                f"gap {best - got:+.2e}  {'ok' if ok else 'MISS'}  "
                f"{n_c} centers, {n_k} at K  {times[None]:6.2f} s vs {times[eps]:6.2f} s  "
                f"[{held}/{cases} ok]{line}",
                flush=True,
            )
    print(
        f"guarantee: {held} of {cases} cases within epsilon = {eps}; largest gap "
        f"{max(gaps):.2e}; centers computed at K {at_k} of {all_c} ({all_c - at_k} pruned); "
        f"planner time (maps, no refinement): exhaustive {t_exh:.1f} s, "
        f"epsilon {t_eps:.1f} s, ratio {t_exh / t_eps:.2f}x"
    )
    for f, (dt, nk_f, held_f, gap_f) in per_f.items():
        print(
            f"screen alone, F = {_name(f)} (K/F = {k // f[0]}): {held_f} of {cases} within "
            f"epsilon, largest gap {gap_f:.2e}, centers at K {nk_f} of {all_c}, {dt:.1f} s; "
            f"time F = {_name(factors[0])} / F = {_name(f)}: {per_f[factors[0]][0] / dt:.2f}x"
        )
    ok_all = held == cases and all(v[2] == cases for v in per_f.values())
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(main())
