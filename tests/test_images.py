import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.images import mask_from_file, mask_from_gray, read_mask
from planargrasp.shape.masks import (
    Silhouette,
    binomial_kernel,
    blur_mask,
    blur_order_for_size,
    border_sides,
    clean_mask,
)


@pytest.fixture
def shape_mask() -> np.ndarray:
    """An L-shaped object (asymmetric, so flips and transposes show) with background around."""
    m = np.zeros((20, 24), bool)
    m[4:15, 5:10] = True
    m[11:15, 5:19] = True
    return m


def _image(mask: np.ndarray, variant: str) -> Image.Image:
    """Pillow image of ``mask`` in a mode/value convention named by ``variant``."""
    u8 = mask.astype(np.uint8)
    ramp = [v for g in range(256) for v in (g, g, g)]
    rgb = np.stack([u8] * 3, axis=-1)
    if variant == "1":
        return Image.fromarray(mask)
    if variant in ("L-255", "L-1"):
        return Image.fromarray(u8 * (255 if variant == "L-255" else 1))
    if variant.startswith("P-"):
        high = 255 if variant == "P-ramp255" else 1
        img = Image.fromarray(u8 * high, mode="L").convert("P")
        img.putpalette([0, 0, 0, 255, 255, 255] if variant == "P-index01" else ramp)
        if variant == "P-transparency":  # index 0 transparent (and white!), object black
            img.putpalette([255, 255, 255, 0, 0, 0])
            img.info["transparency"] = 0
        return img
    if variant == "RGB-255":
        return Image.fromarray(rgb * 255)
    if variant == "RGB-1":
        return Image.fromarray(rgb)
    if variant == "RGB-color":  # dark red object on black
        return Image.fromarray(rgb * np.array([120, 0, 0], np.uint8))
    if variant == "RGBA-alpha":  # constant black colour, object opaque
        return Image.fromarray(np.dstack([np.zeros_like(rgb), u8 * 255]))
    if variant == "RGBA-opaque":
        return Image.fromarray(np.dstack([rgb * 255, np.full_like(u8, 255)]))
    if variant == "RGBA-both":  # white opaque object, transparent background of random colour
        noise = np.random.default_rng(0).integers(0, 256, rgb.shape, dtype=np.uint8)
        return Image.fromarray(np.dstack([np.where(rgb, 255, noise), u8 * 255]).astype(np.uint8))
    if variant == "LA-alpha":
        return Image.fromarray(np.dstack([np.full_like(u8, 200), u8 * 255]), mode="LA")
    if variant == "I;16":
        return Image.fromarray(mask.astype(np.uint16) * 65535)
    raise AssertionError(variant)


ALL = ["1", "L-255", "L-1", "P-index01", "P-ramp255", "P-ramp1", "P-transparency", "RGB-255"]
ALL += ["RGB-1", "RGB-color", "RGBA-alpha", "RGBA-opaque", "RGBA-both", "LA-alpha", "I;16"]
CASES = [("PNG", v) for v in ALL] + [("TIFF", v) for v in ALL if v != "P-transparency"]
CASES += [("GIF", v) for v in ["1", "L-255", "P-index01", "P-ramp255", "P-ramp1", "RGB-255"]]
CASES += [("GIF", "P-transparency")]
# Not BMP "P-index01": Pillow 13 writes it as 8-bit with a 2-colour palette and reads that back
# as mode "1" with garbage pixels (read_mask then reports a constant image).
CASES += [("BMP", v) for v in ["1", "L-255", "L-1", "P-ramp255", "RGB-255", "RGB-1"]]
CASES += [("JPEG", v) for v in ["L-255", "RGB-255", "RGB-color"]]


@pytest.mark.parametrize(("fmt", "variant"), CASES, ids=[f"{f}-{v}" for f, v in CASES])
def test_read_mask_formats_and_modes(tmp_path, shape_mask, fmt, variant):
    path = tmp_path / f"shape.{fmt.lower()}"
    img = _image(shape_mask, variant)
    img.save(path, format=fmt, **({"quality": 90} if fmt == "JPEG" else {}))
    if variant == "P-transparency":
        with Image.open(path) as reread:
            assert reread.info.get("transparency") == 0
    mask = read_mask(path)
    assert mask.dtype == bool and mask.shape == shape_mask.shape
    np.testing.assert_array_equal(mask, shape_mask)


def test_read_mask_jpeg_noise(tmp_path, shape_mask):
    big = np.kron(shape_mask, np.ones((4, 4), bool))
    Image.fromarray(big.astype(np.uint8) * 255).save(tmp_path / "a.jpg", quality=30)
    np.testing.assert_array_equal(read_mask(tmp_path / "a.jpg"), big)


def test_read_mask_threshold(tmp_path):
    gray = np.zeros((6, 6), np.uint8)
    gray[1:5, 1:5] = [[0, 10, 20, 30]] * 2 + [[40, 50, 60, 70]] * 2
    Image.fromarray(gray).save(tmp_path / "g.png")
    mask, info = mask_from_file(tmp_path / "g.png", threshold=35)
    np.testing.assert_array_equal(mask, gray > 35)
    assert (info.threshold, info.method, info.polarity, info.gray_range) == (
        35.0,
        "given",
        "bright",
        (0.0, 70.0),
    )
    np.testing.assert_array_equal(read_mask(str(tmp_path / "g.png"), threshold=0), gray > 0)
    # A many-level image: Otsu's threshold (skimage), reported.
    from skimage.filters import threshold_otsu

    mask, info = mask_from_file(tmp_path / "g.png")
    assert info.method == "otsu" and info.threshold == pytest.approx(
        threshold_otsu(gray.astype(float))
    )
    np.testing.assert_array_equal(mask, gray > threshold_otsu(gray))


def test_two_level_threshold_is_midway(tmp_path, shape_mask):
    Image.fromarray(shape_mask.astype(np.uint8) * 200 + 20).save(tmp_path / "m.png")
    mask, info = mask_from_file(tmp_path / "m.png")
    np.testing.assert_array_equal(mask, shape_mask)
    assert (info.method, info.threshold, info.polarity, info.polarity_from) == (
        "two-level",
        120.0,
        "bright",
        "auto",
    )
    assert info.channel == "gray" and info.image_shape == shape_mask.shape and not info.inverted


@pytest.mark.parametrize("fmt", ["png", "jpg"])
def test_dark_object_on_bright_background_is_inverted(tmp_path, shape_mask, fmt):
    Image.fromarray(np.where(shape_mask, 0, 255).astype(np.uint8)).save(tmp_path / f"d.{fmt}")
    with pytest.warns(ShapeWarning, match=r"d\.\w+: dark object on a bright background \(100%"):
        mask, info = mask_from_file(tmp_path / f"d.{fmt}")
    np.testing.assert_array_equal(mask, shape_mask)
    assert info.polarity == "dark" and info.inverted and info.polarity_from == "auto"
    assert info.as_dict()["inverted"] is True
    # Forced polarity: no detection, no warning.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bright, info = mask_from_file(tmp_path / f"d.{fmt}", polarity="bright")
        np.testing.assert_array_equal(bright, ~shape_mask)
        assert info.polarity_from == "given" and not info.inverted
        dark, _ = mask_from_file(tmp_path / f"d.{fmt}", polarity="dark")
        np.testing.assert_array_equal(dark, shape_mask)


def test_polarity_from_border_majority():
    """The background is the side holding most border pixels, even if the object touches it."""
    gray = np.zeros((10, 10))
    gray[0:6, 2:8] = 1.0  # a bright object covering 6 of the 36 border pixels
    mask, info = mask_from_gray(gray)
    assert info.polarity == "bright"
    np.testing.assert_array_equal(mask, gray > 0.5)
    with pytest.raises(InputError, match=r"polarity: expected one of \('auto', 'bright', 'dark'\)"):
        mask_from_gray(gray, polarity="light")
    with pytest.raises(InputError, match=r"expected a finite 2-D gray image"):
        mask_from_gray(np.full((3, 3), np.nan))


def test_read_mask_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"nothere\.png: file not found"):
        read_mask(tmp_path / "nothere.png")


def test_read_mask_not_an_image(tmp_path):
    (tmp_path / "text.png").write_text("this is not an image\n")
    with pytest.raises(InputError, match=r"text\.png: cannot read image \(expected PNG"):
        read_mask(tmp_path / "text.png")


def test_read_mask_truncated(tmp_path, shape_mask):
    Image.fromarray(np.kron(shape_mask, np.ones((8, 8), np.uint8)) * 255).save(tmp_path / "a.png")
    data = (tmp_path / "a.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"cut\.png: cannot read image .*truncated"):
        read_mask(tmp_path / "cut.png")


def test_read_mask_constant_empty_full(tmp_path, shape_mask):
    Image.fromarray(np.full((5, 5), 7, np.uint8)).save(tmp_path / "c.png")
    with pytest.raises(InputError, match=r"c\.png: image is constant \(every pixel is 7\)"):
        read_mask(tmp_path / "c.png")
    Image.fromarray(shape_mask.astype(np.uint8) * 255).save(tmp_path / "m.png")
    with pytest.raises(InputError, match=r"m\.png: threshold 255 leaves no object: no pixel is"):
        read_mask(tmp_path / "m.png", threshold=255)
    with pytest.raises(InputError, match=r"m\.png: threshold -1 leaves no background: every"):
        read_mask(tmp_path / "m.png", threshold=-1)
    for bad in (float("nan"), "10", True, [1]):
        with pytest.raises(InputError, match=r"threshold: expected a finite number, got"):
            read_mask(tmp_path / "m.png", threshold=bad)


def test_clean_mask_keeps_clean_mask(shape_mask):
    out = clean_mask(shape_mask)
    assert out.dtype == bool
    np.testing.assert_array_equal(out, shape_mask)
    np.testing.assert_array_equal(clean_mask(shape_mask.astype(np.uint8)), shape_mask)


def test_clean_mask_drops_components(shape_mask):
    m = shape_mask.copy()
    m[1, 1] = m[17:19, 20:22] = True  # two strays: 1 and 4 pixels
    m[15, 19] = True  # touches the object only at a corner: 4-connectivity drops it
    with pytest.warns(ShapeWarning, match=r"a\.png: dropped 3 extra component\(s\) \(6 px\)"):
        out = clean_mask(m, source="a.png")
    np.testing.assert_array_equal(out, shape_mask)


def test_clean_mask_fills_holes(shape_mask):
    m = shape_mask.copy()
    m[6, 7] = m[12:14, 12:14] = False
    with pytest.warns(ShapeWarning, match=r"filled 2 hole\(s\) \(5 px\)"):
        out = clean_mask(m)
    np.testing.assert_array_equal(out, shape_mask)


def test_clean_mask_corner_gap_is_no_hole():
    m = np.zeros((20, 20), bool)
    m[5:15, 5:15] = True
    m[5, 5] = m[6, 6] = False  # (6, 6) reaches the outside through a corner: not a hole
    np.testing.assert_array_equal(clean_mask(m), m)


def test_clean_mask_touching_border(shape_mask):
    m = np.zeros((10, 12), bool)
    m[0:5, 3:9] = True
    with pytest.raises(InputError, match=r"b\.png: object touches the image border \(top\)"):
        clean_mask(m, source="b.png", strict_border=True)
    with pytest.warns(ShapeWarning, match=r"b\.png: object touches the image border \(top\)"):
        np.testing.assert_array_equal(clean_mask(m, source="b.png"), m)
    m[4:10, 6:12] = True
    assert border_sides(m) == ("top", "bottom", "right")
    with pytest.raises(InputError, match=r"\(top, bottom, right\).*strict_border=True"):
        clean_mask(m, strict_border=True)
    with pytest.warns(ShapeWarning, match=r"\(top, bottom, right\).*--strict-border"):
        np.testing.assert_array_equal(clean_mask(m), m)
    assert border_sides(shape_mask) == ()


def test_clean_mask_too_small():
    m = np.zeros((10, 10), bool)
    m[3:6, 3:6] = True
    with pytest.raises(InputError, match=r"object too small: 9 pixels, bounding box 3 x 3"):
        clean_mask(m)
    m = np.zeros((30, 30), bool)
    m[5, 5:25] = m[6, 5:25] = True  # 40 pixels but only 2 rows tall
    with pytest.raises(InputError, match=r"40 pixels, bounding box 2 x 20; expected at least 16"):
        clean_mask(m)


@pytest.mark.parametrize(
    ("mask", "match"),
    [
        (
            np.zeros((3, 4, 2), bool),
            r"mask: expected a 2-D boolean mask \(H, W\), got shape \(3, 4, 2\)",
        ),
        (np.full((3, 4), 2), "expected a mask of 0/1 values, got values in 2..2"),
        (np.array([["a", "b"]]), "got shape"),
        (np.zeros((3, 4), bool), "empty mask: expected some object pixels, got none"),
        (np.ones((3, 4), bool), "mask fills the whole image"),
    ],
)
def test_clean_mask_bad_input(mask, match):
    with pytest.raises(InputError, match=match):
        clean_mask(mask)


def test_binomial_kernel_values():
    np.testing.assert_array_equal(binomial_kernel(0), [1.0])
    np.testing.assert_array_equal(binomial_kernel(1), [0.5, 0.5])
    np.testing.assert_array_equal(binomial_kernel(4) * 16, [1, 4, 6, 4, 1])
    np.testing.assert_array_equal(binomial_kernel(np.int64(2)), [0.25, 0.5, 0.25])


@given(st.integers(0, 80))
def test_binomial_kernel_is_normalized_with_variance_order_over_4(order):
    k = binomial_kernel(order)
    x = np.arange(order + 1) - order / 2
    assert k.shape == (order + 1,)
    np.testing.assert_allclose(k.sum(), 1.0, rtol=1e-12)
    np.testing.assert_allclose(k, k[::-1])
    np.testing.assert_allclose((k * x**2).sum(), order / 4, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("order", [-1, 2.0, True, "4", None])
def test_binomial_kernel_bad_order(order):
    with pytest.raises(InputError, match=r"order: expected a non-negative integer, got"):
        binomial_kernel(order)


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4, 7, 10, 12, 16])
def test_blur_mask(shape_mask, order):
    sil = blur_mask(shape_mask, order=order, source="s")
    assert isinstance(sil, Silhouette) and sil.source == "s" and sil.shape == (20, 24)
    assert sil.order == order and sil.info is None
    # Cropped to the object's bounding box (rows 4..14, cols 5..18), padded.
    assert sil.image.shape == (11 + 4 + order, 14 + 4 + order)
    np.testing.assert_array_equal(sil.offset, np.array([2 + order / 2] * 2) - (4, 5))
    # mass is kept, the border is background, values stay in [0, 1]
    np.testing.assert_allclose(sil.image.sum(), shape_mask.sum())
    for edge in (sil.image[:2], sil.image[-2:], sil.image[:, :2], sil.image[:, -2:]):
        assert not edge.any()
    assert sil.image.min() >= 0 and sil.image.max() <= 1 + 1e-12
    # the blur does not move the object: centroids agree once the offset is removed
    rows, cols = np.indices(sil.image.shape)
    centroid = np.array([(rows * sil.image).sum(), (cols * sil.image).sum()]) / sil.image.sum()
    np.testing.assert_allclose(centroid - sil.offset, np.argwhere(shape_mask).mean(axis=0))
    with pytest.raises(ValueError, match="read-only"):
        sil.image[0, 0] = 1


def test_blur_mask_order_0_is_padded_mask(shape_mask):
    sil = blur_mask(shape_mask, order=0)
    np.testing.assert_array_equal(sil.image, np.pad(shape_mask[4:15, 5:19], 2).astype(float))


def test_blur_mask_is_separable_binomial(shape_mask):
    sil = blur_mask(shape_mask, order=2)
    k = binomial_kernel(2)
    expected = np.pad(shape_mask[4:15, 5:19].astype(float), 2 + 2)
    for axis in (0, 1):
        expected = np.apply_along_axis(lambda v: np.convolve(v, k, mode="valid"), axis, expected)
    np.testing.assert_allclose(sil.image, expected)


@pytest.mark.parametrize("order", [17, 40, 113])
def test_wide_blur_cut_at_4_sigma_matches_full_binomial(order):
    m = np.zeros((120, 130), bool)
    m[20:100, 40:90] = m[50:60, 10:40] = True
    sil = blur_mask(m, order=order)
    full = np.pad(m[20:100, 10:90].astype(float), 2 + order)
    for axis in (0, 1):
        full = np.apply_along_axis(
            lambda v: np.convolve(v, binomial_kernel(order), mode="valid"), axis, full
        )
    shift = (2 + order / 2) - (sil.offset[0] + 20)  # rows of `full` beyond the cut kernel
    assert shift == int(shift) and shift == (2 + order / 2) - (sil.offset[1] + 10)
    k = int(shift)
    crop = full[k : k + sil.image.shape[0], k : k + sil.image.shape[1]]
    np.testing.assert_allclose(sil.image, crop, atol=1e-4)
    assert sil.image.min() >= 0 and sil.image.max() <= 1 + 1e-12 and not sil.image[:2].any()
    np.testing.assert_allclose(sil.image.sum(), m.sum())


def test_blur_order_for_size_scales_with_area(shape_mask):
    assert blur_order_for_size(150**2) == 4 and blur_order_for_size(300**2) == 16
    assert blur_order_for_size(75**2) == 1 and blur_order_for_size(10) == 1
    sil = blur_mask(np.kron(shape_mask, np.ones((30, 30), bool)), order=None)
    assert sil.order == blur_order_for_size(shape_mask.sum() * 900) == 15
    for bad in (0, -1.0, float("nan")):
        with pytest.raises(InputError, match="n_pixels: expected a positive pixel count"):
            blur_order_for_size(bad)


def test_blur_mask_bad_order(shape_mask):
    with pytest.raises(InputError, match="order: expected a non-negative integer, got -2"):
        blur_mask(shape_mask, order=-2)


WARNED = {"apple-9.png", "Bone-12.png", "cup-7.png", "cup-8.png"}
WARNED |= {"fork-6.png", "fork-9.png", "fork-10.png", "fork-13.png"}


def test_mpeg7_border_and_polarity(mpeg7_dir):
    """Every image reads and cleans with default options; the strict border check refuses
    exactly the images whose object touches the border; only rat-09 is inverted."""
    touching, inverted = set(), set()
    for path in sorted(mpeg7_dir.glob("*.png")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ShapeWarning)
            mask, info = mask_from_file(path)
            clean = clean_mask(mask, source=str(path))
        messages = [str(w.message) for w in caught]
        if info.inverted:
            inverted.add(path.name)
        if border_sides(clean):
            touching.add(path.name)
            assert any("touches the image border" in m for m in messages), path.name
            with warnings.catch_warnings(), pytest.raises(InputError, match="touches the"):
                warnings.simplefilter("ignore", ShapeWarning)
                clean_mask(mask, source=str(path), strict_border=True)
        if path.name in WARNED:
            assert any("component" in m or "hole" in m for m in messages), path.name
        assert info.method in ("two-level", "otsu") and 0 < info.threshold < 255
    bones = {p.name for p in mpeg7_dir.glob("Bone-*.png")}
    assert len(bones) == 20 and bones <= touching
    assert inverted == {"rat-09.png"}
