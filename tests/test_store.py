"""Saved shapes: round trips bit for bit, clear errors (exit 2) for damaged or foreign files."""

import json
import zipfile

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.errors import InputError
from planargrasp.planning.maps import load_maps, probability_maps
from planargrasp.shape.classes import load_class
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty.affine_space import AffineShapeSpace
from planargrasp.uncertainty.matching import MatchingErrorModel
from planargrasp.uncertainty.pca import PCAShapeModel
from planargrasp.uncertainty.shapes import ShapeSet
from planargrasp.uncertainty.store import FORMAT_VERSION, _digest, load_shapes, save_shapes

VARIABLES = ("probability", "std_error", "lower", "upper")


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    return write_class(tmp_path_factory.mktemp("keys"), "key", n=3, rng=2, size=128)


@pytest.fixture(scope="module")
def aligned(images):
    return load_class(None, "", files=images)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def models(aligned):
    base = aligned[0].spline
    return {
        "set": ShapeSet(aligned, weights=[0.5, 0.3, 0.2]),
        "affine": AffineShapeSpace(
            aligned[0], np.linspace(0, 1, base.n_ctrl), cov=np.diag(np.full(8, 1e-3))
        ),
        "matching": MatchingErrorModel(base, base.coef[::5], 0.02, [[1, 0.1, 0.2], [0, 1.1, 0]]),
        "pca": PCAShapeModel.fit(aligned, n_ctrl=24),
    }


def test_class_round_trip_keeps_everything(tmp_path, aligned):
    back = load_shapes(save_shapes(aligned, tmp_path / "c.npz"))
    assert len(back) == len(aligned)
    for a, b in zip(aligned, back, strict=True):
        np.testing.assert_array_equal(a.spline.coef, b.spline.coef)
        assert a.spline.period == b.spline.period
        np.testing.assert_array_equal(a.matrix, b.matrix)
        np.testing.assert_array_equal(a.offset, b.offset)
        assert (a.fit, a.source, a.image_shape, a.pixel_size) == (
            b.fit,
            b.source,
            b.image_shape,
            b.pixel_size,
        )
        np.testing.assert_array_equal(a.to_image([[0.1, 0.2]]), b.to_image([[0.1, 0.2]]))


@pytest.mark.parametrize("name", ["set", "affine", "matching", "pca"])
def test_model_round_trip_gives_bit_identical_maps(tmp_path, aligned, name):
    model = models(aligned)[name]
    back = load_shapes(save_shapes(model, tmp_path / "m.npz"))
    assert type(back) is type(model)
    kw = dict(resolution=16, n_shapes=None if name == "set" else 5, rng=7)
    a, b = probability_maps(model, [0.0, 0.4], **kw), probability_maps(back, [0.0, 0.4], **kw)
    for v in VARIABLES:
        np.testing.assert_array_equal(a[v].values, b[v].values)


def test_sampler_models_cannot_be_saved(tmp_path, aligned):
    space = AffineShapeSpace(aligned[0], cov=lambda n, rng: np.zeros((n, 8)))
    with pytest.raises(InputError, match="user sampler of q cannot be saved"):
        save_shapes(space, tmp_path / "s.npz")
    with pytest.raises(InputError, match="expected a list of AlignedShape"):
        save_shapes("bottle", tmp_path / "s.npz")


def test_fit_save_then_map_shapes_is_bit_identical(capsys, tmp_path, images):
    saved = tmp_path / "keys.npz"
    code, _, err = run(capsys, "fit", *images, "--save", saved)
    assert code == 0, err
    common = ["--resolution", "16", "--center", "-0.5,0.5"]
    code, _, err = run(capsys, "map", *images, *common, "--out", tmp_path / "a.nc")
    assert code == 0, err
    code, _, err = run(capsys, "map", "--shapes", saved, *common, "--out", tmp_path / "b.nc")
    assert code == 0, err
    a, b = load_maps(tmp_path / "a.nc"), load_maps(tmp_path / "b.nc")
    for v in VARIABLES:
        np.testing.assert_array_equal(a[v].values, b[v].values)
    # A saved class feeds the shape models too; a saved model is used as it is.
    argv = ["--shape-model", "pca", "--n-shapes", "8", "--resolution", "16"]
    code, out, err = run(capsys, "best", "--shapes", saved, *argv, "--check-samples", "0")
    assert code == 0 and "P=" in out, err
    model = tmp_path / "pca.npz"
    save_shapes(PCAShapeModel.fit(load_shapes(saved), n_ctrl=24), model)
    code, out, err = run(capsys, "map", "--shapes", model, "--n-shapes", "4", "--resolution", "16")
    assert code == 0 and "integrated" in out, err
    code, _, err = run(capsys, "map", "--shapes", model, "--shape-model", "affine")
    assert code == 2 and "--shape-model must be class" in err
    code, _, err = run(capsys, "map", images[0], "--shapes", saved)
    assert code == 2 and "not both" in err


def rewrite(src, dst, change):
    """Copy the npz ``src`` to ``dst`` with ``change(name, bytes) -> bytes`` per member."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, change(item.filename, zin.read(item.filename)))


def test_damaged_and_foreign_files_exit_2_with_a_reason(capsys, tmp_path, aligned):
    good = save_shapes(aligned, tmp_path / "good.npz")
    data = good.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF
    (tmp_path / "flipped.npz").write_bytes(bytes(flipped))
    (tmp_path / "text.npz").write_text("hello")
    np.savez(tmp_path / "foreign.npz", x=np.zeros(3))

    with np.load(good) as archive:
        meta = json.loads(archive["metadata"].tobytes())
        arrays = {k: archive[k] for k in archive.files if k != "metadata"}
    meta.update(format_version=FORMAT_VERSION + 1, planargrasp_version="9.0")
    text = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(tmp_path / "newer.npz", metadata=text, **arrays)

    def tamper(name, body):  # valid zip, but an array no longer matches its checksum
        return body[:-8] + np.float64(1.5).tobytes() if name == "coef.npy" else body

    rewrite(good, tmp_path / "tampered.npz", tamper)
    cases = {
        "truncated": "not an .npz archive",
        "flipped": "corrupted, truncated or of another kind",
        "text": "not an .npz archive",
        "foreign": "corrupted, truncated or of another kind",
        "newer": f"planargrasp 9.0 in format version {FORMAT_VERSION + 1}; this planargrasp",
        "tampered": "checksums do not match",
        "missing": "no such file",
    }
    for name, message in cases.items():
        path = tmp_path / f"{name}.npz"
        with pytest.raises(InputError, match=message):
            load_shapes(path)
        code, out, err = run(capsys, "map", "--shapes", path, "--resolution", "16")
        assert code == 2 and message in err and str(path) in err, (name, err)
        assert "Traceback" not in err and out == ""


def test_fit_save_to_a_bad_target_does_no_work(capsys, tmp_path, images):
    code, _, err = run(capsys, "fit", *images, "--save", tmp_path / "nope" / "x.npz")
    assert code == 2 and "existing folder" in err
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    code, _, err = run(capsys, "fit", bad, "--save", tmp_path / "x.npz")
    assert code == 2 and "bad.png" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.png"]  # nothing written


@pytest.mark.parametrize("name", ["set", "affine", "matching", "pca"])
def test_model_round_trip_keeps_the_length_scale(tmp_path, aligned, name):
    """A saved model converts a gripper's lengths as the model it was saved from did."""
    model = models(aligned)[name]
    if name == "matching":  # built from a plain spline: give it the scale of a pixel class
        model = MatchingErrorModel(
            model.outline, model.keypoints, 0.02, model.observed_transform, length_scale=0.004
        )
    assert not np.allclose(model.length_scale, 1.0)  # the test would not see a lost scale
    back = load_shapes(save_shapes(model, tmp_path / "m.npz"))
    np.testing.assert_array_equal(back.length_scale, model.length_scale)


def resave(src, dst, version, **arrays):
    """``src`` written again as ``dst`` in ``version``, with ``arrays`` replaced (None: dropped)
    and the checksums recomputed, as another writer would make it."""
    with np.load(src) as archive:
        meta = json.loads(archive["metadata"].tobytes())
        kept = {k: archive[k] for k in archive.files if k != "metadata"}
    for name, value in arrays.items():
        kept.pop(name) if value is None else kept.update({name: np.asarray(value)})
    meta.update(format_version=version, sha256={k: _digest(v) for k, v in kept.items()})
    np.savez(dst, metadata=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **kept)
    return dst


def test_a_version_1_model_reads_with_length_scale_1(tmp_path, aligned):
    good = save_shapes(models(aligned)["pca"], tmp_path / "v2.npz")
    assert load_shapes(resave(good, tmp_path / "v1.npz", 1, length_scale=None)).length_scale == 1
    with pytest.raises(InputError, match="length_scale"):  # version 2 needs it
        load_shapes(resave(good, tmp_path / "bad.npz", 2, length_scale=None))


@pytest.mark.parametrize("name", ["set", "affine"])
def test_a_non_positive_length_scale_is_refused(tmp_path, aligned, name):
    good = save_shapes(models(aligned)[name], tmp_path / "good.npz")
    bad = -np.load(good)["length_scale"]
    with pytest.raises(InputError, match="length_scale"):
        load_shapes(resave(good, tmp_path / "bad.npz", FORMAT_VERSION, length_scale=bad))
