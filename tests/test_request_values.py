"""The request as values (issue 20): `Gripper`, `Metric`, `PoseNoise` and `PlanSearch`, and the
rules every public signature follows.

* Each value is frozen, checked once at construction (an `InputError` naming the field), has a
  readable ``repr`` and compares by value.
* No public function takes more than 12 parameters; the loose metric keywords (``friction``,
  ``rho``, ``epsilon0``, ``epsilon_norm``, ``quality``) and the noise keywords (``variance``,
  ``noise``) appear in no public signature, and a ``gripper`` or ``metric`` parameter takes the
  value, not a string.
* One resolution default, `planargrasp.defaults.DEFAULT_RESOLUTION`, for every function and
  subcommand.
* No import cycle among the package's modules (module-level and function-level imports, with
  the parent packages an import runs).
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
from pathlib import Path

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.defaults import DEFAULT_RESOLUTION
from planargrasp.errors import InputError
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.planner import PlanSearch
from planargrasp.uncertainty.pose import PoseNoise

PACKAGE = Path(pg.__file__).resolve().parent
LOOSE = {"friction", "rho", "epsilon0", "epsilon_norm", "quality", "variance", "noise"}
MAX_PARAMETERS = 12
# The values themselves hold those fields (that is where they live), and the grasp stage's
# formulas take the quantities they are formulas of (force_closure's mu, epsilon's rho).
VALUES = (Gripper, Metric, PoseNoise, PlanSearch)
FORMULA_MODULES = ("planargrasp.grasp.quality", "planargrasp.grasp.friction")


# ----------------------------------------------------------------------------- values


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (Gripper.independent(), "Gripper.independent(variance=0.05)"),
        (Gripper.parallel(variance=0.1), "Gripper.parallel(variance=0.1)"),
        (Metric.closure(0.5), "Metric.closure(mu=0.5)"),
        (Metric.min_friction(), "Metric.min_friction(mu=1)"),
        (Metric.epsilon(threshold=0.2, norm="linf"), "Metric.epsilon(mu=1, threshold=0.2, "),
        (Metric.closure(friction="normal:0.5,0.1"), "Metric.closure(friction=TruncatedNormal("),
    ],
)
def test_values_have_a_readable_repr(value, text):
    assert repr(value).startswith(text)


@pytest.mark.parametrize(
    "value",
    [Gripper.parallel(), Metric.epsilon(), PoseNoise(0.1), PlanSearch(n_centers=10)],
)
def test_values_are_frozen_and_compare_by_value(value):
    field = dataclasses.fields(value)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(value, field, getattr(value, field))
    assert value == dataclasses.replace(value)
    assert hash(value) == hash(dataclasses.replace(value))


def test_named_constructors_agree_with_the_fields():
    assert Gripper.from_name("parallel", variance=0.2) == Gripper("parallel", 0.2)
    assert Gripper.parallel().is_parallel and not Gripper.independent().is_parallel
    assert Metric.from_name("closure", 0.7) == Metric.closure(0.7)
    assert Metric.from_name("epsilon", 0.7, threshold=0.1) == Metric.epsilon(0.7, threshold=0.1)
    # A point mass is its fixed mu; a law's mu is its median.
    assert Metric.closure(friction="fixed:0.7") == Metric.closure(0.7)
    law = Metric.closure(friction="lognormal:0.8,0.3")
    assert law.mu == pytest.approx(0.8) and law.friction is not None
    assert Metric.epsilon(threshold=0.1).label() == "P(epsilon >= 0.1)"
    assert Metric.epsilon().is_mean and not Metric.epsilon(threshold=0.1).is_mean


def test_metric_settings_round_trip():
    for metric in (
        Metric.closure(0.4),
        Metric.closure(friction="uniform:0.3,0.9"),
        Metric.epsilon(0.6, threshold=0.2, norm="linf", rho=2.0),
        Metric.min_friction(0.8),
    ):
        assert Metric.from_settings(metric.settings(), metric.mu) == metric


@pytest.mark.parametrize(
    ("build", "source"),
    [
        (lambda: Gripper("pinch"), "gripper"),
        (lambda: Gripper.independent(variance=-0.1), "variance"),
        (lambda: Gripper.parallel(variance=float("nan")), "variance"),
        (lambda: Metric.closure(0.0), "mu"),
        (lambda: Metric.closure(float("inf")), "mu"),
        (lambda: Metric.closure(friction="gamma:1,2"), "friction"),
        (lambda: Metric.epsilon(norm="l2"), "norm"),
        (lambda: Metric.epsilon(threshold=-1.0), "threshold"),
        (lambda: Metric.epsilon(rho=0.0), "rho"),
        (lambda: Metric.epsilon(origin=[np.nan, 0.0]), "origin"),
        (lambda: Metric.from_name("closure", threshold=0.1), "threshold"),
        (lambda: Metric.from_name("quality"), "metric"),
        (lambda: Metric("closure", 1.0, threshold=0.1), "threshold"),
        (lambda: PoseNoise(-1.0), "translation"),
        (lambda: PlanSearch(n_centers=0), "n_centers"),
        (lambda: PlanSearch(mc_samples=2.5), "mc_samples"),
        (lambda: PlanSearch(epsilon=1.0), "epsilon"),
        (lambda: PlanSearch(delta=0.0), "delta"),
        (lambda: PlanSearch(min_separation=(-1.0, 0.2)), "min_separation"),
        (lambda: PlanSearch(threads=0), "threads"),
    ],
)
def test_values_are_checked_at_construction(build, source):
    with pytest.raises(InputError, match=f"^{source}: expected"):
        build()


def test_estimators_refuse_loose_values():
    circle = pg.synthetic_class("bottle", n=1, rng=0, size=96)
    with pytest.raises(InputError, match="^gripper: expected a Gripper"):
        pg.estimate_grid(circle, [0.0, 0.0], 0.0, np.pi, gripper="parallel", resolution=16)
    with pytest.raises(InputError, match="^metric: expected a Metric"):
        pg.estimate_mc(circle, [0.0, 0.0], 0.0, np.pi, metric="epsilon", n_samples=2)
    with pytest.raises(InputError, match="^pose: expected a PoseNoise"):
        pg.estimate_mc(circle, [0.0, 0.0], 0.0, np.pi, pose=0.1, n_samples=2)
    with pytest.raises(InputError, match="^search: expected a PlanSearch"):
        pg.plan_grasps(circle, search={"n_centers": 10})


def test_pose_noise_draws_have_the_stated_spread():
    draws = PoseNoise(0.5).sample([1.0, -2.0], n_samples=20000, rng=3)
    assert draws.shape == (20000, 2)
    # Mean within 5 standard errors, standard deviation within 3 %.
    np.testing.assert_allclose(draws.mean(axis=0), [1.0, -2.0], atol=5 * 0.5 / np.sqrt(20000))
    np.testing.assert_allclose(draws.std(axis=0), 0.5, rtol=0.03)
    assert np.all(PoseNoise().sample([1.0, 2.0], n_samples=3) == [1.0, 2.0])


# ----------------------------------------------------------------------------- signatures


def _public_modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages([str(PACKAGE)], prefix="planargrasp."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts[1:]) or parts[1] == "cli":
            continue
        names.append(info.name)
    return sorted(names)


def _public_callables() -> dict[str, object]:
    found = {f"planargrasp.{n}": getattr(pg, n) for n in pg.__all__ if n != "__version__"}
    for name in _public_modules():
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", ()):
            found[f"{name}.{attr}"] = getattr(module, attr)
    out = {}
    for qual, obj in found.items():
        if inspect.isclass(obj):
            if obj in VALUES or getattr(obj, "__module__", "").startswith(FORMULA_MODULES):
                continue
            for meth, fn in vars(obj).items():
                fn = fn.__func__ if isinstance(fn, classmethod | staticmethod) else fn
                if meth == "__init__" and dataclasses.is_dataclass(obj):
                    continue  # a result's fields, not options
                if inspect.isfunction(fn) and (meth == "__init__" or not meth.startswith("_")):
                    out[f"{qual}.{meth}"] = fn
        elif callable(obj) and not getattr(obj, "__module__", "").startswith(FORMULA_MODULES):
            out[qual] = obj
    return out


PUBLIC = _public_callables()


def test_the_walk_sees_the_main_entry_points():
    for name in ("plan_grasps", "estimate_mc", "estimate_grid", "grid_map", "probability_maps"):
        assert f"planargrasp.{name}" in PUBLIC
    assert len(PUBLIC) > 100


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_public_signatures_follow_the_rules(name):
    fn = PUBLIC[name]
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # a builtin or Numba dispatcher: no Python signature
        return
    params = [p for p in sig.parameters.values() if p.name not in ("self", "cls")]
    assert len(params) <= MAX_PARAMETERS, f"{name}: {len(params)} parameters"
    loose = LOOSE & {p.name for p in params}
    assert not loose, f"{name} takes {sorted(loose)}"
    for value_name, value_type in (("gripper", "Gripper"), ("metric", "Metric")):
        if value_name in sig.parameters:  # the value (or None for its default), not a string
            hint = str(sig.parameters[value_name].annotation)
            assert hint in (value_type, f"{value_type} | None"), f"{name}: {value_name}: {hint}"
    if "resolution" in sig.parameters:
        default = sig.parameters["resolution"].default
        assert default in (DEFAULT_RESOLUTION, inspect.Parameter.empty), f"{name}: {default}"


def test_every_subcommand_has_one_resolution_default():
    from planargrasp.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    seen = {}
    for command, p in sub.choices.items():
        for action in p._actions:
            if "--resolution" in action.option_strings:
                seen[command] = action.default
    assert {"map", "best", "plan", "batch", "reproduce"} <= set(seen)
    assert set(seen.values()) == {DEFAULT_RESOLUTION}, seen


# ----------------------------------------------------------------------------- imports


def _module_names() -> dict[str, Path]:
    mods = {}
    for p in PACKAGE.rglob("*.py"):
        parts = p.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = p
    return mods


def _import_graph() -> dict[str, set[str]]:
    """Module -> the package modules its import statements (anywhere in it) run."""
    mods = _module_names()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, path in mods.items():
        package = m if path.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = package
                for _ in range(max(node.level - 1, 0)):
                    base = base.rpartition(".")[0]
                mod = (base + "." + node.module if node.module else base) if node.level else None
                mod = mod or node.module or ""
                targets = [mod, *(f"{mod}.{a.name}" for a in node.names)]
            for t in targets:
                if t not in mods:
                    continue
                parts = t.split(".")
                # importing a.b.c runs a, a.b (their __init__) and a.b.c
                graph[m].update(".".join(parts[:i]) for i in range(2, len(parts) + 1))
        graph[m].discard(m)
        graph[m] -= {p for p in graph[m] if m.startswith(p + ".")}  # its own parents
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_import_graph_sees_known_edges():
    graph = _import_graph()
    assert "planargrasp.estimators.grid" in graph["planargrasp.planning.maps"]
    assert "planargrasp.planning._finishing" in graph["planargrasp.planning.pac"]
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]


def test_no_import_cycle():
    assert _cycles(_import_graph()) == []
