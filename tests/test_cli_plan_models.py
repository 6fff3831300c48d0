"""`planargrasp plan --shape-model`: a sampled shape model runs the PAC search, stated in the
target image's frames; bad models and parameters are clear errors that write nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.shape.synthetic import write_class

FAST = ["--resolution", "36", "--n-centers", "20", "--check-samples", "20", "--top", "2"]


@pytest.fixture(scope="module")
def bottles(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    folder = tmp_path_factory.mktemp("bottles")
    return [str(p) for p in write_class(folder, "bottle", n=3, rng=4, size=128)]


@pytest.mark.parametrize("model", ["affine", "matching", "pca"])
def test_a_sampled_model_runs_the_pac_search(bottles, model, capsys):
    argv = ["plan", *bottles, "--shape-model", model, "--gripper", "parallel", *FAST, "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    s = doc["settings"]
    assert s["shape_model"] == model and s["method"] == "pac"
    assert 0 < s["shape_samples"] <= s["uniform_samples"] and s["epsilon"] == 0.05
    first = doc["plans"][0]
    assert 0.0 <= first["pac_lower"] <= first["probability"] <= 1.0
    assert first["check"]["lower"] <= first["check"]["upper"]
    for plan in doc["plans"]:  # contacts on the target image (the first input), in pixels
        contacts = np.array(plan["image"]["contacts"], dtype=float)
        assert contacts.shape == (2, 2) and np.isfinite(contacts).all()
        assert plan["image"]["source"] == bottles[0]


def test_the_class_is_exact_and_says_so(bottles, capsys):
    assert main(["plan", *bottles, "--gripper", "parallel", *FAST, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["settings"]["method"] == "grid" and doc["settings"]["shape_model"] == "class"
    assert "pac_lower" not in doc["plans"][0] and "epsilon" not in doc["settings"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--shape-model", "gaussian"], "--shape-model"),
        (["--shape-model", "affine", "--affine-sigma", "-1"], "--affine-sigma"),
        (["--shape-model", "matching", "--n-keypoints", "2"], "--n-keypoints"),
        (["--shape-model", "affine", "--epsilon", "0"], "--epsilon"),
        (["--shape-model", "affine", "--delta", "1.5"], "--delta"),
        (["--shape-model", "affine", "--affine-cov", "missing.npy"], "missing.npy"),
    ],
)
def test_bad_models_and_parameters_exit_2_and_write_nothing(
    bottles, tmp_path, capsys, extra, needle
):
    out = ["--out", str(tmp_path / "w.nc"), "--plot", str(tmp_path / "p.png")]
    assert main(["plan", *bottles, *FAST, *out, *extra]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_pca_needs_two_shapes(bottles, tmp_path, capsys):
    assert main(["plan", bottles[0], "--shape-model", "pca", *FAST]) == 2
    assert "pca model needs at least 2 shapes" in capsys.readouterr().err


def test_a_saved_class_plans_as_its_images(bottles, tmp_path, capsys):
    saved = str(tmp_path / "class.npz")
    assert main(["fit", *bottles, "--save", saved]) == 0
    capsys.readouterr()
    assert main(["plan", *bottles, *FAST, "--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert main(["plan", "--shapes", saved, *FAST, "--json"]) == 0
    loaded = json.loads(capsys.readouterr().out)
    assert loaded["settings"]["shapes_file"] == saved
    assert loaded["settings"]["images"] == direct["settings"]["images"]
    for a, b in zip(direct["plans"], loaded["plans"], strict=True):
        assert a["probability"] == b["probability"] and a["class"] == b["class"]
        assert a["image"]["contacts"] == b["image"]["contacts"]


def test_saved_inputs_that_plan_cannot_take(bottles, tmp_path, capsys):
    from planargrasp.shape.classes import load_class
    from planargrasp.uncertainty.affine_space import AffineShapeSpace
    from planargrasp.uncertainty.store import save_shapes

    model = str(tmp_path / "model.npz")
    base = load_class(None, "", files=bottles[:1])[0].spline
    save_shapes(AffineShapeSpace(base, cov=np.eye(8) * 1e-4), model)
    cases = [
        (["--shapes", model], "saved AffineShapeSpace"),
        (["--shapes", model, bottles[0]], "not both"),
        ([], "expected images or --shapes FILE"),
    ]
    for extra, needle in cases:
        assert main(["plan", *FAST, *extra]) == 2
        assert needle in capsys.readouterr().err
