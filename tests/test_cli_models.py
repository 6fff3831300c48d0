"""CLI shape models: map and best with --shape-model affine|matching|pca agree with estimate_mc."""

import json

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.estimators.mc import estimate_mc
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning.maps import load_maps
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty.affine_space import AffineShapeSpace
from planargrasp.uncertainty.matching import MatchingErrorModel
from planargrasp.uncertainty.pca import PCAShapeModel

K = 48  # map resolution


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    return write_class(tmp_path_factory.mktemp("bottles"), "bottle", n=3, rng=1, size=128)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def python_model(name: str, files) -> object:
    """The model the CLI options below describe, built here from the library."""
    aligned = load_class(None, "", files=files)
    base = aligned[0].spline
    if name == "matching":
        s = np.arange(6) * (base.period / 6)
        return MatchingErrorModel(aligned, base.evaluate(s), 0.03) if len(aligned) == 1 else None
    if name == "affine":
        cov = np.diag([0.02**2] * 2 + [0.06**2] * 4 + [0.0] * 2)
        return AffineShapeSpace(aligned, cov=cov)
    pca = PCAShapeModel.fit(aligned, n_modes=2)
    return PCAShapeModel(
        pca.mean, pca.modes, pca.variances * 1.5**2, pca.period, pca.total_variance
    )


OPTIONS = {
    "matching": ["--keypoint-noise", "0.03", "--n-keypoints", "6"],
    "affine": ["--affine-sigma", "0.06", "--affine-shift", "0.02"],
    "pca": ["--pca-modes", "2", "--pca-scale", "1.5"],
}


@pytest.mark.parametrize("name", ["matching", "affine", "pca"])
def test_map_with_a_shape_model_agrees_with_monte_carlo(capsys, tmp_path, images, name):
    files = images[:1] if name != "pca" else images  # one image: the paper's single object
    nc = tmp_path / "maps.nc"
    code, out, err = run(
        capsys,
        "map",
        *files,
        "--shape-model",
        name,
        *OPTIONS[name],
        "--n-shapes",
        "200",
        "--resolution",
        K,
        "--center",
        "0.3",
        "--out",
        nc,
        "--seed",
        "3",
    )
    assert code == 0, err
    ds = load_maps(nc)
    assert ds.attrs["interval"] == "cluster-t" and ds.attrs["n_shapes"] == 200
    center = [float(ds["center_x"][0]), float(ds["center_y"][0])]
    theta = ds["theta1"].values
    i, j = np.meshgrid(np.arange(K), np.arange(K), indexing="ij")
    pick = (i < j) & (i % 6 == 0) & (j % 8 == 0)  # a spread of plans, each pair once
    cli = {v: ds[v].values[0][pick] for v in ("probability", "lower", "upper")}
    model = python_model(name, files)
    mc = estimate_mc(
        model,
        center,
        theta[i[pick]],
        theta[j[pick]],
        gripper=Gripper.independent(),
        n_shapes=200,
        n_samples=40,
        rng=11,
    )
    assert mc.interval == "cluster-t"
    # Two independent estimates of one value: their 95% intervals overlap, up to the grid's
    # discretization error (its K/2 check, an over-estimate), which the interval leaves out.
    disc = float(ds["discretization_error"][0])
    assert np.all(cli["lower"] <= mc.upper + disc) and np.all(mc.lower <= cli["upper"] + disc)
    assert disc < 0.1
    assert np.ptp(mc.probability) > 0.3  # the plans are not all alike


def test_best_with_matching_from_one_image(capsys, images):
    code, out, err = run(
        capsys,
        "best",
        images[0],
        "--shape-model",
        "matching",
        "--n-shapes",
        "30",
        "--resolution",
        K,
        "--check-samples",
        "20",
        "--json",
    )
    assert code == 0, err
    plans = json.loads(out)["plans"]
    assert "30 shapes" in plans[0]["interval_from"]
    for plan in plans:
        assert 0 <= plan["lower"] <= plan["probability"] <= plan["upper"] <= 1


def test_shape_model_errors_exit_2(capsys, tmp_path, images):
    cases = [
        (["--shape-model", "pca"], "pca model needs at least 2 shapes"),
        (["--shape-model", "cube"], "invalid choice"),
        (["--n-keypoints", "2"], "--n-keypoints: expected an integer >= 3"),
        (["--affine-sigma", "-1"], "--affine-sigma: expected a number >= 0"),
        (["--shape-model", "affine", "--affine-cov", tmp_path / "none.npy"], "8x8 covariance"),
    ]
    for extra, message in cases:
        code, out, err = run(capsys, "map", images[0], "--resolution", K, *extra)
        assert code == 2 and message in err and "Traceback" not in err, (extra, err)
    bad = tmp_path / "cov.npy"
    np.save(bad, np.eye(3))
    code, _, err = run(capsys, "map", images[0], "--shape-model", "affine", "--affine-cov", bad)
    assert code == 2 and "cov: expected a finite (8, 8) array" in err
    code, _, err = run(capsys, "map", "--resolution", K)
    assert code == 2 and "expected images or --shapes FILE" in err
