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

    def refuse(scheduler, workers):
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
