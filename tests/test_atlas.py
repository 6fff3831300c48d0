"""The grasp atlas of a batch store: table, best plans, gallery (store built without Dask)."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numba
import numpy as np
import pytest
from PIL import Image

from planargrasp.batch.settings import batch_settings
from planargrasp.batch.store import BatchStore
from planargrasp.batch.tasks import compute_piece, fit_class, task_list
from planargrasp.cli.main import main
from planargrasp.report.atlas import atlas_rows


def _ellipse_image(path: Path, a: float, b: float, angle: float, shift: tuple[int, int]) -> None:
    rows, cols = np.mgrid[0:120, 0:120].astype(float)
    x, y = cols - 60 - shift[0], rows - 60 - shift[1]
    c, s = np.cos(angle), np.sin(angle)
    u, v = c * x + s * y, -s * x + c * y
    mask = (u / a) ** 2 + (v / b) ** 2 <= 1
    Image.fromarray(np.where(mask, 255, 0).astype(np.uint8)).save(path)


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> BatchStore:
    """Ellipses (rotated, shifted) as class ``ellipse``, and a class ``empty`` with no object."""
    data = tmp_path_factory.mktemp("atlas-data")
    for i, (angle, shift) in enumerate([(0.0, (0, 0)), (0.7, (5, -3)), (2.0, (-4, 6))], 1):
        _ellipse_image(data / f"ellipse-{i}.png", 40.0, 18.0, angle, shift)
    Image.fromarray(np.zeros((50, 50), np.uint8)).save(data / "empty-1.png")
    settings = batch_settings(data, center=[-0.5, 0.0, 0.5], resolution=48)
    store = BatchStore.create_or_resume(tmp_path_factory.mktemp("atlas") / "store", settings)
    entries = {}
    threads, env = numba.get_num_threads(), dict(os.environ)  # the tasks pin one thread
    try:
        fits = {c: fit_class(settings["data"], c, settings["fit"]) for c in settings["classes"]}
        for t in task_list(settings["classes"], grippers=settings["gripper"], plan=False):
            rec = compute_piece(fits[t.class_name], t, settings, str(store.path))
            entries[t.key] = {
                "class": t.class_name,
                "status": "done" if rec["ok"] else "failed",
                "error": rec["error"],
                "file": t.piece,
            }
    finally:
        numba.set_num_threads(threads)
        os.environ.clear()
        os.environ.update(env)
    store.write_manifest({"tasks": entries})
    return store


def test_rows_state_shapes_means_and_best_plans(store) -> None:
    rows = {r["class"]: r for r in atlas_rows(store)}
    assert rows.keys() == {"ellipse", "empty"}
    assert rows["empty"]["status"].startswith(str(Path(store.settings["data"]) / "empty-1.png"))
    e = rows["ellipse"]
    assert e["status"] == "ok" and e["n_shapes"] == 3
    ind = store.load_piece("maps/ellipse--independent.nc")["probability"].values.astype(float)
    np.testing.assert_allclose(e["mean"]["independent"], ind.mean(axis=(1, 2)), rtol=1e-12)
    # Brute force over the exchangeable cells theta1 < theta2.
    theta = 2 * np.pi * np.arange(48) / 48
    best = max(
        (ind[k, i, j], k, i, j)
        for k in range(3)
        for i in range(48)
        for j in range(48)
        if theta[i] < theta[j]
    )
    b = e["best"]["independent"]
    assert b["probability"] == pytest.approx(best[0])
    assert (b["c"], b["theta1"], b["theta2"]) == pytest.approx(
        ([-0.5, 0.0, 0.5][best[1]], theta[best[2]], theta[best[3]])
    )
    # Known answer: an ellipse (aligned: major axis on x) is best held by parallel jaws across
    # its short axis, at its center (a plateau of near-ties around pi/2; ties keep grid order).
    p = e["best"]["parallel"]
    par = store.load_piece("maps/ellipse--parallel.nc")["probability"].values.astype(float)
    assert p["c"] == 0.0 and abs(p["theta1"] - np.pi / 2) < 0.3
    assert par[1, 12] == pytest.approx(p["probability"], abs=1e-3) and p["probability"] > 0.95


def test_atlas_command_writes_table_and_gallery(store, tmp_path, capsys) -> None:
    out = tmp_path / "atlas"
    assert main(["atlas", str(store.path), "--out", str(out), "--dpi", "40"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["atlas.csv", "atlas.md", "gallery.png"]
    with open(out / "atlas.csv", newline="") as f:
        table = {r["class"]: r for r in csv.DictReader(f)}
    assert abs(float(table["ellipse"]["best_parallel_theta1_rad"]) - np.pi / 2) < 0.3
    assert float(table["ellipse"]["mean_independent_c+0.00"]) > 0
    md = (out / "atlas.md").read_text()
    assert "| ellipse | 3 |" in md and "- empty: empty-1.png:" in md
    with Image.open(out / "gallery.png") as img:
        assert img.width > 100 and img.height > 100
    assert "atlas of 2 classes" in capsys.readouterr().out


def test_atlas_of_a_folder_that_is_no_store(tmp_path, capsys) -> None:
    assert main(["atlas", str(tmp_path), "--out", str(tmp_path / "a")]) == 2
    assert "expected a batch store" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
