"""The gripper on the command line: ``--gripper`` (kinds and presets), ``--finger-radius``,
``--opening``, ``--gripper-file`` on ``map``, ``best``, ``plan`` and ``batch``; the units rule
(``--pixel-size``), what every output records, and bad input (exit 2, nothing written)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from planargrasp.cli._metric_options import gripper_request
from planargrasp.cli.main import build_parser, main
from planargrasp.cli.outputs import TEMP_PREFIX
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.synthetic import write_class

FAST_MAP = ("--estimator", "mc", "--resolution", "16", "--n-samples", "30", "--no-progress")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "Traceback" not in out
    return code, out, err


def _args(*argv: str):
    return build_parser().parse_args(["map", "x.png", *argv])


def _toml(tmp_path: Path, text: str, name: str = "g.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------ the units rule (no work)


def test_lengths_are_pixels_without_pixel_size_and_its_unit_with_it():
    r = gripper_request(
        _args("--gripper", "parallel", "--finger-radius", "3", "--opening", "0,120")
    )
    assert r.gripper == Gripper.parallel(finger_radius=3.0, opening=(0.0, 120.0))
    assert r.unit == "pixel" and r.name is None
    assert r.settings()["opening"] == [0.0, 120.0] and r.settings()["gripper_units"] == "pixel"
    mm = gripper_request(_args("--finger-radius", "3", "--pixel-size", "0.1"))
    assert mm.gripper.finger_radius == 3.0 and mm.unit == "mm"
    assert mm.settings()["opening"] == [0.0, None]  # strict JSON: no upper limit is null
    assert mm.attrs()["opening_max"] == "none"


def test_a_preset_is_in_mm_and_needs_pixel_size():
    r = gripper_request(_args("--gripper", "robotiq-2f-85", "--pixel-size", "0.1"))
    assert r.gripper == Gripper.from_preset("robotiq-2f-85")
    assert (r.unit, r.name, r.origin) == ("mm", "robotiq-2f-85", "--gripper robotiq-2f-85")
    assert r.describe() == "parallel jaw robotiq-2f-85, fingertip radius 11 mm, opening 0 to 85 mm"
    # --pixel-size 1 given is 1 mm per pixel (not "no pixel size")
    assert gripper_request(_args("--gripper", "franka-hand", "--pixel-size", "1")).unit == "mm"
    with pytest.raises(Exception, match=r"--pixel-size: expected --pixel-size .*robotiq-2f-85"):
        gripper_request(_args("--gripper", "robotiq-2f-85"))
    # every mm length replaced by pixels: nothing metric is left
    px = gripper_request(
        _args("--gripper", "robotiq-2f-85", "--finger-radius", "4", "--opening", "0,50")
    )
    assert px.gripper == Gripper.parallel(finger_radius=4.0, opening=(0.0, 50.0))
    assert px.origin == "--gripper robotiq-2f-85 --finger-radius --opening"


def test_a_gripper_file_with_the_options_over_it(tmp_path):
    px = _toml(tmp_path, 'kind = "parallel"\nunits = "px"\nfinger_radius = 6\nvariance = 0.2\n')
    r = gripper_request(_args("--gripper-file", str(px), "--pixel-size", "0.5"))
    assert r.gripper == Gripper.parallel(variance=0.2, finger_radius=3.0)  # 6 px of 0.5 mm
    assert r.unit == "mm"
    r = gripper_request(_args("--gripper-file", str(px), "--variance", "0.05"))
    assert r.gripper.variance == 0.05  # a given --variance wins over the file's
    r = gripper_request(_args("--gripper-file", str(px), "--opening", "1,2"))
    assert r.gripper.finger_radius == 6.0 and r.gripper.opening == (1.0, 2.0)
    mm = _toml(tmp_path, 'preset = "franka-hand"\nname = "lab"\n', "mm.toml")
    with pytest.raises(Exception, match="--pixel-size: expected --pixel-size"):
        gripper_request(_args("--gripper-file", str(mm)))
    r = gripper_request(_args("--gripper-file", str(mm), "--pixel-size", "0.2"))
    assert r.name == "lab" and r.unit == "mm" and r.gripper == Gripper.from_preset("franka-hand")


def test_the_gripper_options_are_on_every_estimating_subcommand():
    parser = build_parser()
    for argv in (["map"], ["best"], ["plan"], ["batch", "data", "--out", "s"]):
        args = parser.parse_args([*argv, "--finger-radius", "2", "--opening", "0,9"])
        assert args.finger_radius == 2.0 and args.opening == (0.0, 9.0)
        assert args.gripper_file is None


# ------------------------------------------------------------- bad input: exit 2, no output


@pytest.fixture(scope="module")
def bottles(tmp_path_factory):
    d = tmp_path_factory.mktemp("class")
    write_class(d, "bottle", n=2, rng=1)
    return sorted(d.glob("bottle-*.png"))


def _leftovers(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.startswith(TEMP_PREFIX)]


@pytest.mark.parametrize(
    "options, needle",
    [
        (["--finger-radius", "-1"], "argument --finger-radius: expected a number >= 0, got -1"),
        (["--finger-radius", "nan"], "argument --finger-radius: expected a finite number"),
        (["--finger-radius", "inf"], "argument --finger-radius: expected a finite number"),
        (["--opening", "90,10"], "argument --opening: expected 0 <= MIN <= MAX, got MIN 90 and"),
        (["--opening", "-1,10"], "argument --opening: expected 0 <= MIN <= MAX"),
        (["--opening", "85"], "argument --opening: expected MIN,MAX (two numbers, e.g. 0,85)"),
        (["--opening", "a,b"], "argument --opening: expected MIN,MAX"),
        (["--opening", "0,inf"], "argument --opening: expected finite MIN,MAX"),
        (["--gripper", "robotiq-2f-86"], "argument --gripper: invalid choice: 'robotiq-2f-86'"),
        (["--gripper", "robotiq-2f-85"], "--pixel-size: expected --pixel-size (the images' mm"),
        (["--gripper", "franka-hand", "--finger-radius", "2"], "with --gripper franka-hand"),
    ],
)
@pytest.mark.parametrize("command", ["map", "best", "plan"])
def test_bad_gripper_options_are_refused_and_nothing_is_written(
    capsys, bottles, tmp_path, command, options, needle
):
    precious = tmp_path / "out.nc"
    precious.write_text("precious")
    out = ["--out", precious] if command != "best" else []
    code, stdout, err = run(capsys, command, *bottles, *options, *out)
    assert code == 2 and needle in err, err
    assert stdout == "" and precious.read_text() == "precious" and not _leftovers(tmp_path)


@pytest.mark.parametrize(
    "text, needle",
    [
        (None, "--gripper-file: {path}: expected a gripper file (TOML), got no such file"),
        ("kind = parallel\n", "--gripper-file: {path}: expected a TOML file, got a syntax error"),
        ("radius = 3\n", "--gripper-file: {path}: unknown key 'radius' (expected keys: name,"),
        ('units = "px"\nfinger_radius = -2\n', "{path}: key 'finger_radius': expected a finite"),
        ('units = "px"\nopening = [9, 1]\n', "{path}: key 'opening': expected w_min <= w_max"),
        ('units = "mm"\nfinger_radius = 5\n', "--pixel-size: expected --pixel-size"),
    ],
)
@pytest.mark.parametrize("command", ["map", "plan", "batch"])
def test_a_bad_gripper_file_is_named_and_nothing_is_written(
    capsys, bottles, tmp_path, command, text, needle
):
    path = tmp_path / "grip.toml"
    if text is not None:
        path.write_text(text)
    if command == "batch":
        store = tmp_path / "store"
        argv = ["batch", bottles[0].parent, "--out", store, "--gripper-file", path]
        code, stdout, err = run(capsys, *argv)
        assert not store.exists()
    else:
        precious = tmp_path / "out.nc"
        precious.write_text("precious")
        argv = [command, *bottles, "--gripper-file", path, "--out", precious]
        code, stdout, err = run(capsys, *argv)
        assert precious.read_text() == "precious"
    assert code == 2 and needle.format(path=path) in err, err
    assert err.startswith("planargrasp: error: ") and not _leftovers(tmp_path)


def test_gripper_and_gripper_file_together_are_refused(capsys, bottles, tmp_path):
    path = _toml(tmp_path, 'kind = "parallel"\n')
    code, _, err = run(capsys, "map", *bottles, "--gripper", "parallel", "--gripper-file", path)
    assert code == 2 and "--gripper-file: give --gripper or --gripper-file, not both" in err


def test_batch_refuses_a_file_of_another_kind_than_grippers(capsys, bottles, tmp_path):
    path = _toml(tmp_path, 'kind = "parallel"\n')
    store = tmp_path / "store"
    argv = ["batch", bottles[0].parent, "--out", store, "--gripper-file", path]
    code, _, err = run(capsys, *argv, "--grippers", "independent")
    assert code == 2 and "is a parallel gripper, --grippers asks for independent" in err
    assert not store.exists()


# ------------------------------------------------------- end to end on a small MPEG-7 class


@pytest.fixture(scope="module")
def keys(mpeg7_dir):
    return [mpeg7_dir / f"key-{i}.png" for i in (1, 2, 3)]


def _map_json(capsys, images, *options) -> dict:
    code, out, err = run(capsys, "map", *images, *FAST_MAP, "--json", *options)
    assert code == 0, err
    return json.loads(out)


def test_map_records_the_gripper_and_an_opening_below_the_object_fails(capsys, keys, tmp_path):
    point = _map_json(capsys, keys, "--gripper", "parallel")
    assert point["settings"]["finger_radius"] == 0.0 and point["settings"]["opening"] == [0, None]
    assert point["centers"][0]["integrated"] > 0.05
    out = tmp_path / "maps.nc"
    narrow = _map_json(
        capsys,
        keys,
        "--gripper",
        "parallel",
        "--finger-radius",
        "2",
        "--opening",
        "0,1",
        "--out",
        out,
    )
    s = narrow["settings"]
    assert (s["gripper"], s["finger_radius"], s["opening"], s["gripper_units"]) == (
        "parallel",
        2.0,
        [0.0, 1.0],
        "pixel",
    )
    assert s["gripper_from"] == "--gripper parallel --finger-radius --opening"
    assert narrow["centers"][0]["integrated"] == 0.0  # no key is 1 px wide: nothing closes
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.attrs["finger_radius"] == 2.0 and ds.attrs["opening_max"] == 1.0
        assert ds.attrs["opening_min"] == 0.0 and ds.attrs["gripper_units"] == "pixel"
        assert float(ds["probability"].max()) == 0.0
    code, text, _ = run(capsys, "map", *keys, *FAST_MAP, "--finger-radius", "2", "--opening", "0,1")
    assert code == 0
    assert "gripper: independent fingers, fingertip radius 2 px, opening 0 to 1 px" in text


def test_a_preset_with_pixel_size_is_the_same_as_its_lengths_given(capsys, keys, tmp_path):
    preset = _map_json(capsys, keys, "--gripper", "robotiq-2f-85", "--pixel-size", "0.25")
    s = preset["settings"]
    assert (s["gripper_name"], s["finger_radius"], s["opening"], s["gripper_units"]) == (
        "robotiq-2f-85",
        11.0,
        [0.0, 85.0],
        "mm",
    )
    given = _map_json(
        capsys,
        keys,
        "--gripper",
        "parallel",
        "--finger-radius",
        "11",
        "--opening",
        "0,85",
        "--pixel-size",
        "0.25",
    )
    assert preset["centers"] == given["centers"]
    # the same gripper in pixels of the images, through a file: 44 px = 11 mm at 0.25 mm/px
    path = _toml(
        tmp_path, 'kind = "parallel"\nunits = "px"\nfinger_radius = 44\nopening = [0, 340]\n'
    )
    from_file = _map_json(capsys, keys, "--gripper-file", path, "--pixel-size", "0.25")
    assert from_file["settings"]["finger_radius"] == 11.0
    assert from_file["centers"] == given["centers"]
    # and the same lengths without the pixel size are 4 times larger on the keys: P changes
    pixels = _map_json(
        capsys, keys, "--gripper", "parallel", "--finger-radius", "11", "--opening", "0,85"
    )
    assert pixels["settings"]["gripper_units"] == "pixel"
    assert pixels["centers"][0]["integrated"] != given["centers"][0]["integrated"]


def test_best_records_the_gripper(capsys, keys):
    code, out, err = run(
        capsys,
        "best",
        *keys,
        *FAST_MAP,
        "--gripper",
        "parallel",
        "--opening",
        "0,400",
        "--top",
        "2",
        "--json",
    )
    assert code == 0, err
    settings = json.loads(out)["settings"]
    assert settings["opening"] == [0.0, 400.0] and settings["gripper"] == "parallel"
    assert math.isfinite(settings["variance"]) and settings["gripper_units"] == "pixel"


FAST_PLAN = ("--resolution", "32", "--n-centers", "50", "--check-samples", "20", "--top", "3")


def _plan_json(capsys, images, *options) -> dict:
    code, out, err = run(capsys, "plan", *images, *FAST_PLAN, "--json", *options)
    assert code == 0, err
    return json.loads(out)


def test_plan_with_fingertips_and_an_opening_records_them(capsys, keys, tmp_path):
    out = tmp_path / "where.nc"
    tips = ("--gripper", "parallel", "--finger-radius", "3", "--opening", "0,120")
    doc = _plan_json(capsys, keys, *tips, "--out", out)
    s = doc["settings"]
    assert (s["finger_radius"], s["opening"], s["gripper_units"]) == (3.0, [0.0, 120.0], "pixel")
    assert doc["plans"] and doc["plans"][0]["probability"] > 0.5
    for p in doc["plans"]:  # contacts beyond the fingertip centers' span (120 + 2 r): P = 0
        if p["metric"]["width"] is not None and p["metric"]["width"] > 120 + 2 * 3:
            assert p["probability"] == 0.0
    widths = [p["metric"]["width"] for p in doc["plans"] if p["probability"] > 0.5]
    assert widths and all(w is None or w <= 120 + 2 * 3 for w in widths)
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.attrs["finger_radius"] == 3.0 and ds.attrs["opening_max"] == 120.0
        assert ds.attrs["gripper_from"] == "--gripper parallel --finger-radius --opening"
    code, text, _ = run(capsys, "plan", *keys, *FAST_PLAN, *tips)
    assert code == 0 and "gripper: parallel jaw, fingertip radius 3 px, opening 0 to 120 px" in text
    # an opening narrower than every key: no plan closes
    closed = _plan_json(capsys, keys, "--gripper", "parallel", "--opening", "0,1")
    assert all(p["probability"] == 0.0 for p in closed["plans"])
    assert all(p["check"]["probability"] == 0.0 for p in closed["plans"])


def test_plan_with_a_preset_and_pixel_size_states_mm(capsys, keys):
    doc = _plan_json(capsys, keys, "--gripper", "robotiq-2f-85", "--pixel-size", "0.5")
    s = doc["settings"]
    assert (s["gripper"], s["gripper_name"], s["gripper_units"], s["pixel_size"]) == (
        "parallel",
        "robotiq-2f-85",
        "mm",
        0.5,
    )
    assert s["finger_radius"] == 11.0 and s["opening"] == [0.0, 85.0]
    for p in doc["plans"]:  # widths in mm: beyond the stroke and the two pads, P = 0
        if p["metric"]["width"] is not None and p["metric"]["width"] > 85 + 2 * 11:
            assert p["probability"] == 0.0


def test_batch_records_the_gripper_in_its_settings_and_pieces(capsys, bottles, tmp_path):
    import xarray as xr

    store = tmp_path / "store"
    argv = ["batch", bottles[0].parent, "--out", store, "--grippers", "parallel"]
    options = ["--finger-radius", "2", "--opening", "0,300", "--resolution", "16", "--workers", "1"]
    code, _, err = run(capsys, *argv, *options, "--no-progress")
    assert code == 0, err
    settings = json.loads((store / "settings.json").read_text())["settings"]
    assert settings["finger_radius"] == 2.0 and settings["opening"] == [0.0, 300.0]
    assert settings["fit"]["pixel_size"] == 1.0  # the lengths are in pixels
    (piece,) = sorted((store / "maps").glob("*.nc"))
    with xr.open_dataset(piece, engine="h5netcdf") as ds:
        recorded = json.loads(ds.attrs["batch_settings"])
    assert recorded["finger_radius"] == 2.0 and recorded["opening"] == [0.0, 300.0]


def test_the_atlas_settings_line_states_the_gripper_lengths():
    from planargrasp.batch.settings import gripper_note

    assert gripper_note({"finger_radius": 0.0, "opening": [0.0, None]}) == ""
    assert gripper_note({}) == ""  # a store of an earlier version: point fingers
    settings = {"finger_radius": 11.0, "opening": [0.0, 85.0], "fit": {"pixel_size": 0.1}}
    assert gripper_note(settings) == (
        ", fingertip radius 11, opening 0 to 85 (unit of the pixel size 0.1)"
    )
    assert gripper_note({"finger_radius": 2.0, "opening": [5.0, None]}) == (
        ", fingertip radius 2 px, opening >= 5 px"
    )


def test_a_file_s_variance_is_the_one_p_covers(capsys, keys, tmp_path):
    path = _toml(tmp_path, 'kind = "parallel"\nvariance = 0.2\n')
    doc = _map_json(capsys, keys, "--gripper-file", path)
    assert doc["settings"]["variance"] == 0.2
    assert doc["settings"]["covers"][0] == "finger-direction noise (variance 0.2 rad^2)"
    given = _map_json(capsys, keys, "--gripper-file", path, "--variance", "0.1")
    assert given["settings"]["variance"] == 0.1


def test_a_saved_class_keeps_its_pixel_size_for_the_gripper(capsys, keys, tmp_path):
    metric, pixels = tmp_path / "mm.npz", tmp_path / "px.npz"
    assert run(capsys, "fit", *keys, "--save", metric, "--pixel-size", "0.25")[0] == 0
    assert run(capsys, "fit", *keys, "--save", pixels)[0] == 0
    preset = ("--gripper", "robotiq-2f-85")
    doc = _map_json(capsys, ["--shapes", metric], *preset)  # no --pixel-size: the class's
    assert doc["settings"]["gripper_units"] == "mm" and doc["settings"]["finger_radius"] == 11.0
    from_images = _map_json(capsys, keys, *preset, "--pixel-size", "0.25")
    assert doc["centers"][0]["integrated"] == from_images["centers"][0]["integrated"]
    code, _, err = run(capsys, "map", "--shapes", pixels, *FAST_MAP, *preset)
    assert code == 2 and "--pixel-size: expected --pixel-size" in err


def test_a_saved_shape_model_takes_point_fingers_only(capsys, keys, tmp_path):
    import numpy as np

    from planargrasp.shape.classes import load_class
    from planargrasp.uncertainty.affine_space import AffineShapeSpace
    from planargrasp.uncertainty.store import save_shapes

    model = tmp_path / "affine.npz"
    base = load_class(None, "", files=keys[:1])[0].spline
    save_shapes(AffineShapeSpace(base, cov=np.eye(8) * 1e-4), model)
    code, _, err = run(capsys, "map", "--shapes", model, *FAST_MAP, "--finger-radius", "3")
    assert code == 2 and "--shapes: expected a saved class (or the images) with fingertips" in err
    point = _map_json(capsys, ["--shapes", model], "--gripper", "parallel")
    assert point["settings"]["finger_radius"] == 0.0 and point["centers"]


@pytest.mark.parametrize(
    "options, needle",
    [
        (["--finger-radius", "-0.5"], "argument --finger-radius: expected a number >= 0"),
        (["--opening", "50,5"], "argument --opening: expected 0 <= MIN <= MAX"),
        (["--opening", "1;2"], "argument --opening: expected MIN,MAX"),
    ],
)
def test_batch_refuses_bad_lengths_before_any_store(capsys, bottles, tmp_path, options, needle):
    store = tmp_path / "store"
    code, _, err = run(capsys, "batch", bottles[0].parent, "--out", store, *options)
    assert code == 2 and needle in err and not store.exists()


def test_best_through_the_planner_takes_the_gripper(capsys, keys):
    tips = ("--gripper", "parallel", "--finger-radius", "3", "--opening", "0,120")
    argv = ("best", *keys, "--resolution", "32", "--check-samples", "20", "--top", "2", *tips)
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["settings"]["finger_radius"] == 3.0 and doc["settings"]["opening"] == [0.0, 120.0]
    assert doc["plans"] and all(0.0 <= p["probability"] <= 1.0 for p in doc["plans"])
    for p in doc["plans"]:  # a plan wider than the opening (and the two tips) never closes
        if p["metric"]["width"] is not None and p["metric"]["width"] > 120 + 2 * 3:
            assert p["probability"] == 0.0 and p["grid_probability"] == 0.0
    code, text, _ = run(capsys, *argv)
    assert code == 0 and "gripper: parallel jaw, fingertip radius 3 px, opening 0 to 120 px" in text
