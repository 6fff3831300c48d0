"""Approach centers, map datasets (structure, NetCDF round trip), integrated scores, best plans."""

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import planargrasp
from planargrasp.errors import InputError
from planargrasp.estimators.result import estimate_from_counts
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.centers import (
    PAPER_OFFSETS,
    WIDE_OFFSETS,
    approach_centers,
    class_axis,
    plan_grid,
    typical_shape,
)
from planargrasp.planning.dataset import maps_from_estimates
from planargrasp.planning.maps import (
    best_plans,
    integrated_score,
    load_maps,
    probability_maps,
    save_maps,
)
from planargrasp.planning.partners import closure_partners, shape_scores
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.uncertainty.shapes import ShapeSet


def ellipse(a=2.0, b=1.0, *, angle=0.0, center=(0.0, 0.0), n_ctrl=48):
    pts = ellipse_points(a, b, angle=angle, center=center).points
    return fit_closed_spline(pts, n_ctrl=n_ctrl)[0]


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


@pytest.fixture(scope="module")
def ellipses():
    """An aligned 'class' of ellipses with lambda1 = a**2 / 4 = 1 and varying widths."""
    return [ellipse(2.0, b) for b in (0.6, 0.8, 1.0)]


def teardrop(neck_at=+1.0):
    """A smooth egg: wide end toward -neck_at, thin end toward +neck_at (third moment sign)."""
    t = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    x = 2 * np.cos(t)
    y = (1.0 - 0.35 * x * neck_at / 2) * np.sin(t)
    return fit_closed_spline(np.c_[x, y], n_ctrl=60)[0]


# ---------------------------------------------------------------------------- centers
def test_offsets_constants():
    assert PAPER_OFFSETS.size == WIDE_OFFSETS.size == 11
    np.testing.assert_allclose(np.diff(PAPER_OFFSETS), 0.04)
    np.testing.assert_allclose(np.diff(WIDE_OFFSETS), 0.2)
    assert PAPER_OFFSETS[5] == 0.0 and WIDE_OFFSETS[0] == -1.0


def test_centers_of_an_ellipse_class_lie_on_the_x_axis(ellipses):
    axis = class_axis(ellipses)
    np.testing.assert_allclose(axis.center, 0, atol=1e-9)
    np.testing.assert_allclose(axis.axis, [1, 0], atol=1e-6)
    np.testing.assert_allclose(axis.minor, [0, 1], atol=1e-6)
    # Mean of diag(a^2/4, b^2/4): lambda1 = 1, lambda2 = mean(b^2) / 4.
    np.testing.assert_allclose(axis.eigenvalues, [1.0, np.mean([0.36, 0.64, 1.0]) / 4], rtol=1e-4)
    assert axis.scale == pytest.approx(1.0, rel=1e-4)
    c = np.array([-1.0, -0.5, 0.0, 0.2, 0.5])
    centers = approach_centers(ellipses, c)
    assert centers.shape == (5, 2)
    np.testing.assert_allclose(centers[:, 1], 0, atol=1e-6)
    np.testing.assert_allclose(centers[:, 0], c, rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(approach_centers(axis, c), centers)  # a ClassAxis works too


def test_mixture_second_moment_includes_the_spread_of_centroids():
    # Two unit-lambda1 ellipses at x = +-1.5: lambda1 = 1 + 1.5**2, center of mass 0.
    shapes = [ellipse(2.0, 1.0, center=(-1.5, 0.0)), ellipse(2.0, 1.0, center=(1.5, 0.0))]
    axis = class_axis(shapes)
    np.testing.assert_allclose(axis.center, 0, atol=1e-9)
    assert axis.eigenvalues[0] == pytest.approx(1 + 1.5**2, rel=1e-4)
    assert axis.eigenvalues[1] == pytest.approx(0.25, rel=1e-4)
    # Weights move the center of mass.
    weighted = class_axis(ShapeSet([s for s in shapes], weights=[3, 1]))
    np.testing.assert_allclose(weighted.center, [-0.75, 0], atol=1e-9)


@pytest.mark.parametrize("neck_at", [1.0, -1.0])
def test_axis_points_to_the_thin_end(neck_at):
    axis = class_axis([teardrop(neck_at)])
    assert np.sign(axis.axis[0]) == neck_at
    assert abs(axis.axis[1]) < 1e-6


def test_centers_broadcast_over_offsets(ellipses):
    c = np.zeros((2, 3))
    assert approach_centers(ellipses, c).shape == (2, 3, 2)
    assert approach_centers(ellipses, 0.5).shape == (2,)


@settings(max_examples=15, deadline=None)
@given(
    angle=st.floats(-np.pi, np.pi),
    scale=st.floats(0.2, 5.0),
    shift=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
)
def test_centers_follow_rigid_motions_and_scale(angle, scale, shift):
    base = [teardrop(1.0), ellipse(2.2, 0.9)]
    m = scale * rotation(angle)
    moved = [s.transformed(m, shift) for s in base]
    c = np.array([-1.0, 0.0, 0.5])
    expected = approach_centers(base, c) @ m.T + np.asarray(shift)
    np.testing.assert_allclose(approach_centers(moved, c), expected, atol=1e-6 * (1 + scale))


def test_typical_shape_is_the_medoid():
    shapes = [ellipse(1.0, 1.0), ellipse(1.05, 1.05), ellipse(3.0, 3.0)]
    assert typical_shape(shapes) == 1


def test_bad_shapes_are_rejected():
    with pytest.raises(InputError, match="shapes: expected a ShapeSet"):
        class_axis(3.0)


# ---------------------------------------------------------------------------- closure partners
def test_closure_partners_on_a_circle():
    circle = ellipse(1.0, 1.0)
    theta2 = 2 * np.pi * np.arange(12) / 12 + np.pi / 12  # 15, 45, ..., 345 degrees
    first, second, closes = closure_partners(circle, [0, 0], 0.0, theta2, mu=1.0)
    assert first.point.shape == (2,) and second.point.shape == (12, 2)
    # Chord and inward normal meet at (pi - delta) / 2 <= atan(1): |delta| >= 90 degrees.
    np.testing.assert_array_equal(np.flatnonzero(closes), [3, 4, 5, 6, 7, 8])


def test_shape_scores_on_a_circle():
    # mu = 0.5: a chord closes iff the directions are >= 126.9 degrees apart: 3 of 12 steps.
    circle = ellipse(1.0, 1.0)
    scores = shape_scores([circle], [0.0], metric=Metric.closure(0.5), resolution=12)
    assert scores.shape == (1, 1)
    assert scores[0, 0] == pytest.approx(3 / 12)
    parallel = shape_scores(
        [circle], [0.0], metric=Metric.closure(0.5), resolution=12, gripper=Gripper.parallel()
    )
    assert parallel[0, 0] == pytest.approx(1.0)


# ---------------------------------------------------------------------------- datasets
def stub_estimates(k, m, *, parallel=False, seed=0):
    """Per-center Estimates of random counts out of 50, like an estimator would return."""
    rng = np.random.default_rng(seed)
    shape = (k,) if parallel else (k, k)
    return [estimate_from_counts(rng.integers(0, 51, shape), 50, method="stub") for _ in range(m)]


def stub_dataset(*, parallel=False, k=6, c=(-0.5, 0.0, 0.5)):
    theta = plan_grid(k)
    centers = np.c_[c, np.zeros(len(c))]
    return maps_from_estimates(
        stub_estimates(k, len(c), parallel=parallel),
        theta=theta,
        c=c,
        centers=centers,
        gripper="parallel" if parallel else "independent",
        attrs={"mu": 1.0, "variance": 0.05, "seed": None, "flag": True, "axis": [1.0, 0.0]},
        extra={"discretization_error": [0.01, 0.02, 0.03]},
    )


def test_dataset_structure():
    ds = stub_dataset()
    assert ds["probability"].dims == ("center", "theta1", "theta2")
    assert ds["probability"].shape == (3, 6, 6)
    assert set(ds.data_vars) == {
        "probability",
        "std_error",
        "lower",
        "upper",
        "discretization_error",
    }
    assert ds["discretization_error"].dims == ("center",)
    np.testing.assert_allclose(ds["theta1"], 2 * np.pi * np.arange(6) / 6)
    assert ds["theta1"].attrs["units"] == "rad"
    assert ds["center"].attrs["units"] == "sqrt(lambda1)"
    np.testing.assert_allclose(ds["center_x"], [-0.5, 0.0, 0.5])
    assert ds.attrs["planargrasp_version"] == planargrasp.__version__
    assert ds.attrs["seed"] == "none" and ds.attrs["flag"] == 1  # NetCDF-safe
    assert bool((ds["lower"] <= ds["probability"]).all() & (ds["probability"] <= ds["upper"]).all())
    par = stub_dataset(parallel=True)
    assert par["probability"].dims == ("center", "theta1")
    assert "theta2" not in par.coords and par.attrs["gripper"] == "parallel"


@pytest.mark.parametrize("parallel", [False, True])
def test_netcdf_round_trip(tmp_path, parallel):
    ds = stub_dataset(parallel=parallel)
    path = save_maps(ds, tmp_path / "maps.nc")
    back = load_maps(path)
    xr.testing.assert_identical(back, ds)
    assert back.attrs["mu"] == 1.0 and back.attrs["variance"] == 0.05
    np.testing.assert_array_equal(back.attrs["axis"], [1.0, 0.0])
    xr.testing.assert_identical(load_maps(save_maps(ds, tmp_path / "raw.nc", compress=False)), ds)


def test_dataset_validation():
    theta = plan_grid(4)
    est = stub_estimates(4, 2)
    with pytest.raises(InputError, match="one estimate and one center per offset"):
        maps_from_estimates(est, theta=theta, c=[0.0], centers=[[0, 0]])
    with pytest.raises(InputError, match=r"plan shape \(4,\) for the parallel"):
        maps_from_estimates(
            est, theta=theta, c=[0, 1], centers=[[0, 0], [1, 0]], gripper="parallel"
        )
    with pytest.raises(InputError, match="gripper: expected one of"):
        maps_from_estimates(est, theta=theta, c=[0, 1], centers=[[0, 0], [1, 0]], gripper="x")
    with pytest.raises(InputError, match="resolution: expected an integer >= 2"):
        plan_grid(1)


def test_integrated_score_is_the_map_mean():
    ds = stub_dataset()
    score = integrated_score(ds)
    assert score.dims == ("center",)
    np.testing.assert_allclose(score, ds["probability"].values.mean(axis=(1, 2)))
    par = stub_dataset(parallel=True)
    np.testing.assert_allclose(integrated_score(par), par["probability"].values.mean(axis=1))


def test_best_plans_independent():
    ds = stub_dataset(k=8)
    p = np.zeros((3, 8, 8))
    p[0, 2, 5] = p[0, 5, 2] = 0.9  # symmetric best at center 0
    p[0, 1, 3] = p[0, 3, 1] = 0.7
    p[1, 6, 0] = 0.8  # only the (theta1 > theta2) half: dropped when exchangeable
    p[2] = np.nan
    p[2, 0, 4] = 0.1
    ds["probability"][:] = p
    best = best_plans(ds, top=2)
    assert best["probability"].dims == ("center", "rank")
    np.testing.assert_allclose(best["probability"][0], [0.9, 0.7])
    np.testing.assert_allclose(best["theta1"][0], plan_grid(8)[[2, 1]])
    np.testing.assert_allclose(best["theta2"][0], plan_grid(8)[[5, 3]])
    assert float(best["probability"][1, 0]) == 0.0  # the 0.8 sits below the diagonal
    assert float(best_plans(ds, top=1, exchangeable=False)["probability"][1, 0]) == 0.8
    assert float(best["probability"][2, 0]) == 0.1 and np.isnan(best["probability"][2, 1])
    lower = float(best["lower"][0, 0])
    assert lower == float(ds["lower"][0, 2, 5])
    assert best_plans(ds, top=1000).sizes["rank"] == 8 * 7 // 2


def test_best_plans_parallel():
    ds = stub_dataset(parallel=True, k=8)
    ds["probability"][:] = np.linspace(0, 1, 24).reshape(3, 8)
    best = best_plans(ds, top=3, exchangeable=False)
    np.testing.assert_allclose(best["theta1"][0], plan_grid(8)[[7, 6, 5]])
    np.testing.assert_allclose(best["theta2"], np.mod(best["theta1"] + np.pi, 2 * np.pi))
    # A jaw pair and its swap (theta1 + pi) are one grasp: only theta1 < pi is ranked.
    swapped = best_plans(ds, top=10)
    assert swapped.sizes["rank"] == 4
    np.testing.assert_allclose(swapped["theta1"][0], plan_grid(8)[[3, 2, 1, 0]])
    with pytest.raises(InputError, match="top: expected an integer >= 1"):
        best_plans(ds, top=0)


# ---------------------------------------------------------------------------- estimators
def test_probability_maps_mc(ellipses):
    ds = probability_maps(
        ellipses[:2], [-0.5, 0.0], estimator="mc", resolution=8, n_samples=16, rng=1
    )
    assert ds["probability"].shape == (2, 8, 8)
    assert ds.attrs["estimator"] == "mc" and ds.attrs["n_samples"] == 16
    assert ds.attrs["seed"] == 1 and ds.attrs["resolution"] == 8
    assert ds.attrs["shape_model"] == "ShapeSet(2 shapes, equal weights)"
    np.testing.assert_allclose(ds["center_x"], [-0.5, 0.0], atol=1e-4)
    again = probability_maps(
        ellipses[:2], [-0.5, 0.0], estimator="mc", resolution=8, n_samples=16, rng=1
    )
    xr.testing.assert_identical(ds, again)  # seeded
    par = probability_maps(
        ellipses[:2],
        [0.0],
        estimator="mc",
        gripper=Gripper.parallel(),
        resolution=8,
        n_samples=16,
        rng=1,
    )
    assert par["probability"].dims == ("center", "theta1")
    # Jaws across an ellipse's short axis close; along the long axis too (both are normals).
    assert float(par["probability"][0, 2]) > 0.9


def test_probability_maps_grid_mean_is_noise_free(ellipses):
    pytest.importorskip("planargrasp.estimators.grid")
    from planargrasp.planning.maps import map_estimates

    ticks = []
    ds = map_estimates(
        ellipses, [0.0, 0.5], resolution=32, progress=lambda i, n: ticks.append((i, n))
    ).to_dataset()
    assert ticks == [(1, 2), (2, 2)]
    assert ds.attrs["estimator"] == "grid" and ds.attrs["lambda1"] == pytest.approx(1, rel=1e-4)
    assert ds["discretization_error"].dims == ("center",)
    # The map mean does not depend on the angle noise (and matches the noise-free score).
    flat = probability_maps(ellipses, [0.0, 0.5], resolution=32, gripper=Gripper(variance=0.3))
    np.testing.assert_allclose(integrated_score(ds), integrated_score(flat), atol=1e-9)
    free = shape_scores(ellipses, [0.0, 0.5], resolution=32).mean(axis=0)
    np.testing.assert_allclose(integrated_score(ds), free, atol=0.03)


def test_probability_maps_validation(ellipses):
    with pytest.raises(InputError, match="estimator: expected one of"):
        probability_maps(ellipses, [0.0], estimator="exact")
    with pytest.raises(InputError, match="gripper"):
        probability_maps(ellipses, [0.0], gripper="three")
    with pytest.raises(InputError, match="gripper"):
        Gripper(kind="three")
    with pytest.raises(InputError, match="c: expected a 1-D array of finite offsets"):
        probability_maps(ellipses, [np.nan], estimator="mc")


# ---------------------------------------------------------------- unlabelled map stacks
def test_map_estimates_has_the_options_of_probability_maps():
    import inspect

    from planargrasp.planning.maps import map_estimates

    a = inspect.signature(map_estimates).parameters
    b = inspect.signature(probability_maps).parameters
    # map_estimates has probability_maps's options, then attrs= and progress= of its own.
    assert list(a) == [*b, "attrs", "progress"]
    assert a["attrs"].default is None and a["progress"].default is None
    a = {k: a[k] for k in b}
    assert all(a[k].default == b[k].default and a[k].kind == b[k].kind for k in a)


@pytest.mark.parametrize(
    ("gripper", "metric"),
    [("independent", "closure"), ("parallel", "closure"), ("parallel", "min-friction")],
)
def test_map_stack_gives_the_dataset_and_its_score(ellipses, gripper, metric):
    """The stack's dataset is `probability_maps`'s; its integrated score and attributes too."""
    from planargrasp.planning.maps import map_estimates

    options = dict(
        gripper=Gripper.from_name(gripper),
        resolution=36,
        metric=Metric.from_name(metric, 0.3),
        rng=3,
    )
    c = [-3.0, -0.5, 0.0, 0.4]  # -3: outside every ellipse, rays miss (NaN cells possible)
    stack = map_estimates(ellipses, c, **options)
    ds = probability_maps(ellipses, c, **options)
    xr.testing.assert_identical(stack.to_dataset(), ds)
    np.testing.assert_array_equal(stack.integrated(), integrated_score(ds).values)
    attrs = stack.dataset_attrs()
    assert set(attrs) == set(ds.attrs)
    for key, value in attrs.items():
        np.testing.assert_array_equal(value, ds.attrs[key], err_msg=key)
    np.testing.assert_array_equal(stack.centers, np.c_[ds["center_x"], ds["center_y"]])
    assert ("probability_ladder" in ds) == (metric == "min-friction")


def test_cli_map_without_outputs_imports_no_xarray(tmp_path):
    """Printing the integrated scores needs no labels: xarray and Dask stay unimported."""
    import subprocess
    import sys

    from planargrasp.shape.synthetic import write_class

    paths = [str(p) for p in write_class(tmp_path, "bottle", n=3, rng=1, size=128)]
    code = (
        "import sys\n"
        "from planargrasp.cli.main import main\n"
        f"status = main(['map', *{paths!r}, '--resolution', '36'])\n"
        "print(status, 'xarray' in sys.modules, 'dask' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-3:] == ["0", "False", "False"]
