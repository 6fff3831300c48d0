"""Saved shapes are validated on load (issue 26): hand-edited files whose checksums match are
refused for their values, naming the file and the field; inflated sizes and JSON nesting are
limited before anything is inflated or parsed; the source image a saved class recorded is
checked before ``plan --plot`` does any work."""

from __future__ import annotations

import hashlib
import json
import os
import struct
import zipfile
from pathlib import Path

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.errors import InputError
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty import store
from planargrasp.uncertainty.store import load_shapes, save_shapes

FAST = ["--resolution", "36", "--n-centers", "20", "--check-samples", "20", "--top", "2"]


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("cls")
    files = write_class(folder, "bottle", n=3, rng=4, size=128)
    return save_shapes(load_class(None, "", files=files), folder / "cls.npz")


def _sha256(array: np.ndarray) -> str:
    """The store's checksum, as docs/file-formats.md states it (dtype string, shape, bytes)."""
    h = hashlib.sha256(f"{array.dtype.str}{array.shape}".encode())
    h.update(np.asarray(array, order="C").tobytes())
    return h.hexdigest()


def edited(src: Path, dst: Path, meta_changes: dict | None = None, **arrays: object) -> Path:
    """``src`` with some arrays (or metadata keys) replaced and every checksum recomputed, so
    that only the validation of the values can catch the edit."""
    with np.load(src, allow_pickle=False) as archive:
        meta = json.loads(archive["metadata"].tobytes())
        data = {k: archive[k] for k in archive.files if k != "metadata"}
    data.update({k: np.asarray(v) for k, v in arrays.items()})
    meta.update(meta_changes or {})
    meta["sha256"] = {k: _sha256(v) for k, v in data.items()}
    text = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(dst, metadata=text, **data)
    return dst


def _class_arrays(saved: Path) -> dict[str, np.ndarray]:
    with np.load(saved) as archive:
        return {k: archive[k] for k in archive.files if k != "metadata"}


def _cases(a: dict[str, np.ndarray]) -> dict[str, tuple[dict, str]]:
    m = len(a["n_ctrl"])
    coef = a["coef"]
    return {
        "matrix-zeros": ({"matrix": np.zeros((m, 2, 2))}, "'matrix': expected invertible"),
        "matrix-nan": ({"matrix": np.full((m, 2, 2), np.nan)}, "'matrix': expected finite"),
        "matrix-rank-1": (
            {"matrix": np.tile([[1.0, 2.0], [2.0, 4.0]], (m, 1, 1))},
            "'matrix': expected invertible",
        ),
        "pixel-size-0": ({"pixel_size": np.zeros(m)}, "'pixel_size': expected values > 0"),
        "pixel-size-neg": ({"pixel_size": -np.ones(m)}, "'pixel_size': expected values > 0"),
        "pixel-size-nan": ({"pixel_size": np.full(m, np.nan)}, "'pixel_size': expected finite"),
        "image-shape-huge": (
            {"image_shape": np.tile([10**12, 5], (m, 1))},
            "'image_shape': expected (rows, cols) from 1 to 1000000",
        ),
        "image-shape-zero": (
            {"image_shape": np.tile([0, 128], (m, 1))},
            "'image_shape': expected (rows, cols)",
        ),
        "coef-complex": ({"coef": coef + 1j}, "'coef': expected a real float64 array"),
        "coef-strings": ({"coef": coef.astype(str)}, "'coef': expected a real float64 array"),
        "coef-inf": ({"coef": np.where(coef > 0, np.inf, coef)}, "'coef': expected finite"),
        "period-0": ({"period": np.zeros(m)}, "'period': expected"),
        "fit-error-neg": ({"fit_error": -np.ones((m, 2))}, "'fit_error': expected values >= 0"),
        "n-ctrl-lies": ({"n_ctrl": a["n_ctrl"] + 1}, "'n_ctrl': expected counts"),
        "offset-shape": ({"offset": np.zeros((m, 3))}, "'offset': expected shape"),
    }


def test_every_bad_value_is_named(saved, tmp_path):
    for name, (arrays, message) in _cases(_class_arrays(saved)).items():
        path = edited(saved, tmp_path / f"{name}.npz", **arrays)
        with pytest.raises(InputError) as caught:
            load_shapes(path)
        text = str(caught.value)
        assert text.startswith(f"{path}: invalid saved shapes, field ") and message in text, (
            name,
            text,
        )


def test_an_object_array_is_refused_before_unpickling(saved, tmp_path):
    path = tmp_path / "object.npz"
    with np.load(saved) as archive:
        data = {k: archive[k] for k in archive.files}
    data["coef"] = np.array([object()] * 4, dtype=object)
    np.savez(path, **data)  # pickled on save; never unpickled on load
    with pytest.raises(InputError, match="field 'coef': expected a real float64 array, got dtype"):
        load_shapes(path)


def test_bad_sources_are_named(saved, tmp_path):
    for sources, message in (
        (["a.png"], "expected a list of 3 paths"),
        ([1, 2, 3], "expected a path"),
        (["a\0b.png", None, None], r"expected a path .* got 'a\\x00b\.png'"),
    ):
        path = edited(saved, tmp_path / "sources.npz", {"sources": sources})
        with pytest.raises(InputError, match=rf"field 'sources': {message}"):
            load_shapes(path)


def test_other_kinds_are_checked(saved, tmp_path):
    from planargrasp.uncertainty.shapes import ShapeSet

    shapes = load_shapes(saved)
    good = save_shapes(ShapeSet([s.spline for s in shapes]), tmp_path / "set.npz")
    path = edited(good, tmp_path / "set-bad.npz", weights=np.array([0.5, -0.25, 0.75]))
    with pytest.raises(InputError, match="field 'weights': expected values >= 0"):
        load_shapes(path)


@pytest.mark.parametrize(
    "case", ["matrix-zeros", "pixel-size-nan", "image-shape-huge", "coef-complex"]
)
def test_plan_on_a_hand_edited_class_exits_2(saved, tmp_path, capsys, case):
    arrays, message = _cases(_class_arrays(saved))[case]
    path = edited(saved, tmp_path / f"{case}.npz", **arrays)
    assert main(["plan", "--shapes", str(path), *FAST, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err and str(path) in captured.err
    assert "Traceback" not in captured.err and captured.err.count("\n") == 1


def _patch_declared_size(path: Path, member: str, size: int) -> None:
    """Rewrite the central directory's uncompressed size of ``member`` (a zip that says it
    inflates to ``size`` bytes, as a hostile one does)."""
    data = bytearray(path.read_bytes())
    name = member.encode()
    at = 0
    while (at := data.find(b"PK\x01\x02", at)) >= 0:
        length = struct.unpack_from("<H", data, at + 28)[0]
        if data[at + 46 : at + 46 + length] == name:
            struct.pack_into("<I", data, at + 24, size)
            break
        at += 4
    else:
        raise AssertionError(f"{member} not found")
    path.write_bytes(bytes(data))


def test_an_inflating_file_is_refused_for_its_size(saved, tmp_path, capsys):
    path = tmp_path / "bomb.npz"
    path.write_bytes(saved.read_bytes())
    _patch_declared_size(path, "coef.npy", 3_200_000_000)
    assert zipfile.ZipFile(path).getinfo("coef.npy").file_size == 3_200_000_000
    with pytest.raises(InputError, match=r"bomb\.npz: expected at most 1 GiB of arrays once infl"):
        load_shapes(path)
    assert main(["plan", "--shapes", str(path), *FAST]) == 2
    err = capsys.readouterr().err
    assert "3.20 GB" in err and "'coef.npy'" in err and "--resolution" not in err


def test_a_really_inflating_file_is_refused(saved, tmp_path, monkeypatch):
    path = tmp_path / "zeros.npz"
    with np.load(saved) as archive:
        data = {k: archive[k] for k in archive.files}
    data["coef"] = np.zeros((2**21, 2))  # 32 MiB of zeros: a few tens of KB compressed
    np.savez_compressed(path, **data)
    assert path.stat().st_size < 2**20
    monkeypatch.setattr(store, "MAX_INFLATED_BYTES", 2**24)
    with pytest.raises(InputError, match="expected at most 0.015625 GiB of arrays once inflated"):
        load_shapes(path)


def test_a_header_that_lies_about_its_size(saved, tmp_path):
    path = tmp_path / "liar.npz"
    with zipfile.ZipFile(saved) as zin, zipfile.ZipFile(path, "w") as zout:
        for item in zin.infolist():
            body = zin.read(item)
            if item.filename == "coef.npy":
                body = body.replace(b"'shape': (", b"'shape': (99999999999, ", 1)
            zout.writestr(item, body)
    with pytest.raises(InputError, match="field 'coef': expected an array that fits its"):
        load_shapes(path)


def test_deeply_nested_metadata_is_refused(saved, tmp_path, capsys):
    path = tmp_path / "deep.npz"
    with np.load(saved) as archive:
        meta = archive["metadata"].tobytes().decode()
        data = {k: archive[k] for k in archive.files if k != "metadata"}
    deep = meta[:-1] + ', "x": ' + "[" * 200_000 + "]" * 200_000 + "}"
    np.savez(path, metadata=np.frombuffer(deep.encode(), dtype=np.uint8), **data)
    with pytest.raises(InputError, match="field 'metadata': expected JSON nested at most 16 deep"):
        load_shapes(path)
    assert main(["plan", "--shapes", str(path), *FAST]) == 2
    err = capsys.readouterr().err
    assert "nested" in err and "Traceback" not in err and "Recursion" not in err


def test_brackets_inside_strings_are_not_nesting(saved, tmp_path):
    sources = ["[" * 100 + '"{' * 50 + ".png", None, None]
    path = edited(saved, tmp_path / "strings.npz", {"sources": sources})
    assert load_shapes(path)[0].source == sources[0]


@pytest.fixture
def no_planning(monkeypatch: pytest.MonkeyPatch) -> None:
    """The planner must not start: the recorded source image is checked before the work."""
    import planargrasp.planning.planner as planner

    def refuse(*args, **kwargs):
        raise AssertionError("planning started")

    monkeypatch.setattr(planner, "plan_grasps", refuse)


def test_a_moved_source_image_fails_before_the_work(saved, tmp_path, capsys, no_planning):
    moved = "gone/bottle-1.png"
    path = edited(saved, tmp_path / "moved.npz", {"sources": [moved, None, None]})
    argv = ["plan", "--shapes", str(path), *FAST, "--plot", str(tmp_path / "p.png")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"'{moved}'" in err and os.path.abspath(moved) in err and str(path) in err
    assert "no such file" in err and "Traceback" not in err
    assert not (tmp_path / "p.png").exists()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_as_source_image_does_not_hang(saved, tmp_path, capsys, no_planning):
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    path = edited(saved, tmp_path / "fifo.npz", {"sources": [str(fifo), None, None]})
    assert main(["plan", "--shapes", str(path), *FAST, "--plot", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err
    assert "FIFO" in err and "not a regular file" in err and str(fifo) in err


def test_a_source_image_over_the_limit(saved, tmp_path, capsys, monkeypatch, no_planning):
    monkeypatch.setenv("PLANARGRASP_MAX_IMAGE_PIXELS", "1000")
    assert main(["plan", "--shapes", str(saved), *FAST, "--plot", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err
    assert "128 x 128" in err and "at most 0.001 megapixels" in err and "Traceback" not in err


def test_a_replaced_source_image(saved, tmp_path, capsys, no_planning):
    from PIL import Image

    other = tmp_path / "other.png"
    Image.new("L", (50, 40)).save(other)
    path = edited(saved, tmp_path / "replaced.npz", {"sources": [str(other), None, None]})
    assert main(["plan", "--shapes", str(path), *FAST, "--plot", str(tmp_path / "p.png")]) == 2
    assert "to be 128 x 128 pixels as recorded, got 50 x 40" in capsys.readouterr().err


def test_a_good_class_plans_and_plots(saved, tmp_path, capsys):
    plot = tmp_path / "p.png"
    assert main(["plan", "--shapes", str(saved), *FAST, "--plot", str(plot)]) == 0
    assert plot.stat().st_size > 0
    capsys.readouterr()
    moved = edited(saved, tmp_path / "moved.npz", {"sources": ["gone.png", None, None]})
    assert main(["plan", "--shapes", str(moved), *FAST, "--json"]) == 0  # no --plot: not read
