"""Robot-ready outputs of ``plan`` (issue 23): calibration, pose, JSON schema 2, CSV, cell files."""

from __future__ import annotations

import csv
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.planning.calibration import calibration_from_dict
from planargrasp.shape.synthetic import write_class

FAST = ["--gripper", "parallel", "--resolution", "36", "--top", "3", "--n-centers", "20"]
FAST += ["--check-samples", "20"]

# A camera looking down at 0.5 mm per pixel, turned 30 degrees, with some perspective.
_A, _YAW = 0.5, math.radians(30.0)
H_TRUE = np.array(
    [
        [_A * math.cos(_YAW), _A * math.sin(_YAW), 200.0],
        [_A * math.sin(_YAW), -_A * math.cos(_YAW), 100.0],
        [2e-4, -1e-4, 1.0],
    ]
)
NOISE_MM = 0.05


def _map(h: np.ndarray, uv: np.ndarray) -> np.ndarray:
    p = np.c_[uv, np.ones(len(uv))] @ h.T
    return p[:, :2] / p[:, 2:]


@pytest.fixture(scope="module")
def keys(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    folder = tmp_path_factory.mktemp("keys")
    return [str(p) for p in write_class(folder, "key", n=4, rng=2, size=128)]


def _pairs(noise: float, rng: int = 7) -> tuple[np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.linspace(0, 127, 6), np.linspace(0, 127, 5))
    uv = np.c_[u.ravel(), v.ravel()]
    xy = _map(H_TRUE, uv) + np.random.default_rng(rng).normal(0, noise, uv.shape)
    return uv, xy


@pytest.fixture(scope="module")
def calibration_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    uv, xy = _pairs(NOISE_MM)
    path = tmp_path_factory.mktemp("cal") / "camera.json"
    data = {"pixels": uv.tolist(), "table": xy.tolist(), "units": "mm", "frame_id": "table"}
    path.write_text(json.dumps(data))
    return path


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _json(capsys, *argv) -> dict:
    code, out, err = _run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out, parse_constant=pytest.fail)  # strict: no NaN or Infinity


@pytest.fixture(scope="module")
def schema() -> dict:
    text = resources.files("planargrasp.planning").joinpath("plan.schema.json").read_text()
    return json.loads(text)


def _numbers(doc) -> list[float]:
    if isinstance(doc, dict):
        return [v for x in doc.values() for v in _numbers(x)]
    if isinstance(doc, list):
        return [v for x in doc for v in _numbers(x)]
    return [doc] if isinstance(doc, float | int) and not isinstance(doc, bool) else []


# ----------------------------------------------------------------------------- calibration


def test_fitted_map_is_within_the_noise_and_reports_it(calibration_file):
    cal = calibration_from_dict(json.loads(calibration_file.read_text()))
    u, v = np.meshgrid(np.linspace(10, 117, 9), np.linspace(10, 117, 9))
    uv = np.c_[u.ravel(), v.ravel()]
    err = np.linalg.norm(cal.table_from_pixels(uv) - _map(H_TRUE, uv), axis=1)
    assert err.max() < 3 * NOISE_MM  # the fit averages the noise of 30 pairs
    assert 0.3 * NOISE_MM < cal.rms_error < 3 * NOISE_MM and cal.n_points == 30
    assert cal.max_error >= cal.rms_error


def test_plan_table_pose_equals_the_known_pose(keys, calibration_file, capsys):
    doc = _json(capsys, "plan", *keys, *FAST, "--calibration", calibration_file)
    assert doc["settings"]["frame"] == "table" and doc["output_frame"]["frame_id"] == "table"
    assert doc["settings"]["calibration"]["n_points"] == 30
    assert 0 < doc["settings"]["calibration"]["rms_error"] < 3 * NOISE_MM
    assert doc["units"]["output"] == "mm"
    assert doc["plans"]
    for p in doc["plans"]:
        truth = _map(H_TRUE, np.array(p["image"]["contacts_rc"])[:, ::-1])  # (u, v) = (col, row)
        pos = p["pose"]["position"]
        assert np.hypot(pos["x"] - truth.mean(0)[0], pos["y"] - truth.mean(0)[1]) < 0.5
        axis = truth[1] - truth[0]
        turn = math.remainder(p["yaw"] - math.atan2(axis[1], axis[0]), 2 * math.pi)
        assert abs(math.degrees(turn)) < 0.2
        assert p["width"] == pytest.approx(np.hypot(*axis), abs=0.5)
        np.testing.assert_allclose(p["contacts"], truth, atol=0.5)
        q = p["pose"]["orientation"]  # the yaw about the table normal
        assert q["x"] == q["y"] == 0.0
        assert math.atan2(q["z"], q["w"]) * 2 == pytest.approx(p["yaw"], abs=1e-9)
        assert p["approach"] == {"x": 0.0, "y": 0.0, "z": -1.0}
        assert p["pose"]["frame_id"] == "table" and p["pose"]["position"]["z"] == 0.0


def test_a_pixel_size_calibration_is_a_similarity_of_the_image_frame(keys, tmp_path, capsys):
    """Top-down camera, 0.25 mm/px, turned 40 degrees: yaw turns by 40, lengths scale by 0.25."""
    path = tmp_path / "down.json"
    path.write_text(json.dumps({"pixel_size": 0.25, "origin": [300, 50], "yaw": 0.7}))
    doc = _json(capsys, "plan", *keys, *FAST, "--calibration", path)
    c, s = math.cos(0.7), math.sin(0.7)
    for p in doc["plans"]:
        rc = np.array(p["image"]["contacts_rc"])
        table = np.array([300.0, 50.0]) + (0.25 * np.c_[rc[:, 1], -rc[:, 0]]) @ [[c, s], [-s, c]]
        np.testing.assert_allclose(p["contacts"], table, atol=1e-9)
        (x1, y1), (x2, y2) = p["image"]["contacts"]  # the image frame (y up) turned by the yaw
        turn = math.remainder(p["yaw"] - math.atan2(y2 - y1, x2 - x1) - 0.7, 2 * math.pi)
        assert abs(turn) < 1e-9
        assert p["width"] == pytest.approx(0.25 * math.hypot(x2 - x1, y2 - y1), rel=1e-9)
        assert p["opening"] == pytest.approx(0.25 * p["image"]["opening"], rel=1e-9)


def test_the_calibration_file_is_the_one_scene_reads(calibration_file, tmp_path):
    """`plan` and `scene` read calibration files with the one reader, lens included."""
    from planargrasp.cli import scene
    from planargrasp.cli._cell import read_calibration

    assert scene.read_calibration is read_calibration
    lens = {"fx": 500.0, "fy": 500.0, "cx": 64.0, "cy": 64.0, "k1": -0.1}
    cell = {"pixel_size": 0.25, "origin": [5, 6], "yaw": 0.3}
    plain, curved = tmp_path / "plain.json", tmp_path / "lens.json"
    plain.write_text(json.dumps(cell))
    curved.write_text(json.dumps({**cell, "lens": lens}))
    a, b = read_calibration(str(plain)), read_calibration(str(curved))
    corner, middle = np.array([[0.0, 0.0]]), np.array([[64.0, 64.0]])
    np.testing.assert_allclose(a.table_from_pixels(middle), b.table_from_pixels(middle))
    assert np.abs(a.table_from_pixels(corner) - b.table_from_pixels(corner)).max() > 0.01


def test_reprojection_error_sets_the_default_pose_noise(keys, tmp_path, capsys):
    uv, xy = _pairs(2.0, rng=3)  # 2 mm of noise: rms / sqrt(2) is about 2.8 px at 0.5 mm/px
    path = tmp_path / "rough.json"
    path.write_text(json.dumps({"pixels": uv.tolist(), "table": xy.tolist()}))
    doc = _json(capsys, "plan", *keys, *FAST, "--calibration", path)
    s = doc["settings"]
    cal = calibration_from_dict(json.loads(path.read_text()))
    expected = cal.rms_error / math.sqrt(2) / float(cal.scale_at([63.5, 63.5]))
    assert expected > 1.5
    assert s["pose_noise"]["translation_std"] == pytest.approx(expected, rel=1e-6)
    assert s["pose_noise_from"].startswith("calibration: RMS")
    given = _json(capsys, "plan", *keys, *FAST, "--calibration", path, "--pose-noise", "1")
    assert given["settings"]["pose_noise"]["translation_std"] == pytest.approx(1.0)
    assert given["settings"]["pose_noise_from"] == "options"
    fine = _json(capsys, "plan", *keys, *FAST)
    assert fine["settings"]["pose_noise"]["translation_std"] == pytest.approx(1.0)


# ----------------------------------------------------------------------------- JSON, CSV, text


@pytest.mark.parametrize("frame", ["image", "metric", "table"])
def test_json_matches_the_shipped_schema(keys, calibration_file, schema, frame, capsys):
    jsonschema = pytest.importorskip("jsonschema")
    extra = ["--calibration", calibration_file] if frame == "table" else []
    extra += ["--pixel-size", "0.5"] if frame == "metric" else []
    doc = _json(capsys, "plan", *keys, *FAST, "--frame", frame, *extra)
    jsonschema.validate(doc, schema)
    assert doc["schema_version"] == 2 and doc["settings"]["frame"] == frame
    assert all(math.isfinite(v) for v in _numbers(doc))
    units = {"image": "pixel", "metric": "mm", "table": "mm"}[frame]
    assert doc["output_frame"]["units"] == units and doc["units"]["output"] == units
    for p in doc["plans"]:
        q = p["pose"]["orientation"]
        assert math.hypot(q["x"], q["y"], q["z"], q["w"]) == pytest.approx(1.0)
        a = p["approach"]
        assert math.hypot(a["x"], a["y"], a["z"]) == pytest.approx(1.0)
        assert p["frame"] == {"frame_id": frame, "units": units}
        iv = p["probability_interval"]
        assert iv["lower"] <= p["check"]["probability"] <= iv["upper"]
        assert iv["confidence"] == doc["settings"]["confidence"]
    if frame == "image":  # the pose in the image frame is the image block's contacts' midpoint
        for p in doc["plans"]:
            mid = np.mean(p["image"]["contacts"], axis=0)
            pos = p["pose"]["position"]
            assert [pos["x"], pos["y"]] == pytest.approx(mid.tolist(), abs=1e-9)
    if frame == "metric":
        for p in doc["plans"]:
            np.testing.assert_allclose(p["contacts"], p["metric"]["contacts"], atol=1e-9)
    broken = json.loads(json.dumps(doc))
    del broken["plans"][0]["pose"]
    with pytest.raises(jsonschema.ValidationError, match="'pose' is a required property"):
        jsonschema.validate(broken, schema)


def test_csv_has_one_plan_per_row(keys, calibration_file, tmp_path, capsys):
    out = tmp_path / "plans.csv"
    doc = _json(capsys, "plan", *keys, *FAST, "--calibration", calibration_file, "--csv", out)
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(doc["plans"]) >= 2
    for row, p in zip(rows, doc["plans"], strict=True):
        assert int(row["rank"]) == p["rank"]
        assert row["frame_id"] == "table" and row["units"] == "mm"
        assert float(row["probability"]) == pytest.approx(p["probability"], rel=1e-5)
        assert float(row["lower"]) == pytest.approx(p["probability_interval"]["lower"], rel=1e-5)
        assert float(row["upper"]) == pytest.approx(p["probability_interval"]["upper"], rel=1e-5)
        assert float(row["x"]) == pytest.approx(p["pose"]["position"]["x"], abs=1e-6)
        assert float(row["y"]) == pytest.approx(p["pose"]["position"]["y"], abs=1e-6)
        assert math.radians(float(row["yaw_deg"])) == pytest.approx(p["yaw"], abs=1e-7)
        assert float(row["width"]) == pytest.approx(p["width"], abs=1e-6)
        got = [float(row[k]) for k in ("contact1_x", "contact1_y", "contact2_x", "contact2_y")]
        np.testing.assert_allclose(got, np.ravel(p["contacts"]), atol=1e-6)
    assert [f.name for f in tmp_path.iterdir()] == ["plans.csv"]  # no temporary left


def test_text_names_its_frame_and_prints_the_contacts(keys, calibration_file, capsys):
    code, out, err = _run(capsys, "plan", *keys, *FAST, "--calibration", calibration_file)
    assert code == 0, err
    lines = out.splitlines()
    frame = [ln for ln in lines if ln.startswith("frame ")]
    assert len(frame) == 1 and "frame table" in frame[0] and "lengths in mm" in frame[0]
    plans = [ln for ln in lines if ln.startswith("#")]
    assert len(plans) == 3
    doc = _json(capsys, "plan", *keys, *FAST, "--calibration", calibration_file)
    for line, p in zip(plans, doc["plans"], strict=True):
        (c1x, c1y), (c2x, c2y) = p["contacts"]
        assert f"contacts ({c1x:.2f}, {c1y:.2f}) ({c2x:.2f}, {c2y:.2f})" in line
        assert f"yaw={math.degrees(p['yaw']):.2f}" in line and "row, col" not in line
    code, out, _ = _run(capsys, "plan", *keys, *FAST)  # no calibration: the image frame, named
    assert code == 0 and "frame image (target image in pixels: x = col, y = H - 1 - row" in out


# ----------------------------------------------------------------------------- cell files

CELL = """\
pixel_size = 0.5

[gripper]
kind = "parallel"
units = "mm"
finger_radius = 1.5
opening = [0.0, 40.0]

[noise]
variance = 0.1
pose_sigma = 0.25

[metric]
mu = 0.5

[output]
frame = "metric"
"""


def test_cell_sets_the_options(keys, tmp_path, capsys):
    cell = tmp_path / "cell.toml"
    cell.write_text(CELL)
    doc = _json(capsys, "plan", *keys, *FAST[2:], "--cell", cell)
    s = doc["settings"]
    assert s["gripper"] == "parallel" and s["finger_radius"] == 1.5 and s["opening"] == [0, 40]
    assert s["variance"] == 0.1 and s["mu"] == 0.5 and s["pixel_size"] == 0.5
    assert s["pose_noise"]["translation_std"] == pytest.approx(0.25)
    assert s["frame"] == "metric" and doc["output_frame"]["frame_id"] == "metric"
    assert s["cell"]["text"] == CELL and s["cell"]["overridden"] == []
    assert set(s["cell"]["applied"]) >= {"--pixel-size", "[gripper]", "--variance", "--mu"}


def test_given_options_win_over_the_cell(keys, tmp_path, capsys):
    cell = tmp_path / "cell.toml"
    cell.write_text(CELL)
    argv = ["plan", *keys, *FAST[2:], "--cell", cell, "--mu", "1", "--variance", "0.05"]
    doc = _json(capsys, *argv, "--frame", "image", "--finger-radius", "0")
    s = doc["settings"]
    assert s["mu"] == 1.0 and s["variance"] == 0.05  # the defaults, typed: they still win
    assert s["finger_radius"] == 0 and s["opening"] == [0, 40]  # only the radius overridden
    assert s["frame"] == "image" and s["pixel_size"] == 0.5
    assert set(s["cell"]["overridden"]) == {"--mu", "--variance", "--frame", "--finger-radius"}
    other = _json(capsys, "plan", *keys, *FAST, "--cell", cell)  # --gripper: not the cell's
    assert (
        other["settings"]["finger_radius"] == 0
        and "[gripper]" in other["settings"]["cell"]["overridden"]
    )


def test_a_run_repeats_from_its_output_alone(keys, tmp_path, capsys):
    import xarray as xr

    cell = tmp_path / "cell.toml"
    cell.write_text(CELL)
    where = tmp_path / "where.nc"
    page = tmp_path / "view.html"
    argv = ["plan", *keys, *FAST[2:], "--cell", cell, "--out", where, "--html", page]
    first = _json(capsys, *argv)
    with xr.open_dataset(where) as ds:
        assert ds.attrs["cell_text"] == CELL and ds.attrs["output_frame"] == "metric"
    assert json.dumps(CELL)[1:-1] in page.read_text()  # the page's settings hold it too
    again = tmp_path / "again.toml"
    again.write_text(first["settings"]["cell"]["text"])
    second = _json(capsys, "plan", *keys, *FAST[2:], "--cell", again)
    assert [p["probability"] for p in second["plans"]] == [p["probability"] for p in first["plans"]]
    assert [p["pose"] for p in second["plans"]] == [p["pose"] for p in first["plans"]]


def test_cell_calibration_table_states_plans_in_the_table(keys, calibration_file, tmp_path, capsys):
    data = json.loads(calibration_file.read_text())
    cell = tmp_path / "cell.toml"
    cell.write_text(f"[calibration]\npixels = {data['pixels']}\ntable = {data['table']}\n")
    by_cell = _json(capsys, "plan", *keys, *FAST, "--cell", cell)
    by_file = _json(capsys, "plan", *keys, *FAST, "--calibration", calibration_file)
    assert by_cell["settings"]["frame"] == "table"
    assert [p["pose"] for p in by_cell["plans"]] == [p["pose"] for p in by_file["plans"]]
    path = tmp_path / "by-path.toml"
    path.write_text(f'calibration = "{calibration_file}"\n')
    by_path = _json(capsys, "plan", *keys, *FAST, "--cell", path)
    assert [p["pose"] for p in by_path["plans"]] == [p["pose"] for p in by_file["plans"]]


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        (
            "few.json",
            json.dumps({"pixels": [[0, 0], [1, 0], [0, 1]], "table": [[0, 0]] * 3}),
            "at least 4 point pairs",
        ),
        (
            "line.json",
            json.dumps(
                {
                    "pixels": [[0, 0], [1, 1], [2, 2], [3, 3]],
                    "table": [[0, 0], [1, 0], [0, 1], [1, 1]],
                }
            ),
            "collinear",
        ),
        (
            "flip.json",
            json.dumps(
                {
                    "pixels": [[0, 0], [100, 0], [100, 100], [0, 100]],
                    "table": [[0, 0], [100, 0], [0, 100], [100, 100]],
                }
            ),
            "degenerate homography",
        ),
        ("size.json", json.dumps({"pixel_size": -1}), "expected a positive pixel size"),
        ("broken.json", "{", "cannot read the calibration"),
    ],
)
def test_bad_calibration_exits_2_with_nothing_written(keys, tmp_path, capsys, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    argv = ["plan", *keys, *FAST, "--calibration", path, "--csv", out / "p.csv"]
    code, stdout, err = _run(capsys, *argv, "--out", out / "w.nc")
    assert code == 2 and stdout == ""
    assert err.startswith(f"planargrasp: error: {path}: ") and match in err, err
    assert "Traceback" not in err and list(out.iterdir()) == []


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[gripper\n", "expected a TOML file, got a syntax error"),
        ("colour = 1\n", "unknown key 'colour'"),
        ("[metric]\nmuu = 1\n", "unknown key 'metric.muu'"),
        ("[metric]\nmu = -1\n", "key 'metric.mu': expected a finite number > 0, got -1"),
        ("[metric]\nfriction = 'normal:x'\n", "key 'metric.friction'"),
        ("[noise]\nvariance = 'big'\n", "key 'noise.variance'"),
        ("[noise]\nno_pose_noise = true\npose_sigma = 1\n", "key 'noise.no_pose_noise'"),
        ("[output]\nframe = 'robot'\n", "key 'output.frame': expected one of"),
        ("[gripper]\nkind = 'claw'\n", "key 'gripper.kind'"),
        ("[gripper]\nfinger_radius = 2\n", "key 'gripper.units'"),
        ("[gripper]\nvariance = 0.1\n", "key 'gripper.variance'"),
        ("[calibration]\npixels = [[0, 0]]\ntable = [[0, 0]]\n", "at least 4 point pairs"),
        ("[calibration]\npixel_size = 0.5\nunits = 3\n", "key 'calibration.units'"),
        ("calibration = 'missing.json'\n", "key 'calibration'"),
        ("pixel_size = 0\n", "key 'pixel_size'"),
    ],
)
def test_bad_cell_names_file_and_key(keys, tmp_path, capsys, text, match):
    cell = tmp_path / "cell.toml"
    cell.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    argv = ["plan", *keys, *FAST[2:], "--cell", cell, "--csv", out / "p.csv", "--out", out / "w.nc"]
    code, stdout, err = _run(capsys, *argv)
    assert code == 2 and stdout == "" and "Traceback" not in err
    assert err.startswith(f"planargrasp: error: {cell}: ") and match in err, err
    assert list(out.iterdir()) == []


def test_missing_cell_and_table_frame_without_calibration(keys, tmp_path, capsys):
    code, _, err = _run(capsys, "plan", *keys, *FAST, "--cell", tmp_path / "none.toml")
    assert code == 2 and "expected a cell file (TOML), got no such file" in err
    csv_out = tmp_path / "p.csv"
    code, _, err = _run(capsys, "plan", *keys, *FAST, "--frame", "table", "--csv", csv_out)
    assert code == 2 and err.startswith("planargrasp: error: --frame: expected a calibration")
    assert not csv_out.exists()
    code, _, err = _run(capsys, "plan", *keys, *FAST, "--csv", tmp_path / "p.txt")
    assert code == 2 and "--csv" in err and not (tmp_path / "p.txt").exists()


def test_a_failed_csv_keeps_the_old_file_and_writes_nothing_else(
    keys, tmp_path, capsys, monkeypatch
):
    import planargrasp.planning._export as export
    from planargrasp.errors import InputError

    old = tmp_path / "p.csv"
    old.write_text("old\n")

    def broken(plans):
        raise InputError("a row cannot be written", source="--csv")

    monkeypatch.setattr(export, "plan_csv_rows", broken)
    code, out, err = _run(capsys, "plan", *keys, *FAST, "--csv", old, "--out", tmp_path / "w.nc")
    assert code == 2 and out == "" and "a row cannot be written" in err
    assert old.read_text() == "old\n" and sorted(f.name for f in tmp_path.iterdir()) == ["p.csv"]


def test_without_a_check_the_interval_is_the_grid_error(keys, schema, capsys):
    jsonschema = pytest.importorskip("jsonschema")
    doc = _json(capsys, "plan", *keys, *FAST[:-2], "--check-samples", "0")
    jsonschema.validate(doc, schema)
    for p in doc["plans"]:
        iv = p["probability_interval"]
        assert iv["method"] == "grid error" and iv["confidence"] is None
        assert iv["upper"] == pytest.approx(p["probability"] + p["discretization_error"])
        assert iv["lower"] == pytest.approx(max(0.0, p["probability"] - p["discretization_error"]))
