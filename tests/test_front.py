"""The public front: ``__init__.pyi`` stubs that type checkers read and lazy_loader imports from.

The package and each subpackage list their public names once, in ``__init__.pyi``
(``from .module import Name``); `lazy_loader.attach_stub` turns the stub into a module
``__getattr__`` that imports a name's module on first use. These tests keep the stubs, the
runtime ``__all__`` and the modules in step.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import json
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
SUBPACKAGES = ("shape", "uncertainty", "grasp", "estimators", "planning", "report", "batch", "cli")
PACKAGES = ("planargrasp", *(f"planargrasp.{s}" for s in SUBPACKAGES))
HEAVY = ("scipy", "numba", "xarray", "matplotlib", "dask", "distributed")
# Stages whose stub re-exports every class and function of its public modules' __all__, except
# those named like a module of theirs (``reproduce``: see test_no_public_name_hides_a_module) and
# these, which stay in their modules: the metric plumbing shared by the two estimators, and
# probability_map (renamed grid_map by the API refactor; publish the new name then).
STAGES = ("shape", "uncertainty", "grasp", "estimators", "planning", "report")
KEPT_IN_MODULE = {
    "planargrasp.estimators.metrics": None,  # the whole module
    "planargrasp.estimators.grid": {"probability_map"},
}


def _stub_file(package: str) -> Path:
    return SRC.joinpath(*package.split(".")) / "__init__.pyi"


def _parse_stub(package: str) -> tuple[list[tuple[str, str]], list[str]]:
    """``([(name, dotted source), ...], __all__)`` of a package's stub, in the stub's order.

    The source of ``from . import sub`` is the subpackage itself (``package.sub``).
    """
    tree = ast.parse(_stub_file(package).read_text())
    imported: list[tuple[str, str]] = []
    stub_all: list[str] = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            assert node.level == 1, ast.unparse(node)  # lazy_loader reads relative imports only
            for alias in node.names:
                assert alias.asname is None, ast.unparse(node)
                source = f"{package}.{node.module}" if node.module else f"{package}.{alias.name}"
                imported.append((alias.name, source))
        elif isinstance(node, ast.Assign) and ast.unparse(node.targets[0]) == "__all__":
            stub_all = ast.literal_eval(node.value)
    return imported, stub_all


def _public_modules(package: str) -> list[str]:
    module = importlib.import_module(package)
    return sorted(
        i.name for i in pkgutil.iter_modules(module.__path__) if not i.name.startswith("_")
    )


def test_every_package_has_a_stub():
    packages = {
        ".".join(p.parent.relative_to(SRC).parts) for p in (SRC / "planargrasp").rglob("*.pyi")
    }
    inits = {
        ".".join(p.parent.relative_to(SRC).parts)
        for p in (SRC / "planargrasp").rglob("__init__.py")
    }
    assert packages == inits == set(PACKAGES)
    # Each __init__.py hands its stub to lazy_loader (the stub alone would not be used at run time).
    for package in PACKAGES:
        init = _stub_file(package).with_suffix(".py").read_text()
        assert "attach_stub(__name__, __file__)" in init, package


@pytest.mark.parametrize("package", PACKAGES)
def test_stub_and_runtime_all_agree(package):
    imported, stub_all = _parse_stub(package)
    names = [name for name, _ in imported]
    assert len(set(names)) == len(names), "a name imported twice"
    extra = ["__version__"] if package == "planargrasp" else []
    assert stub_all == extra + sorted(names)  # the stub's __all__: what it imports, sorted
    module = importlib.import_module(package)
    assert module.__all__ == stub_all
    assert set(module.__all__) <= set(dir(module))


@pytest.mark.parametrize("package", PACKAGES)
def test_stub_names_are_defined_where_the_stub_imports_them_from(package):
    module = importlib.import_module(package)
    for name, source in _parse_stub(package)[0]:
        obj = getattr(module, name)
        home = importlib.import_module(source)
        if source == f"{package}.{name}":  # from . import sub
            assert obj is home
            continue
        assert name in home.__all__, f"{name} is not public in {source}"
        assert obj is getattr(home, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__ == source, f"{name} is defined in {obj.__module__}"
    with pytest.raises(AttributeError, match="nope"):
        module.nope  # noqa: B018


@pytest.mark.parametrize("package", PACKAGES)
def test_no_public_name_hides_a_module(package):
    # ``import planargrasp.report.reproduce as m`` and mock.patch("...report.reproduce.x") look
    # the module up as an attribute of its package: a function of the same name would win.
    imported = {name for name, source in _parse_stub(package)[0] if source != f"{package}.{name}"}
    module = importlib.import_module(package)
    assert imported.isdisjoint(i.name for i in pkgutil.iter_modules(module.__path__))


@pytest.mark.parametrize("stage", STAGES)
def test_stage_stubs_publish_their_modules(stage):
    package = f"planargrasp.{stage}"
    expected = set()
    modules = _public_modules(package)
    for name in modules:
        modname = f"{package}.{name}"
        kept = KEPT_IN_MODULE.get(modname, set())
        if kept is None:
            continue
        mod = importlib.import_module(modname)
        expected |= {
            n
            for n in mod.__all__
            if (inspect.isclass(obj := getattr(mod, n)) or inspect.isfunction(obj))
            and obj.__module__ == modname
            and n not in kept
            and n not in modules
        }
    assert {name for name, _ in _parse_stub(package)[0]} == expected


@pytest.mark.parametrize("sub", SUBPACKAGES)
def test_subpackage_docstrings_list_their_modules(sub):
    package = f"planargrasp.{sub}"
    doc = importlib.import_module(package).__doc__
    named = set(re.findall(r"``(\w+)``", doc))
    modules = set(_public_modules(package))
    assert modules <= named, f"not in the docstring: {sorted(modules - named)}"
    module = importlib.import_module(package)
    assert named <= modules | set(module.__all__), f"not modules: {sorted(named - modules)}"


def test_api_page_lists_the_top_level_names():
    import planargrasp as pg

    page = (ROOT / "docs" / "api.rst").read_text().split("Modules by stage")[0]
    listed = re.findall(r"^   (\w+)$", page, flags=re.M)
    assert len(set(listed)) == len(listed)
    subpackages = {name for name in pg.__all__ if inspect.ismodule(getattr(pg, name))}
    assert set(listed) == set(pg.__all__) - subpackages - {"__version__"}


SAMPLES = [  # (subpackage, name, module that defines it)
    ("shape", "ClosedBSpline", "spline"),
    ("shape", "Contour", "contour"),
    ("uncertainty", "ShapeSet", "shapes"),
    ("uncertainty", "PoseNoise", "pose"),
    ("grasp", "Gripper", "gripper"),
    ("grasp", "Metric", "metric"),
    ("estimators", "estimate_grid", "grid"),
    ("estimators", "GridMap", "gridmap"),
    ("planning", "plan_grasps", "planner"),
    ("planning", "PlanResult", "result"),
    ("report", "plot_map", "mapplot"),
    ("batch", "run_batch", "engine"),
    ("batch", "BatchStore", "store"),
    ("cli", "run", "main"),
]


@pytest.mark.parametrize(("sub", "name", "home"), SAMPLES)
def test_from_subpackage_import(sub, name, home):
    namespace: dict = {}
    exec(f"from planargrasp.{sub} import {name}", namespace)  # the statement users write
    assert namespace[name] is getattr(importlib.import_module(f"planargrasp.{sub}.{home}"), name)
    assert namespace[name].__module__ == f"planargrasp.{sub}.{home}"


def test_modules_stay_modules():
    import planargrasp.cli.main as cli_main
    import planargrasp.report.reproduce as report_reproduce

    assert inspect.ismodule(cli_main) and inspect.ismodule(report_reproduce)
    assert cli_main.run is importlib.import_module("planargrasp.cli").run


def _run_python(code: str) -> list:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    return json.loads(out.stdout)


def test_import_loads_no_heavy_module_and_no_stage():
    subs = ", ".join(f"pg.{s}" for s in SUBPACKAGES)
    code = (
        "import json, sys, planargrasp as pg\n"
        f"pg.__version__, dir(pg), [dir(s) for s in ({subs})]\n"
        "mods = sorted(sys.modules)\n"
        f"heavy = sorted({{m.split('.')[0] for m in mods}} & {set(HEAVY)!r})\n"
        "stages = [m for m in mods if m.startswith('planargrasp.') and m.count('.') > 1]\n"
        "print(json.dumps([heavy, stages, pg.__version__]))\n"
    )
    heavy, stages, version = _run_python(code)
    assert heavy == []
    assert stages == []  # a subpackage imports none of its modules until a name is used
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", version)


def test_a_name_imports_only_its_own_modules():
    code = (
        "import json, sys\n"
        "from planargrasp.estimators import estimate_mc\n"
        "from planargrasp.batch import BatchStore, run_batch\n"
        "mods = set(sys.modules)\n"
        "print(json.dumps(sorted(m for m in mods if m.split('.')[0] in ('dask', 'distributed')"
        " or m in ('planargrasp.estimators.grid', 'planargrasp.estimators.multicenter',"
        " 'planargrasp.planning.planner', 'planargrasp.report.plot'))))\n"
    )
    assert _run_python(code) == []  # the batch runner imports Dask only when a run starts


EXAMPLE = """\
import planargrasp as pg

reveal_type(pg.plan_grasps)
reveal_type(pg.estimators.estimate_grid)
reveal_type(pg.__version__)
pg.plan_grasps([], no_such_option=3)
"""
# Third-party packages are not analysed (their types become Any): about 8 s instead of 30 s.
MYPY_INI = """\
[mypy]
[mypy-numpy.*,scipy.*,xarray.*,matplotlib.*,numba.*,dask.*,distributed.*,skimage.*,PIL.*,\
h5py.*,h5netcdf.*,tqdm.*,pandas.*,lazy_loader.*]
follow_imports = skip
"""


def test_type_checker_sees_the_real_signatures(tmp_path):
    if importlib.util.find_spec("mypy") is None:
        pytest.fail("mypy is not installed: pip install -e .[test]")
    (tmp_path / "example.py").write_text(EXAMPLE)
    (tmp_path / "mypy.ini").write_text(MYPY_INI)
    env = {**os.environ, "MYPYPATH": str(SRC)}  # this checkout's stubs, not an installed copy
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", "mypy.ini", "--follow-imports=silent"]
        + ["--ignore-missing-imports", "--cache-dir", str(tmp_path / "cache"), "example.py"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    lines = result.stdout.splitlines()
    revealed = [line for line in lines if "Revealed type is" in line]
    errors = [line for line in lines if ": error:" in line]
    assert len(revealed) == 3, result.stdout + result.stderr
    plan, grid, version = revealed
    assert re.search(r"def \(shapes: .*, \*, .*\btop: int\b", plan), plan
    assert 'Revealed type is "def (' in grid and "resolution: int" in grid, grid
    assert re.search(r'"(builtins\.)?str"$', version), version
    assert len(errors) == 1 and "example.py:6:" in errors[0], result.stdout
    assert 'Unexpected keyword argument "no_such_option"' in errors[0]
