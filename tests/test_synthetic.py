import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy import ndimage

from planargrasp.errors import InputError
from planargrasp.shape.synthetic import CLASS_NAMES, bottle_mask, key_mask, shape_class, write_class

EIGHT = np.ones((3, 3), dtype=bool)


def aligned_points(mask: np.ndarray) -> tuple[np.ndarray, float]:
    """Pixel centres (x, y up) with centroid at 0, principal axis along x, third moment > 0."""
    rows, cols = np.nonzero(mask)
    points = np.column_stack([cols, -rows]).astype(float)
    points -= points.mean(axis=0)
    eigenvalues, vectors = np.linalg.eigh(np.cov(points.T))
    points = points @ vectors[:, ::-1]
    if np.mean(points[:, 0] ** 3) < 0:
        points = -points
    return points, eigenvalues[1] / eigenvalues[0]


def end_widths(points: np.ndarray, fraction: float = 0.15) -> tuple[float, float]:
    """Extent perpendicular to the axis in the first and the last `fraction` of the length."""
    x, y = points[:, 0], points[:, 1]
    length = x.max() - x.min()
    minus = y[x < x.min() + fraction * length]
    plus = y[x > x.max() - fraction * length]
    return np.ptp(minus), np.ptp(plus)


def check_silhouette(mask: np.ndarray, size: int, margin: int) -> None:
    assert mask.dtype == bool and mask.shape == (size, size)
    assert ndimage.label(mask, structure=EIGHT)[1] == 1
    assert np.array_equal(ndimage.binary_fill_holes(mask), mask)
    rows, cols = np.nonzero(mask)
    assert min(rows.min(), cols.min(), size - 1 - rows.max(), size - 1 - cols.max()) >= margin
    assert 0.02 < mask.mean() < 0.5


@pytest.fixture(scope="module", params=CLASS_NAMES)
def named_class(request: pytest.FixtureRequest) -> tuple[str, list[np.ndarray]]:
    return request.param, shape_class(request.param, rng=2007)


def test_class_names() -> None:
    assert CLASS_NAMES == ("bottle", "key", "guitar")


@pytest.mark.parametrize("name", CLASS_NAMES)
def test_same_seed_same_masks_different_seed_different(name: str) -> None:
    first = shape_class(name, n=4, rng=7, size=128)
    again = shape_class(name, n=4, rng=np.random.default_rng(7), size=128)
    other = shape_class(name, n=4, rng=8, size=128)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not any(np.array_equal(a, b) for a, b in zip(first, other, strict=True))
    assert not np.array_equal(first[0], first[1])


@pytest.mark.parametrize("name", CLASS_NAMES)
def test_n_respected_and_prefix_independent_of_n(name: str) -> None:
    assert shape_class(name, n=0, rng=1) == []
    three = shape_class(name, n=3, rng=1, size=96)
    five = shape_class(name, n=5, rng=1, size=96)
    assert len(three) == 3 and len(five) == 5
    assert all(np.array_equal(a, b) for a, b in zip(three, five[:3], strict=True))


def test_default_class_size_and_silhouettes(named_class: tuple[str, list[np.ndarray]]) -> None:
    _, masks = named_class
    assert len(masks) == 20
    for mask in masks:
        check_silhouette(mask, 256, 12)


def test_thin_end_is_positive_third_moment(named_class: tuple[str, list[np.ndarray]]) -> None:
    name, masks = named_class
    for mask in masks:
        points, ratio = aligned_points(mask)
        assert ratio > 2.5, f"{name}: not elongated, eigenvalue ratio {ratio:.2f}"
        minus, plus = end_widths(points)
        assert plus < 0.75 * minus, f"{name}: thin end not at +x ({plus:.1f} vs {minus:.1f})"


def test_class_varies_in_aspect_scale_and_orientation(
    named_class: tuple[str, list[np.ndarray]],
) -> None:
    _, masks = named_class
    aspects = np.sqrt([aligned_points(m)[1] for m in masks])
    areas = np.array([m.sum() for m in masks], dtype=float)
    assert np.std(aspects) > 0.15
    assert areas.max() > 1.5 * areas.min()
    angles = []
    for mask in masks:
        rows, cols = np.nonzero(mask)
        _, vectors = np.linalg.eigh(np.cov(np.column_stack([cols, -rows]).T.astype(float)))
        angles.append(np.arctan2(vectors[1, 1], vectors[0, 1]) % np.pi)
    assert np.ptp(angles) > np.pi / 2


def test_zero_rotation_puts_thin_end_to_the_right() -> None:
    for seed in range(5):
        for mask in (bottle_mask(seed, max_rotation=0.0), key_mask(seed, max_rotation=0.0)):
            rows, cols = np.nonzero(mask)
            assert np.ptp(rows) < np.ptp(cols)
            x = cols - cols.mean()
            assert np.mean(x**3) > 0


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    size=st.integers(72, 200),
    margin=st.integers(1, 12),
    kind=st.sampled_from(CLASS_NAMES),
)
def test_any_seed_gives_a_valid_silhouette(seed: int, size: int, margin: int, kind: str) -> None:
    draw = bottle_mask if kind == "bottle" else key_mask
    check_silhouette(draw(seed, size=size, margin=margin), size, margin)


def test_key_holes_option_gives_one_hole() -> None:
    for seed in range(10):
        mask = key_mask(seed, holes=True)
        assert ndimage.label(mask, structure=EIGHT)[1] == 1
        filled = ndimage.binary_fill_holes(mask)
        assert ndimage.label(filled & ~mask)[1] == 1
        solid = key_mask(seed)
        assert np.array_equal(ndimage.binary_fill_holes(solid), solid)
        assert np.array_equal(filled, solid)  # same key, same pose: holes only cuts the head


def test_write_class_mpeg7_names_and_pixels(tmp_path) -> None:
    bottles = write_class(tmp_path / "data", "bottle", n=11, rng=3, size=96)
    keys = write_class(tmp_path / "data", "key", n=11, rng=3, size=96)
    assert [p.name for p in bottles[:2]] + [bottles[-1].name] == [
        "bottle-01.png",
        "bottle-02.png",
        "bottle-11.png",
    ]
    assert [p.name for p in keys[:2]] + [keys[-1].name] == ["key-1.png", "key-2.png", "key-11.png"]
    masks = shape_class("key", n=11, rng=3, size=96)
    for path, mask in zip(keys, masks, strict=True):
        with Image.open(path) as image:
            assert image.mode == "L"
            pixels = np.asarray(image)
        assert set(np.unique(pixels)) == {0, 255}
        assert np.array_equal(pixels == 255, mask)


def test_bad_name_lists_valid_names() -> None:
    with pytest.raises(
        ValueError, match=r"name: expected one of 'bottle', 'key', 'guitar', got 'cup'"
    ):
        shape_class("cup")
    with pytest.raises(InputError, match="name"):
        write_class(".", "bottles")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: shape_class("key", n=-1), "n: expected an integer >= 0, got -1"),
        (lambda: shape_class("key", n=2.5), "integer"),
        (lambda: bottle_mask(0, size=60), r"size: expected an integer >= 2 \* margin \+ 48"),
        (lambda: key_mask(0, size=100, margin=30), "size: expected"),
        (lambda: key_mask(0, margin=0), "margin: expected an integer >= 1, got 0"),
        (lambda: bottle_mask(0, max_rotation=4.0), r"max_rotation: expected a value in \[0, pi\]"),
    ],
)
def test_bad_options_raise(call, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        call()
