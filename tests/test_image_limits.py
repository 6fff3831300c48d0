"""One pixel and file-size limit for every image read (issue 26): the CLI's image arguments,
``reproduce --data``, the Python API and the readers all refuse an oversized image from its
header, before anything is decoded, with an error naming the file and the limit; a FIFO or a
device is named as such and never opened; empty plan lists are a clear error."""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageFile

import planargrasp as pg
from planargrasp.cli.main import main
from planargrasp.errors import InputError, SkippedFileWarning
from planargrasp.shape.images import (
    MAX_IMAGE_PIXELS,
    image_size,
    mask_from_file,
    max_image_bytes,
    max_image_pixels,
    open_image,
)
from planargrasp.shape.synthetic import write_class


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def write_blank_png(path: Path, width: int, height: int) -> Path:
    """A valid 1-bit PNG of ``width x height`` black pixels, compressed row by row (a few KB
    for 12000 x 12000: the decompression bomb of the issue, without the memory to draw it)."""
    row = b"\0" * (1 + (width + 7) // 8)  # filter byte, packed bits
    z = zlib.compressobj(9)
    data = b"".join(z.compress(row) for _ in range(height)) + z.flush()
    header = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", data)
    path.write_bytes(png + _chunk(b"IEND", b""))
    return path


@pytest.fixture(scope="module")
def bombs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("bombs")
    (folder / "12k").mkdir()
    (folder / "30k").mkdir()
    return {
        "12k": write_blank_png(folder / "12k" / "bottle-1.png", 12000, 12000),
        "30k": write_blank_png(folder / "30k" / "bottle-1.png", 30000, 30000),
    }


@pytest.fixture
def no_decoding(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any decoding of an image fails the test: the limit must be checked from the header."""

    def refuse(self, *args, **kwargs):
        raise AssertionError(f"decoded {self.size}")

    monkeypatch.setattr(ImageFile.ImageFile, "load", refuse)


def test_the_bombs_are_small_files_of_many_pixels(bombs):
    assert bombs["12k"].stat().st_size < 30_000
    assert image_size(bombs["12k"], max_pixels=10**9) == (12000, 12000)
    assert image_size(bombs["30k"], max_pixels=10**9) == (30000, 30000)  # above Pillow's limit


@pytest.mark.parametrize("which, size", [("12k", "12000 x 12000"), ("30k", "30000 x 30000")])
def test_load_class_refuses_a_bomb_unread(bombs, no_decoding, which, size):
    path = bombs[which]
    for call in (
        lambda: pg.load_class(path.parent, "bottle"),
        lambda: pg.load_class(None, "", files=[path]),
        lambda: pg.load_class(path.parent, "bottle", on_error="raise"),
        lambda: mask_from_file(path),
    ):
        with pytest.raises(InputError) as caught:
            call()
        message = str(caught.value)
        assert message.startswith(f"{path}: ") and size in message
        assert "at most 64 megapixels" in message and "PLANARGRASP_MAX_IMAGE_PIXELS" in message


def test_skipping_a_bomb_names_it(bombs, no_decoding):
    with pytest.warns(SkippedFileWarning, match="12000 x 12000") as caught:
        shapes = pg.load_class(None, "", files=[bombs["12k"]], on_error="skip")
    assert shapes == [] and caught[0].message.path == str(bombs["12k"])


@pytest.mark.parametrize("which", ["12k", "30k"])
def test_reproduce_and_map_refuse_a_bomb_with_exit_2(bombs, no_decoding, which, tmp_path, capsys):
    path = bombs[which]
    argv = ["reproduce", "--data", str(path.parent), "--classes", "bottle"]
    assert main([*argv, "--out", str(tmp_path / "rp")]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "at most 64 megapixels" in err
    assert "Traceback" not in err and "DecompressionBomb" not in err
    assert main(["map", str(path), "--resolution", "16"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "at most 64 megapixels" in err and "Traceback" not in err


def test_the_limit_is_raised_by_the_environment_or_a_keyword(tmp_path, monkeypatch):
    path = tmp_path / "small.png"
    Image.new("L", (20, 10)).save(path)
    assert max_image_pixels() == MAX_IMAGE_PIXELS and max_image_bytes() == 2**30
    monkeypatch.setenv("PLANARGRASP_MAX_IMAGE_PIXELS", "199")
    assert max_image_pixels() == 199
    with pytest.raises(InputError, match=r"small\.png: expected an image of at most .* 20 x 10"):
        image_size(path)
    assert image_size(path, max_pixels=200) == (10, 20)  # the keyword wins
    monkeypatch.setenv("PLANARGRASP_MAX_IMAGE_PIXELS", "2_000")
    assert image_size(path) == (10, 20)
    for bad in ("lots", "0", "-5", "1.5", "nan"):
        monkeypatch.setenv("PLANARGRASP_MAX_IMAGE_PIXELS", bad)
        with pytest.raises(InputError, match="PLANARGRASP_MAX_IMAGE_PIXELS: expected a positive"):
            image_size(path)
    monkeypatch.delenv("PLANARGRASP_MAX_IMAGE_PIXELS")
    for bad in (0, -1, 2.5, True, "100"):
        with pytest.raises(InputError, match="max_pixels: expected a positive whole number"):
            image_size(path, max_pixels=bad)


def test_the_file_size_limit(tmp_path, monkeypatch, capsys):
    path = tmp_path / "noise.png"
    Image.fromarray(np.random.default_rng(0).integers(0, 255, (64, 64), dtype=np.uint8)).save(path)
    monkeypatch.setenv("PLANARGRASP_MAX_IMAGE_BYTES", "1000")
    with pytest.raises(InputError, match=r"noise\.png: expected an image file of at most"):
        mask_from_file(path)
    assert main(["map", str(path), "--resolution", "16"]) == 2
    err = capsys.readouterr().err
    assert "PLANARGRASP_MAX_IMAGE_BYTES" in err and "Traceback" not in err


def test_the_environment_reaches_the_cli(bombs, tmp_path, monkeypatch, capsys, no_decoding):
    folder = tmp_path / "cls"
    files = write_class(folder, "bottle", n=2, rng=0, size=96)
    monkeypatch.setenv("PLANARGRASP_MAX_IMAGE_PIXELS", "1000")
    assert main(["map", *map(str, files), "--resolution", "16"]) == 2
    err = capsys.readouterr().err
    assert "96 x 96" in err and "at most 0.001 megapixels" in err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_is_named_and_never_opened(tmp_path, capsys):
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)  # opening it for reading would block: the check is a stat
    for call in (
        lambda: mask_from_file(fifo),
        lambda: image_size(fifo),
        lambda: pg.load_class(None, "", files=[fifo]),
    ):
        with pytest.raises(InputError, match=r"pipe\.png: expected an image file, got a FIFO"):
            call()
    assert main(["map", str(fifo), "--resolution", "16"]) == 2
    err = capsys.readouterr().err
    assert "FIFO" in err and "not a regular file" in err and "not found" not in err


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="no /dev/null")
def test_a_device_is_named(capsys):
    with pytest.raises(InputError, match="/dev/null: expected an image file, got a character"):
        mask_from_file("/dev/null")
    assert main(["map", "/dev/null", "--resolution", "16"]) == 2
    assert "character device: not a regular file" in capsys.readouterr().err


def test_open_image_is_lazy_and_closes(tmp_path):
    path = tmp_path / "a.png"
    Image.new("L", (30, 20), 255).save(path)
    with open_image(path) as img:
        assert img.size == (30, 20) and np.asarray(img).shape == (20, 30)
    assert img.fp is None  # closed on leaving the block


def test_a_non_image_keeps_its_message(tmp_path):
    path = tmp_path / "text.png"
    path.write_text("not an image")
    with pytest.raises(InputError, match=r"text\.png: cannot read image"):
        image_size(path)
    with pytest.raises(InputError, match=r"nothere\.png: file not found"):
        image_size(tmp_path / "nothere.png")


@pytest.mark.parametrize("estimator", ["estimate_grid", "estimate_mc"])
def test_empty_angle_lists_are_a_clear_error(estimator):
    ellipse, _ = pg.fit_closed_spline(pg.shape.ellipse_points(2.0, 1.0).points, n_ctrl=12)
    estimate = getattr(pg, estimator)
    for theta1, theta2, named in (([], [], "theta1 and theta2"), ([0.5], [], "theta2")):
        with pytest.raises(InputError, match=rf"expected at least one plan, got none: {named}"):
            estimate(pg.ShapeSet([ellipse]), [0.0, 0.0], theta1, theta2)
    with pytest.raises(InputError, match="center empty"):
        estimate(pg.ShapeSet([ellipse]), np.zeros((0, 2)), [0.5], [1.0])
