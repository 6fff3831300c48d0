"""Every MPEG-7 image in the data folder fits with default options (issue 8 acceptance)."""

import json
import warnings

import numpy as np
import pytest

from planargrasp.cli.main import main
from planargrasp.errors import ShapeWarning
from planargrasp.estimators.grid import grid_map
from planargrasp.shape.classes import load_class


def _classes(mpeg7_dir):
    return sorted({p.stem.rsplit("-", 1)[0] for p in mpeg7_dir.glob("*.png")})


@pytest.mark.slow
def test_every_class_loads_fits_within_a_pixel_and_maps(mpeg7_dir):
    """load_class with default options on every class (1200 images), a small map per class."""
    classes = _classes(mpeg7_dir)
    assert len(classes) >= 60
    n_images, inverted, touching = 0, set(), 0
    for name in classes:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            shapes = load_class(mpeg7_dir, name)
        n_images += len(shapes)
        worst = max(s.fit.max_error for s in shapes)
        assert worst <= 1.0, (name, worst)
        inverted |= {s.source for s in shapes if s.info.inverted}
        touching += sum(bool(s.info.border) for s in shapes)
        splines = [s.spline for s in shapes]
        p = grid_map(splines, np.zeros(2), resolution=16, error_estimate=False)
        values = np.asarray(p.probability)
        assert values.shape == (16, 16) and np.all(np.isfinite(values)), name
        assert 0 <= values.min() and values.max() <= 1 and values.max() > 0, name
    assert n_images == len(list(mpeg7_dir.glob("*.png"))) == 1200
    assert [name.rsplit("/", 1)[-1] for name in inverted] == ["rat-09.png"]
    assert touching >= 20  # all the Bones, at least


def test_fit_json_on_a_class_with_inverted_and_border_images(mpeg7_dir, capsys):
    """One CLI run on classes holding a dark-on-white image and border-touching ones."""
    files = sorted(mpeg7_dir.glob("rat-*.png")) + sorted(mpeg7_dir.glob("Bone-*.png"))
    assert main(["fit", "--json", *map(str, files)]) == 0
    records = json.loads(capsys.readouterr().out)
    assert len(records) == len(files) == 40
    assert all(r["max_error"] <= 1.0 for r in records)
    by_name = {r["file"].rsplit("/", 1)[-1]: r for r in records}
    rat = by_name["rat-09.png"]
    assert rat["inverted"] and rat["polarity"] == "dark" and rat["threshold"] == 127.5
    assert any("dark object on a bright background" in w for w in rat["warnings"])
    bones = [r for name, r in by_name.items() if name.startswith("Bone")]
    assert all(r["touches_border"] and r["border"] for r in bones)
    assert all(any("touches the image border" in w for w in r["warnings"]) for r in bones)
    assert not by_name["rat-01.png"]["inverted"]
