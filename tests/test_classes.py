"""Shape classes: natural order, alignment conventions, invariance, real MPEG-7 data."""

import pickle
import warnings

import numpy as np
import pytest
from PIL import Image

from planargrasp.errors import InputError, ShapeWarning, SkippedFileWarning, collect_shape_warnings
from planargrasp.shape.classes import align_spline, class_files, load_class
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.synthetic import write_class
from planargrasp.uncertainty.shapes import ShapeSet


def bottle_points(angle=0.0, scale=1.0, shift=(0.0, 0.0), n=2000):
    """A smooth bottle: wide body toward -x, narrow neck toward +x."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x = 3 * np.cos(t)
    w = 1.0 - 0.7 / (1 + np.exp(-4 * (x - 0.8)))
    y = w * np.sin(t)
    p = np.c_[x, y] * scale
    r = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return p @ r.T + np.asarray(shift)


@pytest.mark.parametrize("angle", [0.0, 1.0, np.pi, -2.5])
@pytest.mark.parametrize("scale", [0.5, 7.0])
def test_alignment_is_invariant_to_rotation_translation_scale(angle, scale):
    ref, _, _ = align_spline(fit_closed_spline(bottle_points(), n_ctrl=120)[0])
    moved, inv, off = align_spline(
        fit_closed_spline(bottle_points(angle, scale, (40.0, -3.0)), n_ctrl=120)[0]
    )
    np.testing.assert_allclose(moved.centroid, 0, atol=1e-9)
    np.testing.assert_allclose(moved.second_moment, ref.second_moment, atol=1e-6)
    assert moved.second_moment[0, 0] == pytest.approx(1.0)
    assert moved.second_moment[0, 0] > moved.second_moment[1, 1]
    # Neck (thin end) at +x: the curve is narrower at x = +2 than at x = -2.
    assert moved.central_moment_along([1, 0], 3) > 0
    s = np.linspace(0, moved.period, 4000, endpoint=False)
    p = moved.evaluate(s)
    near = lambda x0: np.ptp(p[np.abs(p[:, 0] - x0) < 0.1, 1])  # noqa: E731
    assert near(0.7 * p[:, 0].max()) < 0.6 * near(0.7 * p[:, 0].min())
    # The kept transform maps back onto the input.
    back = moved.transformed(inv, off)
    np.testing.assert_allclose(
        back.centroid, np.array([40.0, -3.0]) + 0 * back.centroid, atol=1.0 * scale
    )


def test_scale_options():
    spline = fit_closed_spline(bottle_points(scale=3.0), n_ctrl=120)[0]
    assert align_spline(spline, scale="area")[0].area == pytest.approx(1.0)
    none = align_spline(spline, scale="none")[0]
    assert none.area == pytest.approx(spline.area)
    with pytest.raises(InputError, match="scale"):
        align_spline(spline, scale="unit")


def test_class_files_natural_order_and_errors(tmp_path):
    for i in (1, 2, 10, 11):
        Image.new("L", (4, 4)).save(tmp_path / f"key-{i}.png")
    Image.new("L", (4, 4)).save(tmp_path / "bottle-01.png")
    names = [p.name for p in class_files(tmp_path, "key")]
    assert names == ["key-1.png", "key-2.png", "key-10.png", "key-11.png"]
    with pytest.raises(InputError, match="classes present: bottle, key"):
        class_files(tmp_path, "hammer")
    with pytest.raises(InputError, match="not a folder"):
        class_files(tmp_path / "missing", "key")


def test_load_synthetic_class_maps_back_to_image(tmp_path):
    write_class(tmp_path, "bottle", n=3, rng=5)
    shapes = load_class(tmp_path, "bottle")
    assert len(shapes) == 3
    for shape in shapes:
        # The aligned spline mapped back lands on the object pixels of its image.
        mask = np.asarray(Image.open(shape.source)) > 0
        inside = shape.to_image(0.8 * shape.spline.sample(200))
        rows, cols = np.round(inside).astype(int).T
        assert mask[rows, cols].mean() > 0.97
    assert len(ShapeSet.from_aligned(shapes)) == 3


@pytest.mark.parametrize("name", ["bottle", "key"])
def test_real_classes_align_with_thin_end_at_plus_x(mpeg7_dir, name):
    shapes = load_class(mpeg7_dir, name)
    assert len(shapes) == 20
    for shape in shapes:
        sp = shape.spline
        assert shape.fit.max_error <= 1.0, shape.source
        np.testing.assert_allclose(sp.centroid, 0, atol=1e-8)
        assert sp.second_moment[0, 0] == pytest.approx(1.0)
        assert abs(sp.second_moment[0, 1]) < 1e-8
        # Thin end at +x: the half at +x has less area than the half at -x.
        p = sp.sample(4000)
        right = np.ptp(p[np.abs(p[:, 0] - 1.2) < 0.1, 1]) if np.any(p[:, 0] > 1.3) else 0
        left = np.ptp(p[np.abs(p[:, 0] + 1.2) < 0.1, 1])
        assert sp.central_moment_along([1, 0], 3) > 0
        assert right < left, shape.source


def test_every_mpeg7_class_loads_and_fits_within_one_pixel(mpeg7_dir):
    import warnings

    from planargrasp.errors import ShapeWarning

    for name in ("apple", "Bone", "cup", "fork", "hammer"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = load_class(mpeg7_dir, name)
        assert len(shapes) == 20
        worst = max(s.fit.max_error for s in shapes)
        assert worst <= 1.0, (name, worst)


@pytest.fixture
def class_with_bad_files(tmp_path):
    """``bottle-01..03`` usable, ``bottle-4`` not an image, ``bottle-5`` with no object."""
    write_class(tmp_path, "bottle", n=3, rng=0, size=96)
    (tmp_path / "bottle-4.png").write_text("not an image")
    Image.fromarray(np.zeros((40, 40), np.uint8)).save(tmp_path / "bottle-5.png")
    return tmp_path


def test_load_class_raises_on_the_first_bad_file(class_with_bad_files):
    with pytest.raises(InputError, match="bottle-4.png"):
        load_class(class_with_bad_files, "bottle")
    with pytest.raises(InputError, match=r"on_error: expected 'raise' or 'skip', got 'ignore'"):
        load_class(class_with_bad_files, "bottle", on_error="ignore")


def test_load_class_returns_a_list_in_both_modes(class_with_bad_files):
    """One return type: a list of AlignedShape; the files left out are warnings."""
    good = [class_with_bad_files / f"bottle-0{i}.png" for i in (1, 2, 3)]
    raised = load_class(None, "bottle", files=good)
    shapes, caught = collect_shape_warnings(
        lambda: load_class(class_with_bad_files, "bottle", on_error="skip")
    )
    assert type(raised) is list and type(shapes) is list
    assert [s.source for s in shapes] == [s.source for s in raised] == [str(p) for p in good]
    skipped = [w for w in caught if isinstance(w, SkippedFileWarning)]
    assert [w.path for w in skipped] == [
        str(class_with_bad_files / f"bottle-{i}.png") for i in (4, 5)
    ]
    assert all(isinstance(w, ShapeWarning) and w.share is None for w in skipped)
    assert "cannot read image" in skipped[0].reason and "no object" in skipped[1].reason
    assert str(skipped[0]) == f"{skipped[0].path}: skipped: {skipped[0].reason}"
    # Nothing usable: an empty list, every file warned of.
    files = [class_with_bad_files / "bottle-4.png", class_with_bad_files / "bottle-5.png"]
    with pytest.warns(SkippedFileWarning) as record:
        assert load_class(None, "bottle", files=files, on_error="skip") == []
    assert len(record) == 2 and record[0].filename == __file__  # told at the caller's line


def test_skipped_file_warning_is_an_error_under_strict_filters(class_with_bad_files):
    """Under ``-W error`` the first skipped file raises, as any warning does."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", ShapeWarning)
        with pytest.raises(SkippedFileWarning, match="bottle-4.png: skipped"):
            load_class(class_with_bad_files, "bottle", on_error="skip")
    w = SkippedFileWarning("a.png", "no object")
    back = pickle.loads(pickle.dumps(w))
    assert (back.path, back.reason, str(back)) == (
        "a.png",
        "no object",
        "a.png: skipped: no object",
    )
