"""Photos (not two-level masks): Otsu's threshold, polarity, and the same shape as the mask."""

import warnings

import numpy as np
import pytest
from PIL import Image

from planargrasp.errors import ShapeWarning
from planargrasp.shape.classes import fit_contour
from planargrasp.shape.contour import contour_from_file
from planargrasp.shape.images import mask_from_file
from planargrasp.shape.synthetic import bottle_mask


def _photo(mask, rng, *, dark=False, colour=False):
    """Object on a shaded (left-right ramp), noisy background, 8-bit."""
    h, w = mask.shape
    background = 40 + 50 * np.linspace(0, 1, w)[None, :] + np.zeros((h, 1))
    obj = np.full((h, w), 200.0)
    gray = np.where(mask, obj, background)
    if dark:
        gray = 255 - gray
    gray = gray + rng.normal(scale=12, size=gray.shape)
    gray = np.clip(np.round(gray), 0, 255).astype(np.uint8)
    if colour:  # a reddish object on a bluish background, same luma ordering
        rgb = np.stack([gray, (gray * 0.8).astype(np.uint8), (gray * 0.6).astype(np.uint8)], -1)
        return Image.fromarray(rgb)
    return Image.fromarray(gray)


def _same_shape(a, b):
    """Areas within 1 %, centroids within 0.3 px, symmetric outline distance under 1.5 px."""
    from scipy.spatial import cKDTree

    assert a.area == pytest.approx(b.area, rel=0.01)
    np.testing.assert_allclose(a.centroid, b.centroid, atol=0.3)
    pa, pb = a.sample(2000), b.sample(2000)
    assert max(cKDTree(pb).query(pa)[0].max(), cKDTree(pa).query(pb)[0].max()) < 1.5


@pytest.mark.parametrize(
    ("dark", "colour", "fmt"),
    [(False, False, "png"), (True, False, "png"), (False, True, "png"), (True, True, "jpg")],
)
def test_photo_gives_the_shape_of_its_clean_mask(tmp_path, dark, colour, fmt):
    rng = np.random.default_rng(7)
    mask = bottle_mask(5, size=240)
    Image.fromarray(mask.astype(np.uint8) * 255).save(tmp_path / "mask.png")
    _photo(mask, rng, dark=dark, colour=colour).save(tmp_path / f"photo.{fmt}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ShapeWarning)
        photo = contour_from_file(tmp_path / f"photo.{fmt}")
    clean = contour_from_file(tmp_path / "mask.png")
    info = photo.info
    assert info.method == "otsu" and 70 < info.threshold < 185, info
    assert info.inverted == dark and info.polarity == ("dark" if dark else "bright")
    assert any("dark object" in str(w.message) for w in caught) == dark
    assert clean.info.method == "two-level" and not clean.info.inverted
    _same_shape(fit_contour(photo)[0], fit_contour(clean)[0])


def test_threshold_override_is_used_and_reported(tmp_path):
    rng = np.random.default_rng(3)
    mask = bottle_mask(2, size=200)
    _photo(mask, rng).save(tmp_path / "p.png")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        auto, auto_info = mask_from_file(tmp_path / "p.png")
        given, info = mask_from_file(tmp_path / "p.png", threshold=150)
    assert info.method == "given" and info.threshold == 150.0
    gray = np.asarray(Image.open(tmp_path / "p.png"), dtype=float)
    np.testing.assert_array_equal(given, gray > 150)
    np.testing.assert_array_equal(auto, gray > auto_info.threshold)
    # The noisy photo's Otsu mask matches the clean mask up to isolated noise pixels.
    assert np.mean(auto != mask) < 0.01
