"""The epsilon-optimal planner (issue 24): `PlanSearch(optimality=eps)` against the exhaustive
search over the same candidates (same lattice, same K), on MPEG-7 classes, both grippers."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from planargrasp.defaults import DEFAULT_MU
from planargrasp.errors import InputError
from planargrasp.estimators._smoothing import smooth_cells, smooth_upsampled
from planargrasp.estimators.multicenter import center_maps, default_threads
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning._screen import cell_term, coarse_resolution, screened_maps
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.shapes import ShapeSet, length_scales

EPS = 0.002
K = 180
CLASSES = [
    "bottle",
    "key",
    "apple",
    "hammer",
    "fork",
    "bat",
    "camel",
    "cup",
    "horseshoe",
    "spring",
    "face",
]
SHAPES = 5  # of each class's 20 (the test's cost; the benchmark uses all 20)
N_CENTERS = 60
GRIPPERS = {"independent": Gripper.independent(), "parallel": Gripper.parallel()}


def _class(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the MPEG-7 images' cleaning notes
        return load_class(folder, name)[:SHAPES]


@pytest.fixture(scope="module")
def cases(mpeg7_dir):
    """Per (class, gripper): the screened plan, the exhaustive optimum, the screen, the
    exhaustive maps and the screened ones."""
    out = {}
    for name in CLASSES:
        shapes = _class(mpeg7_dir, name)
        model = ShapeSet(shapes)
        splines, weights = model.enumerate()
        splines, weights = list(splines), np.asarray(weights, dtype=float)
        scales = length_scales(model, splines)
        lattice = class_lattice(splines, weights, n_centers=N_CENTERS)
        for kind, gripper in GRIPPERS.items():
            exact = center_maps(
                splines,
                weights,
                lattice.centers,
                resolution=K,
                mu=DEFAULT_MU,
                gripper=gripper,
                length_scale=scales,
            )
            search = PlanSearch(n_centers=N_CENTERS, refine=False, mc_samples=0, optimality=EPS)
            res = plan_grasps(shapes, gripper=gripper, top=3, resolution=K, rng=0, search=search)
            maps, screen = screened_maps(
                splines,
                weights,
                lattice.centers,
                epsilon=EPS,
                resolution=K,
                mu=DEFAULT_MU,
                gripper=gripper,
                peaks=4,
                threads=None,
                length_scale=scales,
            )
            out[name, kind] = (res, float(exact.best.max()), screen, exact, maps)
    return out


@pytest.mark.slow
def test_top_plan_within_epsilon_of_the_exhaustive_optimum(cases):
    assert len(cases) == 2 * len(CLASSES) >= 20
    misses = {
        key: (res.plans[0].probability, best)
        for key, (res, best, *_) in cases.items()
        if not res.plans[0].probability >= best - EPS
    }
    assert not misses, misses


@pytest.mark.slow
def test_top_plan_is_never_above_the_exhaustive_optimum(cases):
    # Without refinement the top plan is a lattice center's value at K: the optimum bounds it.
    for res, best, *_ in cases.values():
        assert res.plans[0].probability <= best + 1e-12


@pytest.mark.slow
def test_the_screen_prunes_and_stays_within_its_bound(cases):
    refined = [screen.refined.mean() for _, _, screen, *_ in cases.values()]
    assert np.mean(refined) < 0.5, refined  # it saves work: most centers stay at K/2
    for _, best, screen, *_ in cases.values():
        assert screen.best >= best - EPS
        assert screen.bound >= 2 * screen.cells > 0
        if screen.best > 1 - EPS:  # no probability beats it by EPS: the first batch only
            assert np.count_nonzero(screen.refined) <= 2 * default_threads()
    assert any(screen.best > 1 - EPS for _, _, screen, *_ in cases.values())


@pytest.mark.slow
def test_refined_centers_are_the_fine_maps_bit_for_bit(cases):
    # The centers computed at K carry the exhaustive search's values, peaks and directions.
    for _, _, screen, exact, maps in cases.values():
        r = screen.refined
        assert r.any() and np.array_equal(maps.best[r], exact.best[r])
        assert np.array_equal(maps.peak_value[r], exact.peak_value[r])
        assert np.array_equal(maps.peak_theta[r], exact.peak_theta[r])
        # The others: their K/2 cells on the K grid, peaks capped below the best found.
        assert np.all(maps.peak_value[~r] < screen.best)


@pytest.mark.slow
def test_where_values_are_the_fine_ones_where_refined(cases, mpeg7_dir):
    res, _, screen, *_ = cases["bottle", "independent"]
    assert res.where_values.attrs["optimality"] == EPS
    assert np.isclose(np.max(res.where_values.best[screen.refined]), screen.best)


def test_optimality_zero_or_none_is_the_exhaustive_planner(mpeg7_dir):
    shapes = _class(mpeg7_dir, "key")[:3]
    kw = dict(gripper=Gripper.parallel(), top=3, resolution=64, rng=0)
    runs = [
        plan_grasps(shapes, search=PlanSearch(n_centers=20, mc_samples=10, optimality=o), **kw)
        for o in (None, 0)
    ]
    assert PlanSearch().optimality is None
    for p, q in zip(runs[0].plans, runs[1].plans, strict=True):
        assert p.probability == q.probability and (p.theta1, p.theta2) == (q.theta1, q.theta2)
        assert np.array_equal(p.center, q.center) and p.mc_probability == q.mc_probability
    assert np.array_equal(runs[0].where_values.best, runs[1].where_values.best)
    assert "optimality" not in runs[0].where_values.attrs


def test_cell_term_at_the_issue_settings():
    # (h / 2)**2 * lambda / sigma**2, h = 2 pi / K, 12.8 degrees of noise; lambda = 2 / e in 2-D.
    s = cell_term(360, Gripper.independent())
    assert 0.0010 < s < 0.0012
    assert cell_term(180, Gripper.independent()) == pytest.approx(4 * s)
    assert cell_term(360, Gripper.parallel()) == pytest.approx(s * 0.4839 / 0.7358, rel=1e-3)
    assert coarse_resolution(180, Gripper.parallel()) == 90
    assert coarse_resolution(100, Gripper.independent()) == 50
    assert coarse_resolution(36, Gripper.parallel()) == 18
    assert coarse_resolution(34, Gripper.parallel()) is None  # K/2 odd: no jaw screen
    assert coarse_resolution(33, Gripper.independent()) is None


@pytest.mark.parametrize("k2", [9, 18, 90])
def test_upsampled_map_is_the_coarse_cells_on_the_fine_grid(k2):
    rng = np.random.default_rng(k2)
    variance = Gripper.independent().variance
    cell = rng.random((k2, k2))
    cell = 0.5 * (cell + cell.T)
    up = smooth_upsampled(cell, variance)
    assert up.shape == (2 * k2, 2 * k2)
    # The K/2 cells repeated on the K grid, smoothed at K; at the even points the K/2 map.
    repeated = smooth_cells(np.repeat(np.repeat(cell, 2, axis=0), 2, axis=1), variance)
    assert np.max(np.abs(up - repeated)) < 1e-12
    assert np.max(np.abs(up[::2, ::2] - smooth_cells(cell, variance))) < 1e-12
    assert np.max(np.abs(up - up.T)) < 1e-12
    line = rng.random(k2)
    up1 = smooth_upsampled(line, variance)
    assert np.max(np.abs(up1 - smooth_cells(np.repeat(line, 2), variance))) < 1e-12
    assert np.max(np.abs(up1[::2] - smooth_cells(line, variance))) < 1e-12
    # A shifted convention would not match: the odd points see the half-shifted kernel.
    assert np.max(np.abs(up1[1::2] - smooth_cells(line, variance))) > 1e-6


@pytest.mark.parametrize("bad", [-0.1, 1, 1.5, "0.01", True, float("nan")])
def test_bad_optimality(bad):
    with pytest.raises(InputError, match="optimality"):
        PlanSearch(optimality=bad)
