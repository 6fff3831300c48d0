"""Maps and plans bit for bit against the arrays saved before the request values (issue 20).

`golden_maps.compute` evaluates the built-in classes and five MPEG-7 classes, both grippers,
closure, epsilon, minimum friction and a friction law; ``tests/data/golden.npz`` holds what main
computed at commit d932454, before the API change. Any difference, however small, fails.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from golden_maps import GOLDEN, compute


@pytest.fixture(scope="module")
def computed(mpeg7_dir):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the MPEG-7 images' cleaning notes
        return compute(mpeg7_dir)


@pytest.mark.slow
def test_maps_and_plans_are_bit_identical(computed):
    saved = np.load(GOLDEN)
    assert sorted(computed) == sorted(saved.files)
    differ = [
        f"{k}: max |diff| {np.nanmax(np.abs(computed[k] - saved[k])):.3g}"
        if computed[k].shape == saved[k].shape
        else f"{k}: shape {computed[k].shape} != {saved[k].shape}"
        for k in saved.files
        if not np.array_equal(computed[k], saved[k], equal_nan=True)
    ]
    assert not differ, "\n".join(differ)
    n_map = sum(k.startswith("map/") for k in saved.files)
    n_plan = sum(k.startswith("plan/") for k in saved.files)
    assert (n_map, n_plan) == (38, 60)
