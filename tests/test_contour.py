import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from PIL import Image

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.analytic import ellipse_area, ellipse_perimeter, render_ellipse
from planargrasp.shape.contour import (
    Contour,
    contour_from_file,
    contour_from_image,
    image_coords_from_points,
    points_from_image_coords,
)
from planargrasp.shape.images import read_mask
from planargrasp.shape.masks import blur_mask, clean_mask

SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]


def test_contour_properties():
    c = Contour(SQUARE, source="sq")
    assert c.n_points == 4 and c.source == "sq"
    np.testing.assert_array_equal(c.arclength, [0, 1, 2, 3])
    assert c.length == 4.0 and c.area == 1.0
    np.testing.assert_allclose(c.centroid, [0.5, 0.5])
    with pytest.raises(ValueError, match="read-only"):
        c.points[0, 0] = 5
    with pytest.raises(AttributeError):
        c.points = np.zeros((3, 2))


def test_contour_copies_input():
    p = np.array(SQUARE)
    c = Contour(p)
    p[0, 0] = -1
    assert c.points[0, 0] == 0


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ([[0, 0], [1, 0]], r"points: expected points of shape \(N, 2\), N >= 3, got \(2, 2\)"),
        (np.zeros((4, 3)), r"got \(4, 3\)"),
        ([[0, 0], [1, 0], [np.nan, 1]], r"expected finite points, got \[nan  1.\] at row 2"),
        (SQUARE[::-1], "expected counter-clockwise points .*signed area -1"),
    ],
)
def test_contour_rejects(points, match):
    with pytest.raises(InputError, match=match):
        Contour(points)


def test_image_coords_literal():
    np.testing.assert_array_equal(
        points_from_image_coords([[0, 0], [9, 2]], image_shape=(10, 20)), [[0, 9], [2, 0]]
    )
    np.testing.assert_array_equal(
        image_coords_from_points([[1.0, 1.0]], image_shape=(10, 20), pixel_size=0.5), [[7, 2]]
    )


@given(
    hnp.arrays(
        float,
        hnp.array_shapes(min_dims=1, max_dims=3).map(lambda s: (*s, 2)),
        elements=st.floats(-1e3, 1e3),
    ),
    st.integers(1, 500),
    st.floats(1e-3, 1e3),
)
def test_image_coords_round_trip(rc, height, pixel_size):
    xy = points_from_image_coords(rc, image_shape=(height, 7), pixel_size=pixel_size)
    assert xy.shape == rc.shape
    back = image_coords_from_points(xy, image_shape=(height, 7), pixel_size=pixel_size)
    np.testing.assert_allclose(back, rc, atol=1e-9 * (1 + abs(height)))


def _sampson(points, a, b, angle, center):
    """First-order signed distance to an ellipse (error ~ d**2 * curvature, < 0.01 px here)."""
    c, s = np.cos(angle), np.sin(angle)
    d = points - center
    u, v = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    return ((u / a) ** 2 + (v / b) ** 2 - 1) / (2 * np.hypot(u / a**2, v / b**2))


# Tolerances measured with the default blur (order 4): the digitized (pixel-centre) outline is
# off by up to 0.5 px on shallow slopes; the blur averages the steps to an rms of 0.12-0.14 px
# and a max of 0.32-0.41 px. Area within 0.3 % (curvature shrink order / (8 R) px at R = 20),
# perimeter within 0.45 % (residual steps), centroid within 0.12 px (digitization).
ELLIPSES = [(20, 20, 0.0), (50, 50, 0.0), (150, 150, 0.0), (20, 10, 0.3), (50, 25, 0.7)]
ELLIPSES += [(150, 60, 1.1)]


@pytest.mark.parametrize(("a", "b", "angle"), ELLIPSES)
def test_rendered_ellipse_known_answers(a, b, angle):
    size = (int(2 * a + 12), int(2 * a + 15))
    center = np.array([(size[1] - 1) / 2 + 0.31, (size[0] - 1) / 2 - 0.17])
    mask = render_ellipse(a, b, angle=angle, image_size=size, center=tuple(center))
    c = contour_from_image(blur_mask(clean_mask(mask)))
    assert c.area > 0
    area_tol = 0.003 if b >= 20 else 0.009  # the 20 x 10 ellipse's ends: curvature 0.2 / px
    assert abs(c.area / ellipse_area(a, b) - 1) < area_tol
    assert abs(c.length / ellipse_perimeter(a, b) - 1) < 0.0045
    d = _sampson(c.points, a, b, angle, center)
    assert np.abs(d).max() < 0.42
    assert np.sqrt(np.mean(d**2)) < 0.15
    np.testing.assert_allclose(c.centroid, center, atol=0.12)
    assert np.diff(c.arclength).max() <= np.sqrt(2)  # one point per marching-squares cell


@pytest.mark.parametrize("order", [2, 4, 8])
def test_blur_shrinks_curved_outline_by_order_over_8r(order):
    """A binomial blur (variance order / 4) moves a circle's half level in by sigma^2 / (2 R)."""
    radius = 20
    mask = render_ellipse(radius, radius, image_size=2 * radius + 9)
    center = np.array([radius + 4.0, radius + 4.0])
    shift = [
        _sampson(contour_from_image(blur_mask(mask, order=k)).points, radius, radius, 0, center)
        for k in (0, order)
    ]
    assert abs(shift[1].mean() - shift[0].mean() + order / (8 * radius)) < 0.003


def test_rot90_rotates_the_contour():
    mask = render_ellipse(30, 12, angle=0.4, image_size=(80, 90), center=(50.3, 35.6))
    h = mask.shape[0]
    c = contour_from_image(blur_mask(mask))
    r = contour_from_image(blur_mask(np.rot90(mask)))
    # np.rot90 turns the picture counter-clockwise: (x, y) -> (H - 1 - y, x)
    turned = np.stack([h - 1 - c.points[:, 1], c.points[:, 0]], axis=-1)
    assert r.area == pytest.approx(c.area, rel=1e-12)
    np.testing.assert_allclose(r.centroid, [h - 1 - c.centroid[1], c.centroid[0]], atol=1e-9)
    gaps = np.linalg.norm(r.points[:, None] - turned[None], axis=-1).min(axis=1)
    assert gaps.max() < 1e-9


def test_pixel_size_scales():
    mask = render_ellipse(15, 9, angle=0.2, image_size=50)
    c = contour_from_image(blur_mask(mask))
    s = contour_from_image(blur_mask(mask), pixel_size=0.25)
    np.testing.assert_allclose(s.points, c.points * 0.25)
    assert s.area == pytest.approx(c.area / 16) and s.length == pytest.approx(c.length / 4)


def test_silhouette_offset_is_removed():
    mask = render_ellipse(15, 9, image_size=(40, 50), center=(20.0, 18.0))
    sil = blur_mask(mask, order=3)  # odd order: half-pixel offset
    c = contour_from_image(sil)
    raw = contour_from_image(sil.image)  # the padded image's own frame
    rc = image_coords_from_points(raw.points, image_shape=sil.image.shape) - sil.offset
    np.testing.assert_allclose(points_from_image_coords(rc, image_shape=(40, 50)), c.points)
    np.testing.assert_allclose(c.centroid, [20.0, 18.0], atol=0.05)


def test_blur_split_warns():
    mask = np.zeros((30, 40), bool)
    mask[5:25, 3:15] = mask[8:22, 22:36] = True
    mask[15, 15:22] = True  # a 1-px neck: the blur breaks it
    with pytest.warns(ShapeWarning, match=r"d: boundary at level 0.5 has 1 extra piece"):
        c = contour_from_image(blur_mask(clean_mask(mask), source="d"))
    assert c.points[:, 0].max() < 16 and c.area == pytest.approx(12 * 20, rel=0.02)


@st.composite
def blobs(draw):
    """Random masks: a few overlapping discs on a 40 x 40 image."""
    n = draw(st.integers(1, 4))
    yy, xx = np.mgrid[:40, :40]
    mask = np.zeros((40, 40), bool)
    for _ in range(n):
        r = draw(st.floats(3, 10))
        cy, cx = draw(st.floats(11, 29)), draw(st.floats(11, 29))
        mask |= (yy - cy) ** 2 + (xx - cx) ** 2 <= r**2
    return mask


@settings(max_examples=40, deadline=None)
@given(blobs(), st.integers(0, 6))
def test_contour_properties_on_random_blobs(mask, order):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        clean = clean_mask(mask)
        c = contour_from_image(blur_mask(clean, order=order))
    steps = np.linalg.norm(np.roll(c.points, -1, axis=0) - c.points, axis=1)
    assert c.area > 0 and steps.min() > 1e-9
    assert c.arclength[0] == 0 and np.all(np.diff(c.arclength) > 0)
    assert c.length == pytest.approx(c.arclength[-1] + steps[-1])
    # the half level keeps the pixel count, less pi sigma^2 (curvature integrates to 2 pi)
    assert abs(c.area - (clean.sum() - np.pi * order / 4)) < 0.03 * clean.sum() + 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"level": 1.5}, r"level: expected a level strictly between the image's min 0 and max 1"),
        ({"level": float("nan")}, "got nan"),
        ({"pixel_size": 0}, "pixel_size: expected a finite positive number, got 0"),
        ({"pixel_size": float("inf")}, "got inf"),
    ],
)
def test_contour_from_image_bad_options(kwargs, match):
    sil = blur_mask(render_ellipse(5, 5, image_size=20))
    with pytest.raises(InputError, match=match):
        contour_from_image(sil, **kwargs)


def test_contour_from_image_bad_images():
    with pytest.raises(InputError, match=r"image: expected a 2-D image \(H, W\), got shape \(5,\)"):
        contour_from_image(np.ones(5))
    open_image = np.zeros((10, 10))
    open_image[:, :4] = 1.0  # the object runs off the image
    with pytest.raises(InputError, match=r"x: no closed boundary at level 0.5.*reaches the"):
        contour_from_image(open_image, source="x")


def test_contour_from_file(tmp_path):
    mask = render_ellipse(25, 14, angle=-0.5, image_size=(70, 80), center=(41.0, 33.0))
    Image.fromarray(mask.astype(np.uint8) * 255).save(tmp_path / "e.png")
    c = contour_from_file(tmp_path / "e.png")
    assert c.source == str(tmp_path / "e.png")
    assert abs(c.area / ellipse_area(25, 14) - 1) < 0.005
    np.testing.assert_allclose(c.centroid, [41.0, 33.0], atol=0.05)
    fine = contour_from_file(tmp_path / "e.png", pixel_size=0.1, blur_order=0, level=0.5)
    assert abs(fine.area / ellipse_area(2.5, 1.4) - 1) < 0.005


def test_contour_from_file_border(tmp_path):
    mask = np.zeros((30, 30), np.uint8)
    mask[10:, 5:20] = 255
    Image.fromarray(mask).save(tmp_path / "b.png")
    with pytest.raises(InputError, match=r"b\.png: object touches the image border \(bottom\)"):
        contour_from_file(tmp_path / "b.png", strict_border=True)
    with pytest.warns(ShapeWarning, match=r"b\.png: object touches the image border \(bottom\)"):
        c = contour_from_file(tmp_path / "b.png", blur_order=4)
    assert c.info.border == ("bottom",) and c.info.image_shape == (30, 30)
    # the cut side runs along the image edge, half a pixel out (y = -0.5)
    assert c.points[:, 1].min() == pytest.approx(-0.5, abs=0.02)
    assert c.area == pytest.approx(20 * 15 - 4, abs=1)  # the blur rounds the 4 corners


def test_contour_from_file_dark_object_and_info(tmp_path):
    mask = render_ellipse(25, 14, angle=-0.5, image_size=(70, 80), center=(41.0, 33.0))
    Image.fromarray(np.where(mask, 30, 220).astype(np.uint8)).save(tmp_path / "d.png")
    Image.fromarray(mask.astype(np.uint8) * 255).save(tmp_path / "e.png")
    with pytest.warns(ShapeWarning, match="dark object on a bright background"):
        dark = contour_from_file(tmp_path / "d.png")
    bright = contour_from_file(tmp_path / "e.png")
    np.testing.assert_allclose(dark.points, bright.points)
    assert dark.info.inverted and dark.info.threshold == 125.0 and dark.info.border == ()
    assert not bright.info.inverted and bright.info.method == "two-level"


MPEG7_WARNINGS = {
    "apple-9.png": "dropped 1 extra component",
    "Bone-12.png": "dropped 2 extra component",
    "cup-7.png": "filled 1 hole",
    "cup-8.png": "filled 1 hole",
    "fork-6.png": "filled 1 hole",
    "fork-9.png": "filled 1 hole",
    "fork-10.png": "filled 1 hole",
    "fork-13.png": "filled 1 hole",
}


@pytest.mark.parametrize("name", ["apple", "Bone", "bottle", "cup", "fork", "hammer", "key"])
def test_mpeg7_class(mpeg7_dir, name):
    """Every image reads, cleans and yields a contour; only the known repairs warn."""
    paths = sorted(mpeg7_dir.glob(f"{name}-*.png"))
    assert len(paths) == 20
    for path in paths:
        expected = MPEG7_WARNINGS.get(path.name)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ShapeWarning)
            c = contour_from_file(path)
        # Border contact and pieces split off by the (size-relative) blur are flagged too.
        flagged = ("touches the image border", "extra piece")
        repairs = [str(w.message) for w in caught if not any(f in str(w.message) for f in flagged)]
        if expected:
            assert len(repairs) == 1 and expected in repairs[0], (path.name, repairs)
        else:
            assert repairs == [], (path.name, repairs)
        touching = any("touches the image border" in str(w.message) for w in caught)
        assert bool(c.info.border) == touching, path.name
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShapeWarning)
            mask = clean_mask(read_mask(path))
        assert c.source == str(path) and c.area > 0 and c.n_points > 100
        rc = image_coords_from_points(c.points, image_shape=mask.shape)
        assert rc.min() > -1 and rc[:, 0].max() < mask.shape[0] and rc[:, 1].max() < mask.shape[1]
        assert abs(c.area / mask.sum() - 1) < 0.01
