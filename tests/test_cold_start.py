"""The first run's image passes (`planargrasp.shape._image_ops`): SciPy's on a cold cache.

Each compiled image kernel falls back to the SciPy / scikit-image call it reimplements; the
outputs must be the same bit for bit, so that a first run (SciPy) and the next (the kernels)
give the same maps. The background compile that follows a fallback is tested for what it must
not do: run under the test suite unless asked, print, leave a cache the next run trusts but
cannot load, or fail loudly.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from planargrasp.errors import InputError
from planargrasp.shape import _image_ops as ops
from planargrasp.shape.classes import n_ctrl_for_contour
from planargrasp.shape.contour import _level_chains, contour_from_file
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.images import mask_from_file
from planargrasp.shape.masks import binomial_kernel, blur_mask, clean_mask

# Plain, with holes (beetle-19: 21, bird-10: 14), with extra components and many holes
# (butterfly-1: 21 and 90, cattle-2: 31 and 138), specks (apple-9, Bone-12), at the border.
MPEG7 = (
    "bottle-01",
    "key-1",
    "device9-3",
    "apple-9",
    "Bone-12",
    "beetle-19",
    "bird-10",
    "butterfly-1",
    "cattle-2",
)


@pytest.fixture(autouse=True)
def _mode_restored():
    yield
    ops.set_image_kernels(None)
    ops._state["pending"] = False


def _equal(a, b) -> bool:
    if isinstance(a, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    return a == b


def _pipeline(path: Path, mode: str, **options) -> dict:
    """Every stage's output of one image, and the warnings, with the image passes of ``mode``."""
    ops.set_image_kernels(mode)
    assert ops.use_compiled() is (mode == "numba")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        read = {k: v for k, v in options.items() if k != "blur_order"}
        mask, info = mask_from_file(path, **read)
        clean = clean_mask(mask)
        silhouette = blur_mask(clean, order=options.get("blur_order"))
        chains = _level_chains(silhouette.image, 0.5)
        contour = contour_from_file(path, **options)
        spline, _ = fit_closed_spline(contour.points, n_ctrl=n_ctrl_for_contour(contour))
    return {
        "mask": mask,
        "info": info,
        "clean": clean,
        "blurred": silhouette.image,
        "chains": chains,
        "points": contour.points,
        "coef": spline.coef,
        "warnings": [str(w.message) for w in caught],
    }


def _same_in_both_modes(path: Path, **options) -> None:
    compiled, fallback = _pipeline(path, "numba", **options), _pipeline(path, "scipy", **options)
    for key, value in compiled.items():
        assert _equal(value, fallback[key]), f"{path.name}: {key} differs"


@pytest.mark.parametrize("name", MPEG7)
def test_scipy_path_is_bitwise_the_kernels_on_mpeg7(mpeg7_dir, name):
    """Masks, their info, cleaned masks, blurred images, chains, contours, spline coefficients
    and the warnings (components dropped, holes filled, border) are identical."""
    _same_in_both_modes(mpeg7_dir / f"{name}.png")


@pytest.mark.parametrize("options", [{"blur_order": 3}, {"blur_order": 8}, {"threshold": 90.0}])
def test_scipy_path_is_bitwise_the_kernels_with_options(mpeg7_dir, options):
    """Odd and even blur kernels, a given threshold."""
    _same_in_both_modes(mpeg7_dir / "butterfly-1.png", **options)


def _synthetic(tmp_path: Path, seed: int) -> Path:
    """A blob with holes, specks and a second component, noisy, as a gray or palette PNG."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:90, :110]
    r = 30 + 6 * np.sin(3 * np.arctan2(yy - 45, xx - 50) + seed)
    blob = np.hypot(yy - 45, xx - 50) < r
    blob &= rng.random(blob.shape) > 0.02  # pinholes: holes of 1 px, some 8-connected
    blob[40:44, 45:52] = False  # a larger hole
    blob[5:9, 100:104] = True  # a second component
    blob |= rng.random(blob.shape) < 0.01  # specks
    values = np.where(blob, 210, 40) + rng.integers(-25, 25, blob.shape)
    img = Image.fromarray(values.clip(0, 255).astype(np.uint8))
    if seed % 2:
        img = img.convert("P", palette=Image.Palette.ADAPTIVE, colors=32)
    path = tmp_path / f"synthetic-{seed}.png"
    img.save(path)
    return path


@pytest.mark.parametrize("seed", range(4))
def test_scipy_path_is_bitwise_the_kernels_on_synthetic_images(tmp_path, seed):
    _same_in_both_modes(_synthetic(tmp_path, seed))


@pytest.mark.parametrize("seed", range(3))
def test_chains_are_bitwise_on_exact_levels_saddles_and_nan(seed):
    rng = np.random.default_rng(seed)
    for _ in range(30):
        image = rng.choice([0.0, 0.25, 0.5, 0.75, 1.0], size=tuple(rng.integers(2, 14, 2)))
        image[rng.random(image.shape) < 0.1 * (seed % 2)] = np.nan
        for level in (0.5, 0.3):
            chains = {}
            for mode in ("numba", "scipy"):
                ops.set_image_kernels(mode)
                chains[mode] = ops.level_chains(np.ascontiguousarray(image), level)
            assert _equal(chains["numba"], chains["scipy"])


def test_blur_and_clean_are_bitwise_on_random_boxes():
    rng = np.random.default_rng(7)
    for trial in range(40):
        box = rng.random(tuple(rng.integers(1, 30, 2))) < 0.6
        box.flat[rng.integers(box.size)] = True  # at least one object pixel
        kernel = binomial_kernel(trial % 9)  # symmetric, odd and even lengths, as in blur_mask
        out = {}
        for mode in ("numba", "scipy"):
            ops.set_image_kernels(mode)
            out[mode] = (ops.clean_box(box), ops.blur_box(box, kernel, kernel.size + 1))
        (fill_a, fig_a), blur_a = out["numba"]
        (fill_b, fig_b), blur_b = out["scipy"]
        assert _equal(fill_a, fill_b) and _equal(fig_a, fig_b) and _equal(blur_a, blur_b)


# ---------------------------------------------------------------- the mode switch


def test_mode_from_the_environment_and_bad_values(monkeypatch):
    monkeypatch.setenv(ops.MODE_ENV, " SciPy ")
    assert ops.image_kernel_mode() == "scipy"
    monkeypatch.setenv(ops.MODE_ENV, "")
    assert ops.image_kernel_mode() == "auto"
    monkeypatch.setenv(ops.MODE_ENV, "fast")
    with pytest.raises(
        InputError,
        match=r"PLANARGRASP_IMAGE_KERNELS: expected one of auto, "
        r"numba, scipy, got 'fast'",
    ):
        ops.use_compiled()
    ops.set_image_kernels("scipy")  # the call's setting wins over the environment
    assert ops.image_kernel_mode() == "scipy" and not ops.use_compiled()
    with pytest.raises(InputError, match="image kernels: expected one of .* got 'gpu'"):
        ops.set_image_kernels("gpu")


def test_background_switch(monkeypatch):
    """Off under pytest unless asked; 0 / 1 otherwise; another value is an error."""
    monkeypatch.delenv(ops.BACKGROUND_ENV, raising=False)
    assert "PYTEST_CURRENT_TEST" in os.environ and not ops.background_compile_allowed()
    monkeypatch.setenv(ops.BACKGROUND_ENV, "1")
    assert ops.background_compile_allowed()
    monkeypatch.setenv(ops.BACKGROUND_ENV, "0")
    assert not ops.background_compile_allowed()
    monkeypatch.setenv(ops.BACKGROUND_ENV, "yes")
    with pytest.raises(InputError, match="PLANARGRASP_BACKGROUND_COMPILE: expected 0 or 1"):
        ops.background_compile_allowed()


def test_a_bad_mode_is_a_clear_cli_error(tmp_path):
    path = _synthetic(tmp_path, 0)
    env = {**os.environ, ops.MODE_ENV: "fast"}
    out = subprocess.run(
        [sys.executable, "-m", "planargrasp", "map", str(path), "--resolution", "24"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "PLANARGRASP_IMAGE_KERNELS: expected one of auto, numba, scipy, got 'fast'" in out.stderr


# ---------------------------------------------------------------- cold caches, in subprocesses

# Reads an image, then reports what this process used and compiled, as JSON.
_REPORT = """
import json, sys, warnings
from numba.core.registry import CPUDispatcher
from planargrasp.shape import _image_ops as ops, _marching, _mask_kernels
from planargrasp.shape.contour import contour_from_file
warnings.simplefilter("ignore")
contour = contour_from_file(sys.argv[1])
kernels = [v for m in (_marching, _mask_kernels) for v in vars(m).values()
           if isinstance(v, CPUDispatcher)]
compiled = [k.__name__ for k in kernels if k.signatures]
misses = sum(sum(k.stats.cache_misses.values()) for k in kernels)
hits = sum(sum(k.stats.cache_hits.values()) for k in kernels)
print(json.dumps({"compiled_kernels": ops.use_compiled(), "signatures": compiled,
                  "cache_misses": misses, "cache_hits": hits,
                  "pending": bool(ops._state["pending"]), "points": contour.points.tolist()}))
"""


def _python(code: str, *args: str, cache: Path, **env: str) -> subprocess.CompletedProcess:
    full = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    full.pop(ops.MODE_ENV, None)  # the default, auto, unless given
    full.update(env)
    out = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=full
    )
    assert out.returncode == 0, out.stderr
    return out


def _report(image: Path, cache: Path, **env: str) -> dict:
    return json.loads(_python(_REPORT, str(image), cache=cache, **env).stdout.splitlines()[-1])


def _compile(cache: Path) -> None:
    """The background process's work, run in the foreground."""
    _python("from planargrasp.shape._image_compile import _main; _main()", cache=cache)


@pytest.fixture(scope="module")
def filled_cache(tmp_path_factory) -> Path:
    """A Numba cache with the image kernels only (copy it before changing it)."""
    cache = tmp_path_factory.mktemp("image-kernels") / "cache"
    _compile(cache)
    return cache


def _copy(cache: Path, to: Path) -> Path:
    import shutil

    shutil.copytree(cache, to)
    return to


def _cached(cache: Path) -> bool:
    code = "from planargrasp.shape._image_ops import image_kernels_cached as c; print(c())"
    return _python(code, cache=cache).stdout.strip() == "True"


def test_modes_on_a_cold_then_a_filled_cache(tmp_path, filled_cache):
    """auto: SciPy on a cold cache (compiling nothing, no background compile under pytest),
    the kernels once the cache has them, the same contour; scipy: never the kernels."""
    image, cache = _synthetic(tmp_path, 1), tmp_path / "cache"
    cold = _report(image, cache)
    assert not cold["compiled_kernels"] and cold["signatures"] == [] and not cold["pending"]
    assert not _cached(cache) and not list(cache.rglob(ops.LOCK_NAME))  # nothing started
    cache = filled_cache
    assert _cached(cache)
    warm = _report(image, cache)
    assert warm["compiled_kernels"] and warm["points"] == cold["points"]
    assert warm["cache_hits"] >= 3 and warm["cache_misses"] == 0  # loaded, nothing compiled
    scipy = _report(image, cache, **{ops.MODE_ENV: "scipy"})
    assert not scipy["compiled_kernels"] and scipy["signatures"] == []
    assert scipy["points"] == cold["points"]


def _files(cache: Path, suffix: str) -> list[Path]:
    """The cache files of ``clean_box`` (a kernel the command calls; the kernels it calls are
    compiled into its own entry)."""
    return sorted(cache.rglob(f"_mask_kernels.clean_box-*{suffix}"))


def test_a_partial_cache_is_not_trusted(tmp_path, filled_cache):
    """An index whose data file is missing (Numba writes the index first), or a kernel without
    an entry: the next run falls back, and its contour is the same."""
    image, cache = _synthetic(tmp_path, 2), _copy(filled_cache, tmp_path / "cache")
    full = _report(image, cache)
    data = _files(cache, ".nbc")
    assert full["compiled_kernels"] and data
    data[0].unlink()
    assert not _cached(cache)
    partial = _report(image, cache)
    assert not partial["compiled_kernels"] and partial["points"] == full["points"]
    for index in _files(cache, ".nbi"):
        index.unlink()
    assert not _cached(cache)


def test_a_killed_compile_leaves_a_usable_cache(tmp_path):
    """The compile stopped (SIGKILL) once it has begun writing: the next run gives the same
    contour, from the kernels or SciPy's, and a later compile completes the cache."""
    image, cache = _synthetic(tmp_path, 3), tmp_path / "cache"
    reference = _report(image, tmp_path / "other", **{ops.MODE_ENV: "scipy"})["points"]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "planargrasp.shape._image_compile"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while proc.poll() is None and not list(cache.rglob("*.nbi")) and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert _report(image, cache)["points"] == reference
    _compile(cache)
    assert _cached(cache) and _report(image, cache)["points"] == reference


def test_a_held_lock_starts_no_second_compile():
    """While a compile holds the lock (here: this test), nothing is started."""
    with ops.compile_lock() as fd:
        assert fd is not None
        assert ops.compile_in_background() is False


def test_start_pending_compile_only_after_a_fallback(monkeypatch):
    monkeypatch.setattr(ops, "compile_in_background", lambda: True)
    ops._state["pending"] = False
    assert ops.start_pending_compile() is False
    monkeypatch.setenv(ops.BACKGROUND_ENV, "1")
    monkeypatch.setattr(ops, "image_kernels_cached", lambda: False)
    ops.set_image_kernels("auto")
    assert not ops.use_compiled() and ops._state["pending"]
    assert ops.start_pending_compile() is True  # once
    assert ops.start_pending_compile() is False


def test_a_failing_background_start_is_silent(monkeypatch, capfd):
    """No interpreter to run (or any start failure): no error, nothing printed."""
    monkeypatch.setattr(ops.sys, "executable", "/nonexistent/python")
    ops.compile_in_background()
    monkeypatch.setattr(ops.subprocess, "run", _raise_os_error)
    assert ops.compile_in_background() is False
    assert capfd.readouterr() == ("", "")


def _raise_os_error(*args, **kwargs):
    raise OSError("no sh")


def _wait_for_compile(cache: Path) -> bool:
    """Wait (at most 5 minutes) for the background compile's lock, then whether it cached."""
    code = (
        "from planargrasp.shape._image_ops import compile_lock, image_kernels_cached\n"
        "with compile_lock(wait=300) as fd:\n"
        "    print(fd is not None and image_kernels_cached())\n"
    )
    return _python(code, cache=cache).stdout.strip() == "True"


def test_first_cli_run_compiles_the_image_kernels_afterwards_when_asked(tmp_path):
    """``map`` on a cold cache in auto mode: the same output as a warm run, SciPy's passes, the
    image kernels compiled after it in a detached process (asked for with
    ``PLANARGRASP_BACKGROUND_COMPILE=1``) that prints nothing, holds no pipe of the command
    and fills the cache that the next run uses."""
    from planargrasp.shape.synthetic import write_class

    paths = [str(p) for p in write_class(tmp_path / "img", "bottle", n=2, rng=3, size=96)]
    cache = tmp_path / "cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), ops.BACKGROUND_ENV: "1"}
    env.pop(ops.MODE_ENV, None)
    cmd = [sys.executable, "-m", "planargrasp", "map", *paths, "--resolution", "36"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env)  # returns: no pipe held
    assert first.returncode == 0, first.stderr
    notice, *rest = first.stderr.splitlines(keepends=True)
    assert "compiling kernels" in notice
    assert _wait_for_compile(cache)
    second = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert second.returncode == 0 and second.stderr == "".join(rest)
    assert second.stdout == first.stdout and "integrated" in first.stdout
    assert _report(Path(paths[0]), cache)["compiled_kernels"]
