"""The first run's compilation split over two processes (`planargrasp.estimators._warm`)."""

import json
import os
import subprocess
import sys

_MODULES = (
    "planargrasp.shape._kernels",
    "planargrasp.shape._roots",
    "planargrasp.estimators._node_kernels",
    "planargrasp.estimators._grid_kernels",
    "planargrasp.estimators._profiles",
    "planargrasp.estimators._cell_area",
    "planargrasp.shape._fit_kernels",
)

# A grid map of each gripper (with its K/2 check) on a small class, then the cache misses.
_MAPS = f"""
import importlib, json, warnings
import numpy as np
from numba.core.registry import CPUDispatcher
from planargrasp.estimators.grid import grid_map
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.uncertainty.shapes import ShapeSet

shapes = ShapeSet([fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=40)[0]
                   for b in (0.7, 1.0)])
for gripper in ("independent", "parallel"):
    grid_map(shapes, np.array([0.1, 0.05]), metric=Metric.closure(0.5), resolution=60,
             gripper=Gripper.from_name(gripper, variance=0.05))
misses, hits = {{}}, []
for name in {_MODULES!r}:
    for key, obj in vars(importlib.import_module(name)).items():
        if isinstance(obj, CPUDispatcher) and obj.stats.cache_misses:
            misses[name + "." + key] = sum(obj.stats.cache_misses.values())
        if isinstance(obj, CPUDispatcher) and obj.stats.cache_hits:
            hits.append(name + "." + key)
print(json.dumps({{"misses": misses, "hits": hits}}))
"""


def _run(code: str, cache: str) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_the_split_compiles_every_kernel_a_grid_map_needs(tmp_path):
    """After `compile_split` (a fresh cache), grid maps of both grippers compile nothing."""
    cache = str(tmp_path / "numba-cache")
    _run(
        "from planargrasp.estimators._warm import accumulation_kernels, compile_split\n"
        "assert compile_split('independent')\n"
        "accumulation_kernels('parallel')\n",
        cache,
    )
    stats = json.loads(_run(_MAPS, cache).strip().splitlines()[-1])
    assert stats["misses"] == {}
    # The maps did run the kernels, from the cache (the statistics are not just empty).
    for kernel in (
        "_grid_kernels.accumulate_rows",
        "_grid_kernels.accumulate_parallel",
        "_node_kernels.plan_nodes",
        "_node_kernels.fill_nodes",
        "shape._kernels.span_bins",
    ):
        assert any(h.endswith(kernel) for h in stats["hits"]), kernel


# A plan of each gripper on a small fitted class, then the cache misses of the planner's module.
_PLAN = f"""
import importlib, json, warnings
import numpy as np
from numba.core.registry import CPUDispatcher
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.grasp.gripper import Gripper
from planargrasp.uncertainty.shapes import ShapeSet

shapes = ShapeSet([fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=40)[0]
                   for b in (0.7, 1.0)])
warnings.simplefilter("ignore")
for gripper in ("independent", "parallel"):
    plan_grasps(shapes, gripper=Gripper.from_name(gripper), resolution=48, top=2, rng=1,
                search=PlanSearch(n_centers=7, mc_samples=8))
misses = {{}}
for name in {_MODULES + ("planargrasp.estimators._multi_kernels",)!r}:
    for key, obj in vars(importlib.import_module(name)).items():
        if isinstance(obj, CPUDispatcher) and obj.stats.cache_misses:
            misses[name + "." + key] = sum(obj.stats.cache_misses.values())
print(json.dumps(misses))
"""


def test_the_plan_split_compiles_every_kernel_a_plan_needs(tmp_path):
    """After `compile_split` with the planner (and the other gripper's accumulation and
    planner kernels, as a plan of each gripper needs), plans of both grippers compile nothing."""
    cache = str(tmp_path / "numba-cache")
    _run(
        "from planargrasp.estimators._warm import compile_split, child_kernels\n"
        "from planargrasp.estimators._warm import accumulation_kernels, planner_kernels\n"
        "assert compile_split('independent', planner=True)\n"
        "accumulation_kernels('parallel')\n"
        "planner_kernels('parallel')\n",
        cache,
    )
    assert json.loads(_run(_PLAN, cache).strip().splitlines()[-1]) == {}


def test_a_failing_child_is_not_an_error(monkeypatch):
    """The child's half is compiled on first use instead: the split just reports False."""
    from planargrasp.estimators import _warm

    monkeypatch.setattr(_warm.sys, "executable", "false")
    assert _warm.compile_split("parallel") is False


def test_the_first_cli_map_splits_and_gives_the_same_map(tmp_path):
    """`planargrasp map` on a cold cache (notice, split) prints what a warm run prints."""
    from planargrasp.shape.synthetic import write_class

    paths = [str(p) for p in write_class(tmp_path / "img", "bottle", n=2, rng=3, size=96)]
    args = ["-m", "planargrasp", "map", *paths, "--resolution", "36"]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env)
    second = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env)
    assert first.returncode == second.returncode == 0, first.stderr + second.stderr
    assert "compiling kernels" in first.stderr and "compiling kernels" not in second.stderr
    assert first.stdout == second.stdout and "integrated" in first.stdout
