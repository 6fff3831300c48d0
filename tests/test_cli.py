"""CLI: every command on good input and on bad input (clear error, status 2, nothing written)."""

import json

import numpy as np
import pytest
from PIL import Image

from planargrasp.cli import main
from planargrasp.synthetic import write_class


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
