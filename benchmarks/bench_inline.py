"""Numba's ``inline="always"`` against its default: first-call compile time and warm speed.

Each measurement runs in a fresh process with an empty ``NUMBA_CACHE_DIR`` (a temporary folder),
so the first call of each entry point compiles its kernels; the warm calls that follow give the
speed. The entry points are those whose kernels use (or used) ``inline="always"``, on the shapes
of the planner's benchmark (20 synthetic bottles, ``synthetic_class("bottle", rng=0)``, fitted
once by this script and handed to the children as spline coefficients, so the fit's kernels are
not part of the figures):

* ``grid`` / ``jaw``: `planargrasp.estimators.grid.grid_map` at 360 x 360 (independent
  fingers) and 360 (parallel jaw), variance 0.05, at the class's center of mass;
* ``law`` / ``epsilon``: the same independent-finger map under a friction law
  (``normal:1,0.2``) and for the expected Ferrari-Canny epsilon (`_metric_kernels`);
* ``centers``: `planargrasp.estimators.multicenter.center_maps` (the planner's maps) at 360 for
  the first 24 centers of the class lattice, independent fingers;
* ``rays``: `planargrasp.grasp.contacts.contacts_from_rays` for 100 000 rays from scattered
  origins (the general ray kernel of Monte Carlo).

Variants: each ``--src`` folder (a ``src`` tree holding ``planargrasp``; default this
checkout's), and with ``--strip-inline`` a copy of each with every ``inline="always"`` removed
from the decorators. To compare against an earlier commit, check it out elsewhere
(``git worktree add /tmp/before COMMIT``) and pass ``--src /tmp/before/src`` as well.

Run::

    python benchmarks/bench_inline.py --repeat 3 --strip-inline
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ENTRIES = ("grid", "jaw", "law", "epsilon", "centers", "rays")

# The child: load the splines, then per entry point one first call (compiles) and warm calls.
_CHILD = r"""
import json, sys, time, warnings
import numpy as np
from planargrasp.estimators.grid import grid_map
from planargrasp.estimators.multicenter import center_maps
from planargrasp.grasp.contacts import contacts_from_rays
from planargrasp.planning.lattice import class_lattice
from planargrasp.shape.spline import ClosedBSpline
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric

data = np.load(sys.argv[1])
coef, bounds, period = data["coef"], data["bounds"], data["period"]
splines = [
    ClosedBSpline(coef[bounds[m] : bounds[m + 1]], period=float(period[m]))
    for m in range(len(period))
]
w = np.full(len(splines), 1 / len(splines))
center = np.zeros(2)
warm = int(sys.argv[2])
independent = Gripper.independent(variance=0.05)
jaw = Gripper.parallel(variance=0.05)
centers = class_lattice(splines, w).centers[:24]
rng = np.random.default_rng(0)
origins = rng.normal(scale=0.3, size=(100_000, 2))
angles = rng.uniform(0, 2 * np.pi, size=100_000)
calls = {
    "grid": lambda: grid_map(splines, center, resolution=360, gripper=independent),
    "jaw": lambda: grid_map(splines, center, resolution=360, gripper=jaw),
    "law": lambda: grid_map(
        splines,
        center,
        resolution=360,
        gripper=independent,
        metric=Metric.closure(friction="normal:1,0.2"),
    ),
    "epsilon": lambda: grid_map(
        splines, center, resolution=360, gripper=independent, metric=Metric.epsilon()
    ),
    "centers": lambda: center_maps(
        splines, w, centers, resolution=360, mu=1.0, gripper=independent
    ),
    "rays": lambda: [contacts_from_rays(s, origins, angles) for s in splines[:4]],
}
out = {}
for name in sys.argv[3].split(","):
    t0 = time.perf_counter()
    calls[name]()
    first = time.perf_counter() - t0
    times = []
    for _ in range(warm):
        t0 = time.perf_counter()
        calls[name]()
        times.append(time.perf_counter() - t0)
    out[name] = {"first": first, "warm": min(times)}
print(json.dumps(out))
"""


def _fit(folder: Path) -> Path:
    """The bottles' spline coefficients, fitted once (in this process, with the usual cache)."""
    sys.path.insert(0, str(REPO / "src"))
    import numpy as np

    import planargrasp

    shapes = planargrasp.synthetic_class("bottle", rng=0)
    path = folder / "bottles.npz"
    sizes = [s.spline.coef.shape[0] for s in shapes]
    np.savez(
        path,
        coef=np.concatenate([s.spline.coef for s in shapes]),
        bounds=np.cumsum([0, *sizes]),
        period=np.array([s.spline.period for s in shapes]),
    )
    return path


def _stripped(src: Path, folder: Path) -> Path:
    """A copy of ``src`` with ``inline="always"`` removed from every decorator."""
    copy = folder / f"stripped-{abs(hash(str(src)))}"
    shutil.copytree(src / "planargrasp", copy / "planargrasp", ignore=_no_caches)
    n = 0
    for path in (copy / "planargrasp").rglob("*.py"):
        text = path.read_text()
        new, k = re.subn(r',\s*inline="always"', "", text)
        if k:
            path.write_text(new)
            n += k
    print(f"{src}: stripped {n} inline='always'", file=sys.stderr)
    return copy


def _no_caches(folder: str, names: list[str]) -> list[str]:
    return [n for n in names if n == "__pycache__" or n.endswith((".nbi", ".nbc"))]


def _child(src: Path, data: Path, warm: int, entries: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": cache}
        args = [sys.executable, "-c", _CHILD, str(data), str(warm), ",".join(entries)]
        out = subprocess.run(args, capture_output=True, text=True, env=env, check=False)
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--src", action="append", type=Path, help="source trees (default ./src)")
    parser.add_argument("--strip-inline", action="store_true", help="also each without inlining")
    parser.add_argument("--repeat", type=int, default=3, help="fresh processes per variant")
    parser.add_argument("--warm", type=int, default=3, help="warm calls per process (min)")
    parser.add_argument("--entries", default=",".join(ENTRIES), help="comma-separated subset")
    parser.add_argument("--json", type=Path, help="also write the raw figures here")
    args = parser.parse_args()
    entries = args.entries.split(",")
    with tempfile.TemporaryDirectory(prefix="bench-inline-") as tmp:
        folder = Path(tmp)
        data = _fit(folder)
        variants = {}
        for src in args.src or [REPO / "src"]:
            variants[str(src)] = src.resolve()
            if args.strip_inline:
                variants[f"{src} (no inline)"] = _stripped(src.resolve(), folder)
        runs = {label: [] for label in variants}
        for r in range(args.repeat):  # interleaved, so a busy spell hits every variant alike
            for label, src in variants.items():
                runs[label].append(_child(src, data, args.warm, entries))
                print(f"run {r + 1}/{args.repeat} {label}: done", file=sys.stderr)
    print(f"{args.repeat} fresh processes per variant; median [min - max], seconds")
    print(f"{'variant':40s} {'entry':8s} {'first call':>26s} {'warm':>26s}")
    for label, results in runs.items():
        for name in entries:
            cells = []
            for key in ("first", "warm"):
                v = [res[name][key] for res in results]
                cells.append(f"{statistics.median(v):8.3f} [{min(v):.3f} - {max(v):.3f}]")
            print(f"{label[-40:]:40s} {name:8s} {cells[0]:>26s} {cells[1]:>26s}")
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))


if __name__ == "__main__":
    main()
