"""`planargrasp plan` with pose noise (issue 22): the default for images, the options, what the
JSON records, and bad values (exit 2, a clear message, nothing written)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.shape.synthetic import write_class

FAST = ["--resolution", "36", "--n-centers", "12", "--check-samples", "20", "--top", "1"]


@pytest.fixture(scope="module")
def bottles(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pose")
    write_class(folder, "bottle", n=2, rng=1, size=128)
    return sorted(folder.glob("bottle-*.png"))


def _plan(capsys, files, *extra):
    code = main([str(a) for a in ["plan", *files, *FAST, "--json", *extra]])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_plan_ranks_images_with_the_default_pose_noise(capsys, bottles):
    doc = _plan(capsys, bottles)
    pose = doc["settings"]["pose_noise"]
    assert pose["translation_std"] == 1.0 and pose["rotation_deg"] == 0.0
    assert pose["unit"] == "pixel" and pose["point"] == "class centroid"
    assert any(c.startswith("pose noise (1 pixel") for c in doc["settings"]["covers"])
    assert _plan(capsys, bottles, "--no-pose-noise")["settings"]["pose_noise"] is None


def test_pose_options_are_recorded_in_the_images_unit(capsys, bottles):
    doc = _plan(capsys, bottles, "--pose-noise", "0.2,2", "--pixel-size", "0.1")
    pose = doc["settings"]["pose_noise"]
    assert pose["translation_std"] == pytest.approx(0.2)
    assert pose["rotation_deg"] == pytest.approx(2.0)
    assert pose["unit"] == "mm"
    np.testing.assert_allclose(pose["translation_covariance"], [[0.04, 0], [0, 0.04]])
    with_point = _plan(capsys, bottles, "--pose-noise", "1,3", "--pose-point", "60,60")
    assert with_point["settings"]["pose_noise"]["point"] == "60,60"


def test_bad_pose_values_exit_2_and_write_nothing(capsys, bottles, tmp_path):
    cov = tmp_path / "cov.txt"
    cov.write_text("1 2\n2 1\n")  # eigenvalues -1 and 3
    skew = tmp_path / "skew.json"
    skew.write_text("[[1, 0.5], [0, 1]]")
    out = tmp_path / "out"
    out.mkdir()
    cases = [
        (["--pose-noise", "-1"], "--pose-noise: expected standard deviations >= 0"),
        (["--pose-noise", "1,inf"], "--pose-noise: expected 1 or 2 finite numbers"),
        (["--pose-noise", "1,-2"], "--pose-noise: expected standard deviations >= 0"),
        (["--pose-covariance", cov], "--pose-covariance: translation: expected a positive semi"),
        (["--pose-covariance", skew], "--pose-covariance: translation: expected a symmetric"),
        (["--pose-covariance", tmp_path / "none.txt"], "--pose-covariance: cannot read"),
        (["--pose-point", "9999,3"], "--pose-point: expected a point inside the 128 x"),
        (["--pose-point", "-1,3"], "--pose-point: expected a point inside"),
        (["--no-pose-noise", "--pose-noise", "1"], "--no-pose-noise: expected either"),
    ]
    for extra, needle in cases:
        args = ["plan", *bottles, *FAST, "--out", out / "w.nc", "--plot", out / "p.png", *extra]
        code = main([str(a) for a in args])
        _, err = capsys.readouterr()
        assert code == 2, extra
        assert needle in err and "Traceback" not in err, err
    assert list(out.iterdir()) == []
