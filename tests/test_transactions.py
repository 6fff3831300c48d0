"""One output transaction per command: the issue-26 reproductions, inputs never outputs, locks,
journals and the sweep of a killed run's leftovers, ``planargrasp doctor``."""

import errno
import json
import os
import socket
import time

import pytest

from planargrasp.cli import _journal, outputs
from planargrasp.cli.main import main
from planargrasp.cli.outputs import LOCK_NAME, TEMP_PREFIX, OutputGroup, atomic_folder
from planargrasp.errors import InputError
from planargrasp.shape.synthetic import write_class

FAST = ["--resolution", "16", "--no-progress"]


@pytest.fixture(scope="module")
def bottles(tmp_path_factory):
    return write_class(tmp_path_factory.mktemp("bottles"), "bottle", n=3, rng=0, size=96)


@pytest.fixture(scope="module")
def saved(bottles, tmp_path_factory):
    path = tmp_path_factory.mktemp("saved") / "cls.npz"
    assert main(["fit", *map(str, bottles), "--save", str(path)]) == 0
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(TEMP_PREFIX))


def _fail_at_write(monkeypatch, n):
    """The n-th low-level write (1-based) fails with ENOSPC, as on a full disk."""
    calls = {"n": 0}
    real = outputs._write

    def write(fd, data):
        calls["n"] += 1
        if calls["n"] >= n:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(outputs, "_write", write)
    return calls


# ------------------------------------------------------------------ inputs are never outputs


@pytest.mark.parametrize("how", ["same", "symlink", "hardlink"])
def test_map_refuses_its_saved_class_as_out(capsys, saved, tmp_path, how):
    before = saved.read_bytes()
    out = {"same": saved, "symlink": tmp_path / "link.npz", "hardlink": tmp_path / "hard.npz"}
    if how == "symlink":
        out[how].symlink_to(saved)
    elif how == "hardlink":
        os.link(saved, out[how])
    code, _, err = run(capsys, "map", "--shapes", saved, "--out", out[how], *FAST)
    assert code == 2 and "not one of the inputs" in err and "--out" in err
    assert saved.read_bytes() == before


def test_plan_refuses_target_and_affine_cov_as_outputs(capsys, bottles, tmp_path):
    import numpy as np

    before = bottles[1].read_bytes()
    code, _, err = run(capsys, "plan", *bottles, "--target", bottles[1], "--plot", bottles[1])
    assert code == 2 and "not one of the inputs" in err and bottles[1].read_bytes() == before
    cov = tmp_path / "cov.npy"
    np.save(cov, np.eye(8) * 1e-4)
    data = cov.read_bytes()
    code, _, err = run(
        capsys, "map", *bottles, "--shape-model", "affine", "--affine-cov", cov, "--out", cov
    )
    assert code == 2 and "not one of the inputs" in err and cov.read_bytes() == data


def test_input_files_lists_every_file_option():
    import argparse

    ns = argparse.Namespace(images=["a.png", "b.png"], shapes="c.npz", target="t.png")
    ns.affine_cov = "q.npy"
    assert outputs.input_files(ns) == ["a.png", "b.png", "c.npz", "t.png", "q.npy"]


# ------------------------------------------------------------------ the group commit


def test_plan_plot_on_a_full_disk_keeps_the_old_out(capsys, bottles, tmp_path, monkeypatch):
    """Room for the .nc but not the .png: exit 2, the old p.nc untouched, nothing left."""
    nc, png = tmp_path / "p.nc", tmp_path / "p.png"
    nc.write_bytes(b"old nc")
    png.write_bytes(b"old png")
    argv = ["plan", *bottles, "--out", nc, "--plot", png, "--resolution", "16", "--top", "1"]
    argv += ["--n-centers", "4", "--check-samples", "0"]
    code, _, _ = run(capsys, *argv)  # to count the writes of the .nc (written first)
    assert code == 0
    new_nc = nc.read_bytes()
    nc.write_bytes(b"old nc")
    png.write_bytes(b"old png")
    calls = _fail_at_write(monkeypatch, 10**9)
    assert run(capsys, *argv)[0] == 0
    total, nc_writes = calls["n"], 1  # save_where writes the .nc with one write
    assert total > nc_writes and nc.read_bytes() == new_nc
    nc.write_bytes(b"old nc")
    png.write_bytes(b"old png")
    _fail_at_write(monkeypatch, nc_writes + 1)
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert "No space left" in err and "nothing was written" in err and str(nc) in err
    assert nc.read_bytes() == b"old nc" and png.read_bytes() == b"old png"
    assert leftovers(tmp_path) == []


def test_reproduce_with_results_json_a_folder_replaces_nothing(capsys, bottles, tmp_path):
    out = tmp_path / "rp"
    argv = ["reproduce", "--data", bottles[0].parent, "--classes", "bottle", "--out", out]
    argv += ["--resolution", "16", "--center", "0", "--no-netcdf", "--no-progress"]
    assert run(capsys, *argv)[0] == 0
    files = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert "report.md" in files and any(n.startswith("fig-") for n in files)
    (out / "results.json").unlink()
    (out / "results.json").mkdir()
    del files["results.json"]
    code, _, err = run(capsys, *argv)
    assert code == 2 and "results.json" in err and "nothing was written" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == files
    assert leftovers(out) == [] and not (out / LOCK_NAME).exists()


def test_group_commit_is_journaled_and_a_killed_commit_rolls_forward(tmp_path, monkeypatch):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    seen = []

    def fault(step):  # a kill after the first rename: the state on disk is kept as it is
        seen.append(step)
        if step == "rename" and seen.count("rename") == 2:
            raise _Killed

    monkeypatch.setattr(outputs, "_fault", fault)
    group = OutputGroup()
    group.add(a)
    group.add(b)
    for key, text in ((str(a), b"new a"), (str(b), b"new b")):
        with group.write(key) as f:
            f.write(text)
    monkeypatch.setattr(group, "abort", lambda: None)  # killed: no clean-up runs
    with pytest.raises(_Killed):
        group.commit()
    assert a.read_text() == "new a" and b.read_text() == "old b"
    journals = [p for p in tmp_path.iterdir() if p.name.startswith(_journal.JOURNAL_PREFIX)]
    assert len(journals) == 1 and "journal" in seen
    monkeypatch.setattr(_journal, "owner_alive", lambda pid, start: False)
    notes = _journal.recover(tmp_path)
    assert "finished the commit" in notes[0] and str(b) in notes[0]
    assert a.read_text() == "new a" and b.read_text() == "new b"
    assert leftovers(tmp_path) == []


class _Killed(BaseException):
    pass


def test_a_live_runs_journal_and_temporaries_are_left_alone(tmp_path):
    tmp = tmp_path / _journal.temp_name(".tmp")
    tmp.write_text("being written")
    old = time.time() - 3600
    os.utime(tmp, (old, old))
    assert _journal.sweep(tmp_path) == [] and tmp.exists()  # our own pid: alive


def test_sweep_removes_a_dead_runs_temporaries_once_old(tmp_path):
    dead = tmp_path / ".planargrasp-999999999.1-abcd.tmp"
    folder = tmp_path / ".planargrasp-999999999.1-abcd.d"
    dead.write_text("x")
    folder.mkdir()
    (folder / "fig.png").write_text("x")
    assert _journal.sweep(tmp_path) == []  # too young: it may be a run starting up
    old = time.time() - 60
    for p in (dead, folder):
        os.utime(p, (old, old))
    assert sorted(_journal.sweep(tmp_path)) == sorted([dead.name, folder.name])
    assert list(tmp_path.iterdir()) == []


def test_a_reused_pid_is_a_dead_owner(tmp_path):
    me = os.getpid()
    start = _journal.start_time(me)
    assert start is not None and _journal.owner_alive(me, start)
    assert not _journal.owner_alive(me, start + 1)  # the pid, another process
    assert not _journal.owner_alive(999_999_999, 0)


# ------------------------------------------------------------------ locks


def _lock_text(**over):
    doc = {"pid": os.getpid(), "start": _journal.start_time(os.getpid()), "time": time.time()}
    doc["host"] = socket.gethostname()
    return json.dumps({**doc, **over})


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (_lock_text(pid=999_999_999), "process 999999999 is gone"),
        (_lock_text(start=1), "another process"),
        ("garbage \x00\x01", "not a planargrasp lock"),
        ("[1, 2]", "not a planargrasp lock"),
        (_lock_text(host="elsewhere", time=time.time() - 3 * 86400), "host elsewhere"),
    ],
    ids=["dead", "reused-pid", "garbage", "list", "old-foreign"],
)
def test_stale_locks_are_taken_over_with_a_message(tmp_path, capsys, content, why):
    out = tmp_path / "run"
    out.mkdir()
    (out / LOCK_NAME).write_text(content)
    with atomic_folder(out) as tmp:
        doc = json.loads((out / LOCK_NAME).read_text())
        assert doc["pid"] == os.getpid() and doc["host"] == socket.gethostname()
        assert doc["start"] == _journal.start_time(os.getpid())
        (tmp / "x.png").write_text("x")
    err = capsys.readouterr().err
    assert "took over the stale lock" in err and why in err
    assert sorted(p.name for p in out.iterdir()) == ["x.png"]


@pytest.mark.parametrize(
    "content",
    [_lock_text(), _lock_text(host="elsewhere"), str(os.getpid())],
    ids=["this-host", "other-host", "pid-only"],  # the contents hold this worker's pid
)
def test_live_locks_are_refused(tmp_path, content):
    out = tmp_path / "run"
    out.mkdir()
    (out / LOCK_NAME).write_text(content)
    with pytest.raises(InputError, match="another planargrasp run"), atomic_folder(out):
        pass
    assert (out / LOCK_NAME).read_text() == content


# ------------------------------------------------------------------ doctor, signals, epilogs


def test_doctor_finishes_a_killed_commit_and_removes_leftovers(capsys, tmp_path):
    target = tmp_path / "m.nc"
    target.write_text("old")
    tmp = tmp_path / ".planargrasp-999999999.1-aaaa.tmp"
    tmp.write_text("new")
    other = tmp_path / ".planargrasp-999999999.1-bbbb.tmp"
    other.write_text("never committed")
    journal = tmp_path / ".planargrasp-commit-999999999.1-cccc.json"
    journal.write_text(json.dumps({"replace": [[str(tmp), str(target)]], "journals": []}))
    (tmp_path / LOCK_NAME).write_text("999999999")
    code, out, _ = run(capsys, "doctor", tmp_path)
    assert code == 0 and "finished the commit" in out and "stale lock" in out
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["m.nc"]
    code, out, _ = run(capsys, "doctor", target)
    assert code == 0 and "nothing to do" in out


def test_terminated_is_a_keyboard_interrupt_with_its_exit_status():
    import signal

    for signum, status in ((signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)):
        exc = outputs.Terminated(signum)
        assert isinstance(exc, KeyboardInterrupt) and exc.exit_status == status
        assert exc.signum == signum


def test_every_epilog_states_the_signal_statuses():
    from test_cli_options import SUBCOMMANDS

    for name, parser in SUBCOMMANDS.items():
        assert "143" in parser.epilog and "129" in parser.epilog and "130" in parser.epilog, name
