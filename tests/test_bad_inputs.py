"""Bad input of every kind: a clear message naming the file or option, the documented exit status,
no traceback, nothing half-written and nothing of the user's replaced.

Each case runs the CLI in-process (``main([...])``); the SIGINT case runs a subprocess.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from planargrasp.cli.main import main
from planargrasp.cli.outputs import LOCK_NAME, TEMP_PREFIX
from planargrasp.shape.synthetic import write_class


def _disk(h=80, w=80, r=20, cx=None):
    y, x = np.mgrid[:h, :w]
    cx = w / 2 if cx is None else cx
    return (x - cx) ** 2 + (y - h / 2) ** 2 < r * r


def _save(path, array, **kw):
    Image.fromarray(array).save(path, **kw)
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """One file of each kind, in a folder of its own."""
    d = tmp_path_factory.mktemp("inputs")
    m = _disk()
    good = _save(d / "good.png", (m * 255).astype(np.uint8))
    (d / "empty.png").write_bytes(b"")
    data = good.read_bytes()
    (d / "truncated.png").write_bytes(data[: len(data) // 2])
    (d / "notes.png").write_text("not an image")
    _save(d / "one-pixel.png", np.full((1, 1), 255, np.uint8))
    _save(d / "black.png", np.zeros((50, 50), np.uint8))
    _save(d / "white.png", np.full((50, 50), 255, np.uint8))
    two = _disk(80, 120, 15, 30) | _disk(80, 120, 12, 90)
    _save(d / "two-objects.png", (two * 255).astype(np.uint8))
    _save(d / "holes.png", ((m & ~_disk(80, 80, 8)) * 255).astype(np.uint8))
    line = np.zeros((50, 50), np.uint8)
    line[25, 5:45] = 255
    _save(d / "line.png", line)
    _save(d / "16bit.png", (m * 65535).astype(np.uint16))
    rgba = np.zeros((80, 80, 4), np.uint8)
    rgba[..., :3] = m[..., None] * 255
    rgba[..., 3] = 255
    _save(d / "rgba.png", rgba)
    Image.fromarray((m * 255).astype(np.uint8)).convert("P").save(d / "palette.png")
    Image.new("1", (20000, 20000)).save(d / "huge.png")  # 400 megapixels, 50 kB
    noise = np.random.default_rng(0).integers(0, 256, (64, 64), dtype=np.uint8)
    _save(d / "noise.jpg", noise, quality=50)
    (d / "a folder.png").mkdir()
    t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    ellipse = np.c_[10 * np.cos(t), 5 * np.sin(t)]
    np.savetxt(d / "two-points.csv", [[0, 0], [1, 1]], delimiter=",")
    with_nan = ellipse.copy()
    with_nan[5] = np.nan
    np.savetxt(d / "nan.csv", with_nan, delimiter=",")
    np.savetxt(d / "eight.csv", np.c_[10 * np.sin(t), 5 * np.sin(2 * t)], delimiter=",")
    np.savetxt(d / "clockwise.csv", ellipse[::-1], delimiter=",")
    np.savetxt(d / "duplicates.csv", np.repeat(ellipse, 2, axis=0), delimiter=",")
    shutil.copy(good, d / "bouteille ünï 01.png")
    return d


@pytest.fixture(scope="module")
def bottles(tmp_path_factory):
    d = tmp_path_factory.mktemp("class")
    write_class(d, "bottle", n=2, rng=1)
    return sorted(d.glob("bottle-*.png"))


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "Traceback" not in out
    return code, out, err


def leftovers(*folders):
    """Temporary files or locks planargrasp left behind."""
    return [
        p
        for d in folders
        for p in Path(d).rglob("*")
        if p.name.startswith((TEMP_PREFIX, LOCK_NAME))
    ]


# --- images and point lists through `fit` -----------------------------------------------------

FIT_CASES = [
    # (file, exit status, text in the output: stderr for failures, stdout for accepted files)
    ("empty.png", 2, "cannot read image"),
    ("truncated.png", 2, "truncated"),
    ("notes.png", 2, "cannot read image"),
    ("one-pixel.png", 2, "no object"),
    ("black.png", 2, "no object"),
    ("white.png", 2, "white.png"),
    ("line.png", 2, "too small"),
    ("huge.png", 2, "megapixels"),
    ("a folder.png", 2, "got a folder"),
    ("missing.png", 2, "not found"),
    ("two-points.csv", 2, "at least 3 points"),
    ("nan.csv", 2, "finite"),
    ("eight.csv", 2, "self-intersecting"),
    ("two-objects.png", 0, "dropped 1 extra component"),
    ("holes.png", 0, "filled 1 hole"),
    ("16bit.png", 0, "n_ctrl="),
    ("rgba.png", 0, "n_ctrl="),
    ("palette.png", 0, "n_ctrl="),
    ("noise.jpg", 0, "extra component"),
    ("clockwise.csv", 0, "n_ctrl="),
    ("duplicates.csv", 0, "repeated point"),
    ("bouteille ünï 01.png", 0, "bouteille ünï 01.png: n_ctrl="),
]


@pytest.mark.parametrize(("name", "status", "needle"), FIT_CASES, ids=[c[0] for c in FIT_CASES])
def test_fit_each_kind_of_file(capsys, files, name, status, needle):
    code, out, err = run(capsys, "fit", files / name)
    assert code == status, err
    if status:
        assert err.startswith("planargrasp: error:") and name in err and needle in err
    else:
        assert needle in out
    assert not leftovers(files)


def test_same_shape_whatever_the_encoding(capsys, files):
    areas = []
    for name in ("good.png", "16bit.png", "rgba.png", "palette.png"):
        code, out, err = run(capsys, "fit", "--json", files / name)
        assert code == 0, err
        areas.append(json.loads(out)[0]["area"])
    assert np.ptp(areas) < 1e-9 * areas[0]


def test_fit_batch_keeps_good_results(capsys, files):
    names = ["good.png", "black.png", "holes.png", "notes.png"]
    code, out, err = run(capsys, "fit", "--json", *(files / n for n in names))
    assert code == 1, err
    records = json.loads(out)
    assert [Path(r["file"]).name for r in records] == names
    assert [r["error"] is None for r in records] == [True, False, True, False]
    assert "black.png" in records[1]["error"] and "2 of 4 files failed" in err
    code, out, err = run(capsys, "fit", files / "black.png", files / "notes.png")
    assert code == 2 and out.count("failed:") == 2


# --- numeric options -----------------------------------------------------------------------

NUMBERS = ["0", "-1", "nan", "inf", "1e300"]
OPTIONS = {  # option -> values accepted among NUMBERS (the others must be refused, status 2)
    "--mu": {"1e300"},
    "--variance": {"0"},
    "--resolution": set(),
    "--n-samples": set(),
    "--center": {"0", "-1"},
    "--seed": {"0"},
    "--top": set(),
    "--check-samples": {"0"},
    "--blur": {"0"},
    "--n-ctrl": set(),
    "--smoothing": {"0", "1e300"},
    "--pixel-size": set(),
}
REFUSED = [(o, v) for o, ok in OPTIONS.items() for v in NUMBERS if v not in ok]


@pytest.mark.parametrize(("option", "value"), REFUSED, ids=[f"{o}={v}" for o, v in REFUSED])
def test_numeric_option_refused_before_work(capsys, bottles, tmp_path, option, value):
    out = tmp_path / "maps.nc"
    code, _, err = run(capsys, "best", *bottles, f"{option}={value}", "--json")
    assert code == 2
    assert err.startswith("planargrasp: error:") and option in err
    code, _, err = run(capsys, "map", *bottles, f"{option}={value}", "--out", out)
    assert code == 2 and option in err and not out.exists()


def test_limits_are_stated(capsys, bottles):
    for option, value, limit in [
        ("--variance", "1e15", "<= 100"),
        ("--resolution", "100000", "<= 4096"),
        ("--center", "1e6", "<= 100"),
        ("--n-samples", "1e12", "integer"),
    ]:
        code, _, err = run(capsys, "map", *bottles, f"{option}={value}")
        assert code == 2 and option in err and limit in err, err
    code, _, err = run(capsys, "map", *bottles, "--resolution", "4096", "--center", "0,1,2")
    assert code == 2 and "GiB" in err and "--resolution" in err


PLAN_LIMITS = [  # plan: values that would exhaust memory or run for hours, refused up front
    ("--variance", "1e15", "<= 100"),
    ("--resolution", "2000", "at most 1440"),
    ("--n-centers", "100000000", "<= 10000"),
    ("--check-samples", "1000000000", "<= 100000"),
    ("--top", "100000000", "<= 1000"),
]


@pytest.mark.parametrize(
    ("option", "value", "limit"), PLAN_LIMITS, ids=[o for o, _, _ in PLAN_LIMITS]
)
def test_plan_and_batch_limits_are_stated(capsys, bottles, tmp_path, option, value, limit):
    out = tmp_path / "where.nc"
    code, _, err = run(capsys, "plan", *bottles, f"{option}={value}", "--out", out)
    assert code == 2 and option in err and limit in err and not out.exists(), err
    store = tmp_path / "store"
    batch = {
        "--variance": ("1e15", "<= 100"),
        "--resolution": ("100000", "<= 4096"),
        "--top": ("5000", "<= 1000"),
    }
    if option in batch:
        code, _, err = run(
            capsys, "batch", bottles[0].parent, "--out", store, f"{option}={batch[option][0]}"
        )
        assert code == 2 and option in err and batch[option][1] in err and not store.exists()


def test_batch_refuses_maps_over_the_memory_limit(capsys, bottles, tmp_path):
    store = tmp_path / "store"
    code, _, err = run(
        capsys,
        "batch",
        bottles[0].parent,
        "--out",
        store,
        "--resolution",
        "4096",
        "--center",
        "0,0.5,1",
    )
    assert code == 2 and "GiB" in err and "--resolution" in err and not store.exists()


def test_huge_mu_is_a_half_plane_and_json_is_strict(capsys, bottles):
    def best(mu):
        code, out, err = run(
            capsys,
            "best",
            *bottles,
            "--mu",
            mu,
            "--resolution",
            "32",
            "--json",
            "--check-samples",
            "0",
        )
        assert code == 0, err
        return json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))

    huge, large = best("1e300"), best("1e12")
    assert [p["probability"] for p in huge["plans"]] == pytest.approx(
        [p["probability"] for p in large["plans"]], abs=1e-9
    )
    code, out, _ = run(capsys, "map", *bottles, "--mu", "1e300", "--resolution", "32")
    assert code == 0 and "nan" not in out.lower()


def test_center_outside_the_object_is_warned(capsys, bottles, tmp_path):
    code, out, err = run(
        capsys, "map", *bottles, "--center", "50", "--resolution", "16", "--out", tmp_path / "m.nc"
    )
    assert code == 0 and "outside the object" in err
    import xarray as xr

    with xr.open_dataset(tmp_path / "m.nc", engine="h5netcdf") as ds:
        assert "outside the object" in ds.attrs["center_warnings"]


# --- outputs -------------------------------------------------------------------------------


def test_output_checks_before_work_touch_nothing(capsys, bottles, tmp_path):
    precious = tmp_path / "x.nc"
    precious.write_text("precious")
    copy = tmp_path / "b.png"
    shutil.copy(bottles[0], copy)
    before = copy.read_bytes()
    cases = [
        (["map", copy, bottles[1], "--plot", copy], "one of the inputs"),
        (["map", *bottles, "--out", precious, "--plot", tmp_path / "m.xyz"], "'.xyz'"),
        (["map", *bottles, "--plot", tmp_path / "noext"], "no suffix"),
        (["map", *bottles, "--out", tmp_path / "no" / "such.nc"], "no such folder"),
        (["map", *bottles, "--out", tmp_path], "got a folder"),
        (["map", *bottles, "--out", os.devnull], "device"),
        (["fit", copy, "--plot", copy], "one of the inputs"),
        (["fit", copy, "--plot", tmp_path / "fit.txt"], "'.txt'"),
        (["reproduce", "--out", precious], "got a file"),
        (["map", tmp_path / "black.png", "--out", precious], "black.png"),
    ]
    _save(tmp_path / "black.png", np.zeros((40, 40), np.uint8))
    for argv, needle in cases:
        code, _, err = run(capsys, *argv)
        assert code == 2, argv
        assert needle in err, (argv, err)
    assert precious.read_text() == "precious" and copy.read_bytes() == before
    assert os.path.exists(os.devnull) and not Path(os.devnull).is_file()
    assert not (tmp_path / "no").exists() and not leftovers(tmp_path)


def test_read_only_output_is_refused(capsys, bottles, tmp_path):
    target = tmp_path / "ro.png"
    target.write_text("keep")
    target.chmod(0o444)
    if os.access(target, os.W_OK):
        pytest.skip("running as a user who can write read-only files")
    code, _, err = run(capsys, "fit", bottles[0], "--plot", target)
    assert code == 2 and "read-only" in err and target.read_text() == "keep"


def test_existing_output_replaced_on_success_with_umask(capsys, bottles, tmp_path):
    target = tmp_path / "maps.nc"
    target.write_text("old")
    old = os.umask(0o027)
    try:
        code, _, err = run(
            capsys,
            "map",
            *bottles,
            "--resolution",
            "16",
            "--out",
            target,
            "--plot",
            tmp_path / "maps.png",
        )
    finally:
        os.umask(old)
    assert code == 0, err
    assert target.read_bytes()[:4] == b"\x89HDF"  # NetCDF-4
    assert (os.stat(tmp_path / "maps.png").st_mode & 0o777) == 0o640
    assert not leftovers(tmp_path)


def test_full_disk_is_a_clear_error_with_nothing_left(capsys, bottles, tmp_path):
    mount = tmp_path / "full"
    mount.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        (mount / "precious.nc").write_text("precious")
        code, _, err = run(
            capsys, "map", *bottles, "--resolution", "64", "--out", mount / "precious.nc"
        )
        assert code == 2 and "No space left" in err and "precious.nc" in err
        assert (mount / "precious.nc").read_text() == "precious"
        assert sorted(p.name for p in mount.iterdir()) == ["precious.nc"]
        code, _, err = run(
            capsys,
            "reproduce",
            "--data",
            bottles[0].parent,
            "--classes",
            "bottle",
            "--resolution",
            "16",
            "--center",
            "0",
            "--no-progress",
            "--out",
            mount / "run",
        )
        assert code == 2 and "No space left" in err
        assert sorted(p.name for p in mount.iterdir()) == ["precious.nc"]
    finally:
        subprocess.run(["umount", str(mount)], check=False)


# --- classes -------------------------------------------------------------------------------


def test_bad_image_in_a_class_names_it_or_is_skipped(capsys, bottles, files, tmp_path):
    bad = files / "black.png"
    code, _, err = run(capsys, "map", *bottles, bad, "--resolution", "16")
    assert code == 2 and "black.png" in err
    out = tmp_path / "m.nc"
    code, _, err = run(
        capsys, "map", *bottles, bad, "--resolution", "16", "--skip-bad", "--out", out
    )
    assert code == 0 and "skipped" in err and "black.png" in err
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert "black.png" in ds.attrs["skipped_images"]
    code, out_text, err = run(
        capsys,
        "best",
        *bottles,
        bad,
        "--resolution",
        "16",
        "--skip-bad",
        "--json",
        "--check-samples",
        "0",
    )
    assert code == 0
    assert [Path(s["file"]).name for s in json.loads(out_text)["skipped"]] == ["black.png"]
    code, _, err = run(capsys, "map", bad, files / "notes.png", "--skip-bad")
    assert code == 2 and "every image was skipped" in err


def test_unknown_class_and_missing_folder(capsys, bottles, tmp_path):
    code, _, err = run(
        capsys,
        "reproduce",
        "--data",
        bottles[0].parent,
        "--classes",
        "nosuch",
        "--out",
        tmp_path / "run",
        "--no-progress",
    )
    assert code == 2 and "nosuch" in err and "classes present: bottle" in err
    assert not (tmp_path / "run").exists()
    code, _, err = run(
        capsys, "reproduce", "--data", tmp_path / "absent", "--out", tmp_path / "run"
    )
    assert code == 2 and "--data" in err and not (tmp_path / "run").exists()
    code, _, err = run(capsys, "reproduce", "--classes", ",", "--out", tmp_path / "run")
    assert code == 2 and "--classes" in err


def test_one_image_class_states_no_interval(capsys, bottles, tmp_path):
    data = tmp_path / "one"
    data.mkdir()
    shutil.copy(bottles[0], data / "bottle-1.png")
    out = tmp_path / "run"
    code, _, err = run(
        capsys,
        "reproduce",
        "--data",
        data,
        "--classes",
        "bottle",
        "--resolution",
        "16",
        "--center",
        "0",
        "--no-progress",
        "--no-netcdf",
        "--out",
        out,
    )
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert "± 0.000" not in report and "n/a: one shape" in report
    assert "nan" not in report.lower().replace("nanargmax", "")
    results = json.loads((out / "results.json").read_text(), parse_constant=pytest.fail)
    assert results["classes"]["bottle"]["integrated_se"][0] is None


def test_reproduce_replaces_earlier_outputs_and_refuses_a_second_run(capsys, bottles, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "mine.txt").write_text("user file")
    (out / "fig-old.png").write_text("stale")
    (out / "results.json").write_text(json.dumps({"files": ["fig-old.png", "results.json"]}))
    (out / LOCK_NAME).write_text(f"{os.getpid()}\n")  # a live run holds the folder
    argv = [
        "reproduce",
        "--data",
        bottles[0].parent,
        "--classes",
        "bottle",
        "--resolution",
        "16",
        "--center",
        "0",
        "--no-progress",
        "--no-netcdf",
        "--out",
        out,
    ]
    code, _, err = run(capsys, *argv)
    assert code == 2 and "another planargrasp run" in err
    assert (out / "fig-old.png").exists()
    (out / LOCK_NAME).write_text("999999999\n")  # a dead run's lock is taken over
    code, _, err = run(capsys, *argv)
    assert code == 0, err
    names = {p.name for p in out.iterdir()}
    assert "fig-old.png" not in names and "mine.txt" in names and "report.md" in names
    assert not leftovers(out)


def _wait_for(predicate, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_sigint_and_concurrent_run_during_reproduce(capsys, bottles, tmp_path):
    """A second run into the same folder is refused while the first runs; Ctrl-C exits 130
    and leaves no temporary files and no output folder."""
    out = tmp_path / "run"
    # Two shapes load in a fraction of a second; 2 x 28 maps at 512 directions then keep the
    # compiled kernels busy for far longer than the 3 s we wait (most of that time is spent in
    # them, so the signal arrives inside compiled code).
    data = str(bottles[0].parent)
    argv = [
        sys.executable,
        "-m",
        "planargrasp",
        "reproduce",
        "--data",
        data,
        "--classes",
        "bottle",
        "--resolution",
        "512",
        "--no-progress",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: (out / LOCK_NAME).exists(), 60), proc.communicate()
        code, _, err = run(
            capsys,
            "reproduce",
            "--data",
            bottles[0].parent,
            "--classes",
            "bottle",
            "--out",
            out,
            "--no-progress",
        )
        assert code == 2 and "another planargrasp run" in err
        time.sleep(3.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not out.exists() and not leftovers(tmp_path)


def test_load_class_skip_warns_of_the_skipped_files(bottles, files, tmp_path):
    from planargrasp.errors import InputError, SkippedFileWarning, collect_shape_warnings
    from planargrasp.shape.classes import load_class

    paths = [*bottles, files / "black.png", files / "notes.png"]
    with pytest.raises(InputError, match="black.png"):
        load_class(None, "bottle", files=paths)
    shapes, caught = collect_shape_warnings(
        lambda: load_class(None, "bottle", files=paths, on_error="skip")
    )
    assert isinstance(shapes, list)
    assert [s.source for s in shapes] == [str(p) for p in bottles]
    skipped = [(w.path, w.reason) for w in caught if isinstance(w, SkippedFileWarning)]
    assert [Path(p).name for p, _ in skipped] == ["black.png", "notes.png"]
    assert "no object" in skipped[0][1] and "cannot read image" in skipped[1][1]
    with pytest.raises(InputError, match="on_error"):
        load_class(None, "bottle", files=paths, on_error="ignore")
