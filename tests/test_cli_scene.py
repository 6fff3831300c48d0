"""``planargrasp scene``: a scene from a mask or a photo, calibrated, and its bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from planargrasp.cli.main import main
from planargrasp.planning.scene import SCENE_SCHEMA


@pytest.fixture()
def scene_png(tmp_path):
    m = np.zeros((200, 300), np.uint8)
    m[40:120, 30:80] = 255
    m[50:110, 150:260] = 255
    path = tmp_path / "scene.png"
    Image.fromarray(m).save(path)
    return path


def test_scene_json_in_the_table_frame(tmp_path, scene_png, capsys):
    jsonschema = pytest.importorskip("jsonschema")
    cal = tmp_path / "cal.json"
    uv = [[0, 0], [300, 0], [300, 200], [0, 200], [150, 100]]
    cal.write_text(json.dumps({"pixels": uv, "table": [[u * 0.5, -v * 0.5] for u, v in uv]}))
    out = tmp_path / "plans.json"
    status = main(["scene", str(scene_png), "--calibration", str(cal), "--out", str(out)])
    text = capsys.readouterr().out
    assert status == 0 and "table frame 'table' in mm" in text and "object 2" in text
    record = json.loads(out.read_text())
    jsonschema.validate(record, SCENE_SCHEMA)
    assert record["calibration"]["rms_error"] < 1e-9
    plan = record["objects"][0]["plans"][0]
    assert plan["width"] == pytest.approx(25.0, abs=0.1)  # the 50 px wide block at 0.5 mm/px


def test_scene_calibration_with_a_lens_undistorts_the_contacts(tmp_path, scene_png, capsys):
    from planargrasp.planning.calibration import LensDistortion

    lens = LensDistortion(fx=300.0, fy=300.0, cx=150.0, cy=100.0, k1=-0.2, p1=1e-3)
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps({"pixel_size": 0.5, "lens": lens.as_dict()}))
    assert main(["scene", str(scene_png), "--calibration", str(cal), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["calibration"]["lens"] == lens.as_dict()
    plan = record["objects"][0]["plans"][0]
    uv = np.array(plan["contacts_rc"])[:, ::-1]
    expected = 0.5 * lens.undistort(uv) * [1, -1]  # pixel_size 0.5, v down = -y
    np.testing.assert_allclose(plan["contacts_table"], expected, atol=1e-9)
    assert not np.allclose(expected, 0.5 * uv * [1, -1], atol=0.05)  # the lens matters here


def test_scene_from_a_photo(tmp_path, capsys):
    yy, xx = np.mgrid[0:200, 0:300]
    gray = 90 + 0.2 * xx + np.random.default_rng(0).normal(scale=2, size=xx.shape)
    gray[40:120, 30:80] += 90
    gray[50:110, 150:260] += 90
    path = tmp_path / "photo.png"
    Image.fromarray(np.clip(gray, 0, 255).astype(np.uint8)).save(path)
    assert main(["scene", str(path), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert [o["area_px"] for o in record["objects"]] == [6600, 4000]  # a photo: by area


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"pixels": [[0, 0], [1, 0], [0, 1]], "table": [[0, 0], [1, 0], [0, 1]]}, "at least 4"),
        (
            {"pixels": [[0, 0], [1, 1], [2, 2], [3, 3]], "table": [[0, 0], [1, 0], [0, 1], [1, 1]]},
            "collinear",
        ),
        ({"pixel_size": -1}, "positive pixel size"),
        ({"pixel_size": 0.5, "lens": {"fx": 100.0, "k1": 0.1}}, "fx, fy, cx, cy required"),
        ({"pixel_size": 0.5, "lens": {"fx": -1.0, "fy": 1, "cx": 0, "cy": 0}}, "focal length"),
        ({"what": 1}, "pixel_size"),
    ],
)
def test_bad_calibration_exit_2_nothing_written(tmp_path, scene_png, capsys, content, message):
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps(content))
    out = tmp_path / "plans.json"
    assert main(["scene", str(scene_png), "--calibration", str(cal), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("planargrasp: error:") and message in err and "Traceback" not in err
    assert not out.exists()


def test_scene_with_no_object_or_a_bad_mask_exit_2(tmp_path, capsys):
    empty = tmp_path / "empty.npy"
    np.save(empty, np.zeros((50, 60), bool))
    assert main(["scene", str(empty)]) == 2
    assert "no object" in capsys.readouterr().err
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((50, 60)))
    assert main(["scene", str(bad)]) == 2
    assert "dtype float64" in capsys.readouterr().err


def test_plan_scene_is_the_scene_command(scene_png, capsys):
    """``plan --scene IMAGE`` (the issue's spelling) runs ``scene IMAGE`` with the same options."""
    argv = ["--top", "1", "--seed", "3", "--json"]
    assert main(["scene", str(scene_png), *argv]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert main(["plan", "--top", "1", f"--scene={scene_png}", "--seed", "3", "--json"]) == 0
    alias = json.loads(capsys.readouterr().out)
    assert main(["plan", "--scene", str(scene_png), *argv]) == 0
    spaced = json.loads(capsys.readouterr().out)
    for doc in (alias, spaced):
        assert [o["plans"] for o in doc["objects"]] == [o["plans"] for o in direct["objects"]]
    assert main(["plan", "--scene", str(scene_png), "extra.png"]) == 2  # images: not both
    assert "unrecognized arguments: extra.png" in capsys.readouterr().err
