"""Scenes with shape uncertainty per object: a class given for it, or a model of its outline."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from PIL import Image

from planargrasp.cli.main import main
from planargrasp.errors import InputError
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.planner import plan_grasps
from planargrasp.planning.scene import SCENE_SCHEMA, Clearance, plan_scene
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.matching import MatchingErrorModel
from test_scene import _scene

JAW = Gripper.parallel()
CLEAR = Clearance(finger_width=8.0)


def _jaw_angle_gap(a: float, b: float) -> float:
    """Distance of two jaw angles (a jaw at theta is the one at theta + pi)."""
    return abs(np.angle(np.exp(2j * (a - b)))) / 2


def _thin_ellipse() -> np.ndarray:
    labels = np.zeros((120, 200), np.int32)
    rr, cc = np.mgrid[0:120, 0:200]
    labels[((rr - 60) / 7.0) ** 2 + ((cc - 100) / 70.0) ** 2 < 1] = 1
    return labels


def _matching(noise: float):
    def model(own):
        base = own.spline
        s = np.arange(8) * (base.period / 8)
        return MatchingErrorModel(base, base.evaluate(s), noise)

    return model


def test_a_class_given_for_an_object_gives_the_planners_plan_for_that_target(mpeg7_dir, tmp_path):
    hammers = load_class(None, "", files=sorted(mpeg7_dir.glob("hammer-*.png"))[:6])
    labels = _scene(mpeg7_dir, [("hammer", 110, 30, (40, 60))], shape=(220, 260))
    png = tmp_path / "hammer.png"
    Image.fromarray(((labels > 0) * 255).astype(np.uint8)).save(png)
    target = load_class(None, "", files=[png])[0]  # as plan --target loads its image
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = plan_grasps(hammers, gripper=JAW, targets=[target], rng=0).plans[0]
        res = plan_scene(labels, gripper=JAW, clearance=CLEAR, shapes=hammers, rng=0)
    obj = res.objects[0]
    top, im = obj.plans[0], ref.images[0]
    assert res.shape_model == "class" and obj.n_shapes == 6
    spacing = 0.5 * np.sqrt(obj.area)  # a few lattice steps would be far more than grid error
    assert np.linalg.norm(top.center_xy - im.center_xy) < 0.05 * spacing
    assert _jaw_angle_gap(top.theta1, im.theta1) < 2 * (2 * np.pi / 180)
    assert top.probability == pytest.approx(ref.probability, abs=0.01)
    # and the object alone (its own outline) is planned elsewhere: the class mattered
    alone = plan_scene(labels, gripper=JAW, clearance=CLEAR, rng=0).objects[0].plans[0]
    assert np.linalg.norm(alone.center_xy - top.center_xy) > 1 or not np.isclose(
        alone.probability, top.probability, atol=1e-4
    )


def test_a_shape_model_lowers_p_on_a_thin_object():
    labels, metric = _thin_ellipse(), Metric.closure(0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = plan_scene(labels, gripper=JAW, metric=metric, clearance=CLEAR, rng=0)
        noisy = [
            plan_scene(
                labels,
                gripper=JAW,
                metric=metric,
                clearance=CLEAR,
                rng=seed,
                shapes=_matching(0.08),
                n_shapes=30,
            )
            for seed in (0, 1)
        ]
    p_plain = plain.objects[0].plans[0].probability
    for res in noisy:
        obj = res.objects[0]
        assert res.shape_model == "matching" and obj.n_shapes == 30
        # 30 draws: the Monte Carlo error of P is below 0.08; the drop is about 0.09
        assert obj.plans[0].probability < p_plain - 0.03, (obj.plans[0].probability, p_plain)
        assert all(p.probability <= p_plain for p in obj.plans)
        record = res.as_json()
        assert record["shape_uncertainty"]["model"] == "matching"
        assert record["objects"][0]["n_shapes"] == 30


def test_draws_of_an_object_do_not_depend_on_the_others(mpeg7_dir):
    one = _thin_ellipse()
    two = one.copy()
    two[100:115, 5:30] = 2  # a far neighbour, planned first or second
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kw = dict(gripper=JAW, clearance=CLEAR, rng=3, shapes=_matching(0.05), n_shapes=8)
        a = plan_scene(one, **kw).objects[0].plans[0]
        b = plan_scene(two, **kw).objects[0].plans[0]
    # object 1 draws from its own child seed whether or not an object 2 is there
    assert a.probability == b.probability and np.array_equal(a.center_xy, b.center_xy)
    other = plan_scene(one, **{**kw, "rng": 4}).objects[0].plans[0]
    assert other.probability != a.probability  # another seed, other draws


def test_bad_shape_options_are_clear_errors():
    labels = _thin_ellipse()
    with pytest.raises(InputError, match="expected a class"):
        plan_scene(labels, shapes=3.5)
    with pytest.raises(InputError, match="positive whole number of shapes"):
        plan_scene(labels, shapes=_matching(0.05), n_shapes=0)


def test_cli_scene_with_a_shape_model_and_a_class(mpeg7_dir, tmp_path, capsys):
    jsonschema = pytest.importorskip("jsonschema")
    labels = _scene(mpeg7_dir, [("apple", 80, 0, (20, 20)), ("key", 90, 20, (20, 140))])
    path = tmp_path / "scene.npy"
    np.save(path, labels)
    out = tmp_path / "plans.json"
    args = ["scene", str(path), "--shape-model", "affine", "--n-shapes", "6", "--out", str(out)]
    assert main(args) == 0
    assert "shape uncertainty: affine, 6 shape(s)" in capsys.readouterr().out
    record = json.loads(out.read_text())
    jsonschema.validate(record, SCENE_SCHEMA)
    su = record["shape_uncertainty"]
    assert su["model"] == "affine" and su["affine_sigma"] == 0.05 and su["n_shapes"] == [6, 6]
    # two kinds: each object takes the nearest class
    apples, keys = tmp_path / "apples", tmp_path / "keys"
    for folder, name in ((apples, "apple"), (keys, "key")):
        folder.mkdir()
        for f in sorted(mpeg7_dir.glob(f"{name}-*.png"))[:3]:
            (folder / f.name).write_bytes(f.read_bytes())
    args = ["scene", str(path), "--class", f"a={apples}", "--class", f"b={keys}/*.png", "--json"]
    assert main(args) == 0
    record = json.loads(capsys.readouterr().out)
    assert [o["class"] for o in record["objects"]] == ["a", "b"]
    assert [o["n_shapes"] for o in record["objects"]] == [3, 3]
    assert record["shape_uncertainty"]["classes"][1]["name"] == "b"
    # a PCA model of a class given for the objects, drawn per object
    args = ["scene", str(path), "--class", f"{apples}/*.png", "--shape-model", "pca"]
    args += ["--n-shapes", "4"]
    assert main([*args, "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["shape_uncertainty"]["model"] == "pca"
    assert [o["n_shapes"] for o in record["objects"]] == [4, 4]
    assert [o["class"] for o in record["objects"]] == ["apples", "apples"]


def test_cli_scene_bad_shape_options_exit_2(tmp_path, capsys):
    path = tmp_path / "scene.npy"
    np.save(path, _thin_ellipse())
    out = tmp_path / "plans.json"
    assert main(["scene", str(path), "--shape-model", "pca", "--out", str(out)]) == 2
    assert "at least 2 shapes" in capsys.readouterr().err
    assert (
        main(["scene", str(path), "--class", str(tmp_path / "none*.png"), "--out", str(out)]) == 2
    )
    err = capsys.readouterr().err
    assert err.startswith("planargrasp: error:") and "no image" in err and not out.exists()


def test_a_class_keeps_the_grippers_lengths_in_the_scenes_pixels(mpeg7_dir):
    from planargrasp.planning import scene as sc
    from planargrasp.uncertainty.shapes import ShapeSet

    hammers = load_class(None, "", files=sorted(mpeg7_dir.glob("hammer-*.png"))[:3])
    labels = _scene(mpeg7_dir, [("hammer", 60, 0, (10, 10))], shape=(100, 100))
    own = sc._aligned_shape(labels == 1, "object 1")
    model, name = sc._object_shapes(hammers, own, None, np.random.default_rng(0))
    assert name == "class" and len(model) == 3
    # one scene pixel in class units for every shape, not one pixel of each class image
    np.testing.assert_allclose(model.length_scale, ShapeSet([own]).length_scale[0])
    assert not np.allclose(ShapeSet(hammers).length_scale, ShapeSet([own]).length_scale[0])
