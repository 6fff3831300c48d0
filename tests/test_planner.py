"""The grasp planner: exhaustive argmax, known answers, MPEG-7 classes, PAC search, bad input."""

import warnings

import numpy as np
import pytest
from scipy.stats import norm

from planargrasp.errors import InputError
from planargrasp.estimators.grid import grid_map, grid_maps
from planargrasp.estimators.multicenter import center_maps
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.centers import WIDE_OFFSETS
from planargrasp.planning.pac import kl_bounds
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.planning.where import save_where
from planargrasp.shape.analytic import ellipse_points, rounded_rectangle_points
from planargrasp.shape.classes import load_class
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.uncertainty.affine_space import AffineShapeSpace


def _spline(contour, n_ctrl=48):
    return fit_closed_spline(contour.points, n_ctrl=n_ctrl)[0]


@pytest.fixture(scope="module")
def ellipses():
    return [_spline(ellipse_points(2.0, b)) for b in (0.8, 1.0, 1.2)]


def test_multicenter_maps_equal_the_per_center_grid(ellipses):
    centers = np.array([[0.0, 0.0], [0.5, 0.3], [-1.0, 0.1]])
    w = np.full(3, 1 / 3)
    for gripper in ("independent", "parallel"):
        g = Gripper.from_name(gripper, variance=0.05)
        cm = center_maps(
            ellipses, w, centers, resolution=36, mu=0.5, gripper=g, keep_maps=True, threads=2
        )
        ref = grid_maps(
            ellipses,
            centers,
            gripper=g,
            metric=Metric.closure(0.5),
            resolution=36,
            error_estimate=False,
        )
        for m, r in zip(cm.maps, ref, strict=True):
            np.testing.assert_allclose(m, r.probability, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cm.best, [r.probability.max() for r in ref], atol=1e-12)


def test_best_plan_is_the_exhaustive_argmax_and_mc_agrees(ellipses):
    res = plan_grasps(
        ellipses,
        gripper=Gripper.independent(),
        metric=Metric.closure(0.5),
        resolution=36,
        top=3,
        confidence=0.99,
        rng=1,
        search=PlanSearch(n_centers=30, refine=False, mc_samples=3000),
    )
    assert len(res.centers) >= 30
    maps = grid_maps(
        ellipses, res.centers, metric=Metric.closure(0.5), resolution=36, error_estimate=False
    )
    values = np.array([m.probability.max() for m in maps])
    best = int(np.argmax(values))
    top = res.plans[0]
    assert top.probability == pytest.approx(values[best], abs=1e-12)
    assert values[best] - np.sort(values)[-2] > 1e-9 or np.allclose(top.center, res.centers[best])
    np.testing.assert_allclose(top.center, res.centers[best])
    gm = maps[best]
    assert gm.at(top.theta1, top.theta2) == pytest.approx(top.probability, abs=1e-12)
    # The independent Monte Carlo re-estimate (99% Wilson interval) contains the grid value.
    assert top.mc_lower <= top.probability <= top.mc_upper
    # Ranked by the number shown, plans distinct, where-map maximum = best probability.
    ps = [p.probability for p in res.plans]
    assert ps == sorted(ps, reverse=True)
    assert float(res.where.max()) == pytest.approx(values.max())
    assert top.contact_point.shape == (3, 2, 2) and np.all(np.isfinite(top.contact_point))


def test_refinement_never_loses_and_where_map_saves(ellipses, tmp_path):
    kw = dict(gripper=Gripper.parallel(), metric=Metric.closure(0.5), resolution=36, top=2)
    search = dict(n_centers=30, mc_samples=50)
    plain = plan_grasps(ellipses, rng=0, search=PlanSearch(refine=False, **search), **kw)
    refined = plan_grasps(ellipses, rng=0, search=PlanSearch(refine=True, **search), **kw)
    assert refined.plans[0].probability >= plain.plans[0].probability - 2e-3
    save_where(refined, tmp_path / "w.nc")
    import xarray as xr

    ds = xr.load_dataset(tmp_path / "w.nc")
    assert ds["where"].dims == ("y", "x") and ds["plan_probability"].size == 2


def test_ellipse_parallel_jaw_grasps_across_the_short_axis_through_the_center():
    ellipse = _spline(ellipse_points(2.0, 1.0), n_ctrl=64)
    res = plan_grasps(
        [ellipse],
        gripper=Gripper.parallel(variance=0.05),
        metric=Metric.closure(0.3),
        resolution=72,
        top=1,
        rng=0,
        search=PlanSearch(n_centers=60, mc_samples=50),
    )
    p = res.plans[0]
    u = np.array([np.cos(p.theta1), np.sin(p.theta1)])
    assert (
        abs(p.center[0] * u[1] - p.center[1] * u[0]) < 0.05
    )  # the jaw line passes through the center
    assert abs(np.mod(p.theta1, np.pi) - np.pi / 2) < 0.05  # across the short (y) axis


def test_circle_where_map_is_symmetric_about_its_center():
    circle = _spline(ellipse_points(1.0, 1.0), n_ctrl=64)
    res = plan_grasps(
        [circle],
        gripper=Gripper.independent(),
        metric=Metric.closure(0.3),
        resolution=36,
        top=1,
        rng=0,
        search=PlanSearch(n_centers=40, mc_samples=20, refine=False),
    )
    w = res.where
    assert np.allclose(w["x"].values, -w["x"].values[::-1])
    v = w.values
    ok = np.isfinite(v) & np.isfinite(v[:, ::-1]) & np.isfinite(v[::-1]) & np.isfinite(v.T)
    assert ok.sum() >= 30
    for other in (v[:, ::-1], v[::-1], v.T):
        assert np.max(np.abs(v - other)[ok]) < 5e-3
    # Rotational symmetry too: the value depends on the distance from the center only, and
    # falls off toward the rim (a finger pair aimed off-center meets the circle obliquely).
    assert v[ok].max() == pytest.approx(float(w.sel(x=0, y=0, method="nearest")), abs=5e-3)


def test_rectangle_best_jaw_angle_is_across_the_long_sides():
    # 2 x 1 rectangle, jaw through the center: across the long sides (theta = pi/2) the jaw
    # closes while the noise keeps it within atan(mu) of the normal; across the short sides
    # (theta = 0) a corner is met already at atan(1/2) < atan(mu) = pi/4.
    rect = _spline(rounded_rectangle_points(2.0, 1.0, 0.02, n=2000), n_ctrl=200)
    var = 0.05
    res = plan_grasps(
        [rect],
        gripper=Gripper.parallel(variance=var),
        metric=Metric.closure(1.0),
        resolution=360,
        centers=[[0.0, 0.0]],
        top=2,
        rng=0,
        search=PlanSearch(mc_samples=50, min_separation=(0.1, 0.5)),
    )
    p = res.plans[0]
    assert abs(np.mod(p.theta1, np.pi) - np.pi / 2) < 0.02
    expected = 2 * norm.cdf(np.pi / 4 / np.sqrt(var)) - 1
    assert p.probability == pytest.approx(expected, abs=0.01)
    other = res.plans[1]
    assert abs(np.mod(other.theta1 + 0.3, np.pi) - 0.3) < 0.05  # the other peak: theta = 0
    assert other.probability == pytest.approx(
        2 * norm.cdf(np.arctan(0.5) / np.sqrt(var)) - 1, abs=0.02
    )


def _mpeg7(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_class(folder, name)


@pytest.mark.slow
def test_mpeg7_keys_parallel_and_bottles_independent(mpeg7_dir):
    keys = _mpeg7(mpeg7_dir, "key")
    res = plan_grasps(
        keys,
        gripper=Gripper.parallel(),
        top=3,
        rng=0,
        search=PlanSearch(mc_samples=50),
    )
    assert res.plans[0].probability >= 0.970  # docs/mpeg7-report: best on the principal axis
    bottles = _mpeg7(mpeg7_dir, "bottle")
    splines = [s.spline for s in bottles]
    axis = np.c_[WIDE_OFFSETS, np.zeros(WIDE_OFFSETS.size)]
    g = Gripper.independent(variance=0.05)
    on_axis = center_maps(splines, np.full(20, 0.05), axis, resolution=360, mu=1.0, gripper=g)
    res = plan_grasps(
        bottles,
        gripper=Gripper.independent(),
        top=1,
        rng=0,
        search=PlanSearch(mc_samples=20),
    )
    # Both sit on a plateau at 0.99997; 1e-6 is far below the grid's discretization error.
    assert res.plans[0].probability >= on_axis.best.max() - 1e-6
    assert res.plans[0].images[0].source.endswith("bottle-01.png")


def test_kl_bounds_are_valid_and_bracket_the_mean():
    lo, up = kl_bounds(np.array([0.0, 0.5, 0.99, 1.0]), 100, 3.0)
    assert np.all(lo <= [0.0, 0.5, 0.99, 1.0]) and np.all(up >= [0.0, 0.5, 0.99, 1.0])
    rng = np.random.default_rng(0)
    x = rng.beta(8, 1, size=(4000, 50))  # [0, 1] values, mean 8/9
    lo, up = kl_bounds(x.mean(axis=1), 50, np.log(2 / 0.05))
    miss = np.mean((lo > 8 / 9) | (up < 8 / 9))
    assert miss < 0.05  # two-sided 95%: Chernoff bounds are conservative


@pytest.mark.slow
def test_pac_search_is_within_epsilon_of_the_best_candidate(ellipses):
    model = AffineShapeSpace(ellipses[1], cov=np.diag([0, 0, 0.01, 0.01, 0.004, 0.004, 0, 0]))
    centers = np.array([[x, y] for x in (-1.0, -0.5, 0.0, 0.5) for y in (0.0, 0.4)])
    g = Gripper.parallel(variance=0.05)
    ref_shapes = model.sample(300, rng=123)
    ref = center_maps(
        ref_shapes,
        np.full(300, 1 / 300),
        centers,
        resolution=36,
        mu=0.4,
        gripper=g,
        keep_maps=True,
    )
    best = ref.best.max()
    eps, delta, runs, ok, ratios = 0.1, 0.2, 4, 0, []
    for seed in range(runs):
        res = plan_grasps(
            model,
            gripper=Gripper.parallel(),
            metric=Metric.closure(0.4),
            centers=centers,
            resolution=36,
            top=1,
            rng=seed,
            search=PlanSearch(epsilon=eps, delta=delta, mc_samples=20),
        )
        p = res.plans[0]
        c = int(np.argmin(np.linalg.norm(centers - p.center, axis=1)))
        k = int(round(p.theta1 / (2 * np.pi / 36))) % 36
        ok += ref.maps[c][k] >= best - eps
        ratios.append(res.uniform_samples / res.shape_samples)
        assert res.stopped and p.pac_lower <= p.probability
    assert ok / runs >= 1 - delta
    assert min(ratios) >= 1.0


def test_bad_input_is_a_clear_error(ellipses):
    with pytest.raises(InputError, match="outside every shape"):
        plan_grasps(ellipses, centers=[[0.0, 0.0], [5.0, 5.0]])
    with pytest.raises(InputError, match="top"):
        plan_grasps(ellipses, top=0)
    with pytest.raises(InputError, match="shapes"):
        plan_grasps("bottle")
    with pytest.raises(InputError, match="gripper"):
        Gripper.from_name("three")
    with pytest.raises(InputError, match="gripper"):
        plan_grasps(ellipses, gripper="parallel")
    with pytest.raises(InputError, match="centers"):
        plan_grasps(ellipses, centers=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="cov"):
        AffineShapeSpace(ellipses[0], cov=np.eye(3))
    model = AffineShapeSpace(ellipses[0], cov=np.zeros((8, 8)))
    with pytest.raises(InputError, match="epsilon"):
        plan_grasps(model, search=PlanSearch(epsilon=2.0), centers=[[0.0, 0.0]])
    gm = grid_map(ellipses[0], [0.0, 0.0], resolution=8)
    assert gm.probability.shape == (8, 8)


def test_lattice_area_raster_equals_the_point_inside_test():
    from planargrasp.planning.lattice import _raster_fraction, inside_fraction

    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    star = np.c_[np.cos(t), np.sin(t)] * (1 + 0.4 * np.cos(5 * t))[:, None]  # not convex
    from planargrasp.shape.outlines import contour_from_points

    stars = [contour_from_points(star), contour_from_points(0.8 * star[::-1])]
    splines = [_spline(stars[0]), _spline(ellipse_points(1.5, 0.7)), _spline(stars[1])]
    w = np.array([0.5, 0.3, 0.2])
    lo, hi = np.array([-1.6, -1.5]), np.array([1.5, 1.45])
    xs, ys = np.linspace(lo[0], hi[0], 256), np.linspace(lo[1], hi[1], 256)
    ref = inside_fraction(splines, w, np.stack(np.meshgrid(xs, ys), axis=-1))
    np.testing.assert_allclose(_raster_fraction(splines, w, lo, hi), ref, atol=1e-12)
    assert 0.1 < (ref >= 0.5).mean() < 0.9


def test_map_peaks_are_the_periodic_local_maxima():
    from scipy.ndimage import gaussian_filter, maximum_filter

    from planargrasp.estimators.multicenter import _peaks

    def reference(p, n):  # the same rule with scipy.ndimage on the whole map
        if p.ndim == 2:
            p = np.where(np.triu(np.ones(p.shape, dtype=bool)), p, -np.inf)
            local = p >= maximum_filter(p, size=3, mode="wrap")
        else:
            local = p >= maximum_filter(p, size=3, mode="wrap")
            local[p.shape[0] // 2 :] = False
        flat = np.flatnonzero(local & np.isfinite(p))
        idx = flat[np.argsort(-p.reshape(-1)[flat], kind="stable")[:n]]
        return p.reshape(-1)[idx], idx

    rng = np.random.default_rng(0)
    for trial in range(60):
        k = 2 * int(rng.integers(4, 30))
        p = rng.random((k, k))
        p = gaussian_filter(p, 2, mode="wrap") if trial % 2 else np.round(4 * p) / 4  # ties
        for q in (p, p[0]):
            values, cells = _peaks(q, 4)
            ref_values, ref_idx = reference(q, 4)
            np.testing.assert_array_equal(values[: ref_values.size], ref_values)
            flat = cells[: ref_idx.size, 0] * (k if q.ndim == 2 else 1)
            flat = flat + (cells[: ref_idx.size, 1] if q.ndim == 2 else 0)
            np.testing.assert_array_equal(flat, ref_idx)


def test_cli_plan_without_outputs_imports_no_xarray(tmp_path):
    """A printed plan needs no labelled map: xarray and Dask stay unimported (start-up time)."""
    import subprocess
    import sys

    from planargrasp.shape.synthetic import write_class

    paths = [str(p) for p in write_class(tmp_path, "bottle", n=3, rng=1, size=128)]
    code = (
        "import sys\n"
        "from planargrasp.cli.main import main\n"
        f"status = main(['plan', *{paths!r}, '--resolution', '36', '--n-centers', '20', "
        "'--json'])\n"
        "print(status, 'xarray' in sys.modules, 'dask' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-3:] == ["0", "False", "False"]
