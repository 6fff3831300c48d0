"""A batch's two plan pieces of a class in one pass (issue 24): the same pieces, one record each."""

from __future__ import annotations

import os
from pathlib import Path

import numba
import pytest

import planargrasp.batch.tasks as tasks
from planargrasp.batch.engine import _groups
from planargrasp.batch.settings import batch_settings
from planargrasp.batch.store import BatchStore
from planargrasp.batch.tasks import (
    FitResult,
    compute_piece,
    compute_plan_pair,
    fit_class,
    pairs_plans,
    task_list,
)
from planargrasp.cli.main import main
from planargrasp.grasp.gripper import Gripper
from planargrasp.grasp.metric import Metric
from planargrasp.shape.synthetic import write_class

BOTH = (Gripper.independent(), Gripper.parallel())
NOISY = [Gripper(k, 0.5) for k in ("independent", "parallel")]  # P < 1: the seeds matter


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("pair-data")
    write_class(folder, "bottle", n=3, rng=2, size=96)
    return folder


@pytest.fixture
def worker_state():
    """The tasks pin one thread (`set_up_worker`): put the test process back as it was."""
    threads, env = numba.get_num_threads(), dict(os.environ)
    yield
    numba.set_num_threads(threads)
    os.environ.clear()
    os.environ.update(env)


def test_which_runs_pair_their_plans(data):
    def pairs(**kw):
        return pairs_plans(batch_settings(data, **{"plan": True, "resolution": 16, **kw}))

    assert pairs()  # both point grippers, closure at mu, exhaustive
    assert pairs(grippers=BOTH[::-1])
    assert not pairs(plan=False)
    assert not pairs(grippers=[Gripper.parallel()])
    assert not pairs(epsilon=0.01)  # the screen shares no contacts
    assert not pairs(grippers=[Gripper(k, 0.05, 1.0) for k in ("independent", "parallel")])
    wide = [Gripper(k, 0.05, 0.0, (0.0, 50.0)) for k in ("independent", "parallel")]
    assert not pairs(grippers=wide)
    assert not pairs(metric=Metric.epsilon(1.0))
    assert not pairs(metric=Metric.closure(friction="normal:0.5,0.1"))


def test_the_pair_is_submitted_once_both_pieces_are_missing():
    todo = task_list(["a", "b"], grippers=["independent", "parallel"], plan=True)
    groups = _groups(todo, True)
    assert [[t.key for t in g] for g in groups] == [
        ["maps/a--independent"],
        ["maps/a--parallel"],
        ["plan/a--independent", "plan/a--parallel"],
        ["maps/b--independent"],
        ["maps/b--parallel"],
        ["plan/b--independent", "plan/b--parallel"],
    ]
    assert [len(g) for g in _groups(todo, False)] == [1] * len(todo)
    resumed = [t for t in todo if t.key != "plan/b--independent"]  # stored already
    assert [t.key for g in _groups(resumed, True) for t in g] == [t.key for t in resumed]
    assert [len(g) for g in _groups(resumed, True)] == [1, 1, 2, 1, 1, 1]


def test_the_pair_writes_the_pieces_of_two_tasks(data, tmp_path, worker_state):
    settings = batch_settings(data, grippers=NOISY, plan=True, resolution=16, top=2, seed=5)
    plans = [t for t in task_list(["bottle"], grippers=settings["gripper"], plan=True)]
    plans = [t for t in plans if t.kind == "plan"]
    fitted = fit_class(str(data), "bottle", settings["fit"])
    one = BatchStore.create_or_resume(tmp_path / "one", settings)
    two = BatchStore.create_or_resume(tmp_path / "two", settings)
    recs = compute_plan_pair(fitted, plans, settings, str(one.path))
    alone = [compute_piece(fitted, t, settings, str(two.path)) for t in plans]
    assert [r["task"] for r in recs] == [t.key for t in plans]
    assert all(r["ok"] and r["error"] is None and r["seconds"] > 0 for r in recs)
    for t, r, a in zip(plans, recs, alone, strict=True):
        assert one.load_piece(t.piece).identical(two.load_piece(t.piece)), t.key
        assert r["sha256"] == a["sha256"]  # the same file, byte for byte
        assert set(r) == set(a)


def test_a_failed_pair_records_each_task_as_alone(data, tmp_path, worker_state, monkeypatch):
    settings = batch_settings(data, plan=True, resolution=16, top=2)
    plans = [t for t in task_list(["bottle"], grippers=settings["gripper"], plan=True)]
    plans = [t for t in plans if t.kind == "plan"]
    store = BatchStore.create_or_resume(tmp_path / "store", settings)
    bad = FitResult("bottle", None, 0, "ValueError: no image", 0.1)
    recs = compute_plan_pair(bad, plans, settings, str(store.path))
    assert [(r["ok"], r["error"]) for r in recs] == [(False, "ValueError: no image")] * 2

    def fails(*args):
        raise RuntimeError("the pass failed")

    monkeypatch.setattr(tasks, "plan_pair_pieces", fails)  # then each alone: both computed
    fitted = fit_class(str(data), "bottle", settings["fit"])
    recs = compute_plan_pair(fitted, plans, settings, str(store.path))
    assert [r["ok"] for r in recs] == [True, True]
    assert store.pieces("plans") == [t.piece for t in plans]


def test_a_paired_run_stores_the_pieces_of_single_tasks(data, tmp_path, worker_state):
    """End to end on a local cluster: the paired plan pieces are those of `compute_piece`."""
    out = tmp_path / "store"
    argv = ["batch", str(data), "--out", str(out), "--resolution", "16", "--plan", "--top", "2"]
    argv += ["--variance", "0.5"]  # P < 1: the Monte Carlo checks depend on the seeds
    assert main([*argv, "--workers", "1", "--no-progress"]) == 0
    store = BatchStore.open(out)
    settings = store.settings
    assert pairs_plans(settings)
    fitted = fit_class(str(data), "bottle", settings["fit"])
    alone = BatchStore.create_or_resume(tmp_path / "alone", settings)
    entries = store.manifest()["tasks"]
    for t in task_list(["bottle"], grippers=settings["gripper"], plan=True):
        assert entries[t.key]["status"] == "done"
        if t.kind == "plan":
            compute_piece(fitted, t, settings, str(alone.path))
            assert store.load_piece(t.piece).identical(alone.load_piece(t.piece)), t.key
    assert sorted(r["task"] for r in store.log()) == sorted(entries)
