"""`map`, `best` and `plan` warn when the images given as one class look like several classes."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from planargrasp.cli._class_check import (
    OUTLINE_PAIR_LIMIT,
    OUTLINE_RATIO_LIMIT,
    OUTLINE_SPREAD_FLOOR,
    PAIR_LIMIT,
    RATIO_LIMIT,
    SPREAD_FLOOR,
    _median,
    check_one_class,
    class_dissimilarities,
    class_warning,
    hull_area,
    hull_areas,
    outline_distances,
    profile_distances,
    radial_profiles,
)
from planargrasp.cli.main import main
from planargrasp.errors import ShapeWarning
from planargrasp.shape.classes import load_class


def _load(folder, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShapeWarning)
        return load_class(folder, name)


def _profiles(folder, name):
    return radial_profiles([s.spline for s in _load(folder, name)])


def test_distance_ignores_rotation_and_mirror_and_sees_shape():
    phi = 2 * np.pi * np.arange(180) / 180
    r = 1 + 0.3 * np.cos(2 * phi) + 0.2 * np.sin(3 * phi)
    turned, mirrored = np.roll(r, 37), r[::-1]
    other = 1 + 0.6 * np.cos(phi)
    d = profile_distances(np.stack([r, turned, mirrored, other]))
    np.testing.assert_allclose(d[0, :3], 0.0, atol=1e-9)
    assert d[0, 3] > 0.3
    np.testing.assert_allclose(d, d.T)


@pytest.mark.parametrize("seed", range(5))
def test_hull_area_is_qhulls(seed):
    """The solidity's hull: known areas (a square with inner points, a regular polygon, a
    degenerate line), and SciPy's Qhull on random clouds and a sampled star."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(seed)
    inner = rng.uniform(-0.9, 0.9, (50, 2))
    square = np.vstack([[[-1, -1], [1, -1], [1, 1], [-1, 1]], inner])
    assert hull_area(rng.permutation(square)) == pytest.approx(4.0, rel=1e-14)
    t = 2 * np.pi * np.arange(7) / 7
    heptagon = np.stack([np.cos(t), np.sin(t)], -1)
    assert hull_area(heptagon) == pytest.approx(3.5 * np.sin(2 * np.pi / 7), rel=1e-14)
    assert hull_area(np.stack([np.arange(5.0), 2 * np.arange(5.0)], -1)) == 0.0
    cloud = rng.normal(size=(300, 2)) * [3.0, 0.5]
    assert hull_area(cloud) == pytest.approx(ConvexHull(cloud).volume, rel=1e-12)
    s = 2 * np.pi * np.arange(1024) / 1024
    r = 1 + 0.4 * np.cos(5 * s + seed)
    star = np.stack([r * np.cos(s), r * np.sin(s)], -1) @ rng.normal(size=(2, 2))
    assert hull_area(star) == pytest.approx(ConvexHull(star).volume, rel=1e-12)
    # all at once, as one at a time (the chains of several sets pruned together)
    sets = [square, heptagon, cloud, star, star[::7]]
    np.testing.assert_array_equal(hull_areas(sets), [hull_area(p) for p in sets])


@pytest.mark.parametrize("n", [1, 2, 3, 10, 11, 190])
def test_median_is_numpys(n):
    """The check's medians are NumPy's, to the last bit (odd and even counts, ties, NaN)."""
    rng = np.random.default_rng(n)
    for values in (rng.random(n), rng.integers(0, 3, n).astype(float), rng.random((n, 2))):
        assert _median(values) == np.median(values)
    with_nan = rng.random(n)
    with_nan[n // 2] = np.nan
    assert np.isnan(_median(with_nan)) and np.isnan(np.median(with_nan))


def test_rule_on_made_up_distances():
    # 5 images 0.2 apart and one 1.5 away: the odd one out is found, the ratio is 7.5
    d = np.full((6, 6), 0.2)
    d[5, :], d[:, 5] = 1.5, 1.5
    np.fill_diagonal(d, 0.0)
    check = check_one_class(d)
    assert check.warn and check.odd == (5,)
    assert check.ratio == pytest.approx(1.5 / 0.2)
    # the same class without its odd member does not warn
    assert not check_one_class(d[:5, :5]).warn
    # two images: the pair limit
    assert check_one_class(np.array([[0, PAIR_LIMIT + 0.01], [PAIR_LIMIT + 0.01, 0]])).warn
    assert not check_one_class(np.array([[0, PAIR_LIMIT - 0.01], [PAIR_LIMIT - 0.01, 0]])).warn
    assert not check_one_class(np.zeros((1, 1))).warn


def _every_split(d):
    """`check_one_class`'s search over every medoid pair, each split scored again (no reuse)."""
    best = None
    n = len(d)
    for a in range(n):
        for b in range(a + 1, n):
            near_a = d[:, a] <= d[:, b]
            ga, gb = np.flatnonzero(near_a), np.flatnonzero(~near_a)
            if len(gb) == 0:
                continue
            within = [
                np.median(d[np.ix_(g, g)][np.triu_indices(len(g), 1)]) if len(g) > 1 else np.nan
                for g in (ga, gb)
            ]
            spread = max(SPREAD_FLOOR, np.nanmax(within))
            ratio = float(np.median(d[np.ix_(ga, gb)])) / spread
            if best is None or ratio > best[0]:
                best = (ratio, tuple(int(i) for i in (ga if len(ga) < len(gb) else gb)))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_the_split_search_scores_each_split_once_with_the_same_result(seed):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(0, 1, (9, 2)), rng.normal(seed, 1, (3, 2))])
    d = np.round(np.linalg.norm(x[:, None] - x[None], axis=-1), 1)  # ties: repeated splits
    ratio, small = _every_split(d)
    check = check_one_class(d)
    assert check.ratio == ratio
    assert check.odd == (small if check.warn else ())


@pytest.mark.slow
def test_every_mpeg7_class_passes_the_rule(mpeg7_dir):
    """The limits are not met by any of the 60 MPEG-7 classes of 20 images (no warning)."""
    classes = sorted({p.stem.rsplit("-", 1)[0] for p in mpeg7_dir.glob("*.png")})
    assert len(classes) == 60
    ratios = {}
    for name in classes:
        check = check_one_class(profile_distances(_profiles(mpeg7_dir, name)))
        ratios[name] = check.ratio
        assert not check.warn, (name, check)
    assert max(ratios.values()) < RATIO_LIMIT
    # ... and the limit is not far above the worst class: it is a working threshold
    assert max(ratios.values()) > 0.7 * RATIO_LIMIT


def test_mixed_images_warn(mpeg7_dir):
    keys = _profiles(mpeg7_dir, "key")
    assert not check_one_class(profile_distances(keys)).warn
    for other in ("apple", "device6", "cup", "octopus"):
        foreign = radial_profiles([_load(mpeg7_dir, other)[2].spline])
        check = check_one_class(profile_distances(np.vstack([keys, foreign])))
        assert check.warn and check.odd == (len(keys),), (other, check)
        pair = check_one_class(profile_distances(np.vstack([keys[:1], foreign])))
        assert pair.warn, (other, pair)
    # half keys, half apples: two groups
    apples = _profiles(mpeg7_dir, "apple")
    check = check_one_class(profile_distances(np.vstack([keys[:10], apples[:10]])))
    assert check.warn and len(check.odd) >= 5
    assert set(check.odd) <= set(range(10)) or set(check.odd) <= set(range(10, 20))


def test_map_of_a_key_and_an_apple_warns(mpeg7_dir, capsys):
    key, apple = str(mpeg7_dir / "key-1.png"), str(mpeg7_dir / "apple-3.png")
    assert main(["map", key, apple, "--resolution", "24", "--json"]) == 0
    captured = capsys.readouterr()
    assert "planargrasp: warning: the images may not be one class" in captured.err
    assert "apple-3.png" in captured.err and "(limit 0.61 for two shapes of" in captured.err
    doc = json.loads(captured.out)
    assert any("may not be one class" in w for w in doc["warnings"])
    # docs/class-check.md shows this very line (with the folder left out)
    line = next(x for x in captured.err.splitlines() if "one class" in x)
    page = (Path(__file__).resolve().parents[1] / "docs" / "class-check.md").read_text()
    assert line.replace(f"{mpeg7_dir}/", "") in page.splitlines()
    # two keys: no such warning
    assert main(["map", key, str(mpeg7_dir / "key-2.png"), "--resolution", "24"]) == 0
    assert "one class" not in capsys.readouterr().err


def test_class_warning_names_the_odd_images(mpeg7_dir):
    shapes = _load(mpeg7_dir, "key")[:6] + [_load(mpeg7_dir, "device6")[0]]
    text = class_warning(shapes)
    assert text is not None and "device6-1.png differs from the others" in text
    assert class_warning(shapes[:6]) is None


@pytest.mark.parametrize("command", ["map", "best", "plan"])
def test_strict_class_refuses_and_writes_nothing(mpeg7_dir, tmp_path, command, capsys):
    key, apple = str(mpeg7_dir / "key-1.png"), str(mpeg7_dir / "apple-3.png")
    out = tmp_path / "out.nc"
    extra = ["--out", str(out)] if command != "best" else []
    assert main([command, key, apple, "--resolution", "24", "--strict-class", *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("planargrasp: error: images: expected images of one class")
    assert "Traceback" not in err and not out.exists()


FOUND_HELD_OUT = 0.1  # measured 0.18 (10 of 56) with the outline rule alone


def _splines(folder, name):
    return [s.spline for s in _load(folder, name)]


def _outline_d(d):
    return check_one_class(
        d,
        ratio_limit=OUTLINE_RATIO_LIMIT,
        pair_limit=OUTLINE_PAIR_LIMIT,
        spread_floor=OUTLINE_SPREAD_FLOOR,
    )


def _outline(splines):
    return _outline_d(class_dissimilarities(splines))


def test_outline_rule_sees_long_thin_intruders(mpeg7_dir):
    """Pairs the fixed radial-profile limit misses (a key with a fork or a bone) warn by the
    outline rule (and a key with a bone also by the pair limit of two such shapes)."""
    key = _splines(mpeg7_dir, "key")[:1]
    for other in ("fork", "Bone", "spring"):
        foreign = [_load(mpeg7_dir, other)[2]]
        assert _outline(key + [foreign[0].spline]).warn, other
        shapes = _load(mpeg7_dir, "key")[:1] + foreign
        text = class_warning(shapes)
        assert text is not None, other
        expected = "radial-profile" if other == "Bone" else "outline and descriptor"
        assert expected in text, (other, text)
    assert not _outline(_splines(mpeg7_dir, "key")[:2]).warn


def test_distance_ignores_flips_and_start_point_and_sees_shape():
    t = 2 * np.pi * np.arange(64) / 64
    r = 1 + 0.3 * np.cos(2 * t) + 0.2 * np.sin(3 * t)
    shape = np.stack([r * np.cos(t), r * np.sin(t)], -1)
    flipped = np.roll(shape * [-1.0, 1.0], 17, axis=0)[::-1]
    turned = -shape
    other = np.stack([1.6 * np.cos(t), 0.6 * np.sin(t)], -1)
    d = outline_distances(np.stack([shape, flipped, turned, other]))
    np.testing.assert_allclose(d[0, :3], 0.0, atol=1e-6)
    assert d[0, 3] > 0.1
    np.testing.assert_allclose(d, d.T)


def _classes(folder):
    return sorted({p.stem.rsplit("-", 1)[0] for p in folder.glob("*.png")})


@pytest.mark.slow
def test_every_mpeg7_class_passes_the_outline_rule(mpeg7_dir):
    """The limits are not met by any of the 60 MPEG-7 classes of 20 images (no warning)."""
    classes = _classes(mpeg7_dir)
    assert len(classes) == 60
    ratios = {}
    for name in classes:
        check = _outline(_splines(mpeg7_dir, name))
        ratios[name] = check.ratio
        assert not check.warn, (name, check)
    assert max(ratios.values()) < OUTLINE_RATIO_LIMIT
    # ... and the limit is not far above the worst class: it is a working threshold
    assert max(ratios.values()) > 0.7 * OUTLINE_RATIO_LIMIT


@pytest.mark.slow
def test_held_out_classes_pass_and_their_intruders_are_found(mpeg7_dir):
    """On 8 classes held out of the calibration (every third of the sorted list), none warns,
    and one image of another held-out class among 20 is found (warns and is named) mostly."""
    held = [c for i, c in enumerate(_classes(mpeg7_dir)) if i % 3 == 2][::2][:8]
    splines = [s for name in held for s in _splines(mpeg7_dir, name)]
    d = class_dissimilarities(splines)
    found = []
    for i in range(len(held)):
        own = np.arange(20 * i, 20 * i + 20)
        assert not _outline_d(d[np.ix_(own, own)]).warn, held[i]
        for j in range(len(held)):
            if j != i:
                sel = np.append(own, 20 * j + (i + j) % 20)
                check = _outline_d(d[np.ix_(sel, sel)])
                found.append(check.warn and check.odd == (20,))
    assert np.mean(found) >= FOUND_HELD_OUT, np.mean(found)
