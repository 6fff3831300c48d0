"""The planner and the batch runner under a metric: friction laws, epsilon, minimum friction."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.errors import InputError, ShapeWarning
from planargrasp.grasp.friction import PointMass, TruncatedNormal
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning._metrics import MU_LADDER
from planargrasp.planning.centers import class_axis
from planargrasp.planning.maps import probability_maps
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.uncertainty.affine_space import AffineShapeSpace

LAW = TruncatedNormal(0.5, 0.1)
FAST = dict(resolution=36, top=2, rng=1, search=PlanSearch(n_centers=20, mc_samples=50))


@pytest.fixture(scope="module")
def ellipses():
    return [fit_closed_spline(ellipse_points(2.0, b).points, n_ctrl=48)[0] for b in (0.8, 1.2)]


@pytest.mark.parametrize("gripper", ["independent", "parallel"])
def test_point_mass_law_gives_the_fixed_mu_plans_bit_for_bit(ellipses, gripper):
    g = Gripper.from_name(gripper)
    fixed = plan_grasps(ellipses, gripper=g, metric=Metric.closure(0.5), **FAST)
    law = plan_grasps(ellipses, gripper=g, metric=Metric.closure(friction=PointMass(0.5)), **FAST)
    # A point mass is its fixed mu (Metric.closure), so the plans record no friction law.
    assert Metric.closure(friction=PointMass(0.5)) == Metric.closure(0.5)
    assert law.metric == fixed.metric and "friction" not in law.metric and law.mu == 0.5
    assert len(fixed.plans) == len(law.plans) > 0
    for a, b in zip(fixed.plans, law.plans, strict=True):
        assert a.probability == b.probability and a.mc_probability == b.mc_probability
        assert (a.theta1, a.theta2) == (b.theta1, b.theta2)
        np.testing.assert_array_equal(a.center, b.center)
    np.testing.assert_array_equal(fixed.where.values, law.where.values)


@pytest.mark.parametrize(
    ("gripper", "metric"),
    [
        ("independent", Metric.closure(friction=LAW)),
        ("parallel", Metric.closure(friction="uniform:0.2,0.9")),
        ("parallel", Metric.epsilon(0.5)),
        ("independent", Metric.epsilon(0.5, threshold=0.1, norm="linf")),
    ],
)
def test_planner_argmax_equals_the_exhaustive_maps(ellipses, gripper, metric):
    c = np.linspace(-0.8, 0.8, 5)
    centers = class_axis(ellipses).centers(c)
    g = Gripper.from_name(gripper)
    res = plan_grasps(
        ellipses,
        gripper=g,
        metric=metric,
        centers=centers,
        resolution=36,
        top=1,
        rng=0,
        search=PlanSearch(refine=False, mc_samples=20),
    )
    ds = probability_maps(
        ellipses, c, gripper=g, metric=metric, resolution=36, error_estimate=False
    )
    p = ds["probability"].values.reshape(len(c), -1)
    best = res.plans[0]
    assert best.probability == pytest.approx(float(p.max()), abs=1e-12)
    i = int(np.argmax(p.max(axis=1)))
    np.testing.assert_allclose(best.center, centers[i], atol=1e-12)
    np.testing.assert_allclose(res.where.values, p.max(axis=1), atol=1e-12)  # per center
    for key in ("metric", "metric_value", "friction", "rho", "epsilon_norm", "epsilon0"):
        if key in ds.attrs:
            assert np.all(res.metric[key] == ds.attrs[key]), key
            assert np.all(res.where.attrs[key] == ds.attrs[key]), key


def test_monte_carlo_check_of_the_top_plan_contains_the_grid_value(ellipses):
    for metric in (Metric.closure(friction=LAW), Metric.epsilon(0.5)):
        res = plan_grasps(
            ellipses,
            gripper=Gripper.independent(),
            metric=metric,
            resolution=72,
            top=1,
            confidence=0.99,
            rng=3,
            search=PlanSearch(n_centers=20, mc_samples=1500),
        )
        p = res.plans[0]
        assert p.mc_lower <= p.probability <= p.mc_upper, (metric, p)
        assert p.mc_lower <= p.mc_probability <= p.mc_upper
    # The expected epsilon: the empirical-Bernstein interval, inside [0, sqrt(1 + mu^2)].
    assert p.mc_interval == "empirical-bernstein"
    assert 0 <= p.mc_lower < p.mc_upper <= np.sqrt(1.25)


def test_min_friction_ladder_and_mu_needed(ellipses):
    res = plan_grasps(ellipses, gripper=Gripper.parallel(), metric=Metric.min_friction(0.5), **FAST)
    for p in res.plans:
        assert p.ladder.shape == (len(MU_LADDER),)
        assert np.all(np.diff(p.ladder) >= -1e-12)  # more friction never hurts
        reached = np.flatnonzero(p.ladder >= 0.5)
        if reached.size:
            assert p.mu_needed == MU_LADDER[reached[0]]
        else:
            assert np.isnan(p.mu_needed)
        # The ranked value is closure at mu = 0.5, between the ladder's 0.4 and 0.6.
        assert p.ladder[1] - 0.02 <= p.probability <= p.ladder[2] + 0.02


def test_metric_options_errors(ellipses):
    with pytest.raises(InputError, match="friction"):
        Metric.closure(friction="normal:0.5")
    with pytest.raises(InputError, match="threshold"):
        Metric.from_name("closure", threshold=0.1)
    with pytest.raises(InputError, match="fixed friction"):
        plan_grasps(ellipses, metric=Metric.epsilon(friction=LAW), **FAST)
    with pytest.raises(InputError, match="metric"):
        Metric.from_name("quality")
    with pytest.raises(InputError, match="metric"):
        plan_grasps(ellipses, metric="quality", **FAST)
    model = AffineShapeSpace(ellipses[0], cov=np.diag([0, 0, 0.01, 0.01, 0, 0, 0, 0]))
    for metric in (Metric.epsilon(), Metric.min_friction()):
        with pytest.raises(InputError, match="metric: expected 'closure'"):
            plan_grasps(model, metric=metric, centers=[[0.0, 0.0]], **FAST)


@pytest.mark.parametrize(
    "metric", [Metric.closure(friction=LAW), Metric.epsilon(0.5, threshold=0.05)]
)
def test_pac_search_under_a_metric(ellipses, metric):
    model = AffineShapeSpace(ellipses[0], cov=np.diag([0, 0, 0.01, 0.01, 0, 0, 0, 0]))
    res = plan_grasps(
        model,
        gripper=Gripper.parallel(),
        metric=metric,
        centers=[[0.0, 0.0], [0.6, 0.0]],
        resolution=16,
        top=1,
        rng=0,
        search=PlanSearch(epsilon=0.2, delta=0.2, mc_samples=10),
    )
    p = res.plans[0]
    law = metric.friction is not None
    assert res.method == "pac" and res.where.attrs["metric"] == res.metric["metric"]
    expected = "P(force closure)" if law else "P(epsilon >= 0.05)"
    assert res.metric["metric_value"] == expected
    assert res.metric.get("friction") == (LAW.spec if law else None)
    assert 0 <= p.pac_lower <= p.probability <= 1 and p.mc_interval == "cluster-t"
    assert p.mc_lower <= p.mc_probability <= p.mc_upper


# ----------------------------------------------------------------------------- CLI


@pytest.fixture(scope="module")
def keys(mpeg7_dir):
    return [mpeg7_dir / f"key-{i}.png" for i in (1, 2)]


CLI_FAST = ["--resolution", "24", "--n-centers", "12", "--check-samples", "20", "--top", "2"]


def _plan(capsys, *argv):
    code = main([str(a) for a in ("plan", *argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_cli_records_the_metric(capsys, keys, tmp_path):
    import xarray as xr

    nc = tmp_path / "where.nc"
    code, out, err = _plan(
        capsys, *keys, *CLI_FAST, "--friction", "normal:0.5,0.1", "--json", "--out", nc
    )
    assert code == 0, err
    doc = json.loads(out)
    s = doc["settings"]
    assert s["friction"] == "normal:0.5,0.1" and s["metric"] == "closure"
    assert s["friction_median"] == pytest.approx(0.5, abs=1e-6)
    assert s["metric_value"] == "P(force closure)"
    assert all(p["check"]["interval"] == "wilson" for p in doc["plans"])
    attrs = xr.load_dataset(nc).attrs
    assert attrs["friction"] == "normal:0.5,0.1" and attrs["metric"] == "closure"
    code, out, err = _plan(
        capsys,
        *keys,
        *CLI_FAST,
        "--metric",
        "epsilon",
        "--rho",
        "0.5",
        "--epsilon-norm",
        "linf",
        "--json",
        "--out",
        nc,
    )
    assert code == 0, err
    s = json.loads(out)["settings"]
    assert s["metric"] == "epsilon" and s["metric_value"] == "expected epsilon"
    assert s["rho"] == 0.5 and s["epsilon_norm"] == "linf" and s["epsilon0"] is None
    assert s["friction"] is None and len(s["torque_origin"]) == 2
    attrs = xr.load_dataset(nc).attrs
    assert attrs["metric"] == "epsilon" and attrs["rho"] == 0.5 and attrs["epsilon0"] == "none"
    code, out, err = _plan(capsys, *keys, *CLI_FAST, "--metric", "min-friction", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["settings"]["mu_ladder"] == list(MU_LADDER)
    assert all(len(p["ladder"]) == len(MU_LADDER) and "mu_needed" in p for p in doc["plans"])


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        (["--friction", "normal:0.5"], "--friction"),
        (["--friction", "gamma:1,2"], "--friction"),
        (["--epsilon0", "0.1"], "--epsilon0"),
        (["--metric", "epsilon", "--friction", "normal:0.5,0.1"], "fixed friction"),
        (["--metric", "epsilon", "--rho", "0"], "--rho"),
    ],
)
def test_plan_cli_bad_metric_options_exit_2(capsys, keys, tmp_path, options, needle):
    out = ["--out", tmp_path / "w.nc", "--plot", tmp_path / "p.png", "--json"]
    code, stdout, err = _plan(capsys, *keys, *CLI_FAST, *out, *options)
    assert code == 2 and needle in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == [] and stdout == ""


# ----------------------------------------------------------------------------- batch

CLASSES = ("crown", "horseshoe")
BATCH = ["--resolution", "16", "--center", "0", "--workers", "1", "--no-progress"]


def _batch(data: Path, out: Path, *extra: str) -> tuple[int, str, str]:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "planargrasp", "batch", str(data), "--out", str(out), *BATCH]
    proc = subprocess.run([*cmd, *extra], capture_output=True, text=True, env=env, timeout=300)
    return proc.returncode, proc.stdout, proc.stderr


def test_batch_under_a_friction_law(mpeg7_dir, tmp_path, capsys):
    from planargrasp.batch.store import BatchStore
    from planargrasp.report.atlas import write_atlas
    from planargrasp.shape.classes import load_class

    data = tmp_path / "data"
    data.mkdir()
    for name in CLASSES:
        for i in (1, 2):
            (data / f"{name}-{i}.png").symlink_to(mpeg7_dir / f"{name}-{i}.png")
    out = tmp_path / "store"
    rc, stdout, stderr = _batch(data, out, "--friction", "normal:0.5,0.1")
    assert rc == 0, stderr
    store = BatchStore.open(out)
    assert store.settings["friction"] == "normal:0.5,0.1"
    assert store.settings["metric"] == "closure"
    for name in CLASSES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = load_class(data, name)
        for gripper in ("independent", "parallel"):
            piece = store.load_piece(f"maps/{name}--{gripper}.nc")
            assert piece.attrs["friction"] == "normal:0.5,0.1"
            g = Gripper.from_name(gripper)
            ref = probability_maps(
                shapes, [0.0], gripper=g, resolution=16, metric=Metric.closure(friction=LAW)
            )
            np.testing.assert_array_equal(
                piece["probability"].values, ref["probability"].values.astype(np.float32)
            )
            fixed = probability_maps(
                shapes, [0.0], gripper=g, resolution=16, metric=Metric.closure(0.5)
            )
            assert not np.array_equal(ref["probability"].values, fixed["probability"].values)
    atlas = tmp_path / "atlas"
    atlas.mkdir()
    paths = write_atlas(store, atlas)
    assert "under friction normal:0.5,0.1" in paths["markdown"].read_text()
    assert paths["csv"].read_text().splitlines()[0].endswith(",metric")
    # A resume with another law is refused, and nothing in the store changes.
    before = sorted(p.name for p in (out / "maps").iterdir())
    code = main(["batch", str(data), "--out", str(out), *BATCH, "--friction", "uniform:0.2,0.8"])
    assert code == 2
    err = capsys.readouterr().err
    assert "different settings" in err and "friction" in err
    assert sorted(p.name for p in (out / "maps").iterdir()) == before
    code = main(["batch", str(data), "--out", str(tmp_path / "new"), *BATCH, "--epsilon0", "0.1"])
    assert code == 2 and "--epsilon0" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
