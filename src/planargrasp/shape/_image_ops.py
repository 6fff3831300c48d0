"""The image passes, compiled or not: the Numba kernels when cached, SciPy's otherwise.

The image kernels (`planargrasp.shape._mask_kernels`, `planargrasp.shape._marching`) are
bitwise reimplementations of NumPy, ``scipy.ndimage`` (``label``, ``binary_fill_holes``,
``correlate1d``) and ``skimage.measure.find_contours``, written in Numba only for speed (about
2.5 ms an MPEG-7 image against 5 ms). On a cold Numba cache (a fresh install, an edited kernel)
compiling them costs about 7 s of one core (issue 24), far more than reading a class with SciPy
and scikit-image. So each pass here dispatches: the compiled kernel when every image kernel has
a complete cache entry (`image_kernels_cached`), else the library call it reimplements, with
the same output bit for bit (``tests/test_cold_start.py``). The choice is made once per process,
at its first image.

The kernels are then compiled after the command, not during it: a process that fell back
starts, when it ends (`start_pending_compile`, called by the command line's exit and by
``atexit``), one detached process (``python -m planargrasp.shape._image_compile``, its
output discarded, nobody waits for it) that compiles them into the cache, so that the next
run uses them. Only one such compile runs per cache folder: it holds an exclusive ``flock`` on
``planargrasp-image-kernels.lock`` in the kernels' cache folder, taken by the starting process
before it starts it (`compile_lock`). Numba writes each cache file under a temporary name and
renames it, and `image_kernels_cached` counts a kernel only when its index and every data file
the index names exist: a compile stopped at any point leaves a cache that the next run either
uses or falls back from, never a half-written entry that it trusts.

Switches (environment variables, read when a process decides):

``PLANARGRASP_IMAGE_KERNELS``
    ``auto`` (the default, as above), ``numba`` (always the kernels, compiled in this process on
    first use; no background compile) or ``scipy`` (always the library calls, nothing compiled).
    `set_image_kernels` sets it for this process.
``PLANARGRASP_BACKGROUND_COMPILE``
    ``1`` or ``0``: whether an ``auto`` fallback starts the compile after the process. Unset, it
    does, except under pytest (``PYTEST_CURRENT_TEST`` set): a test suite never leaves a
    detached process writing into its cache unless a test asks for one.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator

import numpy as np

__all__ = [
    "BACKGROUND_ENV",
    "IMAGE_KERNEL_MODES",
    "LOCK_NAME",
    "MODE_ENV",
    "background_compile_allowed",
    "blur_box",
    "clean_box",
    "code_counts",
    "compile_in_background",
    "compile_lock",
    "image_kernel_mode",
    "image_kernels_cached",
    "level_chains",
    "lookup",
    "set_image_kernels",
    "start_pending_compile",
    "use_compiled",
]

IMAGE_KERNEL_MODES = ("auto", "numba", "scipy")
MODE_ENV = "PLANARGRASP_IMAGE_KERNELS"
BACKGROUND_ENV = "PLANARGRASP_BACKGROUND_COMPILE"
LOCK_NAME = "planargrasp-image-kernels.lock"
# mode: set_image_kernels' (None: the environment's); compiled: this process's decision
# (None: not made yet); pending: a background compile to start when the process ends.
_state: dict[str, object] = {"mode": None, "compiled": None, "pending": False}


def _expected_mode(got: object, source: str):
    from planargrasp.errors import InputError

    modes = ", ".join(IMAGE_KERNEL_MODES)
    return InputError(f"expected one of {modes}, got {got!r}", source=source)


def set_image_kernels(mode: str | None) -> None:
    """Choose the image passes for this process (None: back to ``PLANARGRASP_IMAGE_KERNELS``).

    The decision is made again at the next image.

    Parameters
    ----------
    mode : {"auto", "numba", "scipy"} or None
        ``auto``: the compiled kernels when cached, else SciPy's; ``numba``: always the
        kernels; ``scipy``: never.

    Returns
    -------
    None

    Raises
    ------
    InputError
        Another ``mode``.
    """
    if mode is not None and mode not in IMAGE_KERNEL_MODES:
        raise _expected_mode(mode, "image kernels")
    _state.update(mode=mode, compiled=None)


def image_kernel_mode() -> str:
    """The mode in force: `set_image_kernels`'s, else ``PLANARGRASP_IMAGE_KERNELS``, else auto.

    Returns
    -------
    {"auto", "numba", "scipy"}

    Raises
    ------
    InputError
        ``PLANARGRASP_IMAGE_KERNELS`` set to another value (named).
    """
    if _state["mode"] is not None:
        return str(_state["mode"])
    raw = os.environ.get(MODE_ENV, "")
    mode = raw.strip().lower() or "auto"
    if mode not in IMAGE_KERNEL_MODES:
        raise _expected_mode(raw, MODE_ENV)
    return mode


def background_compile_allowed() -> bool:
    """Whether an ``auto`` fallback compiles the kernels after the process
    (``PLANARGRASP_BACKGROUND_COMPILE``; unset: yes, except under pytest).

    Returns
    -------
    bool

    Raises
    ------
    InputError
        ``PLANARGRASP_BACKGROUND_COMPILE`` set to something other than 0 or 1.
    """
    raw = os.environ.get(BACKGROUND_ENV, "").strip()
    if raw not in ("", "0", "1"):
        from planargrasp.errors import InputError

        raise InputError(f"expected 0 or 1, got {raw!r}", source=BACKGROUND_ENV)
    if raw:
        return raw == "1"
    return "PYTEST_CURRENT_TEST" not in os.environ


def _kernels() -> list:
    from planargrasp.shape import _marching, _mask_kernels

    return [
        _mask_kernels.code_counts,
        _mask_kernels.lookup,
        _mask_kernels.clean_box,
        _mask_kernels.blur_box,
        _marching.chain_points,
    ]


def _complete_entry(kernel) -> bool:
    """Whether ``kernel`` has a cache index whose every data file exists (Numba writes the index
    before the data: a compile stopped in between leaves an index naming a missing file)."""
    cache_file = kernel._cache._cache_file
    names = cache_file._load_index().values()  # {} when missing or obsolete (source changed)
    return bool(names) and all(os.path.isfile(cache_file._data_path(n)) for n in names)


def image_kernels_cached() -> bool:
    """Whether every image kernel is compiled in this process or has a complete cache entry.

    The entry is read as Numba reads it: the kernel's cache index (empty once the kernel's
    source changes) and the data files it names.

    Returns
    -------
    bool
    """
    try:
        return all(k.signatures or _complete_entry(k) for k in _kernels())
    except Exception:  # numba internals changed: take the kernels, as before the fallback
        return True


def use_compiled() -> bool:
    """Whether this process's image passes run the compiled kernels (decided at the first call).

    An ``auto`` fallback marks the background compile as pending (`start_pending_compile`)
    where `background_compile_allowed`.

    Returns
    -------
    bool

    Raises
    ------
    InputError
        A bad ``PLANARGRASP_IMAGE_KERNELS`` or ``PLANARGRASP_BACKGROUND_COMPILE``.
    """
    if _state["compiled"] is None:
        mode = image_kernel_mode()
        compiled = mode == "numba" or (mode == "auto" and image_kernels_cached())
        if mode == "auto" and not compiled and background_compile_allowed():
            if not _state["pending"]:
                atexit.register(start_pending_compile)
            _state["pending"] = True
        _state["compiled"] = compiled
    return bool(_state["compiled"])


def start_pending_compile() -> bool:
    """Start the background compile if this process fell back to SciPy (once).

    The command line calls it when the command is over (`planargrasp.cli.main.run`); ``atexit``
    calls it for other programs.

    Returns
    -------
    bool
        Whether one was started.
    """
    if not _state["pending"]:
        return False
    _state["pending"] = False
    return compile_in_background()


@contextlib.contextmanager
def compile_lock(*, wait: float = 0.0) -> Iterator[int | None]:
    """The exclusive lock on the image kernels' compile in their cache folder.

    Parameters
    ----------
    wait : float
        Seconds to wait for a compile that holds it (0: do not wait).

    Yields
    ------
    int or None
        The open lock file's descriptor, locked; None where it is held elsewhere (still after
        ``wait``) or cannot be opened.
    """
    import time

    try:
        import fcntl

        folder = _kernels()[0]._cache._cache_path
        os.makedirs(folder, exist_ok=True)
        fd = os.open(os.path.join(folder, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o644)
    except Exception:  # no fcntl (Windows), no cache folder, numba internals changed
        yield None
        return
    try:
        deadline = time.monotonic() + wait
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                if time.monotonic() >= deadline:
                    yield None
                    return
                time.sleep(0.05)
        yield fd
    finally:
        os.close(fd)


def compile_in_background() -> bool:
    """Start ``python -m planargrasp.shape._image_compile`` detached, holding the compile lock.

    The lock is taken here and the process inherits it (a ``flock`` belongs to the open file,
    which the detached process keeps until it ends), so that a compile already running, or
    started by another process at the same moment, is not started twice. Through ``sh``, which
    exits at once, so nothing is left to wait for; stdin, stdout and stderr are ``/dev/null``.
    Never an error: what cannot start is compiled by a later run.

    Returns
    -------
    bool
        Whether it was started.
    """
    if os.name != "posix":  # pragma: no cover
        return False
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    with compile_lock() as fd:
        if fd is None:
            return False
        try:
            subprocess.run(
                ["/bin/sh", "-c", '"$0" -m planargrasp.shape._image_compile &', sys.executable],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=env,
                pass_fds=(fd,),
                start_new_session=True,
                timeout=10,
                check=True,
            )
        except (OSError, subprocess.SubprocessError):
            return False
    return True


def code_counts(codes: np.ndarray) -> np.ndarray:
    """How often each value 0..255 occurs in a 2-D uint8 array.

    Parameters
    ----------
    codes : (H, W) uint8 ndarray

    Returns
    -------
    (256,) int64 ndarray
    """
    if use_compiled():
        from planargrasp.shape._mask_kernels import code_counts as kernel

        return kernel(codes)
    return np.bincount(codes.ravel(), minlength=256).astype(np.int64)


def lookup(table: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``table[codes]``.

    Parameters
    ----------
    table : (256,) bool ndarray
    codes : (H, W) uint8 ndarray

    Returns
    -------
    (H, W) bool ndarray
    """
    if use_compiled():
        from planargrasp.shape._mask_kernels import lookup as kernel

        return kernel(table, codes)
    return np.ascontiguousarray(table[codes])


def blur_box(box: np.ndarray, kernel: np.ndarray, pad: int) -> np.ndarray:
    """``box`` padded by ``pad`` zeros, correlated with ``kernel`` along axis 0 then 1, where
    the kernel fully covers it (`planargrasp.shape._mask_kernels.blur_box`, or
    ``ndimage.correlate1d`` with ``mode="constant"`` and a crop).

    Parameters
    ----------
    box : (h, w) bool ndarray
    kernel : (K,) float ndarray
        Symmetric, ``K - 1 <= pad``.
    pad : int

    Returns
    -------
    (h + 2 pad - K + 1, w + 2 pad - K + 1) float64 ndarray
    """
    if use_compiled():
        from planargrasp.shape._mask_kernels import blur_box as compiled

        return compiled(box, kernel, pad)
    from scipy import ndimage

    image = np.pad(box.astype(np.float64), pad)
    reach, start = kernel.size - 1, kernel.size // 2
    for axis in (0, 1):
        full = ndimage.correlate1d(image, kernel, axis=axis, mode="constant")
        image = full.take(np.arange(start, start + image.shape[axis] - reach), axis=axis)
    return np.ascontiguousarray(image)


def clean_box(box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The largest 4-connected component of ``box`` (the first in raster order on ties), cropped,
    its 8-connected holes filled (`planargrasp.shape._mask_kernels.clean_box`, or
    ``ndimage.label`` and ``ndimage.binary_fill_holes``).

    Parameters
    ----------
    box : (h, w) bool ndarray
        With at least one True pixel.

    Returns
    -------
    filled : (bottom - top, right - left) bool ndarray
    figures : (9,) int64 ndarray
        ``top, bottom, left, right`` of the component's box in ``box``, the number of
        components, the pixels of the kept one and of all, the number of holes and their pixels.
    """
    if use_compiled():
        from planargrasp.shape._mask_kernels import clean_box as compiled

        return compiled(box)
    from scipy import ndimage

    labels, n_comp = ndimage.label(box)  # numbered in raster order of their first pixels
    sizes = np.bincount(labels.ravel(), minlength=n_comp + 1)[1:]
    best = int(np.argmax(sizes))  # the first on ties, as the kernel's
    kept = labels == best + 1
    rows, cols = np.flatnonzero(kept.any(axis=1)), np.flatnonzero(kept.any(axis=0))
    top, bottom, left, right = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    inner = kept[top:bottom, left:right]
    eight = np.ones((3, 3), bool)
    filled = ndimage.binary_fill_holes(inner, structure=eight)
    holes = filled & ~inner
    n_holes = ndimage.label(holes, structure=eight)[1]
    figures = np.array(
        [top, bottom, left, right, n_comp, sizes[best], sizes.sum(), n_holes, holes.sum()],
        dtype=np.int64,
    )
    return np.ascontiguousarray(filled), figures


def level_chains(image: np.ndarray, level: float) -> list[np.ndarray]:
    """The iso-level chains of an image, in ``skimage.measure.find_contours(image, level)``'s
    order and points (`planargrasp.shape._marching.chain_points`, or that call).

    Parameters
    ----------
    image : (H, W) float64 ndarray
        C-contiguous, ``H, W >= 2``.
    level : float

    Returns
    -------
    list of (M, 2) float64 ndarray
        (row, col) points; a closed chain repeats its first point at the end.
    """
    if use_compiled():
        from planargrasp.shape._marching import chain_points

        points, bounds = chain_points(image, float(level))
        return [points[bounds[k] : bounds[k + 1]] for k in range(len(bounds) - 1)]
    from skimage.measure import find_contours

    return list(find_contours(image, float(level)))
