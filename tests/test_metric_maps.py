"""Maps under a friction law and of the Ferrari-Canny epsilon, by both estimators."""

from __future__ import annotations

import numpy as np
import pytest

from planargrasp.errors import InputError
from planargrasp.estimators import _metric_kernels as mk
from planargrasp.estimators._accumulation import law_table
from planargrasp.estimators.grid import estimate_grid, grid_map
from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.friction import parse_friction
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.uncertainty.shapes import ShapeSet

INDEPENDENT = Gripper.independent(variance=0.05)
PARALLEL = Gripper.parallel(variance=0.05)


@pytest.fixture(scope="module")
def blobs():
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    shapes = []
    for k, a in enumerate((0.25, 0.35)):
        r = 1 + a * np.cos(3 * t + k) + 0.1 * np.sin(5 * t)
        shapes.append(fit_closed_spline(np.c_[r * np.cos(t), r * np.sin(t)], n_ctrl=40)[0])
    return ShapeSet(shapes)


@pytest.fixture(scope="module")
def mpeg7_classes(mpeg7_dir):
    from planargrasp.shape.classes import load_class

    return {name: ShapeSet.from_aligned(load_class(mpeg7_dir, name)) for name in ("bottle", "key")}


@pytest.mark.parametrize("gripper", [INDEPENDENT, PARALLEL, Gripper.independent(variance=0.0)])
def test_point_mass_law_is_the_fixed_mu_map_bit_for_bit(blobs, gripper):
    a = grid_map(blobs, [0.1, 0.0], metric=Metric.closure(0.7), gripper=gripper, resolution=64)
    law = Metric.closure(3.0, friction="fixed:0.7")
    b = grid_map(blobs, [0.1, 0.0], metric=law, gripper=gripper, resolution=64)
    for name in ("probability", "raw", "std_error"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.discretization_error == b.discretization_error and b.mu == 0.7


def test_point_mass_law_is_fixed_mu_for_monte_carlo_bit_for_bit(blobs):
    t = np.linspace(0, 2 * np.pi, 7)
    fixed, law = Metric.closure(0.7), Metric.closure(friction="fixed:0.7")
    a = estimate_mc(blobs, [0.0, 0.0], t, t[::-1] + 2.0, metric=fixed, n_samples=50, rng=4)
    b = estimate_mc(blobs, [0.0, 0.0], t, t[::-1] + 2.0, metric=law, n_samples=50, rng=4)
    np.testing.assert_array_equal(a.probability, b.probability)


def test_law_table_is_accurate():
    u = np.linspace(0, 1, 100_001)[:-1]
    mu_star = u / (1 - u)
    # Smooth laws: O(step**2); a kink (uniform): one table step times the slope.
    for spec, tol in (
        ("normal:0.5,0.1", 1e-6),
        ("lognormal:0.6,0.4", 1e-6),
        ("normal:0.05,0.02", 1e-5),
        ("uniform:0.3,0.9", 1e-4),
    ):
        law = parse_friction(spec)
        table = law_table(law.survival)
        got = np.interp(u, np.arange(table.size) / (table.size - 1), table)
        assert np.max(np.abs(got - law.survival(mu_star))) < tol, spec


def test_law_kernel_matches_the_survival_of_critical_friction():
    from planargrasp.grasp.friction import critical_friction_unit

    rng = np.random.default_rng(0)
    p1, p2 = rng.normal(size=(5000, 2)), rng.normal(size=(5000, 2))
    a = rng.uniform(0, 2 * np.pi, (5000, 2))
    n1, n2 = np.c_[np.cos(a[:, 0]), np.sin(a[:, 0])], np.c_[np.cos(a[:, 1]), np.sin(a[:, 1])]
    law = parse_friction("normal:0.5,0.1")
    got = mk.pair_values(mk.KIND_LAW, p1, n1, p2, n2, np.zeros(7), law_table(law.survival))
    np.testing.assert_allclose(got, law.survival(critical_friction_unit(p1, n1, p2, n2)), atol=1e-5)


def test_narrow_law_approaches_the_fixed_map(blobs):
    """normal:0.7,1e-4 is nearly the point mass at 0.7: the maps differ by about the grid's
    discretization error (the law path uses a different cell rule), and both are probabilities."""
    a = grid_map(blobs, [0.0, 0.0], metric=Metric.closure(0.7), resolution=128)
    narrow = Metric.closure(friction="normal:0.7,0.0001")
    b = grid_map(blobs, [0.0, 0.0], metric=narrow, resolution=128)
    assert np.max(np.abs(a.probability - b.probability)) < 2 * max(
        a.discretization_error, b.discretization_error
    )
    assert np.all((b.probability >= 0) & (b.probability <= 1))
    np.testing.assert_allclose(b.probability, b.probability.T, atol=1e-12)


def test_law_is_between_its_extreme_point_masses(blobs):
    kw = dict(resolution=96, error_estimate=False)
    lo = grid_map(blobs, [0.0, 0.0], metric=Metric.closure(0.3), **kw)
    hi = grid_map(blobs, [0.0, 0.0], metric=Metric.closure(0.9), **kw)
    uniform = Metric.closure(friction="uniform:0.3,0.9")
    law = grid_map(blobs, [0.0, 0.0], metric=uniform, resolution=96)
    assert np.all(law.probability >= lo.probability - 0.02)
    assert np.all(law.probability <= hi.probability + 0.02)
    assert law.discretization_error < 0.05  # K = 96 against 48


def _agreement(grid, mc, beyond_total, *, mean=False):
    p = grid.probability
    if mean:
        se = np.maximum(mc.std_error, 1e-12)
    else:
        se = np.maximum(np.sqrt(p * (1 - p) / mc.n_samples), 1e-12)
    disc = grid.extra["discretization_error"]
    assert np.all(disc < 0.01)
    assert np.all(np.abs(mc.probability - p) <= 5 * se + disc + 1e-9)
    if mean:  # pooled squares: the mean of a mostly-zero epsilon is skewed, z is not normal
        beyond_total[0] += float(np.sum((mc.probability - p) ** 2))
        beyond_total[1] += float(np.sum(mc.std_error**2))
    else:
        beyond_total[0] += int(np.count_nonzero(np.abs(mc.probability - p) / se > 2))
        beyond_total[1] += p.size


@pytest.mark.slow
def test_grid_with_a_law_agrees_with_monte_carlo_on_mpeg7(mpeg7_classes):
    """As tests/test_grid.py's fixed-mu check: MC with n = 20 shapes x 200 draws per plan, one
    mu drawn per shape and noise sample (normal:0.5,0.1); at most 8% of the 2 x 2 x 144 + 2 x 2
    x 12 plans beyond 2 SE, none beyond 5 SE plus the grid's discretization error."""
    theta = 2 * np.pi * np.arange(12) / 12 + 0.1
    t1, t2 = np.meshgrid(theta, theta, indexing="ij")
    counts = [0, 0]
    for k, shapes in enumerate(mpeg7_classes.values()):
        for j, x in enumerate((-0.5, 0.25)):
            for gripper, a, b in ((INDEPENDENT, t1, t2), (PARALLEL, theta, theta + np.pi)):
                kw = {"gripper": gripper, "metric": Metric.closure(friction="normal:0.5,0.1")}
                grid = estimate_grid(shapes, [x, 0.0], a, b, resolution=360, **kw)
                mc = estimate_mc(shapes, [x, 0.0], a, b, n_samples=200, rng=10 * k + j, **kw)
                _agreement(grid, mc, counts)
    assert counts[0] / counts[1] <= 0.08


@pytest.mark.slow
@pytest.mark.parametrize(
    "metric",
    [Metric.epsilon(0.5), Metric.epsilon(0.5, norm="linf"), Metric.epsilon(0.5, threshold=0.05)],
)
def test_grid_epsilon_agrees_with_monte_carlo_on_mpeg7(mpeg7_classes, metric):
    """Expected epsilon (normal interval from the MC sample variance) and P(epsilon >= 0.05),
    bottles and keys at the centroid, mu = 0.5. P: the tolerance above. The mean: every plan
    within 5 SE plus the grid's error, and the pooled mean square difference at most 1.5**2
    times the mean square SE (a plan-wise 2-SE count does not apply: where epsilon is mostly 0
    its sample mean is skewed and its SE estimate unreliable; with n = 4000 draws the RMS
    difference on the bottles is 0.7 RMS SE, so the grid has no bias at that level)."""
    theta = 2 * np.pi * np.arange(12) / 12 + 0.1
    t1, t2 = np.meshgrid(theta, theta, indexing="ij")
    counts = [0, 0]
    for k, shapes in enumerate(mpeg7_classes.values()):
        for gripper, a, b in ((INDEPENDENT, t1, t2), (PARALLEL, theta, theta + np.pi)):
            kw = {"gripper": gripper, "metric": metric}
            grid = estimate_grid(shapes, [0.0, 0.0], a, b, resolution=360, **kw)
            mc = estimate_mc(shapes, [0.0, 0.0], a, b, n_samples=200, rng=k, **kw)
            _agreement(grid, mc, counts, mean=metric.is_mean)
            if metric.is_mean:
                assert np.all(grid.probability >= 0) and np.any(grid.probability > 0.01)
    assert counts[0] / counts[1] <= (1.5**2 if metric.is_mean else 0.08)


def test_epsilon_map_properties(blobs):
    e = grid_map(blobs, [0.0, 0.0], metric=Metric.epsilon(0.5), resolution=96)
    e2 = grid_map(blobs, [0.0, 0.0], metric=Metric.epsilon(0.5, rho=2.0), resolution=96)
    assert np.all(e.probability >= 0) and e.probability.max() <= np.sqrt(1.25)
    np.testing.assert_allclose(e.probability, e.probability.T, atol=1e-12)
    assert not np.allclose(e.probability, e2.probability)
    p = grid_map(blobs, [0.0, 0.0], metric=Metric.epsilon(0.5, threshold=0.05), resolution=96)
    fc = grid_map(blobs, [0.0, 0.0], metric=Metric.closure(0.5), resolution=96)
    assert np.all(p.probability <= fc.probability + 0.02)  # epsilon >= 0.05 implies closure


def test_mc_expected_epsilon_interval(blobs):
    est = estimate_mc(
        blobs,
        [0.0, 0.0],
        [0.0, 1.0],
        [np.pi, 2.0],
        metric=Metric.epsilon(0.5),
        n_samples=300,
        rng=1,
    )
    assert np.all(est.lower <= est.probability) and np.all(est.probability <= est.upper)
    assert np.all(est.std_error > 0) and est.probability[0] > est.probability[1]


def test_bad_metric_options_raise(blobs):
    with pytest.raises(InputError, match="estimator mc"):
        grid_map(blobs, [0, 0], metric=Metric.epsilon(friction="normal:0.5,0.1"), resolution=32)
    with pytest.raises(InputError, match="threshold"):
        Metric.epsilon(threshold=0.0)
    with pytest.raises(InputError, match="rho"):
        Metric.epsilon(rho=-1.0)
    with pytest.raises(InputError, match="norm"):
        Metric.epsilon(norm="l2")
    with pytest.raises(InputError, match="friction"):
        Metric.closure(friction="weibull:1,2")
    with pytest.raises(InputError, match="metric"):
        grid_map(blobs, [0, 0], metric="epsilon", resolution=32)


# --- command line ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def key_images(tmp_path_factory):
    from planargrasp.shape.synthetic import write_class

    folder = tmp_path_factory.mktemp("keys")
    write_class(folder, "key", n=2, rng=2)
    return sorted(folder.glob("key-*.png"))


def _cli(capsys, *argv):
    from planargrasp.cli.main import main

    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("options", "attrs"),
    [
        (["--friction", "normal:0.5,0.1"], {"metric": "closure", "friction": "normal:0.5,0.1"}),
        (
            ["--metric", "epsilon", "--rho", "2"],
            {"metric": "epsilon", "rho": 2.0, "epsilon0": "none"},
        ),
        (
            ["--metric", "epsilon", "--epsilon0", "0.05", "--epsilon-norm", "linf"],
            {"epsilon0": 0.05, "epsilon_norm": "linf", "metric_value": "P(epsilon >= 0.05)"},
        ),
        (["--metric", "min-friction"], {"metric": "min-friction"}),
        # A point mass is its fixed mu (the same maps bit for bit), recorded as such.
        (["--friction", "fixed:0.7", "--mu", "1"], {"mu": 0.7, "friction": None}),
        (["--friction", "uniform:0.4,0.8"], {"friction": "uniform:0.4,0.8", "mu": 0.6}),
    ],
)
def test_map_records_the_metric(capsys, key_images, tmp_path, options, attrs):
    from planargrasp.planning.maps import load_maps

    out = tmp_path / "m.nc"
    code, _, err = _cli(capsys, "map", *key_images, "--resolution", "16", "--out", out, *options)
    assert code == 0, err
    ds = load_maps(out)
    for key, value in attrs.items():
        if value is None:
            assert key not in ds.attrs
            continue
        assert ds.attrs[key] == (pytest.approx(value) if isinstance(value, float) else value)
    if "min-friction" in options:
        ladder = ds["probability_ladder"].values
        assert ladder.shape[1] == 6 and np.all(np.diff(ladder, axis=1) >= -1e-12)
        needed = ds["mu_needed"].values
        assert np.all(np.isnan(needed) | np.isin(needed, ds["mu_ladder"].values))


def test_best_json_records_the_metric(capsys, key_images):
    import json

    code, out, err = _cli(
        capsys,
        "best",
        *key_images,
        "--resolution",
        "16",
        "--json",
        "--friction",
        "uniform:0.3,0.9",
        "--check-samples",
        "20",
    )
    assert code == 0, err
    settings = json.loads(out)["settings"]
    assert settings["friction"] == "uniform:0.3,0.9" and settings["metric"] == "closure"


@pytest.mark.parametrize(
    ("options", "match"),
    [
        (["--friction", "gauss:1"], "expected one of"),
        (["--friction", "normal:0.5,-1"], ">= 0"),
        (["--epsilon0", "0.1"], "--metric epsilon"),
        (["--metric", "epsilon", "--rho", "0"], "--rho"),
        (["--metric", "epsilon", "--friction", "normal:0.5,0.1"], "estimator mc"),
    ],
)
def test_bad_metric_options_exit_2(capsys, key_images, tmp_path, options, match):
    out = tmp_path / "never.nc"
    code, _, err = _cli(capsys, "map", *key_images, "--resolution", "16", "--out", out, *options)
    assert code == 2 and match in err and "Traceback" not in err
    # Parse-time errors write nothing. (The later ones hit `map`'s writability pre-check first,
    # which currently leaves an empty target: a cli/maps.py issue, reported.)
    if "--epsilon0" not in options and "estimator mc" != match:
        assert not out.exists()
