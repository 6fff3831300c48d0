"""cli.outputs: targets checked without touching them, replaced only on success, nothing left."""

import errno
import json
import os
import stat

import pytest

from planargrasp.cli.outputs import (
    LOCK_NAME,
    PLOT_SUFFIXES,
    TEMP_PREFIX,
    atomic_folder,
    atomic_output,
    check_output,
)
from planargrasp.errors import InputError


def test_plot_suffixes_are_matplotlib_formats():
    from matplotlib.figure import Figure

    supported = {f".{s}" for s in Figure().canvas.get_supported_filetypes()}
    assert set(PLOT_SUFFIXES) <= supported


def test_check_output_touches_nothing(tmp_path):
    target = tmp_path / "a.png"
    assert check_output(target, suffixes=PLOT_SUFFIXES) == target
    assert not target.exists() and list(tmp_path.iterdir()) == []
    target.write_text("keep")
    check_output(target)
    assert target.read_text() == "keep"
    with pytest.raises(InputError, match="one of the inputs"):
        check_output(tmp_path / "." / "a.png", inputs=[target], option="--plot")
    with pytest.raises(InputError, match=r"--plot .*a\.png.*\.png, .*got '\.xyz'"):
        check_output(tmp_path / "a.png.xyz", suffixes=PLOT_SUFFIXES, option="--plot a.png")
    with pytest.raises(InputError, match="got a folder"):
        check_output(tmp_path)
    with pytest.raises(InputError, match="device, pipe or socket"):
        check_output(os.devnull)
    with pytest.raises(InputError, match="no such folder"):
        check_output(tmp_path / "missing" / "a.png")
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(InputError, match="device, pipe or socket"):
        check_output(tmp_path / "pipe")


def test_success_replaces_with_umask_or_kept_mode(tmp_path):
    old = os.umask(0o077)
    try:
        with atomic_output(tmp_path / "new.txt") as f:
            f.write(b"new")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "new.txt").st_mode) == 0o600
    keep = tmp_path / "kept.txt"
    keep.write_text("old")
    keep.chmod(0o664)
    with atomic_output(keep) as f:
        f.write(b"new")
    assert keep.read_text() == "new" and stat.S_IMODE(os.stat(keep).st_mode) == 0o664
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.txt", "new.txt"]


def test_failure_leaves_target_and_no_temp(tmp_path):
    target = tmp_path / "t.nc"
    target.write_text("precious")
    with pytest.raises(RuntimeError), atomic_output(target) as f:
        f.write(b"partial")
        raise RuntimeError("late failure")
    with pytest.raises(InputError, match=r"t\.nc.*No space left.*nothing was written"):
        with atomic_output(target) as f:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    with pytest.raises(KeyboardInterrupt), atomic_output(target):
        raise KeyboardInterrupt
    assert target.read_text() == "precious"
    assert [p.name for p in tmp_path.iterdir()] == ["t.nc"]


def test_symlink_target_replaces_the_file_it_points_to(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    with atomic_output(link) as f:
        f.write(b"new")
    assert link.is_symlink() and real.read_text() == "new"


def test_folder_replaces_earlier_outputs_keeps_user_files(tmp_path):
    out = tmp_path / "run"
    with atomic_folder(out) as tmp:
        (tmp / "a.png").write_text("1")
        (tmp / "results.json").write_text(json.dumps({"files": ["a.png", "results.json"]}))
    (out / "notes.txt").write_text("mine")
    with atomic_folder(out) as tmp:
        (tmp / "b.png").write_text("2")
        (tmp / "results.json").write_text(json.dumps({"files": ["b.png", "results.json"]}))
    assert sorted(p.name for p in out.iterdir()) == ["b.png", "notes.txt", "results.json"]
    with pytest.raises(RuntimeError), atomic_folder(out) as tmp:
        (tmp / "c.png").write_text("3")
        raise RuntimeError
    assert sorted(p.name for p in out.iterdir()) == ["b.png", "notes.txt", "results.json"]


def test_folder_created_by_a_failed_run_is_removed(tmp_path):
    with pytest.raises(KeyboardInterrupt), atomic_folder(tmp_path / "run") as tmp:
        (tmp / "partial.png").write_text("x")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_folder_lock_refuses_a_live_run_and_takes_over_a_dead_one(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / LOCK_NAME).write_text(f"{os.getpid()}\n")
    with pytest.raises(InputError, match=rf"another planargrasp run \(pid {os.getpid()}\)"):
        with atomic_folder(out):
            pass
    assert (out / LOCK_NAME).exists()  # the other run's lock is not ours to remove
    (out / LOCK_NAME).write_text("999999999\n")
    with atomic_folder(out) as tmp:
        assert json.loads((out / LOCK_NAME).read_text())["pid"] == os.getpid()
        (tmp / "x.png").write_text("x")
    assert sorted(p.name for p in out.iterdir()) == ["x.png"]
    assert not any(p.name.startswith(TEMP_PREFIX) for p in out.iterdir())
