"""The epsilon-optimal search from the command line (issue 24): ``plan --optimality`` and
``batch --plan --epsilon``, recorded in the plan JSON, the store's settings and pieces, and the
atlas; bad values are usage errors."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from planargrasp.batch.store import BatchStore
from planargrasp.cli.main import main
from planargrasp.shape.synthetic import write_class

FAST = ["--resolution", "36", "--n-centers", "30", "--check-samples", "0", "--top", "2"]
THREADS = {v: "1" for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
CLASSES = ("crown", "horseshoe")  # the smallest images of the MPEG-7 folder


@pytest.fixture(scope="module")
def bottles(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    folder = tmp_path_factory.mktemp("bottles")
    return [str(p) for p in write_class(folder, "bottle", n=3, rng=4, size=128)]


def _plan_json(argv: list[str], capsys) -> dict:
    assert main(["plan", *argv, *FAST, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("gripper", ["independent", "parallel"])
def test_plan_optimality_is_recorded_with_what_the_screen_did(bottles, gripper, capsys):
    doc = _plan_json([*bottles, "--gripper", gripper, "--optimality", "0.002"], capsys)
    s = doc["settings"]
    assert s["optimality"] == 0.002
    screen = s["screen"]
    assert screen["screen_resolution"] == 18 and screen["screen_bound"] > 0
    assert screen["centers_at_k"] >= 1 and screen["centers_pruned"] >= 0
    assert screen["centers_at_k"] + screen["centers_pruned"] == s["n_centers"]


def test_plan_is_exhaustive_by_default_and_says_so(bottles, capsys):
    s = _plan_json([*bottles, "--gripper", "parallel"], capsys)["settings"]
    assert s["optimality"] is None and s["screen"] is None
    assert main(["plan", *bottles, "--gripper", "parallel", *FAST]) == 0
    assert "search: " not in capsys.readouterr().out


def test_plan_prints_the_screen(bottles, capsys):
    assert main(["plan", *bottles, "--gripper", "parallel", "--optimality", "0.01", *FAST]) == 0
    line = next(t for t in capsys.readouterr().out.splitlines() if t.startswith("search: "))
    assert (
        "epsilon-optimal" in line
        and "within 0.01" in line
        and "pruned by the screen from K/2 = 18" in line
    )


def test_plan_optimality_with_a_sampled_model_is_exhaustive(bottles, capsys):
    argv = [*bottles, "--gripper", "parallel", "--shape-model", "affine", "--optimality", "0.01"]
    s = _plan_json(argv, capsys)["settings"]
    assert s["method"] == "pac" and s["optimality"] == 0.01 and s["screen"] is None


@pytest.mark.parametrize("bad", ["-0.1", "0.6", "nan", "x"])
def test_bad_optimality_is_a_usage_error(bottles, bad, capsys):
    assert main(["plan", *bottles, *FAST, "--optimality", bad]) == 2
    assert "--optimality" in capsys.readouterr().err


def test_batch_epsilon_needs_plan(bottles, tmp_path, capsys):
    data = str(Path(bottles[0]).parent)
    out = tmp_path / "store"
    assert main(["batch", data, "--out", str(out), "--epsilon", "0.002"]) == 2
    err = capsys.readouterr().err
    assert "--epsilon" in err and "--plan" in err and not out.exists()
    assert main(["batch", data, "--out", str(out), "--optimality", "-1"]) == 2
    assert "argument --epsilon/--optimality: expected a number >= 0" in capsys.readouterr().err


@pytest.fixture(scope="module")
def screened_store(mpeg7_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``batch --plan --epsilon 0.002``: two MPEG-7 classes of four images, the parallel jaw."""
    data = tmp_path_factory.mktemp("eps-data")
    for name in CLASSES:
        for i in range(1, 5):
            (data / f"{name}-{i}.png").symlink_to(mpeg7_dir / f"{name}-{i}.png")
    out = tmp_path_factory.mktemp("eps-store") / "store"
    cmd = [sys.executable, "-m", "planargrasp", "batch", str(data), "--out", str(out)]
    cmd += ["--resolution", "32", "--grippers", "parallel", "--plan", "--top", "1"]
    cmd += ["--epsilon", "0.002", "--workers", "1", "--no-progress"]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, env={**os.environ, **THREADS}, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    return out


def test_batch_records_epsilon_and_each_class_s_guarantee(screened_store):
    store = BatchStore.open(screened_store)
    assert store.settings["epsilon"] == 0.002 and store.settings["plan"] is True
    for name in CLASSES:
        attrs = store.load_piece(f"plans/{name}--parallel.nc").attrs
        assert attrs["epsilon"] == 0.002 and attrs["screened"] == 1
        assert attrs["screen_resolution"] == 16 and attrs["screen_bound"] > 0
        assert attrs["centers_at_k"] + attrs["centers_pruned"] == attrs["n_centers"] >= 100


def test_atlas_shows_epsilon_and_the_guarantee(screened_store, tmp_path):
    out = tmp_path / "atlas"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["atlas", str(screened_store), "--out", str(out)]) == 0
    text = (out / "atlas.md").read_text(encoding="utf-8")
    assert "epsilon-optimal search (`batch --epsilon 0.002`)" in text
    assert "Screened: 2 of 2 class and gripper plans" in text
    with open(out / "atlas.csv", encoding="utf-8", newline="") as f:
        rows = {r["class"]: r for r in csv.DictReader(f)}
    store = BatchStore.open(screened_store)
    for name in CLASSES:
        attrs = store.load_piece(f"plans/{name}--parallel.nc").attrs
        row = rows[name]
        assert row["plan_parallel_epsilon"] == "0.002" and row["plan_parallel_screened"] == "yes"
        assert int(row["plan_parallel_centers_pruned"]) == attrs["centers_pruned"]
        assert row["plan_independent_screened"] == ""  # not run


def test_batch_settings_refuse_a_bad_epsilon(mpeg7_dir):
    from planargrasp.batch.settings import batch_settings
    from planargrasp.errors import InputError

    for bad in (-0.1, 1.0, True, "0.1"):
        with pytest.raises(InputError, match="epsilon: expected a number in"):
            batch_settings(mpeg7_dir, classes=["crown"], plan=True, epsilon=bad)
    with pytest.raises(InputError, match="epsilon: expected epsilon with plan"):
        batch_settings(mpeg7_dir, classes=["crown"], epsilon=0.01)
    for plan in (False, True):  # exhaustive: the settings of before (stores resume)
        assert "epsilon" not in batch_settings(mpeg7_dir, classes=["crown"], plan=plan)
    assert batch_settings(mpeg7_dir, classes=["crown"], plan=True, epsilon=0.01)["epsilon"] == 0.01


def test_plan_optimality_and_batch_epsilon_are_one_option():
    from planargrasp.cli.main import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    found = {}
    for name, flag in (("plan", "--optimality"), ("batch", "--epsilon")):
        (action,) = [a for a in sub.choices[name]._actions if flag in a.option_strings]
        found[name] = (action.dest, action.default, action.type.bounds, action.help)
        assert "--optimality" in action.option_strings  # plan's spelling works for both
    assert (
        found["plan"]
        == found["batch"]
        == (
            "optimality",
            0.0,
            (0.0, 0.5, False),
            found["plan"][3],
        )
    )
    (pac,) = [a for a in sub.choices["plan"]._actions if "--epsilon" in a.option_strings]
    assert pac.dest == "epsilon"  # plan's --epsilon stays the PAC search's


def test_the_html_view_lists_the_optimality_where_asked():
    import argparse

    from planargrasp.cli.view import view_settings

    label = "epsilon-optimal search (optimality)"
    assert view_settings(argparse.Namespace(optimality=0.002))[label] == 0.002
    assert label not in view_settings(argparse.Namespace(optimality=0.0))


def test_plan_both_grippers_record_each_screen(bottles, capsys):
    argv = [*bottles, "--gripper", "independent,parallel", "--optimality", "0.002"]
    assert main(["plan", *argv, *FAST, "--json"]) == 0
    docs = json.loads(capsys.readouterr().out)["grippers"]
    assert [d["settings"]["gripper"] for d in docs] == ["independent", "parallel"]
    for d in docs:  # the screen runs by separate passes, one per gripper
        assert d["settings"]["optimality"] == 0.002
        assert d["settings"]["screen"]["screen_resolution"] == 18
