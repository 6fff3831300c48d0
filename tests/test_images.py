import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.images import Silhouette, binomial_kernel, blur_mask, clean_mask, read_mask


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
    gray = np.array([[0, 10, 20], [30, 40, 50]], np.uint8)
    Image.fromarray(gray).save(tmp_path / "g.png")
    np.testing.assert_array_equal(read_mask(tmp_path / "g.png"), gray > 25)
    np.testing.assert_array_equal(read_mask(tmp_path / "g.png", threshold=35), gray > 35)
    np.testing.assert_array_equal(read_mask(str(tmp_path / "g.png"), threshold=0), gray > 0)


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
    with pytest.raises(InputError, match=r"m\.png: empty mask: no pixel above threshold 255"):
        read_mask(tmp_path / "m.png", threshold=255)
    with pytest.raises(InputError, match=r"m\.png: mask fills the whole image.*threshold -1"):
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
        clean_mask(m, source="b.png")
    m[4:10, 6:12] = True
    with pytest.raises(InputError, match=r"\(top, bottom, right\).*allow_border=True"):
        clean_mask(m)
    np.testing.assert_array_equal(clean_mask(m, allow_border=True), m)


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


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4, 7, 10])
def test_blur_mask(shape_mask, order):
    sil = blur_mask(shape_mask, order=order, source="s")
    assert isinstance(sil, Silhouette) and sil.source == "s" and sil.shape == (20, 24)
    assert sil.image.shape == (20 + 4 + order, 24 + 4 + order)
    np.testing.assert_array_equal(sil.offset, [2 + order / 2] * 2)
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
    np.testing.assert_array_equal(sil.image, np.pad(shape_mask, 2).astype(float))


def test_blur_mask_is_separable_binomial(shape_mask):
    sil = blur_mask(shape_mask, order=2)
    k = binomial_kernel(2)
    expected = np.pad(shape_mask.astype(float), 2 + 2)
    for axis in (0, 1):
        expected = np.apply_along_axis(lambda v: np.convolve(v, k, mode="valid"), axis, expected)
    np.testing.assert_allclose(sil.image, expected)


def test_blur_mask_bad_order(shape_mask):
    with pytest.raises(InputError, match="order: expected a non-negative integer, got -2"):
        blur_mask(shape_mask, order=-2)


WARNED = {"apple-9.png", "Bone-12.png", "cup-7.png", "cup-8.png"}
WARNED |= {"fork-6.png", "fork-9.png", "fork-10.png", "fork-13.png"}


def test_mpeg7_border(mpeg7_dir):
    """The images the README names warn as documented; a refused image is refused for the border.

    The folder holds 60 MPEG-7 classes: many silhouettes touch the border (all the Bones do), so
    only the noted classes are checked for their warnings.
    """
    touching = set()
    for path in sorted(mpeg7_dir.glob("*.png")):
        mask = read_mask(path)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ShapeWarning)
            try:
                clean_mask(mask, source=str(path))
            except InputError as exc:
                assert "touches the image border" in str(exc) or "whole image" in str(exc)
                touching.add(path.name)
                continue
        if path.name in WARNED:
            assert any(issubclass(w.category, ShapeWarning) for w in caught), path.name
    bones = {p.name for p in mpeg7_dir.glob("Bone-*.png")}
    assert len(bones) == 20 and bones <= touching
