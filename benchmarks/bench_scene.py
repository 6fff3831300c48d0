"""Benchmark: a scene of 5 MPEG-7 objects planned with clearance, against a one-object plan.

Run:  .venv/bin/python benchmarks/bench_scene.py [--data DIR] [--repeat 3]

Work: the 5-object scene of ``tests/test_scene.py`` (apple, bottle, Bone, car, hat; 300 x 420
px, the bottle close to the apple), `plan_scene` with the default parallel jaw and
``Clearance(finger_width=8)``: per object a fit, `plan_grasps` (``top + 1`` candidates, no
Monte Carlo check), grid maps at its candidate centers and the clearance indicators, all
candidates at once, the objects planned at once on the process's CPUs (and, a row below, one
at a time, as before). Baselines in the same run: `plan_grasps` of one of them (the apple, the
cheapest of the five) with the default `PlanSearch` (as ``planargrasp plan`` runs it, with its
Monte Carlo check), (a) fitted and aligned once outside the timing, as `load_class` does, and
(b) with its fit inside the timing, as ``planargrasp plan IMAGE`` fits its image (the scene
fits its objects inside its timing); (a) without the check; and (c) each of the five objects
planned alone as (a), their mean (the scene's ratio to (c) is its cost over planning each
object on its own: 5 means no overhead).
All warm (compiled kernels loaded by a first call). Prints a Markdown table, and ``uptime``.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

from _common import default_data_dir, median_time

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from planargrasp.grasp.gripper import Gripper  # noqa: E402
from planargrasp.planning import scene as scene_module  # noqa: E402
from planargrasp.planning.planner import PlanSearch, plan_grasps  # noqa: E402
from planargrasp.planning.scene import Clearance, _aligned_shape, plan_scene  # noqa: E402
from test_scene import SCENES, _scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=default_data_dir())
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    labels = _scene(args.data, SCENES[1])
    apple = _aligned_shape(labels == 1, "apple")  # as load_class fits and aligns an image
    jaw = Gripper.parallel()

    def scene() -> object:
        return plan_scene(labels, clearance=Clearance(finger_width=8.0), rng=0)

    def scene_serial() -> object:  # one object at a time, each planner on its threads
        scene_module._OBJECT_THREADS = 1
        try:
            return scene()
        finally:
            scene_module._OBJECT_THREADS = None

    def single() -> object:
        return plan_grasps([apple], gripper=jaw, rng=0)

    def single_no_mc() -> object:
        return plan_grasps([apple], gripper=jaw, rng=0, search=PlanSearch(mc_samples=0))

    def single_fitted() -> object:
        return plan_grasps([_aligned_shape(labels == 1, "apple")], gripper=jaw, rng=0)

    each = [_aligned_shape(labels == k, f"object {k}") for k in range(1, 6)]

    def every_alone() -> object:  # the five objects, each planned alone (fits outside)
        return [plan_grasps([shape], gripper=jaw, rng=0) for shape in each]

    fns = (single, scene, scene_serial, single_fitted, single_no_mc, every_alone)
    for fn in fns:
        fn()  # warm
    times = {}
    for _ in range(args.repeat):  # interleaved, so that a change of load hits all alike
        for fn in fns:
            times.setdefault(fn.__name__, []).append(median_time(fn, 1))
    t = {name: sorted(v)[len(v) // 2] for name, v in times.items()}
    t_scene, t_single, t_fit, t_bare, t_all = (
        t["scene"],
        t["single"],
        t["single_fitted"],
        t["single_no_mc"],
        t["every_alone"],
    )
    print(f"`{' '.join(sys.argv)}`; load average {os.getloadavg()[0]:.2f} (1 min)\n")
    print("| what | time | ratio |\n|---|---|---|")
    print(
        f"| plan_scene, 5 objects, clearance | {t_scene:.2f} s | {t_scene / t_single:.2f}x"
        f" (a), {t_scene / t_fit:.2f}x (b) |"
    )
    t_serial = t["scene_serial"]
    print(
        f"| plan_scene, one object at a time | {t_serial:.2f} s | {t_serial / t_single:.2f}x"
        f" (a), {t_serial / t_fit:.2f}x (b) |"
    )
    print(f"| (a) plan_grasps, the apple (default, Monte Carlo check) | {t_single:.3f} s | 1 |")
    print(
        f"| (b) the same with the apple's fit, as `plan IMAGE` | {t_fit:.3f} s |"
        f" {t_fit / t_single:.2f}x |"
    )
    print(
        f"| plan_grasps, the apple, no Monte Carlo check | {t_bare:.3f} s |"
        f" {t_bare / t_single:.2f}x |"
    )
    print(
        f"| (c) the five objects each planned alone as (a), mean | {t_all / 5:.3f} s |"
        f" {t_all / 5 / t_single:.2f}x; the scene is {t_scene / (t_all / 5):.2f}x (c) |"
    )
    print(f"| scene per object | {t_scene / 5:.3f} s | {t_scene / 5 / t_single:.2f}x (a) |")


if __name__ == "__main__":
    main()
