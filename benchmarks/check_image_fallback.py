"""Check the image passes' SciPy fallback against the compiled kernels on every MPEG-7 image.

For each image, both modes of `planargrasp.shape._image_ops` (``numba``, ``scipy``) read,
clean, blur and trace it and fit its spline; the masks, `MaskInfo`, cleaned masks, blurred
images, chains, contour points, spline coefficients, warnings and errors must be identical.
Prints the images that differ (none expected) and the time each mode took.

Run: ``PYTHONPATH=src python benchmarks/check_image_fallback.py [--data DIR]``
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from _common import default_data_dir
from planargrasp.errors import InputError
from planargrasp.shape import _image_ops as ops
from planargrasp.shape.classes import n_ctrl_for_contour
from planargrasp.shape.contour import _level_chains, contour_from_file
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.images import mask_from_file
from planargrasp.shape.masks import blur_mask, clean_mask


def _stages(path, mode: str) -> dict:
    ops.set_image_kernels(mode)
    out: dict = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            mask, info = mask_from_file(path)
            clean = clean_mask(mask)
            silhouette = blur_mask(clean, order=None)
            chains = _level_chains(np.ascontiguousarray(silhouette.image), 0.5)
            contour = contour_from_file(path)
            spline, _ = fit_closed_spline(contour.points, n_ctrl=n_ctrl_for_contour(contour))
            out = {"mask": mask, "info": info, "clean": clean, "image": silhouette.image}
            out |= {"chains": chains, "points": contour.points, "coef": spline.coef}
        except InputError as exc:
            out = {"error": str(exc)}
    out["warnings"] = [str(w.message) for w in caught]
    return out


def _same(a, b) -> bool:
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=default_data_dir())
    args = parser.parse_args()
    files = sorted(Path(args.data).glob("*.png"))
    differ, seconds = [], {"numba": 0.0, "scipy": 0.0}
    for path in files:
        got = {}
        for mode in seconds:
            t0 = time.perf_counter()
            got[mode] = _stages(path, mode)
            seconds[mode] += time.perf_counter() - t0
        a, b = got["numba"], got["scipy"]
        if a.keys() != b.keys() or not all(_same(a[k], b[k]) for k in a):
            differ.append(path.name)
    print(f"{len(files)} images, {len(differ)} differ: {differ}")
    print(", ".join(f"{m} {s:.1f} s" for m, s in seconds.items()))


if __name__ == "__main__":
    main()
