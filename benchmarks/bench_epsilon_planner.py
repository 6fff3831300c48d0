"""Benchmark: the epsilon-optimal planner against the exhaustive one, in the same run (issue 24).

Run:  .venv/bin/python benchmarks/bench_epsilon_planner.py [--data DIR] [--classes N]
      [--start S] [--resolution 360] [--epsilon 0.002] [--threads 2] [--repeat 2]
      [--timing-classes bottle,key] [--skip-bottles] [--no-guarantee]

* Guarantee: for each MPEG-7 class (all its shapes, the default lattice of >= 200 centers) and
  both grippers, `plan_grasps` without refinement or Monte Carlo check, exhaustive
  (``PlanSearch(optimality=None)``) and screened (``optimality=epsilon``): the screened top
  plan's P (at K) must be >= the exhaustive top plan's P - epsilon. Prints each case (with
  the centers computed at K), the count that hold, the centers computed at K and the time
  ratio.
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

from _common import default_data_dir
from planargrasp._process import tune_allocator_once
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class


def _load(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_class(folder, name)


def _classes(folder) -> list[str]:
    images = (p for p in folder.glob("*-*.*") if p.suffix.lower() in {".png", ".gif"})
    return sorted({p.name.rsplit("-", 1)[0] for p in images})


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
    print(f"K = {k}, epsilon = {eps}, threads = {args.threads}, {len(names)} classes")

    def search(opt, **kw):
        return PlanSearch(optimality=opt, threads=args.threads, **kw)

    warm = _load(folder, names[0])[:2]
    for g in grippers.values():  # compile K and K/2 outside the timings
        for opt in (None, eps):
            plan_grasps(warm, gripper=g, resolution=k, rng=0, search=search(opt, n_centers=8))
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
            print(
                f"{name:15s} {kind:11s} exhaustive P {best:.6f}  epsilon P {got:.6f}  "
                f"gap {best - got:+.2e}  {'ok' if ok else 'MISS'}  "
                f"{n_c} centers, {n_k} at K  {times[None]:6.2f} s vs {times[eps]:6.2f} s  "
                f"[{held}/{cases} ok]",
                flush=True,
            )
    print(
        f"guarantee: {held} of {cases} cases within epsilon = {eps}; largest gap "
        f"{max(gaps):.2e}; centers computed at K {at_k} of {all_c} ({all_c - at_k} pruned); "
        f"planner time (maps, no refinement): exhaustive {t_exh:.1f} s, "
        f"epsilon {t_eps:.1f} s, ratio {t_exh / t_eps:.2f}x"
    )
    return 0 if held == cases else 1


if __name__ == "__main__":
    raise SystemExit(main())
