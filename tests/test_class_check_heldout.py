"""The mixed-class warning on look-alikes of the 10 MPEG-7 classes our data folder lacks.

A key with a spoon must warn; a class of 20 spoons, jars, bells, ... must not. No real spoon
image is at hand: the spoons, like the other look-alikes, are drawn by ``tests/heldout_shapes.py``
from a description of the data set (docs/class-check.md).
"""

import json
import warnings

import numpy as np
import pytest

from heldout_shapes import CLASSES, load
from planargrasp.cli._class_check import (
    PAIR_LIMIT,
    class_warning,
    pair_limits,
    profile_distances,
    radial_profiles,
    shape_descriptors,
    two_image_warnings,
)
from planargrasp.cli.main import main
from planargrasp.errors import ShapeWarning
from planargrasp.shape.classes import load_class

KEY_SPOON_RATE = 0.95  # measured 0.965 (1158 of 1200: the 20 keys x the 60 spoons below)
RAGGED_RATE = 0.9  # measured 0.968 (581 of 600: 20 keys x 30 ragged spoons)
SAME_CLASS_RATE = 0.025  # measured 0.0146 (0.017 calibration classes, 0.011 held out)


def _load(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        return load_class(folder, name)


@pytest.fixture(scope="module")
def spoons(tmp_path_factory):
    """60 varied spoons (4 to 7 bowl widths long), as ``planargrasp map`` loads them."""
    return load(tmp_path_factory.mktemp("spoons"), "spoon", 60, 25)


def test_the_spoons_vary_as_the_description_says(spoons):
    """Proportions from 4:1 to 7:1, every rotation and image size 200 to 500 px a side."""
    lengths = []
    for shape in spoons:
        p = shape.spline.sample(512)  # aligned: the long axis along x
        extent = p.max(axis=0) - p.min(axis=0)
        lengths.append(extent[0] / extent[1])
    assert 3.5 < min(lengths) < 4.5 and 6.0 < max(lengths) < 7.5, (min(lengths), max(lengths))
    assert all(200 <= n <= 500 for s in spoons for n in s.image_shape)
    turns = [np.degrees(np.arctan2(s.matrix[1, 0], s.matrix[0, 0])) for s in spoons]
    assert np.ptp(turns) > 270  # all around, not one orientation


def test_a_key_with_a_spoon_warns(mpeg7_dir, spoons):
    """key-i with spoon-j, given as two images, warns for most pairs and key-1 for nearly all."""
    keys = [s.spline for s in _load(mpeg7_dir, "key")]
    warn = two_image_warnings(keys + [s.spline for s in spoons])[:20, 20:]
    assert warn.mean() >= KEY_SPOON_RATE, warn.mean()
    assert warn[0].mean() >= KEY_SPOON_RATE, warn[0].mean()
    # the fixed radial-profile limit misses most of them: the pair limit is what catches them
    profiles = radial_profiles(keys[:1] + [s.spline for s in spoons])
    assert np.mean(profile_distances(profiles)[0, 1:] > PAIR_LIMIT) < 0.5
    # the vectorized pairs are the warning class_warning gives
    key_1 = _load(mpeg7_dir, "key")[0]
    for j in range(0, 60, 6):
        assert (class_warning([key_1, spoons[j]]) is not None) == warn[0, j], j


def test_a_key_with_a_ragged_spoon_warns(mpeg7_dir, tmp_path):
    """Ragged edges, as a scanned silhouette has, do not hide a spoon from the rule."""
    ragged = load(tmp_path, "spoon", 30, 7, roughness=0.8)
    keys = [s.spline for s in _load(mpeg7_dir, "key")]
    warn = two_image_warnings(keys + [s.spline for s in ragged])[:20, 20:]
    assert warn.mean() >= RAGGED_RATE, warn.mean()


def test_map_of_key_1_and_a_spoon_warns(mpeg7_dir, spoons, capsys):
    key, spoon = str(mpeg7_dir / "key-1.png"), spoons[2].source
    assert main(["map", key, spoon, "--resolution", "24", "--json"]) == 0
    captured = capsys.readouterr()
    assert "planargrasp: warning: the images may not be one class: " in captured.err
    assert "spoon-3.png are " in captured.err and "(limit 0." in captured.err
    assert any("may not be one class" in w for w in json.loads(captured.out)["warnings"])


def test_pair_limit_follows_the_shapes():
    """Thin, solid, simple shapes get a lower limit than round, ragged, complex ones."""
    thin_simple = [0.02, 0.9, 2.0]  # elongation, solidity, perimeter^2 / (4 pi area)
    round_ragged = [0.8, 0.5, 4.0]
    limits = pair_limits(np.array([thin_simple, round_ragged]))
    assert limits[0, 0] < limits[0, 1] < limits[1, 1]
    np.testing.assert_allclose(limits, limits.T)
    np.testing.assert_allclose(limits[0, 1] ** 2, limits[0, 0] * limits[1, 1])  # geometric


@pytest.mark.parametrize("name", list(CLASSES))
def test_a_look_alike_class_of_20_does_not_warn(tmp_path, name):
    """A class of 20 of each class our data lacks passes, and few of its pairs warn."""
    shapes = load(tmp_path, name, 20, 100 + list(CLASSES).index(name))
    assert class_warning(shapes) is None
    pairs = two_image_warnings([s.spline for s in shapes])[np.triu_indices(20, 1)]
    assert pairs.mean() <= 0.05, pairs.mean()
    assert np.all(np.isfinite(shape_descriptors([s.spline for s in shapes])))


@pytest.mark.slow
def test_two_image_false_warnings_on_mpeg7(mpeg7_dir):
    """Two images of one MPEG-7 class warn rarely (all 60 classes, their 11 400 pairs)."""
    classes = sorted({p.stem.rsplit("-", 1)[0] for p in mpeg7_dir.glob("*.png")})
    assert len(classes) == 60
    rates = {}
    for name in classes:
        warn = two_image_warnings([s.spline for s in _load(mpeg7_dir, name)])
        rates[name] = warn[np.triu_indices(20, 1)].mean()
    assert np.mean(list(rates.values())) <= SAME_CLASS_RATE, rates
    assert np.mean(list(rates.values())) > 0.002  # a working limit, not one nothing reaches
    # a class with a wider spread warns more often, but none of its pairs in most
    assert max(rates.values()) < 0.35, max(rates, key=rates.get)
