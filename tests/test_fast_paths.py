"""The compiled fast paths of loading and fitting against slow reference implementations.

Each reference is the straightforward formulation the fast path replaced: a dense design matrix
and a dense solve for the spline fit, NumPy Newton steps for the closest points,
``skimage.measure.find_contours`` for the boundary chains, whole-image labelling and
``ndimage.binary_fill_holes`` for the mask cleaning.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage
from skimage import measure

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape import _fit_kernels as kernels
from planargrasp.shape.classes import n_ctrl_for_contour
from planargrasp.shape.contour import _level_chains as level_chains
from planargrasp.shape.contour import contour_from_file
from planargrasp.shape.fit import fit_closed_spline
from planargrasp.shape.images import mask_from_file, mask_from_gray, read_mask
from planargrasp.shape.masks import binomial_kernel, blur_mask, clean_mask
from planargrasp.shape.spline import ClosedBSpline, _local_basis

# ---------------------------------------------------------------- references


def ellipse(a: float, b: float, n: int, angle: float = 0.0) -> np.ndarray:
    """``(n, 2)`` counter-clockwise points of an ellipse with half-axes a, b, rotated."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c, s = np.cos(angle), np.sin(angle)
    return np.c_[a * np.cos(t), b * np.sin(t)] @ np.array([[c, s], [-s, c]])


def _design(u: np.ndarray, n: int, period: float) -> np.ndarray:
    """Dense ``(N, n)`` periodic cubic B-spline design matrix at parameters ``u``."""
    x = u / (period / n)
    i = np.minimum(np.floor(x).astype(np.intp), n - 1)
    a = np.zeros((len(u), n))
    rows = np.arange(len(u))[:, None]
    np.add.at(a, (rows, (i[:, None] + np.arange(4)) % n), _local_basis(x - i, 0))
    return a


def _numpy_project(spline: ClosedBSpline, pts: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Four clipped Newton steps toward the closest curve points, vectorized NumPy."""
    h = spline.knot_spacing
    for _ in range(4):
        x = np.mod(u, spline.period) / h
        i = np.minimum(x.astype(np.intp), spline.n_ctrl - 1)
        c0, c1, c2, c3 = spline.polys[i].transpose(1, 0, 2)
        t = (x - i)[:, None]
        r = c0 + t * (c1 + t * (c2 + t * c3)) - pts
        d1 = (c1 + t * (2 * c2 + 3 * t * c3)) / h
        d2 = (2 * c2 + 6 * t * c3) / (h * h)
        g = np.sum(r * d1, axis=1)
        hess = np.sum(d1 * d1, axis=1) + np.sum(r * d2, axis=1)
        step = np.where(hess > 0, g / np.where(hess > 0, hess, 1.0), 0.0)
        u = u - np.clip(step, -h, h)
    return np.mod(u, spline.period)


def _reference_fit(points: np.ndarray, n: int, smoothing: float = 1e-3) -> np.ndarray:
    """Control points of the P-spline fit by dense normal equations (the slow path)."""
    pts = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0, append=pts[:1]), axis=1)
    length = float(seg.sum())
    u = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    eye = np.eye(n)
    d2 = np.roll(eye, -1, axis=1) - 2 * eye + np.roll(eye, 1, axis=1)
    penalty = smoothing * (len(pts) / n) * (d2.T @ d2)
    for _ in range(3):
        a = _design(u, n, length)
        coef = np.linalg.solve(a.T @ a + penalty, a.T @ pts)
        u = _numpy_project(ClosedBSpline(coef, length), pts, u)
    return coef


def _reference_clean(mask: np.ndarray) -> np.ndarray:
    """Largest 4-connected component of the whole image, 8-connected holes filled."""
    labels, n = ndimage.label(mask)
    keep = labels == 1 + int(np.argmax(np.bincount(labels.ravel())[1:])) if n > 1 else mask
    return ndimage.binary_fill_holes(keep, structure=np.ones((3, 3), bool))


# ---------------------------------------------------------------- the spline fit


def _chains():
    rng = np.random.default_rng(5)
    t = np.linspace(0, 2 * np.pi, 700, endpoint=False)
    wobbly = np.c_[(3 + 0.4 * np.sin(5 * t)) * np.cos(t), (2 + 0.3 * np.cos(3 * t)) * np.sin(t)]
    noisy = ellipse(40.0, 25.0, n=900, angle=0.4) + rng.normal(scale=0.3, size=(900, 2))
    return {"ellipse": ellipse(2.0, 1.0, n=400), "wobbly": wobbly, "noisy": noisy}


@pytest.mark.parametrize("name", ["ellipse", "wobbly", "noisy"])
@pytest.mark.parametrize("n_ctrl", [16, 40, 150])
def test_fit_equals_dense_reference(name, n_ctrl):
    points = _chains()[name]
    spline, _ = fit_closed_spline(points, n_ctrl=n_ctrl)
    scale = np.ptp(points, axis=0).max()
    np.testing.assert_allclose(
        spline.coef, _reference_fit(points, n_ctrl), rtol=0, atol=1e-9 * scale
    )


def test_fit_of_a_key_equals_dense_reference(mpeg7_dir):
    """A real 1000-point image chain, at its default knots: the same spline within 1e-9 px."""
    contour = contour_from_file(mpeg7_dir / "key-1.png")
    n = n_ctrl_for_contour(contour)
    spline, _ = fit_closed_spline(contour.points, n_ctrl=n)
    np.testing.assert_allclose(spline.coef, _reference_fit(contour.points, n), atol=1e-9)


def test_normal_equations_are_the_dense_ones():
    rng = np.random.default_rng(1)
    n, period = 23, 7.0
    u = np.sort(rng.uniform(0, period, 300))
    pts = rng.normal(size=(300, 2))
    bands, rhs = kernels.normal_equations(u / (period / n), pts, n)
    a = _design(u, n, period)
    normal = a.T @ a
    j = np.arange(n)
    for d in range(4):
        np.testing.assert_allclose(bands[d], normal[j, (j + d) % n], atol=1e-12)
    np.testing.assert_allclose(rhs, a.T @ pts, atol=1e-12)


@pytest.mark.parametrize("n", [7, 8, 16, 101])
def test_cyclic_solve_is_the_dense_solve(n):
    rng = np.random.default_rng(n)
    bands = rng.uniform(-1, 1, (4, n))
    bands[0] = 10.0 + rng.uniform(0, 1, n)  # diagonally dominant: SPD
    dense = np.zeros((n, n))
    j = np.arange(n)
    np.add.at(dense, (j, j), bands[0])
    for d in range(1, 4):
        np.add.at(dense, (j, (j + d) % n), bands[d])
        np.add.at(dense, ((j + d) % n, j), bands[d])
    rhs = rng.normal(size=(n, 2))
    coef, ok = kernels.solve_cyclic(bands, rhs)
    assert ok
    np.testing.assert_allclose(coef, np.linalg.solve(dense, rhs), atol=1e-12)


def test_cyclic_solve_reports_a_singular_system():
    bands = np.zeros((4, 20))
    bands[0, :10] = 1.0
    assert not kernels.solve_cyclic(bands, np.ones((20, 2)))[1]
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    with pytest.raises(InputError, match="singular"):  # 30 control points, 40 chain points
        fit_closed_spline(
            np.c_[np.cos(t), np.sin(t)][:20].repeat(2, axis=0), n_ctrl=30, smoothing=0
        )


def test_power_form_and_projection_match_numpy():
    spline, _ = fit_closed_spline(_chains()["wobbly"], n_ctrl=40)
    np.testing.assert_allclose(kernels.power_form(spline.coef), spline.polys, atol=1e-14)
    rng = np.random.default_rng(2)
    pts = spline.sample(500) + rng.normal(scale=0.05, size=(500, 2))
    u = rng.uniform(-1, spline.period + 1, 500)  # some outside the period
    fast = kernels.project(spline.polys, pts, u, spline.period, 4)
    np.testing.assert_allclose(fast, _numpy_project(spline, pts, u), atol=1e-12)
    assert np.all((0 <= fast) & (fast < spline.period))


# ---------------------------------------------------------------- boundary chains


def _same_chains(image: np.ndarray, level: float) -> None:
    ref = measure.find_contours(image, level)
    new = level_chains(image, level)
    assert len(new) == len(ref)
    for a, b in zip(new, ref, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("seed", range(6))
def test_chains_equal_find_contours_on_images_with_exact_levels_and_nan(seed):
    """Saddles, pixels exactly at the level (degenerate segments) and missing data."""
    rng = np.random.default_rng(seed)
    for _ in range(40):
        image = rng.choice([0.0, 0.25, 0.5, 0.75, 1.0], size=tuple(rng.integers(2, 14, 2)))
        if seed % 2:
            image[rng.random(image.shape) < 0.1] = np.nan
        for level in (0.5, 0.3):
            _same_chains(image, level)


def test_chains_of_tiny_and_flat_images():
    assert level_chains(np.zeros((1, 5)), 0.5) == []
    assert level_chains(np.zeros((4, 4)), 0.5) == []
    _same_chains(np.pad(np.ones((1, 1)), 1), 0.5)


@pytest.mark.parametrize(
    "name", ["key-1", "bottle-01", "device9-3", "Bone-1", "rat-09", "cup-1", "elephant-1"]
)
def test_chains_equal_find_contours_on_blurred_silhouettes(mpeg7_dir, name):
    """Real silhouettes at their default (odd and even) blur orders, bit for bit."""
    path = mpeg7_dir / f"{name}.png"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        silhouette = blur_mask(clean_mask(read_mask(path)), order=None)
    _same_chains(silhouette.image, 0.5)


# ---------------------------------------------------------------- mask cleaning


def test_clean_mask_equals_whole_image_reference():
    rng = np.random.default_rng(3)
    for _ in range(60):
        mask = ndimage.binary_opening(rng.random((40, 50)) < 0.55)
        mask[rng.random(mask.shape) < 0.03] ^= True  # pinholes and specks
        if not mask.any() or mask.all():
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            try:
                got = clean_mask(mask)
            except InputError:  # too small: the reference has no such check
                continue
        np.testing.assert_array_equal(got, _reference_clean(mask))


def test_clean_mask_hole_count_and_corner_hole():
    m = np.zeros((12, 12), bool)
    m[2:10, 2:10] = True
    m[4, 4] = m[6, 6] = False  # two 8-separate holes
    m[5, 5] = False  # 8-connected to both: one hole of three pixels
    m[8, 8] = False  # a second hole
    with pytest.warns(ShapeWarning, match=r"filled 2 hole\(s\) \(4 px\)"):
        np.testing.assert_array_equal(clean_mask(m), _reference_clean(m))


# ---------------------------------------------------------------- blur


def _reference_blur(box: np.ndarray, kernel: np.ndarray, pad: int) -> np.ndarray:
    """SciPy's correlate1d along axis 0 then 1 of the padded box, cropped where it is full."""
    image = np.pad(box.astype(float), pad)
    reach, start = kernel.size - 1, kernel.size // 2
    for axis in (0, 1):
        full = ndimage.correlate1d(image, kernel, axis=axis, mode="constant")
        n = image.shape[axis] - reach
        image = full.take(np.arange(start, start + n), axis=axis)
    return image


@pytest.mark.parametrize("order", [0, 1, 2, 5, 16, 22, 39])
def test_blur_is_bitwise_scipy(order):
    """Odd and even kernels, exact dyadic ones and cut, renormalized ones (rounding)."""
    rng = np.random.default_rng(order)
    box = ndimage.binary_opening(rng.random((37, 52)) < 0.6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        silhouette = blur_mask(np.pad(box, 3), order=order)
    kernel = binomial_kernel(order)
    cut = max(0, int((order - 4 * np.sqrt(order)) // 2))
    if cut:
        kernel = kernel[cut:-cut] / kernel[cut:-cut].sum()
    rows, cols = np.flatnonzero(box.any(axis=1)), np.flatnonzero(box.any(axis=0))
    tight = box[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    expected = _reference_blur(tight, kernel, 2 + kernel.size - 1)
    np.testing.assert_array_equal(silhouette.image, expected)


# ---------------------------------------------------------------- reading coded images


def _reference_read(path, **options):
    """The float path: the palette's (or pixels') luma as a float image, then `mask_from_gray`."""
    with Image.open(path) as img:
        if img.mode == "P":
            palette = np.asarray(img.getpalette("RGB"), dtype=float).reshape(-1, 3)
            gray = (palette @ np.array([0.299, 0.587, 0.114]))[np.asarray(img)]
        else:
            gray = np.asarray(img, dtype=float)
    return mask_from_gray(gray, source=str(path), **options)


@pytest.mark.parametrize("kind", ["P-mask", "P-photo", "L-mask", "L-photo", "L-dark"])
@pytest.mark.parametrize("options", [{}, {"threshold": 100.0}, {"polarity": "dark"}])
def test_coded_read_equals_float_path(tmp_path, kind, options):
    rng = np.random.default_rng(4)
    obj = np.zeros((30, 40), bool)
    obj[8:22, 10:31] = True
    if kind.endswith("photo"):  # shaded, noisy: Otsu's threshold
        values = np.where(obj, 200, 60) + rng.integers(-40, 40, obj.shape)
    else:
        values = np.where(obj, 255, 0) if kind != "L-dark" else np.where(obj, 0, 255)
    img = Image.fromarray(values.clip(0, 255).astype(np.uint8))
    if kind.startswith("P"):
        img = img.convert("P", palette=Image.Palette.ADAPTIVE, colors=64)
    path = tmp_path / f"{kind}.png"
    img.save(path)
    with warnings.catch_warnings(record=True) as got_warnings:
        warnings.simplefilter("always")
        mask, info = mask_from_file(path, **options)
    with warnings.catch_warnings(record=True) as ref_warnings:
        warnings.simplefilter("always")
        ref_mask, ref_info = _reference_read(path, **options)
    np.testing.assert_array_equal(mask, ref_mask)
    assert info == ref_info
    assert [str(w.message) for w in got_warnings] == [str(w.message) for w in ref_warnings]


def test_coded_read_of_mpeg7_equals_float_path(mpeg7_dir):
    for name in ("key-1", "rat-09", "Bone-1", "device9-3"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            mask, info = mask_from_file(mpeg7_dir / f"{name}.png")
            ref_mask, ref_info = _reference_read(mpeg7_dir / f"{name}.png")
        np.testing.assert_array_equal(mask, ref_mask)
        assert info == ref_info
