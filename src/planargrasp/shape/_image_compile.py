"""The image kernels' compile: what the detached process of a cold first run does.

`planargrasp.shape._image_ops.compile_in_background` starts ``python -m
planargrasp.shape._image_compile`` after a command that read its images with SciPy; this
module drives the reader (`planargrasp.shape.contour.contour_from_file`) over a small
silhouette with the kernels on, so that each image kernel compiles for the argument types of
real images. It is apart from `planargrasp.shape._image_ops` because it uses the reader,
which uses the dispatch.
"""

from __future__ import annotations

import os

import numpy as np

from planargrasp.shape._image_ops import _state, image_kernels_cached

__all__ = ["compile_image_kernels"]


def compile_image_kernels() -> None:
    """Compile (or load) the image kernels on a small silhouette read as a real one is.

    A palette PNG with a hole and a speck goes through reading, cleaning, the blur and the
    trace with the kernels on, so each kernel compiles for the argument types of real images.
    The kernels are compiled in an order that caches the cheap ones first.

    Returns
    -------
    None
    """
    import tempfile
    import warnings

    from PIL import Image

    from planargrasp.errors import ShapeWarning
    from planargrasp.shape.contour import contour_from_file

    saved = dict(_state)
    _state.update(mode="numba", compiled=True)
    try:
        yy, xx = np.mgrid[:48, :48]
        disk = (yy - 24) ** 2 + (xx - 24) ** 2 < 18**2
        disk[22:26, 22:26] = False  # a hole
        disk[2, 2] = True  # a speck
        img = Image.fromarray(np.where(disk, 255, 0).astype(np.uint8)).convert("P")
        with tempfile.TemporaryDirectory(prefix="planargrasp-warm-") as tmp:
            path = os.path.join(tmp, "disk.png")
            img.save(path)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ShapeWarning)
                for blur in (3, 4):  # odd and even kernels: one signature, both branches run
                    contour_from_file(path, blur_order=blur)
    finally:
        _state.update(mode=saved["mode"], compiled=saved["compiled"])


def _main() -> None:
    """The detached compile: the lock is the starting process's (inherited); compile unless
    another compile filled the cache meanwhile."""
    if not image_kernels_cached():
        compile_image_kernels()


if __name__ == "__main__":  # the package's module, not this copy: one state
    from planargrasp.shape._image_compile import _main

    _main()
