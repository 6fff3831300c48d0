"""Batch runs against hostile input: scheduler addresses, damaged store files, races, signals.

Issue 26: a bad ``--scheduler`` is refused before connecting, a port that is not a scheduler
fails within ``--connect-timeout``; damaged ``settings.json``, manifest and pieces are named
(and pieces recomputed on resume); two runs into one new store: one is refused and the store is
complete; SIGTERM and SIGINT end a run with 143 and 130, removing a new store without results.
"""

from __future__ import annotations

import http.server
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numba
import pytest
import xarray as xr

from planargrasp._processes import start_time as process_start
from planargrasp.batch import engine
from planargrasp.batch.lock import StoreLock
from planargrasp.batch.settings import batch_settings
from planargrasp.batch.store import BatchStore, atomic_write_dataset, file_sha256
from planargrasp.batch.tasks import compute_piece, fit_class, task_list
from planargrasp.cli.main import main
from planargrasp.errors import InputError
from planargrasp.grasp.gripper import Gripper
from planargrasp.shape.synthetic import write_class

THREADS = {v: "1" for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
TINY = ["--resolution", "16", "--workers", "1", "--no-progress"]


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two classes of three small synthetic images each."""
    folder = tmp_path_factory.mktemp("robust-data")
    for i, name in enumerate(("bottle", "key")):
        write_class(folder, name, n=3, rng=i, size=96)
    return folder


def _pieces(settings: dict, store: BatchStore) -> dict[str, dict]:
    """Compute every piece in this process (no Dask) and record them as a run does."""
    threads, env = numba.get_num_threads(), dict(os.environ)  # the tasks pin one thread
    entries = {}
    try:
        fits = {c: fit_class(settings["data"], c, settings["fit"]) for c in settings["classes"]}
        for t in task_list(settings["classes"], grippers=settings["gripper"], plan=False):
            rec = compute_piece(fits[t.class_name], t, settings, str(store.path))
            assert rec["ok"], rec["error"]
            entries[t.key] = {
                "class": t.class_name,
                "status": "done",
                "error": None,
                "file": t.piece,
                "sha256": rec["sha256"],
            }
    finally:
        numba.set_num_threads(threads)
        os.environ.clear()
        os.environ.update(env)
    store.write_manifest({"tasks": entries})
    return entries


@pytest.fixture(scope="module")
def good_store(data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished store of the tiny data (both classes, the parallel gripper)."""
    settings = batch_settings(data, grippers=[Gripper.parallel()], resolution=16)
    out = tmp_path_factory.mktemp("robust-store") / "store"
    _pieces(settings, BatchStore.create_or_resume(out, settings))
    return out


def _copy(store: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(store, tmp_path / "copy"))


def _cli(capsys, *argv) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


def _resume_argv(data: Path, out: Path) -> list:
    return ["batch", data, "--out", out, "--grippers", "parallel", *TINY]


# --- --scheduler -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("address", "why"),
    [
        ("foo://127.0.0.1:8786", "unknown scheme 'foo'"),
        ("127.0.0.1", "no port"),
        ("tcp://", "no host and no port"),
        ("tcp://:8786", "no host"),
        ("tcp://127.0.0.1:0", "expected a port 1..65535, got '0'"),
        ("tcp://127.0.0.1:70000", "expected a port 1..65535, got '70000'"),
        ("tcp://127.0.0.1:http", "expected a port 1..65535, got 'http'"),
    ],
)
def test_a_bad_scheduler_address_is_refused_before_connecting(
    data, tmp_path, capsys, address, why
) -> None:
    out = tmp_path / "store"
    code, err = _cli(capsys, "batch", data, "--out", out, "--scheduler", address, *TINY)
    assert code == 2
    assert err.startswith("planargrasp: error: --scheduler: expected a Dask scheduler address")
    assert why in err and "Traceback" not in err
    assert not out.exists()


def test_scheduler_addresses_are_normalised() -> None:
    assert engine.scheduler_address("127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert engine.scheduler_address("TLS://[::1]:8786") == "tls://[::1]:8786"
    assert engine.scheduler_address("tcp://node-3:8786/") == "tcp://node-3:8786"
    with pytest.raises(InputError, match="unknown scheme 'http'"):
        engine.scheduler_address("http://127.0.0.1:8786")


def test_a_web_server_is_not_a_scheduler(data, tmp_path, capsys) -> None:
    """A port that answers HTTP fails within --connect-timeout, with a message saying so."""

    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # no request log on stderr
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    out = tmp_path / "store"
    address = f"tcp://127.0.0.1:{server.server_address[1]}"
    try:
        code, err = _cli(
            capsys,
            *_resume_argv(data, out),
            "--scheduler",
            address,
            "--connect-timeout",
            "2",
        )
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)
    assert code == 2, err
    assert f"cannot use the scheduler at {address}" in err
    assert "not a Dask scheduler" in err and "Traceback" not in err
    assert not out.exists()


def test_a_closed_port_is_refused(data, tmp_path, capsys) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed once the socket is
    out = tmp_path / "store"
    code, err = _cli(capsys, *_resume_argv(data, out), "--scheduler", f"127.0.0.1:{port}")
    assert code == 2
    assert f"nothing listens on port {port}" in err and "connection refused" in err
    assert not out.exists()


def test_connect_timeout_is_checked_and_not_a_setting(data, tmp_path, capsys) -> None:
    code, err = _cli(capsys, *_resume_argv(data, tmp_path / "s"), "--connect-timeout", "0")
    assert code == 2 and "--connect-timeout" in err and "expected a number > 0" in err
    settings = batch_settings(data, resolution=16)
    assert not any("timeout" in key for key in settings)


# --- damaged store files ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("settings.json", b"{not json", "expected a JSON object, got unreadable JSON"),
        ("settings.json", b"[1, 2]", "expected a JSON object, got a JSON list"),
        ("settings.json", b'{"settings": {"classes": 3}}', "settings 'data' to be"),
        ("settings.json", b"[" * 100000 + b"]" * 100000, "got unreadable JSON"),
        ("manifest.json", b"\x00\xff garbage", "expected a JSON object, got unreadable JSON"),
        ("manifest.json", b'{"tasks": [1]}', "'tasks' to be an object of task entries"),
    ],
)
def test_a_damaged_store_file_is_named(
    good_store, data, tmp_path, capsys, name, content, message
) -> None:
    out = _copy(good_store, tmp_path)
    (out / name).write_bytes(content)
    for argv in (_resume_argv(data, out), ["atlas", out, "--out", tmp_path / "atlas"]):
        code, err = _cli(capsys, *argv)
        assert code == 2, (argv[0], err)
        assert f"planargrasp: error: {out / name}: damaged store file: " in err, err
        assert message in err and "Traceback" not in err
    assert (out / name).read_bytes() == content  # nothing was rewritten
    assert not (tmp_path / "atlas").exists()


def _rewrite(path: Path, change) -> None:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        piece = change(ds.load())
    atomic_write_dataset(piece, path)


@pytest.mark.parametrize(
    ("change", "problem"),
    [
        (lambda ds: ds.rename_dims({"theta1": "angle"}), "with dims (center, theta1), got dims"),
        (lambda ds: ds.drop_vars("probability"), "expected a variable 'probability', got none"),
    ],
)
def test_atlas_names_a_piece_of_the_wrong_form(good_store, tmp_path, capsys, change, problem):
    """A piece with a renamed dim or a missing variable (no checksum recorded: an older store,
    or a killed run's last piece) is named, not a KeyError."""
    out = _copy(good_store, tmp_path)
    manifest = json.loads((out / "manifest.json").read_text())
    for entry in manifest["tasks"].values():
        entry.pop("sha256")
    (out / "manifest.json").write_text(json.dumps(manifest))
    piece = out / "maps" / "key--parallel.nc"
    _rewrite(piece, change)
    code, err = _cli(capsys, "atlas", out, "--out", tmp_path / "atlas")
    assert code == 2
    assert f"{piece}: damaged store piece: " in err and problem in err
    assert "Traceback" not in err
    assert "--out" not in err and not (tmp_path / "atlas").exists()


def test_a_corrupted_piece_is_named_by_atlas_and_recomputed_on_resume(good_store, tmp_path, capsys):
    out = _copy(good_store, tmp_path)
    piece = out / "maps" / "bottle--parallel.nc"
    good = file_sha256(piece)
    blob = bytearray(piece.read_bytes())
    blob[len(blob) // 2] ^= 0xFF  # one flipped byte: the file may even still open
    piece.write_bytes(bytes(blob))
    code, err = _cli(capsys, "atlas", out, "--out", tmp_path / "atlas")
    assert code == 2
    assert f"{piece}: damaged store piece: its checksum differs" in err
    assert "--out" not in err

    # A resumed run does not count it as done: it is removed and listed as missing.
    store = BatchStore.open(out)
    tasks = task_list(store.settings["classes"], grippers=["parallel"], plan=False)
    notes: list[str] = []
    run = engine._Run(store, tasks, None, notes.append)
    status = {k: e["status"] for k, e in run.entries.items()}
    assert status == {"maps/bottle--parallel": "missing", "maps/key--parallel": "done"}
    assert notes == [
        f"{piece}: its checksum differs from the one recorded when it was written; "
        "computing it again"
    ]
    assert not piece.exists()
    # Recomputed (here without Dask), it is the same piece again.
    _pieces(store.settings, store)
    assert file_sha256(piece) == good
    assert {e["status"] for e in engine._Run(store, tasks, None).entries.values()} == {"done"}


def test_a_piece_without_a_recorded_checksum_is_checked_and_recorded(good_store, tmp_path):
    out = _copy(good_store, tmp_path)
    (out / "manifest.json").unlink()  # as a run killed before its first manifest
    store = BatchStore.open(out)
    tasks = task_list(store.settings["classes"], grippers=["parallel"], plan=False)
    run = engine._Run(store, tasks, None)
    for entry in run.entries.values():
        assert entry["status"] == "done"
        assert entry["sha256"] == file_sha256(out / entry["file"])


# --- the lock and the new-store race ---------------------------------------------------------


def test_two_runs_into_one_new_store_one_is_refused(data, tmp_path, monkeypatch) -> None:
    """In process and exact: run A holds the store (inside its compute step) until run B has
    returned; B, started at the same moment, must be refused and must leave A's store alone.
    Twenty times, with either thread reaching the lock first."""
    settings = batch_settings(data, grippers=[Gripper.parallel()], resolution=16)
    b_done = threading.Event()

    def compute(run, todo, *args):
        b_done.wait(timeout=60)  # hold the lock until the other run gave up
        for t in todo:
            run.record(
                {
                    "task": t.key,
                    "class_name": t.class_name,
                    "ok": True,
                    "error": None,
                    "seconds": 0.0,
                    "sha256": None,
                }
            )
        return 0.0, 1

    monkeypatch.setattr(engine, "_compute", compute)
    for i in range(20):
        out = tmp_path / f"store-{i}"
        barrier = threading.Barrier(2)
        results: dict[int, object] = {}
        b_done.clear()

        def go(n: int, barrier=barrier, results=results, out=out) -> None:
            barrier.wait(timeout=30)
            try:
                results[n] = engine.run_batch(settings, out)
            except InputError as exc:
                results[n] = exc
                b_done.set()

        threads = [threading.Thread(target=go, args=(n,)) for n in (0, 1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=120)
        refused = [r for r in results.values() if isinstance(r, InputError)]
        ran = [r for r in results.values() if isinstance(r, engine.BatchReport)]
        assert len(refused) == 1 and len(ran) == 1, results
        assert "the store is in use by another run (pid" in str(refused[0])
        assert ran[0].n_computed == 2
        assert BatchStore.open(out).settings == settings  # the store is complete, not removed
        assert not (out / ".lock").exists()


def test_two_batch_commands_started_together(data, tmp_path) -> None:
    """Two real ``planargrasp batch`` processes into one new store, started together.

    Each round costs one full local-cluster run (6-10 s on 2 busy cores), so 5 rounds here, not
    20, to stay near a minute; the exact in-process test above does 20. One run computes, the
    other is refused (or, had it started after the first finished, finds everything done), and
    the store is complete with each piece computed once.
    """
    env = {**os.environ, **THREADS}
    cmd = [sys.executable, "-m", "planargrasp", "batch", str(data), *TINY]
    refusals = 0
    for i in range(5):
        out = tmp_path / f"store-{i}"
        procs = [
            subprocess.Popen(
                [*cmd, "--out", str(out)],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
            for _ in range(2)
        ]
        results = [(p.wait(timeout=300), *p.communicate()) for p in procs]
        codes = sorted(rc for rc, _, _ in results)
        assert codes in ([0, 0], [0, 2]), results
        for rc, stdout, stderr in results:
            assert "Traceback" not in stderr
            if rc == 2:
                assert "the store is in use by another run" in stderr
                refusals += 1
            elif "0 computed" in stdout:
                assert "4 already in the store" in stdout
        store = BatchStore.open(out)
        assert {e["status"] for e in store.manifest()["tasks"].values()} == {"done"}
        assert len(store.pieces("maps")) == 4
        computed = [r["task"] for r in store.log() if r["ok"]]
        assert sorted(computed) == sorted(set(computed)) and len(computed) == 4
        for name, sha in store.checksums().items():
            assert file_sha256(out / name) == sha
        assert not (out / ".lock").exists()
    assert refusals >= 1  # the runs did overlap: the race was exercised


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _write_lock(folder: Path, **record) -> None:
    base = {"pid": os.getpid(), "start": process_start(os.getpid()), "token": "t"}
    base["host"] = socket.gethostname()
    (folder / ".lock").write_text(json.dumps({**base, **record}))


@pytest.mark.parametrize(
    ("record", "why"),
    [
        ({"pid": "dead"}, "is gone"),
        ({"start": -1}, "is now another process"),
        (None, "not a lock of a planargrasp run"),
    ],
)
def test_a_stale_lock_is_taken_over_with_a_notice(tmp_path, record, why) -> None:
    if record is None:
        (tmp_path / ".lock").write_bytes(b"\x00garbage")
    else:
        if record.get("pid") == "dead":
            record = {"pid": _dead_pid(), "start": None}
        _write_lock(tmp_path, **record)
    notes: list[str] = []
    lock = StoreLock(tmp_path)
    lock.acquire(notice=notes.append)
    assert lock.held and len(notes) == 1 and why in notes[0], notes
    assert json.loads((tmp_path / ".lock").read_text())["pid"] == os.getpid()
    lock.release()
    assert not (tmp_path / ".lock").exists()


def test_a_live_lock_is_not_taken_over(tmp_path) -> None:
    _write_lock(tmp_path)  # this very process, same start time
    with pytest.raises(InputError, match="in use by another run"):
        StoreLock(tmp_path).acquire()
    _write_lock(tmp_path, host="elsewhere.example")
    with pytest.raises(InputError, match=r"on elsewhere\.example.*remove .*\.lock"):
        StoreLock(tmp_path).acquire()
    assert json.loads((tmp_path / ".lock").read_text())["host"] == "elsewhere.example"


# --- signals ---------------------------------------------------------------------------------


def _interrupt_in_warm_up(data: Path, out: Path, signum: int) -> tuple[int, str, bool]:
    """Start a new store's run, send ``signum`` once the store exists (the cluster starting or
    warming up, before any piece), and return (exit status, stderr, workers gone)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "planargrasp", "batch", str(data), "--out", str(out), *TINY],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **THREADS},
        start_new_session=True,
    )
    try:
        for _ in range(3000):  # at most 300 s
            if (out / "settings.json").exists() or proc.poll() is not None:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        time.sleep(1.0)  # into the cluster's start or warm-up
        assert not list((out / "maps").glob("[!.]*.nc")), "a piece was written already"
        if signum == signal.SIGINT:  # a terminal's Ctrl-C reaches the whole group; one
            for _ in range(600):  # during the cluster's start is dropped: pressed until it ends
                os.killpg(proc.pid, signum)
                try:
                    proc.wait(timeout=0.2)
                    break
                except subprocess.TimeoutExpired:
                    pass
        else:
            proc.send_signal(signum)  # timeout(1), kill(1): the command only
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    gone = False
    for _ in range(300):  # the workers (same process group) stop: at most 30 s
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            gone = True
            break
        time.sleep(0.1)
    if not gone:
        os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, stderr, gone


@pytest.mark.parametrize(
    ("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["TERM", "INT"]
)
def test_a_signal_in_the_warm_up_removes_the_new_store(data, tmp_path, signum, code) -> None:
    out = tmp_path / "store"
    rc, stderr, gone = _interrupt_in_warm_up(data, out, signum)
    assert rc == code, stderr
    name = signal.Signals(signum).name
    assert f"planargrasp: interrupted ({name}); the new store was removed" in stderr
    assert "Traceback" not in stderr and "distributed" not in stderr, stderr
    assert not out.exists()
    assert gone, "worker processes outlived the run"
