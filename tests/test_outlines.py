import contextlib

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape import outlines
from planargrasp.shape.analytic import (
    circle_points,
    ellipse_area,
    ellipse_perimeter,
    ellipse_points,
    render_ellipse,
    rounded_rectangle_area,
    rounded_rectangle_perimeter,
    rounded_rectangle_points,
)
from planargrasp.shape.contour import Contour
from planargrasp.shape.outlines import contour_from_points, read_points

TRIANGLE = np.array([[0.0, 0.0], [2.5, 0.0], [1.0, 3.0]])


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("a.csv", "0,0\n2.5,0\n1,3\n"),
        ("b.csv", "x,y\n0, 0\n 2.5 ,0.0\n\n1,3e0  # apex\n"),
        ("c.csv", "# a triangle\n\nx, y\n0,0\n2.5,0\n1,3"),
        ("d.json", "[[0, 0], [2.5, 0], [1, 3.0]]"),
        ("e.json", '{"points": [[0, 0], [2.5, 0], [1, 3]], "units": "mm"}'),
        ("f.JSON", "[[0, 0], [2.5, 0], [1, 3]]"),
    ],
)
def test_read_points_text(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    p = read_points(tmp_path / name)
    assert p.dtype == float
    np.testing.assert_array_equal(p, TRIANGLE)


@pytest.mark.parametrize("dtype", [float, np.float32, np.int64])
def test_read_points_npy(tmp_path, dtype):
    np.save(tmp_path / "t.npy", (TRIANGLE * 2).astype(dtype))
    np.testing.assert_array_equal(read_points(str(tmp_path / "t.npy")), TRIANGLE * 2)


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        (
            "s.txt",
            "0,0",
            r"s\.txt: unknown extension '\.txt'; expected one of \.csv, \.json, \.npy",
        ),
        ("n", "0,0", r"unknown extension ''; expected one of"),
        ("w.csv", "0,0,1\n1,0,1\n", r"w\.csv: line 1: expected 2 columns x,y, got 3"),
        ("h.csv", "x,y\n0,0\n1,zero\n", r"line 3: expected numbers x,y, got '1,zero'"),
        (
            "q.csv",
            "0,0\n1,0\nnan,1\n",
            r"q\.csv: row 2 \(line 3\): expected finite x, y, got \[nan",
        ),
        (
            "i.csv",
            "x,y\n0,0\n1,inf\n2,2\n",
            r"row 1 \(line 3\): expected finite x, y, got \[1.0, inf\]",
        ),
        ("f.csv", "0,0\n1,0\n", r"f\.csv: expected at least 3 points, got 2"),
        ("e.csv", "x,y\n", r"expected at least 3 points, got 0"),
        ("j.json", "[[0, 0], [1, 0], [1, 1]", r"j\.json: invalid JSON at line 1"),
        (
            "k.json",
            '{"pts": [[0, 0]]}',
            r'expected a list of \[x, y\] or an object with "points", got',
        ),
        ("l.json", "[[0, 0], [1, 0], [1]]", r"shape \(N, 2\), got rows of different lengths"),
        ("m.json", '[["a", 0], [1, 0], [1, 1]]', r"got shape \(3, 2\) dtype <U"),
        ("o.json", "[[0, 0], [1, 0], [1, NaN]]", r"row 2: expected finite x, y, got \[1.0, nan\]"),
    ],
)
def test_read_points_errors(tmp_path, name, content, match):
    (tmp_path / name).write_text(content)
    with pytest.raises(InputError, match=match):
        read_points(tmp_path / name)


def test_read_points_bad_files(tmp_path):
    with pytest.raises(InputError, match=r"gone\.csv: file not found"):
        read_points(tmp_path / "gone.csv")
    np.save(tmp_path / "b.npy", np.zeros((4, 3)))
    with pytest.raises(InputError, match=r"b\.npy: expected numeric points .* got shape \(4, 3\)"):
        read_points(tmp_path / "b.npy")
    np.save(tmp_path / "o.npy", np.array([None, 1, 2], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match=r"o\.npy: cannot read \.npy file"):
        read_points(tmp_path / "o.npy")
    (tmp_path / "x.npy").write_bytes(b"not an npy file")
    with pytest.raises(InputError, match=r"x\.npy: cannot read \.npy file"):
        read_points(tmp_path / "x.npy")
    (tmp_path / "u.csv").write_bytes(b"\xff\xfe\x00\x81binary")
    with pytest.raises(InputError, match=r"u\.csv: cannot read \.csv file"):
        read_points(tmp_path / "u.csv")
    np.save(tmp_path / "nan.npy", np.array([[0, 0], [1, 0], [1, np.nan]]))
    with pytest.raises(InputError, match=r"row 2: expected finite"):
        read_points(tmp_path / "nan.npy")


def test_contour_from_points_square_is_densified():
    c = contour_from_points([[0, 0], [1, 0], [1, 1], [0, 1]], source="sq")
    assert isinstance(c, Contour) and c.source == "sq"
    assert c.n_points == 400 and c.length == pytest.approx(4) and c.area == pytest.approx(1)
    steps = np.diff(np.r_[c.arclength, c.length])
    assert steps.max() <= 4 / 400 + 1e-12
    for corner in [[0, 0], [1, 0], [1, 1], [0, 1]]:
        assert np.linalg.norm(c.points - corner, axis=1).min() < 1e-12
    np.testing.assert_array_equal(c.points[0], [0, 0])


def test_contour_from_points_densify_options():
    square = [[0, 0], [3, 0], [3, 3], [0, 3]]
    np.testing.assert_array_equal(contour_from_points(square, densify=np.inf).points, square)
    c = contour_from_points(square, densify=0.7)
    assert c.n_points == 4 * 5 and np.diff(c.arclength).max() <= 0.7
    dense = circle_points(1.0, n=1000)
    np.testing.assert_array_equal(contour_from_points(dense.points).points, dense.points)


@pytest.mark.parametrize("densify", [0, -1.0, float("nan"), "1", True])
def test_contour_from_points_bad_densify(densify):
    with pytest.raises(InputError, match="densify: expected a positive number, got"):
        contour_from_points(TRIANGLE, densify=densify)


def test_contour_from_points_orients_ccw_keeping_first_point():
    cw = [[0, 0], [0, 2], [1, 2], [1, 0]]
    c = contour_from_points(cw, densify=np.inf)
    np.testing.assert_array_equal(c.points, [[0, 0], [1, 0], [1, 2], [0, 2]])
    assert c.area == 2


def test_contour_from_points_closing_and_repeated_points():
    closed = [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]
    assert contour_from_points(closed, densify=np.inf).n_points == 4  # no warning
    with pytest.warns(ShapeWarning, match=r"p\.csv: removed 2 repeated point\(s\)"):
        c = contour_from_points([[0, 0], [1, 0], [1, 0], [1, 1], [1, 1], [0, 1]], source="p.csv")
    assert c.area == pytest.approx(1)


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (
            [[0, 0], [1, 1], [1, 0], [0, 1]],  # a bow tie
            r"points: polygon is self-intersecting: edge \[0.0, 0.0\]-\[1.0, 1.0\] meets edge"
            r" \[1.0, 0.0\]-\[0.0, 1.0\]; expected a simple polygon",
        ),
        ([[0, 0], [4, 0], [4, 4], [2, 0.0], [0, 4]], "self-intersecting"),  # vertex on an edge
        ([[0, 0], [4, 0], [2, 0], [2, 3]], "self-intersecting"),  # turns back on itself
        (
            [[0, 0], [4, 0], [4, 1], [6, 1], [6, 2], [0, 2], [0, 1], [5, 1], [5, 0.5], [0, 0.5]],
            "self-intersecting",
        ),
        (
            [[0, 0], [1, 1], [2, 2], [3, 3]],
            "expected a polygon with non-zero area, got collinear points",
        ),
        ([[0, 0], [1, 0], [1, 0], [0, 0]], "expected at least 3 distinct points, got 2"),
        ([[0, 0], [1, 0]], "expected at least 3 points, got 2"),
        ([[0, 0], [1, 0], [np.nan, 1]], r"row 2: expected finite x, y, got \[nan, 1.0\]"),
        (np.zeros((3, 3)), r"expected numeric points of shape \(N, 2\), got shape \(3, 3\)"),
    ],
)
def test_contour_from_points_rejects(points, match):
    with pytest.raises(InputError, match=match):
        with pytest.warns(ShapeWarning) if "distinct" in match else contextlib.nullcontext():
            contour_from_points(points)


def _reference_is_simple(p):
    """Brute force, exact in integers: edges share no point, neighbours only their vertex."""
    n = len(p)
    edges = [(tuple(p[i]), tuple(p[(i + 1) % n])) for i in range(n)]

    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return (v > 0) - (v < 0)

    def on(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(
            a[1], b[1]
        )

    for i in range(n):
        for j in range(i + 1, n):
            (a, b), (c, d) = edges[i], edges[j]
            if j == i + 1 or (i == 0 and j == n - 1):
                (u, v), w = ((a, b), d) if j == i + 1 else ((c, d), b)  # u-v then v-w
                du, dw = (v[0] - u[0], v[1] - u[1]), (w[0] - v[0], w[1] - v[1])
                if du[0] * dw[1] - du[1] * dw[0] == 0 and du[0] * dw[0] + du[1] * dw[1] < 0:
                    return False
                continue
            o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
            if o1 * o2 < 0 and o3 * o4 < 0:
                return False
            touching = [(o1, a, b, c), (o2, a, b, d), (o3, c, d, a), (o4, c, d, b)]
            if any(o == 0 and on(s, t, q) for o, s, t, q in touching):
                return False
    return True


@pytest.mark.parametrize("chunk", [1, 5, 1 << 20])
def test_self_intersection_matches_brute_force(monkeypatch, chunk):
    monkeypatch.setattr(outlines, "_PAIRS_PER_CHUNK", chunk)
    rng = np.random.default_rng(7)
    verdicts = []
    for _ in range(400):
        n = int(rng.integers(3, 12))
        p = rng.integers(0, 5, size=(n, 2))  # a small grid: many touching and collinear cases
        if (p == np.roll(p, 1, axis=0)).all(axis=1).any() or np.linalg.matrix_rank(p - p[0]) < 2:
            continue
        simple = _reference_is_simple(p.tolist())
        try:
            contour_from_points(p)
            verdicts.append(True)
        except InputError as exc:
            assert "self-intersecting" in str(exc)
            verdicts.append(False)
        assert verdicts[-1] == simple, p.tolist()
    assert 20 < sum(verdicts) < len(verdicts) - 20  # both kinds were tried


@st.composite
def star_polygons(draw):
    """Star-shaped about the origin: angular gaps between 2 pi / (1.9 n) and just under pi."""
    n = draw(st.integers(3, 40))
    gaps = np.array(draw(st.lists(st.floats(1, 1.9), min_size=n, max_size=n)))
    angles = draw(st.floats(0, 2 * np.pi)) + 2 * np.pi * np.cumsum(gaps) / gaps.sum()
    radii = np.array(draw(st.lists(st.floats(0.5, 5), min_size=n, max_size=n)))
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=-1)


@given(star_polygons(), st.floats(-np.pi, np.pi), st.tuples(st.floats(-50, 50), st.floats(-50, 50)))
@example(np.array([[1.0, 0], [0, 1], [-1, 0], [0, -1]]), 0.5, (3.0, -2.0))
def test_star_polygons_rigid_motion_invariance(p, theta, shift):
    base = contour_from_points(p, densify=np.inf)
    c, s = np.cos(theta), np.sin(theta)
    rotation = np.array([[c, s], [-s, c]])
    other = contour_from_points((p @ rotation + shift)[::-1], densify=np.inf)  # and reversed
    assert base.area > 0 and other.area == pytest.approx(base.area, rel=1e-9)
    assert other.length == pytest.approx(base.length, rel=1e-9)
    np.testing.assert_allclose(other.centroid, base.centroid @ rotation + shift, atol=1e-8)
    dense = contour_from_points(p)
    assert dense.area == pytest.approx(base.area, rel=1e-9) and dense.length == pytest.approx(
        base.length
    )


def test_circle_and_ellipse_points_literal():
    n = 512
    c = circle_points(2.0, center=(1.0, -1.0), n=n)
    np.testing.assert_allclose(np.linalg.norm(c.points - [1, -1], axis=1), 2.0)
    assert c.area == pytest.approx(0.5 * n * 4 * np.sin(2 * np.pi / n))
    assert c.length == pytest.approx(n * 4 * np.sin(np.pi / n))
    np.testing.assert_allclose(c.points[0], [3.0, -1.0])
    e = ellipse_points(3.0, 1.0, angle=np.pi / 2, center=(5, 5), n=n)
    assert e.area == pytest.approx(0.5 * n * 3 * np.sin(2 * np.pi / n))  # affine regular polygon
    np.testing.assert_allclose(e.points[0], [5.0, 8.0], atol=1e-12)
    np.testing.assert_allclose(e.centroid, [5, 5], atol=1e-12)
    assert ellipse_points(3.0, 1.0, n=20000).length == pytest.approx(
        ellipse_perimeter(3, 1), rel=1e-8
    )


def test_analytic_values():
    assert ellipse_area(2, 3) == pytest.approx(6 * np.pi)
    assert ellipse_perimeter(2, 2) == pytest.approx(4 * np.pi)
    assert ellipse_perimeter(2, 1) == pytest.approx(9.688448220547675)
    assert ellipse_perimeter(1, 2) == ellipse_perimeter(2, 1)
    assert rounded_rectangle_area(4, 2, 0) == 8 and rounded_rectangle_area(
        2, 2, 1
    ) == pytest.approx(np.pi)
    assert rounded_rectangle_perimeter(4, 2, 0) == 12
    assert rounded_rectangle_perimeter(2, 2, 1) == pytest.approx(2 * np.pi)


@pytest.mark.parametrize(("w", "h", "r"), [(4, 2, 0.5), (2, 5, 1.0), (3, 3, 1.5), (6, 1, 0.0)])
def test_rounded_rectangle_points(w, h, r):
    c = rounded_rectangle_points(w, h, r, angle=0.3, center=(2, -1), n=4096)
    assert c.area == pytest.approx(rounded_rectangle_area(w, h, r), rel=2e-5 if r else 2e-3)
    assert c.length == pytest.approx(rounded_rectangle_perimeter(w, h, r), rel=2e-5 if r else 2e-3)
    np.testing.assert_allclose(c.centroid, [2, -1], atol=1e-3)
    steps = np.diff(np.r_[c.arclength, c.length])
    assert steps.max() <= rounded_rectangle_perimeter(w, h, r) / 4096 * (1 + 1e-9)
    local = (c.points - [2, -1]) @ np.array(
        [[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]]
    )
    assert np.abs(local[:, 0]).max() <= w / 2 + 1e-9 and np.abs(local[:, 1]).max() <= h / 2 + 1e-9


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: circle_points(0), "radius: expected a finite positive number, got 0"),
        (lambda: ellipse_points(1, -2), "b: expected a finite positive number, got -2"),
        (lambda: ellipse_points(1, 2, n=2), "n: expected an integer >= 3, got 2"),
        (lambda: ellipse_points(1, 2, n=3.0), "n: expected an integer >= 3, got 3.0"),
        (
            lambda: rounded_rectangle_points(2, 1, 0.6),
            r"radius: expected 0 <= radius <= 0.5, got 0.6",
        ),
        (lambda: rounded_rectangle_points(2, np.inf, 0.6), "height: expected a finite positive"),
        (
            lambda: render_ellipse(2, 1, image_size=(0, 5)),
            r"image_size: expected positive integers \(H, W\)",
        ),
        (lambda: render_ellipse(2, 1, image_size=5.5), "image_size: expected positive integers"),
    ],
)
def test_analytic_shape_errors(call, match):
    with pytest.raises(InputError, match=match):
        call()


def test_render_ellipse():
    m = render_ellipse(10, 3, image_size=(30, 40))
    assert m.shape == (30, 40) and m.dtype == bool
    assert abs(m.sum() - ellipse_area(10, 3)) < 0.1 * ellipse_area(10, 3)
    rows, cols = np.nonzero(m)
    assert np.ptp(cols) == 19 and np.ptp(rows) == 5  # x in 19.5 -+ 10: columns 10..29
    np.testing.assert_allclose([rows.mean(), cols.mean()], [14.5, 19.5])
    turned = render_ellipse(10, 3, angle=np.pi / 2, image_size=31)
    np.testing.assert_array_equal(turned, render_ellipse(3, 10, image_size=31))
    # the centre is (x, y) with y up: row = H - 1 - y
    m = render_ellipse(2, 2, image_size=20, center=(4.0, 3.0))
    np.testing.assert_allclose(np.argwhere(m).mean(axis=0), [16.0, 4.0])
    assert m[16, 6] and not m[16, 7] and m[14, 4] and not m[13, 4]
