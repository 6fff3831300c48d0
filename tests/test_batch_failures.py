"""A batch run that fails before any result leaves the user's folder as it was; an atlas needs
results."""

from __future__ import annotations

from pathlib import Path

import pytest

from planargrasp.batch import engine
from planargrasp.batch.settings import batch_settings
from planargrasp.batch.store import BatchStore
from planargrasp.cli.main import main
from planargrasp.errors import InputError
from planargrasp.shape.synthetic import write_class


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("data")
    write_class(folder, "bottle", n=2, rng=1, size=96)
    return folder


@pytest.fixture
def no_cluster(monkeypatch: pytest.MonkeyPatch) -> None:
    """Connecting to the cluster fails, as with an unreachable ``--scheduler``."""

    def refuse(*args, **kwargs):
        raise InputError("cannot connect to the scheduler (refused)", source="--scheduler")

    monkeypatch.setattr(engine, "_client", refuse)


def _batch(data: Path, out: Path) -> int:
    return main(["batch", str(data), "--out", str(out), "--resolution", "16", "--no-progress"])


def test_a_new_store_is_removed_when_the_run_gets_no_result(data, tmp_path, no_cluster, capsys):
    out = tmp_path / "store"
    assert _batch(data, out) == 2
    assert "cannot connect to the scheduler" in capsys.readouterr().err
    assert not out.exists()
    empty = tmp_path / "empty"  # an existing empty folder stays, empty
    empty.mkdir()
    assert _batch(data, empty) == 2
    assert empty.is_dir() and not any(empty.iterdir())


def test_a_resumed_store_is_kept_when_the_run_fails(data, tmp_path, no_cluster, capsys):
    out = tmp_path / "store"
    settings = batch_settings(data, classes=["bottle"], resolution=16)
    BatchStore.create_or_resume(out, settings)
    before = {p.relative_to(out) for p in out.rglob("*")}
    with pytest.raises(InputError, match="cannot connect"):
        engine.run_batch(settings, out)
    assert {p.relative_to(out) for p in out.rglob("*")} >= before
    assert (out / "settings.json").is_file()


def test_atlas_of_a_store_without_results_is_an_error(data, tmp_path, capsys):
    out = tmp_path / "store"
    BatchStore.create_or_resume(out, batch_settings(data, classes=["bottle"], resolution=16))
    assert main(["atlas", str(out), "--out", str(tmp_path / "atlas")]) == 2
    assert "expected a store with results, got none" in capsys.readouterr().err
    assert not (tmp_path / "atlas").exists()


def test_pieces_record_what_the_loading_changed(tmp_path):
    """A class whose images were cleaned (a speck dropped) says so in its pieces' attributes;
    a clean class records none."""
    import os

    import numba
    import numpy as np
    from PIL import Image

    from planargrasp.batch.tasks import compute_piece, fit_class, task_list

    data = tmp_path / "data"
    data.mkdir()
    write_class(data, "bottle", n=2, rng=1, size=96)
    for i in (1, 2):
        a = np.array(Image.open(data / f"bottle-0{i}.png").convert("L"))
        a = np.pad(a, 4, constant_values=a[0, 0])  # keep the object off the border
        a[1, 1] = 255 - a[0, 0]  # a one-pixel speck of object colour
        Image.fromarray(a).save(data / f"specks-{i}.png")
    settings = batch_settings(data, classes=["bottle", "specks"], resolution=16)
    store = BatchStore.create_or_resume(tmp_path / "store", settings)
    threads, env = numba.get_num_threads(), dict(os.environ)  # the tasks pin one thread
    try:
        attrs = {}
        for name in ("bottle", "specks"):
            fitted = fit_class(str(data), name, settings["fit"])
            task = next(t for t in task_list([name], grippers=["parallel"], plan=False))
            assert compute_piece(fitted, task, settings, str(store.path))["ok"]
            attrs[name] = store.load_piece(task.piece).attrs
    finally:
        numba.set_num_threads(threads)
        os.environ.clear()
        os.environ.update(env)
    assert attrs["bottle"]["n_cleaned_images"] == 0 and "shape_warnings" not in attrs["bottle"]
    assert attrs["specks"]["n_cleaned_images"] == 2
    assert attrs["specks"]["shape_warnings"].count("dropped 1 extra component(s) (1 px)") == 2
