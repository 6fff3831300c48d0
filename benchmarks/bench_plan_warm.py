"""Benchmark: a warm `plan` of the 20 MPEG-7 bottles, per stage and end to end (issue 24).

Run:  OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_plan_warm.py \\
          [--data DIR] [--repeat 3] [--against ../main/src] [--parts stages,inproc,cli]

* ``stages``: the command's work in-process (``planargrasp.cli.main.main(["plan", ...])``, the
  defaults: 1 px pose noise, 180 directions, about 200 lattice centers, refinement, 200 Monte
  Carlo draws, ``--top 5``), the second call of one process (kernels and imports warm), with
  each stage's own wall time (nested stages subtracted): load + fit, the mixed-class check,
  lattice, lattice maps, the pose ranking's node maps, refinement, fine maps, distinct
  suppression, the Monte Carlo check, contacts and frames, export. Both grippers.
* ``inproc``: `plan_grasps` on the 20 loaded bottles (the command's arguments), the median of
  ``--repeat`` warm calls, in a fresh process per tree, this tree and ``--against``
  alternating; the ratio is against ``--against`` measured in the same run.
* ``cli``: ``python -m planargrasp plan bottle-*.png --top 5`` (and the keys, and the parallel
  jaw) end to end in fresh processes, numba cache warm, the trees alternating.

Without ``--against`` only this tree is measured. Print the load (``uptime``) with the figures.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _common import REPO, default_data_dir

CASES = {  # name: (class, extra plan arguments)
    "bottles, independent": ("bottle", []),
    "bottles, parallel": ("bottle", ["--gripper", "parallel"]),
    "keys, independent": ("key", []),
    "keys, parallel": ("key", ["--gripper", "parallel"]),
}


def _files(data: Path, name: str) -> list[str]:
    return sorted(str(p) for p in data.glob(f"{name}-*.png"))


class Stages:
    """Wall time per stage, each stage's own (the time of stages called inside it subtracted)."""

    def __init__(self) -> None:
        self.own: dict[str, float] = {}
        self.maps: dict[str, int] = {}  # centers whose maps a stage computed
        self._stack: list[float] = []  # time spent in children, per open stage
        self._undo: list = []

    def wrap(self, owner, attr: str, label: str, maps: bool = False) -> None:
        """Time ``owner.attr`` (a module function or a class's method) as ``label``; ``maps``:
        also count the centers (``center_maps``'s third argument). Missing names (another
        tree) are skipped."""
        if not hasattr(owner, attr):
            return
        raw = owner.__dict__[attr] if isinstance(owner, type) else getattr(owner, attr)
        kind = type(raw) if isinstance(raw, classmethod | staticmethod) else None
        fn = raw.__func__ if kind else raw

        @functools.wraps(fn)
        def timed(*a, **kw):
            if maps:
                self.maps[label] = self.maps.get(label, 0) + len(a[2])
            self._stack.append(0.0)
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                dt = time.perf_counter() - t0
                inner = self._stack.pop()
                self.own[label] = self.own.get(label, 0.0) + dt - inner
                if self._stack:
                    self._stack[-1] += dt

        setattr(owner, attr, kind(timed) if kind else timed)
        self._undo.append((owner, attr, raw))


def _instrument() -> Stages:
    import planargrasp.cli._class_check as class_check
    import planargrasp.cli._common as common
    import planargrasp.cli.main as cli
    import planargrasp.cli.plan as cli_plan
    import planargrasp.planning._candidates as candidates
    import planargrasp.planning._distinct as distinct
    import planargrasp.planning._finishing as finishing
    import planargrasp.planning._plan_metrics as plan_metrics
    import planargrasp.planning._pose_ranking as pose_ranking
    import planargrasp.planning.planner as planner

    st = Stages()
    st.wrap(cli, "main", "command line (parsing, printing, other)")
    st.wrap(common, "load_images_with_skipped", "load + fit + align")
    st.wrap(class_check, "class_warning", "mixed-class check")
    st.wrap(planner, "plan_grasps", "planner, other")
    st.wrap(planner, "class_lattice", "lattice")
    st.wrap(planner, "center_maps", "lattice maps", maps=True)
    st.wrap(pose_ranking, "center_maps", "pose node maps", maps=True)
    for name in ("robust_candidates", "robust_ranking"):
        st.wrap(planner, name, "pose ranking (without its maps)")
    for name in ("robust_refine", "robust_search"):
        st.wrap(planner, name, "pose refinement (without its maps)")
    st.wrap(planner, "refine", "refinement (without its maps)")
    st.wrap(planner, "fine_directions_batch", "fine maps (without their maps)")
    st.wrap(candidates, "center_maps", "refinement and fine maps", maps=True)
    st.wrap(distinct.DistinctPlans, "of", "distinct: typical shape")
    st.wrap(distinct.DistinctPlans, "suppress", "distinct suppression")
    st.wrap(plan_metrics.PlanMetric, "check", "Monte Carlo check")
    st.wrap(finishing, "_contacts", "contacts and frames")
    st.wrap(finishing, "plan_in_image", "contacts and frames")
    st.wrap(cli_plan, "plan_to_dict", "export")
    return st


def _child_stages(files: list[str], extra: list[str]) -> dict:
    st = _instrument()
    import planargrasp.cli.main as cli

    argv = ["plan", *files, "--top", "5", *extra]
    with contextlib.redirect_stdout(io.StringIO()):
        t0 = time.perf_counter()
        cli.main(argv)
        first = time.perf_counter() - t0
        st.own.clear()
        st.maps.clear()
        t0 = time.perf_counter()
        cli.main(argv)
        second = time.perf_counter() - t0
    return {"first": first, "second": second, "stages": st.own, "maps": st.maps}


def _child_inproc(files: list[str], extra: list[str], repeat: int) -> dict:
    import warnings

    import planargrasp as pg
    from planargrasp.shape.classes import load_class
    from planargrasp.uncertainty.pose import PoseNoise

    folder = Path(files[0]).parent
    name = Path(files[0]).name.split("-")[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shapes = load_class(folder, name)
    gripper = pg.Gripper.parallel() if "parallel" in extra else pg.Gripper.independent()

    def call():
        return pg.plan_grasps(
            shapes, gripper=gripper, top=5, rng=0, targets=[shapes[0]], pose=PoseNoise(1.0)
        )

    res = call()
    times, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = call()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    top = res.plans[0]
    return {"times": times, "cpu": cpu, "top": [float(top.probability), *map(float, top.center)]}


def _run_child(src: str, what: str, files: list[str], extra: list[str], repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=f"{src}{os.pathsep}{REPO / 'benchmarks'}")
    cmd = [sys.executable, __file__, "--child", what, "--repeat", str(repeat), "--files", *files]
    out = subprocess.run(
        [*cmd, "--extra", json.dumps(extra)], env=env, capture_output=True, text=True
    )
    if out.returncode:
        raise SystemExit(f"{what} with {src} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cli_time(src: str, files: list[str], extra: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=src)
    cmd = [sys.executable, "-m", "planargrasp", "plan", *files, "--top", "5", *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, capture_output=True, check=True)
    return time.perf_counter() - t0


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=default_data_dir())
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--against", help="another tree's src folder (e.g. ../main/src)")
    ap.add_argument("--parts", default="stages,inproc,cli")
    ap.add_argument("--cases", default="bottles, independent;bottles, parallel")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--files", nargs="*", help=argparse.SUPPRESS)
    ap.add_argument("--extra", default="[]", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        extra = json.loads(args.extra)
        if args.child == "stages":
            print(json.dumps(_child_stages(args.files, extra)))
        else:
            print(json.dumps(_child_inproc(args.files, extra, args.repeat)))
        return
    print("command:", " ".join(sys.argv))
    here = str(REPO / "src")
    trees = [("this tree", here)] + ([("against", args.against)] if args.against else [])
    parts = args.parts.split(",")
    cases = [c.strip() for c in args.cases.split(";")]
    print(f"load average at start: {_load()}")
    if "stages" in parts:
        for case in cases:
            name, extra = CASES[case]
            r = _run_child(here, "stages", _files(args.data, name), extra, 1)
            total = sum(r["stages"].values())
            calls = f"call 1 {r['first']:.2f} s, call 2 {r['second']:.2f} s"
            print(f"\n{case}: in-process `plan` {calls}; call 2's stages:")
            for label, t in sorted(r["stages"].items(), key=lambda kv: -kv[1]):
                n = r["maps"].get(label)
                count = f"  ({n} maps)" if n else ""
                print(f"  {label:42s} {t:7.3f} s  {100 * t / total:5.1f} %{count}")
    if "inproc" in parts:
        for case in cases:
            name, extra = CASES[case]
            got: dict[str, list[float]] = {t: [] for t, _ in trees}
            cpu: dict[str, list[float]] = {t: [] for t, _ in trees}
            tops = {}
            for _ in range(2):  # alternating, two fresh processes per tree
                for label, src in trees:
                    r = _run_child(src, "inproc", _files(args.data, name), extra, args.repeat)
                    got[label] += r["times"]
                    cpu[label] += r["cpu"]
                    tops[label] = r["top"]
            for what, runs in (("wall", got), ("CPU (all threads)", cpu)):
                med = {t: statistics.median(v) for t, v in runs.items()}
                line = ", ".join(f"{t} {m:.3f} s (top P {tops[t][0]:.4f})" for t, m in med.items())
                ratio = f"; ratio {med['against'] / med['this tree']:.2f}x" if args.against else ""
                n = 2 * args.repeat
                print(f"\nplan_grasps warm, {case}, {what}, median of {n}: {line}{ratio}")
    if "cli" in parts:
        for case in cases:
            name, extra = CASES[case]
            files = _files(args.data, name)
            for _, src in trees:
                _cli_time(src, files, extra)  # warm the numba cache of both trees
            got = {t: [] for t, _ in trees}
            for _ in range(args.repeat):
                for label, src in trees:
                    got[label].append(_cli_time(src, files, extra))
            med = {t: statistics.median(v) for t, v in got.items()}
            line = ", ".join(f"{t} {m:.2f} s" for t, m in med.items())
            ratio = f"; ratio {med['against'] / med['this tree']:.2f}x" if args.against else ""
            print(f"\n`plan {name}-*.png --top 5 {' '.join(extra)}`: {line}{ratio}")
    print(f"\nload average at end: {_load()}")


if __name__ == "__main__":
    main()
