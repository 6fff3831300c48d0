"""The public API: the lazy top-level namespace and numpydoc docstrings on every public object."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import planargrasp as pg

HEAVY = ("numba", "xarray", "matplotlib", "scipy", "skimage", "dask")


def _public_modules() -> list[str]:
    """Every module of the package whose dotted path has no ``_`` part, except the CLI."""
    names = []
    for info in pkgutil.walk_packages(pg.__path__, prefix="planargrasp."):
        parts = info.name.split(".")[1:]
        # The command line is an application, not an API: its options are tested in test_cli.
        if any(p.startswith("_") for p in parts) or parts[0] == "cli":
            continue
        names.append(info.name)
    return sorted(names)


MODULES = _public_modules()


def _public_objects() -> list[tuple[str, object]]:
    found: dict[int, tuple[str, object]] = {}
    for name in pg.__all__:
        if name != "__version__" and not inspect.ismodule(obj := getattr(pg, name)):
            found.setdefault(id(obj), (f"planargrasp.{name}", obj))
    for modname in MODULES:
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                found.setdefault(id(obj), (f"{modname}.{name}", obj))
    return sorted(found.values(), key=lambda item: item[0])


def _sections(doc: str) -> set[str]:
    """Names of the numpydoc sections of ``doc`` (a title line underlined with dashes)."""
    lines = inspect.cleandoc(doc).splitlines()
    return {
        lines[i].strip()
        for i in range(len(lines) - 1)
        if lines[i].strip() and re.fullmatch(r"-{3,}", lines[i + 1].strip())
    }


def _needs_parameters(obj: object) -> bool:
    try:
        params = inspect.signature(obj).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False
    return any(name not in ("self", "cls") for name in params)


def _returns_something(func: object) -> bool:
    return inspect.signature(func).return_annotation not in (None, "None")


def test_every_module_declares_all():
    missing = [m for m in MODULES if not hasattr(importlib.import_module(m), "__all__")]
    assert missing == []


def test_top_level_names_resolve_to_their_modules():
    for name in pg.__all__:
        obj = getattr(pg, name)
        if name == "__version__":
            assert isinstance(obj, str)
            continue
        if inspect.ismodule(obj):  # a subpackage
            assert obj.__name__ == f"planargrasp.{name}"
            continue
        # The stubs' sources are checked in test_front; here: the object is its module's.
        assert obj is getattr(importlib.import_module(obj.__module__), name)
    assert set(pg.__all__) <= set(dir(pg))
    assert {"shape", "estimators", "report"} <= set(dir(pg))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        pg.nope  # noqa: B018


def test_main_entry_points_are_published():
    expected = {
        "load_class",
        "fit_contour",
        "contour_from_file",
        "read_points",
        "contour_from_points",
        "ClosedBSpline",
        "fit_closed_spline",
        "ShapeSet",
        "AffineShapeSpace",
        "MatchingErrorModel",
        "PCAShapeModel",
        "Gripper",
        "PoseNoise",
        "Metric",
        "estimate_mc",
        "estimate_grid",
        "probability_maps",
        "best_plans",
        "reproduce",
        "force_closure",
        "contacts_from_rays",
        "Estimate",
        "synthetic_class",
        "plan_grasps",
        "PlanResult",
        "GraspPlan",
        "AlignedShape",
        "Contour",
        "Contacts",
        "collect_shape_warnings",
    }
    assert expected <= set(pg.__all__)


def test_one_function_per_name():
    # Each published name is defined once: no second function of the same name elsewhere.
    definitions: dict[str, set[str]] = {}
    for modname in MODULES:
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                definitions.setdefault(name, set()).add(f"{obj.__module__}.{obj.__qualname__}")
    assert {n: d for n, d in definitions.items() if len(d) > 1} == {}


def test_import_is_light():
    code = (
        "import sys, planargrasp as pg; pg.__version__; dir(pg);"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _ids(value: object) -> str:
    return value if isinstance(value, str) else ""


@pytest.mark.parametrize(("name", "obj"), _public_objects(), ids=_ids)
def test_numpydoc_docstring(name, obj):
    doc = inspect.getdoc(obj)
    assert doc, f"{name} has no docstring"
    sections = _sections(doc)
    if inspect.isclass(obj):
        if _needs_parameters(obj) or not issubclass(obj, Exception):
            assert sections & {"Parameters", "Attributes"}, f"{name}: no Parameters/Attributes"
        return
    if _needs_parameters(obj):
        assert "Parameters" in sections, f"{name}: no Parameters section"
    if _returns_something(obj):
        assert sections & {"Returns", "Yields"}, f"{name}: no Returns section"


def test_one_default_grid_resolution():
    # Every grid-resolution default of the library is the same number (180, 2 degree steps).
    from planargrasp.estimators import grid
    from planargrasp.planning import partners
    from planargrasp.report import reproduce

    defaults = {
        f.__qualname__: inspect.signature(f).parameters["resolution"].default
        for f in (
            grid.grid_map,
            grid.grid_maps,
            grid.estimate_grid,
            partners.shape_scores,
            reproduce.reproduce,
        )
    }
    assert set(defaults.values()) == {180}, defaults


def test_short_reprs():
    square = [[0, 0], [2, 0], [2, 1], [0, 1]]
    shapes = pg.ShapeSet.from_points([square, [[0, 0], [3, 0], [0, 1]]])
    assert repr(shapes) == "ShapeSet(2 shapes, finite, weights uniform)"
    assert (
        repr(pg.ShapeSet(shapes.shapes, [1, 3]))
        == "ShapeSet(2 shapes, finite, weights 0.25 to 0.75)"
    )
    assert re.fullmatch(
        r"ClosedBSpline\(\d+ control points, period [\d.]+\)", repr(shapes.shapes[0])
    )
    from planargrasp.estimators.grid import grid_map

    gm = grid_map(shapes, [0.0, 0.0], resolution=16, error_estimate=False)
    assert repr(gm) == "GridMap(independent, K=16, mu=1, variance=0.05, 2 shapes)"
    est = pg.estimate_grid(shapes, [0.0, 0.0], 0.0, [np.pi, 1.0], resolution=16)
    assert re.fullmatch(r"Estimate\(grid, plans \(2,\), P in \[.+\], 0.95 interval\)", repr(est))
    for obj in (shapes, gm, est, shapes.shapes[0]):
        assert len(repr(obj)) < 100 and "\n" not in repr(obj)


def test_shape_set_from_points_aligns_like_load_class():
    # A 4 x 1 rectangle given clockwise and shifted: aligned along +x, centroid at 0, lambda1 = 1.
    rect = np.array([[5, 5], [5, 6], [9, 6], [9, 5]], float)
    (spline,) = pg.ShapeSet.from_points([rect]).shapes
    np.testing.assert_allclose(spline.centroid, 0.0, atol=1e-9)
    p = spline.sample(400)
    assert np.ptp(p[:, 0]) > 3.5 * np.ptp(p[:, 1])
    (raw,) = pg.ShapeSet.from_points([rect], align=False).shapes
    np.testing.assert_allclose(raw.area, 4.0, rtol=1e-3)
    np.testing.assert_allclose(raw.centroid, [7.0, 5.5], atol=1e-6)
    with pytest.raises(pg.InputError, match=r"outlines\[1\]"):
        pg.ShapeSet.from_points([rect, [[0, 0], [1, 1]]])


def test_synthetic_class_matches_the_files_it_would_write(tmp_path):
    from planargrasp.shape.synthetic import write_class

    direct = pg.synthetic_class("bottle", n=2, rng=5, size=128)
    write_class(tmp_path, "bottle", n=2, rng=5, size=128)
    loaded = pg.load_class(tmp_path, "bottle")
    assert [s.source for s in direct] == ["synthetic bottle 1", "synthetic bottle 2"]
    for a, b in zip(direct, loaded, strict=True):
        np.testing.assert_allclose(a.spline.coef, b.spline.coef, atol=1e-9)
        assert a.image_shape == b.image_shape == (128, 128)


def test_readme_python_example_uses_one_import():
    import ast

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    tree = ast.parse(code)
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    assert [ast.unparse(n) for n in imports] == ["import planargrasp as pg"]
    used = {
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "pg"
    }
    assert used and used <= set(pg.__all__)
