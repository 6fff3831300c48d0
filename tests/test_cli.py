"""CLI: every command on good input and on bad input (clear error, status 2, nothing written)."""

import json

import numpy as np
import pytest
from PIL import Image

from planargrasp.cli.main import main
from planargrasp.shape.synthetic import write_class


@pytest.fixture(scope="module")
def bottles(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bottles")
    write_class(folder, "bottle", n=2, rng=1)
    write_class(folder, "key", n=2, rng=2)
    return folder


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_fit_prints_summary_and_json(capsys, bottles):
    files = sorted(bottles.glob("bottle-*.png"))
    code, out, err = run(capsys, "fit", *files)
    assert code == 0, err
    assert out.count("n_ctrl=") == 2 and "centroid=" in out and "axis=" in out
    code, out, _ = run(capsys, "fit", "--json", files[0])
    assert code == 0
    (record,) = json.loads(out)
    assert record["max_error"] < 1.0
    assert record["area"] > 100
    assert np.hypot(*record["principal_axis"]) == pytest.approx(1.0)


def test_fit_plot_writes_png(capsys, bottles, tmp_path):
    target = tmp_path / "fit.png"
    code, _, err = run(capsys, "fit", sorted(bottles.glob("key-*.png"))[0], "--plot", target)
    assert code == 0, err
    assert target.stat().st_size > 5000
    assert [p.name for p in tmp_path.iterdir()] == ["fit.png"]


def test_fit_bad_inputs_exit_2_without_traceback(capsys, tmp_path):
    text = tmp_path / "notes.png"
    text.write_text("not an image")
    empty = tmp_path / "empty.png"
    Image.fromarray(np.zeros((40, 40), np.uint8)).save(empty)
    cases = [
        (["fit", tmp_path / "missing.png"], "missing.png"),
        (["fit", text], "notes.png"),
        (["fit", empty], "empty.png"),
        (["fit", empty, "--blur", "-1"], "--blur"),
        (["fit", empty, "--pixel-size", "nan"], "--pixel-size"),
    ]
    for argv, needle in cases:
        code, out, err = run(capsys, *argv)
        assert code == 2, argv
        assert needle in err and "Traceback" not in err
        assert err.startswith("planargrasp: error:")


def test_fit_plot_unwritable_folder_leaves_nothing(capsys, bottles, tmp_path):
    target = tmp_path / "no" / "such" / "fit.png"
    code, _, err = run(capsys, "fit", sorted(bottles.glob("bottle-*.png"))[0], "--plot", target)
    assert code == 2 and "folder" in err
    assert not (tmp_path / "no").exists()


def test_fit_point_lists_and_their_errors(capsys, tmp_path):
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    good = tmp_path / "ellipse.csv"
    np.savetxt(good, np.c_[30 * np.cos(t), 10 * np.sin(t)], delimiter=",")
    code, out, err = run(capsys, "fit", "--json", good)
    assert code == 0, err
    assert json.loads(out)[0]["area"] == pytest.approx(np.pi * 300, rel=1e-3)
    bad = tmp_path / "nan.csv"
    bad.write_text("0,0\n1,0\nnan,1\n0,1\n")
    bow = tmp_path / "bowtie.json"
    bow.write_text("[[0, 0], [1, 1], [1, 0], [0, 1]]")
    few = tmp_path / "few.npy"
    np.save(few, np.zeros((2, 2)))
    for path, needle in [(bad, "row"), (bow, "intersect"), (few, "3")]:
        code, _, err = run(capsys, "fit", path)
        assert code == 2 and path.name in err and needle in err, err


@pytest.mark.parametrize("estimator", ["grid", "mc"])
def test_map_writes_netcdf_and_plot(capsys, bottles, tmp_path, estimator):
    from planargrasp.planning.maps import load_maps

    files = sorted(bottles.glob("bottle-*.png"))
    nc, png = tmp_path / "maps.nc", tmp_path / "maps.png"
    code, out, err = run(
        capsys,
        "map",
        *files,
        "--center",
        "-0.5,0",
        "--resolution",
        "12",
        "--estimator",
        estimator,
        "--n-samples",
        "20",
        "--out",
        nc,
        "--plot",
        png,
    )
    assert code == 0, err
    assert out.count("integrated P(force closure)") == 2
    ds = load_maps(nc)
    assert ds["probability"].shape == (2, 12, 12)
    assert ds.attrs["estimator"] == estimator and ds.attrs["mu"] == 1.0
    assert float(ds["probability"].min()) >= 0 and float(ds["probability"].max()) <= 1
    assert png.stat().st_size > 5000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["maps.nc", "maps.png"]


def test_best_json_lists_plans_with_intervals(capsys, bottles):
    files = sorted(bottles.glob("key-*.png"))
    code, out, err = run(
        capsys,
        "best",
        *files,
        "--gripper",
        "parallel",
        "--resolution",
        "16",
        "--top",
        "2",
        "--json",
        "--center",
        "-0.5,0.5",
    )
    assert code == 0, err
    result = json.loads(out)
    assert result["settings"]["gripper"] == "parallel"
    plans = result["plans"]
    assert 2 <= len(plans) <= 4  # distinct plans only (suppression, as in "plan")
    for plan in plans:
        assert 0 <= plan["lower"] <= plan["probability"] <= plan["upper"] <= 1
        # Grid plans are re-estimated by Monte Carlo: a real interval, and close to the grid.
        assert plan["upper"] > plan["lower"] or plan["probability"] in (0.0, 1.0)
        assert abs(plan["grid_probability"] - plan["probability"]) < 0.1
        assert plan["interval_from"].startswith("Monte Carlo")
    first = [p["probability"] for p in plans if p["center"] == -0.5]
    assert first == sorted(first, reverse=True)


def test_map_and_best_bad_numbers(capsys, bottles, tmp_path):
    files = sorted(bottles.glob("bottle-*.png"))
    cases = [
        (["--mu", "0"], "--mu"),
        (["--mu", "abc"], "--mu"),
        (["--variance", "-1"], "--variance"),
        (["--resolution", "3"], "--resolution"),
        (["--center", "x"], "--center"),
        (["--gripper", "three"], "--gripper"),
        (["--out", tmp_path / "nope" / "m.nc"], "folder"),
    ]
    for extra, needle in cases:
        code, _, err = run(capsys, "map", *files, *extra)
        assert code == 2, extra
        assert needle in err and "Traceback" not in err, err
    code, _, err = run(capsys, "best", tmp_path / "none.png")
    assert code == 2 and "none.png" in err
    assert list(tmp_path.iterdir()) == []


def test_reproduce_on_builtin_classes(capsys, tmp_path):
    out = tmp_path / "run"
    code, stdout, err = run(
        capsys,
        "reproduce",
        "--out",
        out,
        "--resolution",
        "24",
        "--center",
        "0",
        "--no-progress",
        "--no-netcdf",
    )
    assert code == 0, err
    results = json.loads((out / "results.json").read_text())
    assert set(results["classes"]) == {"bottle", "key"}
    assert (out / "report.md").stat().st_size > 1000
    assert stdout.count("claim (") == 4
    # Nothing but the output folder was created beside it.
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_reproduce_bad_input(capsys, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        (["--data", empty], "found none"),
        (["--data", tmp_path / "missing"], "not a folder"),
        (["--classes", "spoon"], "spoon"),
        (["--resolution", "ten"], "--resolution"),
        (["--center", "0,nan"], "--center"),
        (["--out", tmp_path / "no" / "such"], "folder"),
    ]
    for extra, needle in cases:
        target = [] if "--out" in extra else ["--out", tmp_path / "o"]
        code, _, err = run(
            capsys, "reproduce", "--no-progress", "--resolution", "16", *target, *extra
        )
        assert code == 2, extra
        assert needle in err and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]
    assert list(empty.iterdir()) == []


def test_reproduce_other_mpeg7_classes_with_strict_border(capsys, mpeg7_dir, tmp_path):
    argv = [
        "reproduce",
        "--data",
        mpeg7_dir,
        "--classes",
        "Bone",
        "--resolution",
        "24",
        "--center",
        "0",
        "--no-progress",
        "--no-netcdf",
        "--out",
        tmp_path / "bone",
    ]
    code, _, err = run(capsys, *argv, "--strict-border")
    assert code == 2 and "touches the image border" in err
    assert not (tmp_path / "bone").exists()
    code, _, err = run(capsys, *argv)
    assert code == 0, err
    results = json.loads((tmp_path / "bone" / "results.json").read_text())
    assert list(results["classes"]) == ["Bone"]
