"""Plans in image frames: rigid motions of the image, pixel size, and the plan CLI."""

import json
import warnings

import numpy as np
import pytest
from PIL import Image

from planargrasp.cli.main import main
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.planning.planner import PlanSearch, plan_grasps
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class

FAST = ["--resolution", "36", "--n-centers", "30", "--check-samples", "20", "--top", "2"]


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    folder = tmp_path_factory.mktemp("classes")
    write_class(folder, "bottle", n=2, rng=1, size=160)
    write_class(folder, "key", n=2, rng=2, size=160)
    moved = folder / "moved"
    moved.mkdir()
    for path in sorted(folder.glob("bottle-*.png")):
        a = np.asarray(Image.open(path).convert("L"))
        b = np.pad(np.rot90(a), ((7, 0), (19, 0)))  # rotate 90 degrees CCW, then shift
        Image.fromarray(b).save(moved / path.name)
    return folder


def _load(files):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_class(None, "", files=files)


def test_rotated_and_shifted_image_moves_the_plan_rigidly(images):
    files = sorted(images.glob("bottle-*.png"))
    kw = dict(gripper=Gripper.parallel(), metric=Metric.closure(0.4), resolution=72, top=1, rng=0)
    search = dict(mc_samples=20, refine=False)
    a = plan_grasps(_load(files), search=PlanSearch(n_centers=40, **search), **kw).plans[0]
    moved = _load([images / "moved" / f.name for f in files])
    # The class frame does not see the motion: the same candidate center gives the same plan.
    b = plan_grasps(moved, centers=[a.center], search=PlanSearch(**search), **kw).plans[0]
    # Equal up to the fits: the traced boundary of a rotated pixel image is not exactly the
    # rotated boundary (sub-pixel differences of the spline fit).
    assert b.probability == pytest.approx(a.probability, abs=0.01)
    assert abs(np.mod(b.theta1 - a.theta1 + 0.5, np.pi) - 0.5) < 1e-9
    with Image.open(files[0]) as img:
        w = img.width
    # np.rot90 then the padding: (row, col) -> (W - 1 - col + 7, row + 19).
    for ia, ib in zip(a.images, b.images, strict=True):
        rc = ia.contact_rc
        expected = np.stack([w - 1 - rc[:, 1] + 7, rc[:, 0] + 19], axis=-1)
        np.testing.assert_allclose(ib.contact_rc, expected, atol=0.5)
        center = np.array([w - 1 - ia.center_rc[1] + 7, ia.center_rc[0] + 19])
        np.testing.assert_allclose(ib.center_rc, center, atol=0.5)
        # Directions turn by the image's rotation (+90 degrees, y up); the jaw modulo pi.
        turn = np.mod(ib.theta1 - ia.theta1 - np.pi / 2 + np.pi / 2, np.pi) - np.pi / 2
        assert abs(turn) < 0.05
        assert ib.width_metric == pytest.approx(ia.width_metric, abs=0.5)


def _json(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_plan_cli_json_frames_and_pixel_size(capsys, images, tmp_path):
    files = sorted(images.glob("bottle-*.png"))
    one = _json(capsys, "plan", *files, *FAST, "--json")
    half = _json(capsys, "plan", *files, *FAST, "--json", "--pixel-size", "0.5")
    assert one["schema_version"] == 2 and set(one["frames"]) >= {"class", "image", "metric"}
    assert one["units"]["angle"] == "rad" and one["settings"]["pixel_size"] == 1.0
    for p, q in zip(one["plans"], half["plans"], strict=True):
        assert q["probability"] == pytest.approx(p["probability"], abs=1e-9)
        np.testing.assert_allclose(q["image"]["center"], p["image"]["center"], atol=1e-6)
        np.testing.assert_allclose(q["metric"]["center"], np.multiply(p["metric"]["center"], 0.5))
        np.testing.assert_allclose(
            q["metric"]["contacts"], np.multiply(p["metric"]["contacts"], 0.5)
        )
        assert q["metric"]["width"] == pytest.approx(p["metric"]["width"] / 2)
        assert p["check"]["lower"] <= p["check"]["probability"] <= p["check"]["upper"]
    ps = [p["probability"] for p in one["plans"]]
    assert ps == sorted(ps, reverse=True)


def test_plan_cli_writes_map_and_plot(capsys, images, tmp_path):
    import xarray as xr

    files = sorted(images.glob("bottle-*.png"))
    nc, png = tmp_path / "where.nc", tmp_path / "plans.png"
    code = main(
        [*map(str, ["plan", *files, *FAST, "--out", nc, "--plot", png, "--target", files[1]])]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "#1 P=" in out and files[1].name in out
    assert xr.load_dataset(nc)["where"].dims == ("y", "x")
    assert png.stat().st_size > 10000


def test_plan_cli_bad_input_exits_2_and_writes_nothing(capsys, images, tmp_path):
    files = sorted(images.glob("bottle-*.png"))
    keys = sorted(images.glob("key-*.png"))
    out = ["--out", tmp_path / "w.nc", "--plot", tmp_path / "p.png"]
    cases = [
        (["--top", "0"], "--top"),
        (["--target", keys[0]], "image of the class"),
        (["--gripper", "three"], "--gripper"),
        (["--resolution", "35", "--gripper", "parallel"], "even"),
        (["--mu", "-1"], "--mu"),
    ]
    for extra, needle in cases:
        code = main([str(a) for a in ["plan", *files, *FAST, *out, *extra]])
        _, err = capsys.readouterr()
        assert code == 2, extra
        assert needle in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_target_outside_the_class_gets_its_own_contacts(images):
    """`--target` with a new image: the plan's image contacts are that image's own ray hits
    (its outline, in its pixels), not the class's; and the CLI states them."""
    from planargrasp.grasp.contacts import contacts_from_rays

    files = sorted(images.glob("bottle-*.png"))
    shapes, target = _load(files[:1]), _load([images / "moved" / files[1].name])[0]
    result = plan_grasps(
        shapes,
        gripper=Gripper.independent(),
        resolution=36,
        top=2,
        rng=0,
        targets=[target],
        search=PlanSearch(n_centers=20, mc_samples=20),
    )
    for plan in result.plans:
        im = plan.images[0]
        assert im.source == target.source and im.contact_xy.shape == (2, 2)
        hit = contacts_from_rays(target.spline, plan.center, np.array([plan.theta1, plan.theta2]))
        expected = target.to_source(hit.point) / target.pixel_size
        np.testing.assert_allclose(im.contact_xy, expected, atol=1e-9)
        # On the target's outline, in its pixels.
        own = target.to_source(target.spline.sample(4096)) / target.pixel_size
        gaps = np.linalg.norm(im.contact_xy[:, None] - own[None], axis=-1).min(axis=1)
        assert np.all(gaps < 0.5)
    out = main(["plan", *map(str, files[:1]), "--target", str(target.source), *FAST, "--json"])
    assert out == 0
