"""The epsilon-optimal planner (issue 24): `PlanSearch(optimality=eps)` against the exhaustive
search over the same candidates (same lattice, same K), on MPEG-7 classes, both grippers, at
K = 180 (the screen at K/2) and K = 360 (at K/4, `screen_factor`)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from planargrasp.defaults import DEFAULT_MU
from planargrasp.errors import InputError
from planargrasp.estimators._smoothing import smooth_cells, smooth_upsampled
from planargrasp.estimators.multicenter import center_maps, default_threads
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning._screen import (
    cell_term,
    coarse_resolution,
    screen_factor,
    screened_maps,
)
from planargrasp.planning.lattice import class_lattice
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.shapes import ShapeSet, length_scales

EPS = 0.002
FACTORS = {180: 2, 360: 4}  # K: the screen's factor there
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


@pytest.fixture(scope="module", params=sorted(FACTORS))
def cases(mpeg7_dir, request):
    """Per (class, gripper), at K = 180 and 360: the screened plan, the exhaustive optimum, the
    screen, the exhaustive maps and the screened ones."""
    K = request.param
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
            assert (
                screen.coarse_resolution
                == K // FACTORS[K]
                == res.where_values.attrs["screen_resolution"]
            )
            assert screen.levels == ((4, 2) if K == 360 else (2,))
            assert screen.at_level[0] == len(lattice.centers)
            assert all(n >= np.count_nonzero(screen.refined) for n in screen.at_level)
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
    assert np.mean(refined) < 0.5, refined  # it saves work: most centers stay at K/F
    for _, best, screen, *_ in cases.values():
        assert screen.best >= best - EPS
        assert screen.bound >= 2 * screen.cells > 0
        if screen.best > 1 - EPS:  # no probability beats it by EPS: the first batch only
            assert np.count_nonzero(screen.refined) <= 2 * default_threads()
    assert any(screen.best > 1 - EPS for _, _, screen, *_ in cases.values())


@pytest.mark.slow
def test_each_level_keeps_its_own_bound(cases):
    for (_, kind), (_, _, screen, *_) in cases.items():
        k = screen.coarse_resolution * screen.levels[0]
        assert len(screen.bounds) == len(screen.levels) == len(screen.at_level)
        assert screen.bounds[0] == screen.bound
        for f, b in zip(screen.levels, screen.bounds, strict=True):
            assert b >= 2 * cell_term(k, GRIPPERS[kind], factor=f)


@pytest.mark.slow
def test_refined_centers_are_the_fine_maps_bit_for_bit(cases):
    # The centers computed at K carry the exhaustive search's values, peaks and directions.
    for _, _, screen, exact, maps in cases.values():
        r = screen.refined
        assert r.any() and np.array_equal(maps.best[r], exact.best[r])
        assert np.array_equal(maps.peak_value[r], exact.peak_value[r])
        assert np.array_equal(maps.peak_theta[r], exact.peak_theta[r])
        # The others: their K/F cells on the K grid, peaks capped below the best found.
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
    free, jaw = Gripper.independent(), Gripper.parallel()
    s = cell_term(360, free)
    assert 0.0010 < s < 0.0012
    assert cell_term(180, free) == pytest.approx(4 * s)
    assert cell_term(360, jaw) == pytest.approx(s * 0.4839 / 0.7358, rel=1e-3)
    assert coarse_resolution(180, jaw) == 90
    assert coarse_resolution(100, free) == 50
    assert coarse_resolution(36, jaw) == 18
    assert coarse_resolution(34, jaw) is None  # K/2 odd: no jaw screen
    assert coarse_resolution(33, free) is None


def test_cell_term_and_factor_of_coarser_screens():
    # (F**2 - 1) h**2 / 12 * lambda / sigma**2: F = 4 is 15/3 = 5 times F = 2 at the same K,
    # 1.25 times the K = 180, F = 2 screen (the same K/F = 90 cells).
    free, jaw = Gripper.independent(), Gripper.parallel()
    for g in (free, jaw):
        assert cell_term(180, g, factor=2) == cell_term(180, g)
        assert cell_term(360, g, factor=4) == pytest.approx(5 * cell_term(360, g))
        assert cell_term(360, g, factor=4) == pytest.approx(1.25 * cell_term(180, g))
        assert cell_term(360, g, factor=3) == pytest.approx(8 / 3 * cell_term(360, g))
    assert 0.0055 < cell_term(360, free, factor=4) < 0.0057
    # The largest F with K/F a screening grid and its cells' term within the cap (K/F >= 90 at
    # the default noise); F = 2 wherever K/2 is one.
    expected = {90: 2, 100: 2, 180: 2, 200: 2, 270: 3, 360: 4, 720: 8}
    for k, f in expected.items():
        assert screen_factor(k, free) == f
        assert coarse_resolution(k, free) == k // f
    assert screen_factor(90, jaw) is None  # K/2 = 45 odd, K/3 = 30 beyond the cap
    assert screen_factor(270, jaw) == 3  # K/2 odd, K/3 = 90 even
    assert screen_factor(360, jaw) == 4 and screen_factor(180, jaw) == 2
    assert screen_factor(360, Gripper.independent(variance=0.05 / 4)) == 2  # half the noise
    assert screen_factor(33, free) is None


def test_screened_maps_rejects_a_factor_that_does_not_divide(mpeg7_dir):
    splines = list(_class(mpeg7_dir, "bottle")[:2])
    kw = dict(epsilon=EPS, mu=DEFAULT_MU, peaks=4, threads=1, length_scale=None)
    centers = np.zeros((3, 2))
    with pytest.raises(ValueError, match="factors"):
        screened_maps(
            splines,
            np.full(2, 0.5),
            centers,
            resolution=36,
            gripper=Gripper.parallel(),
            levels=(4,),
            **kw,
        )  # K/4 = 9 odd for the jaw


@pytest.mark.parametrize(("kc", "factor"), [(9, 2), (18, 2), (90, 2), (10, 3), (12, 4), (90, 4)])
def test_upsampled_map_is_the_coarse_cells_on_the_fine_grid(kc, factor):
    rng = np.random.default_rng(kc * factor)
    variance = Gripper.independent().variance
    f = factor
    cell = rng.random((kc, kc))
    cell = 0.5 * (cell + cell.T)
    up = smooth_upsampled(cell, variance, factor=f)
    assert up.shape == (f * kc, f * kc)
    # The K/F cells repeated on the K grid, smoothed at K; at phase 0 the K/F map.
    repeated = smooth_cells(np.repeat(np.repeat(cell, f, axis=0), f, axis=1), variance)
    assert np.max(np.abs(up - repeated)) < 1e-12
    assert np.max(np.abs(up[::f, ::f] - smooth_cells(cell, variance))) < 1e-12
    assert np.max(np.abs(up - up.T)) < 1e-12
    line = rng.random(kc)
    up1 = smooth_upsampled(line, variance, factor=f)
    assert np.max(np.abs(up1 - smooth_cells(np.repeat(line, f), variance))) < 1e-12
    assert np.max(np.abs(up1[::f] - smooth_cells(line, variance))) < 1e-12
    # A shifted convention would not match: the other phases see the shifted kernels.
    for p in range(1, f):
        assert np.max(np.abs(up1[p::f] - smooth_cells(line, variance))) > 1e-6
    if f == 2:  # the default
        assert np.array_equal(smooth_upsampled(line, variance), up1)


@pytest.mark.parametrize("bad", [-0.1, 1, 1.5, "0.01", True, float("nan")])
def test_bad_optimality(bad):
    with pytest.raises(InputError, match="optimality"):
        PlanSearch(optimality=bad)
