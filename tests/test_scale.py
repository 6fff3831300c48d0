"""Scale invariance: the same silhouettes at 0.5x, 1x and 2x resolution give the same maps.

Blur and knot spacing are relative to each object's size (`masks.blur_order_for_size`,
`classes.n_ctrl_for_contour`), so resampling the images changes the maps only by what the
resampling itself changes (pixel steps, lost detail at 0.5x).
"""

import warnings

import numpy as np
import pytest
from PIL import Image

from planargrasp.errors import ShapeWarning
from planargrasp.planning.maps import probability_maps
from planargrasp.shape.classes import load_class


def _resampled(mpeg7_dir, folder, factor, how):
    folder.mkdir()
    for path in sorted(mpeg7_dir.glob("bottle-*.png")):
        with Image.open(path) as img:
            mask = Image.fromarray(((np.asarray(img.convert("L")) > 127) * 255).astype(np.uint8))
        if factor != 1:
            size = (round(mask.width * factor), round(mask.height * factor))
            gray = np.asarray(mask.resize(size, how))
            mask = Image.fromarray(((gray > 127) * 255).astype(np.uint8))
        mask.save(folder / path.name)
    return folder


def _maps(folder):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        shapes = load_class(folder, "bottle")
    ds = probability_maps(shapes, [-0.5, 0.0, 0.5], resolution=180, rng=0, error_estimate=False)
    return ds["probability"].values


@pytest.mark.slow
def test_bottle_maps_agree_at_half_and_double_resolution(mpeg7_dir, tmp_path):
    ref = _maps(_resampled(mpeg7_dir, tmp_path / "x1", 1, None))
    double = _maps(_resampled(mpeg7_dir, tmp_path / "x2", 2, Image.BILINEAR))
    half = _maps(_resampled(mpeg7_dir, tmp_path / "x05", 0.5, Image.BOX))
    change_2x = np.abs(double - ref).mean()
    change_half = np.abs(half - ref).mean()
    # Issue 8: mean per-cell change <= 0.006 at 2x (it was 0.017 with pixel-fixed blur/knots).
    assert change_2x <= 0.006, change_2x
    # Half resolution loses detail (bottles are about 36 px across there): a looser bound.
    assert change_half <= 0.01, change_half
    assert np.abs(double - ref).max() < 0.05
