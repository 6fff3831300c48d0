"""Outlines that do not come from images: point files, polygons and analytic shapes.

Points are ``(N, 2)`` (x, y) in the shape frame of :mod:`planargrasp.shape.contour`. The analytic
shapes (circle, ellipse, rounded rectangle) come with their exact area and perimeter and an
image renderer, so that the image pipeline can be checked against known answers.
"""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
from scipy import special

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.contour import Contour, points_from_image_coords

__all__ = [
    "POINT_EXTENSIONS",
    "circle_points",
    "contour_from_points",
    "ellipse_area",
    "ellipse_perimeter",
    "ellipse_points",
    "read_points",
    "render_ellipse",
    "rounded_rectangle_area",
    "rounded_rectangle_perimeter",
    "rounded_rectangle_points",
]

POINT_EXTENSIONS = (".csv", ".json", ".npy")
"""File name extensions :func:`read_points` reads."""
MIN_POINTS = 3
"""Fewest points of a polygon."""
DEFAULT_SEGMENTS = 400
"""Default densification: edges split into pieces no longer than ``length / DEFAULT_SEGMENTS``."""
_PAIRS_PER_CHUNK = 1 << 20


def read_points(path: str | os.PathLike[str]) -> np.ndarray:
    """Read polygon vertices from a CSV, NPY or JSON file.

    Parameters
    ----------
    path
        ``.csv``: two comma-separated columns x, y per line, an optional header line, ``#``
        comments. ``.npy``: an ``(N, 2)`` numeric array. ``.json``: ``[[x, y], ...]`` or
        ``{"points": [[x, y], ...]}``.

    Returns
    -------
    points : (N, 2) float ndarray
        Finite, N >= ``MIN_POINTS`` (3).
    """
    source = os.fspath(path)
    ext = os.path.splitext(source)[1].lower()
    if ext not in POINT_EXTENSIONS:
        raise InputError(
            f"unknown extension {ext!r}; expected one of {', '.join(POINT_EXTENSIONS)}",
            source=source,
        )
    if not os.path.isfile(source):
        raise InputError("file not found (expected a point file)", source=source)
    try:
        if ext == ".npy":
            data = np.load(source, allow_pickle=False)
            if not isinstance(data, np.ndarray):
                raise ValueError(f"expected one array, got {type(data).__name__}")
            return _check_points(data, source)
        with open(source, encoding="utf-8") as f:
            text = f.read()
        if ext == ".csv":
            return _points_from_csv(text, source)
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON at line {exc.lineno}: {exc.msg}", source=source) from None
    except (OSError, ValueError, EOFError) as exc:  # includes UnicodeDecodeError
        raise InputError(f"cannot read {ext} file: {exc}", source=source) from None
    if isinstance(data, dict):
        if "points" not in data:
            raise InputError(
                f'expected a list of [x, y] or an object with "points", got keys {sorted(data)}',
                source=source,
            )
        data = data["points"]
    return _check_points(data, source)


def _points_from_csv(text: str, source: str) -> np.ndarray:
    rows: list[list[float]] = []
    line_numbers: list[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        fields = [f.strip() for f in line.split("#", 1)[0].split(",")]
        if fields == [""]:
            continue
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if not rows and not line_numbers:
                line_numbers.append(0)  # the header line, allowed once before the data
                continue
            raise InputError(
                f"line {number}: expected numbers x,y, got {line!r}", source=source
            ) from None
        if len(values) != 2:
            raise InputError(
                f"line {number}: expected 2 columns x,y, got {len(values)}: {line!r}", source=source
            )
        rows.append(values)
        line_numbers.append(number)
    return _check_points(np.array(rows).reshape(-1, 2), source, [n for n in line_numbers if n])


def _check_points(data: object, source: str, lines: list[int] | None = None) -> np.ndarray:
    """Validate ``(N, 2)`` finite numeric points, N >= MIN_POINTS; rows named by file line."""
    try:
        a = np.asarray(data)
    except ValueError:  # ragged nested lists
        raise InputError(
            "expected numeric points of shape (N, 2), got rows of different lengths", source=source
        ) from None
    if a.size == 0:
        a = a.reshape(0, 2)
    if a.dtype.kind not in "iuf" or a.ndim != 2 or a.shape[1] != 2:
        raise InputError(
            f"expected numeric points of shape (N, 2), got shape {a.shape} dtype {a.dtype}",
            source=source,
        )
    a = a.astype(float)
    bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
    if bad.size:
        i = int(bad[0])
        where = f"row {i}" + (f" (line {lines[i]})" if lines else "")
        raise InputError(f"{where}: expected finite x, y, got {a[i].tolist()}", source=source)
    if len(a) < MIN_POINTS:
        raise InputError(f"expected at least {MIN_POINTS} points, got {len(a)}", source=source)
    return a


def contour_from_points(
    points: np.ndarray, *, source: str | None = None, densify: float | None = None
) -> Contour:
    """Closed-polygon contour from vertices, validated, oriented counter-clockwise, densified.

    Parameters
    ----------
    points : (N, 2) array_like of float
        Vertices in order around the outline, either orientation; a repeated closing vertex is
        dropped. The polygon must be simple: at least 3 distinct points, non-zero area, no
        crossing or touching edges (checked exactly; sort-and-sweep on x, typically
        O(N sqrt N), O(N^2) at worst).
    source
        Name for messages and the result.
    densify
        Longest edge after splitting edges at equal steps (vertices are kept). Default: the
        perimeter / ``DEFAULT_SEGMENTS`` (400), so a 4-corner square becomes ~400 points for a
        spline fit. ``np.inf`` keeps the vertices only.

    Returns
    -------
    Contour
        Starting at the first given vertex.

    Warns
    -----
    ShapeWarning
        When repeated consecutive vertices were removed.
    """
    name = source or "points"
    p = _check_points(points, name)
    if np.array_equal(p[0], p[-1]):
        p = p[:-1]
    repeated = (p == np.roll(p, 1, axis=0)).all(axis=1)
    if repeated.any() and len(p) > 1:
        warnings.warn(
            f"{name}: removed {repeated.sum()} repeated point(s)", ShapeWarning, stacklevel=2
        )
        p = p[~repeated]
    if len(p) < MIN_POINTS:
        raise InputError(
            f"expected at least {MIN_POINTS} distinct points, got {len(p)}", source=name
        )
    centered = p - p.mean(axis=0)
    singular = np.linalg.svd(centered, compute_uv=False)
    if singular[1] <= 1e-12 * singular[0]:
        raise InputError("expected a polygon with non-zero area, got collinear points", source=name)
    _check_simple(p, name)
    area = 0.5 * float(
        np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(np.roll(p[:, 0], -1), p[:, 1])
    )
    if area < 0:
        p = np.roll(p[::-1], 1, axis=0)
    edges = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    step = (
        edges.sum() / DEFAULT_SEGMENTS
        if densify is None
        else _positive(densify, "densify", inf=True)
    )
    k = (
        np.maximum(1, np.ceil(edges / step - 1e-9)).astype(int)
        if np.isfinite(step)
        else np.ones(len(p), int)
    )
    i = np.repeat(np.arange(len(p)), k)
    t = (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)) / np.repeat(k, k)
    p = p[i] + t[:, None] * (np.roll(p, -1, axis=0) - p)[i]
    return Contour(p, source=source)


def _check_simple(p: np.ndarray, name: str) -> None:
    """Raise if two edges of the closed polygon cross, touch or overlap."""
    n = len(p)
    a, b = p, np.roll(p, -1, axis=0)
    d = b - a
    # adjacent edges: only a reversal (turning back on itself) makes them overlap
    dn = np.roll(d, -1, axis=0)
    back = (d[:, 0] * dn[:, 1] - d[:, 1] * dn[:, 0] == 0) & ((d * dn).sum(axis=1) < 0)
    if back.any():
        i = int(np.flatnonzero(back)[0])
        _raise_crossing(p, i, (i + 1) % n, name)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    order = np.argsort(lo[:, 0], kind="stable")
    end = np.searchsorted(lo[order, 0], hi[order, 0], side="right")
    counts = end - np.arange(n) - 1
    cum = np.cumsum(counts)
    k0 = 0
    while k0 < n:
        k1 = max(k0 + 1, int(np.searchsorted(cum, cum[k0] - counts[k0] + _PAIRS_PER_CHUNK)))
        c = counts[k0:k1]
        rank = np.repeat(np.arange(k0, k1), c)
        rank2 = rank + 1 + np.arange(c.sum()) - np.repeat(np.cumsum(c) - c, c)
        i, j = order[rank], order[rank2]
        gap = (j - i) % n
        keep = (gap != 1) & (gap != n - 1) & (lo[i, 1] <= hi[j, 1]) & (lo[j, 1] <= hi[i, 1])
        i, j = i[keep], j[keep]
        hit = _segments_meet(a[i], b[i], a[j], b[j])
        if hit.any():
            first = int(np.argmin(np.where(hit, np.minimum(i, j), n)))
            _raise_crossing(p, int(min(i[first], j[first])), int(max(i[first], j[first])), name)
        k0 = k1


def _segments_meet(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Whether closed segments a-b and c-d (each ``(..., 2)``) share a point."""

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.sign(
            (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])
        )

    def within(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return ((np.minimum(p, q) <= r) & (r <= np.maximum(p, q))).all(axis=1)

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    touch = (
        ((o1 == 0) & within(a, b, c))
        | ((o2 == 0) & within(a, b, d))
        | ((o3 == 0) & within(c, d, a))
        | ((o4 == 0) & within(c, d, b))
    )
    return proper | touch


def _raise_crossing(p: np.ndarray, i: int, j: int, name: str) -> None:
    n = len(p)
    raise InputError(
        f"polygon is self-intersecting: edge {p[i].tolist()}-{p[(i + 1) % n].tolist()} meets edge"
        f" {p[j].tolist()}-{p[(j + 1) % n].tolist()}; expected a simple polygon, vertices in"
        " order around the outline",
        source=name,
    )


def circle_points(
    radius: float = 1.0, *, center: tuple[float, float] = (0.0, 0.0), n: int = 512
) -> Contour:
    """Circle as ``n`` equally spaced counter-clockwise points, starting at angle 0."""
    radius = _positive(radius, "radius")
    return ellipse_points(radius, radius, center=center, n=n)


def ellipse_points(
    a: float,
    b: float,
    *,
    angle: float = 0.0,
    center: tuple[float, float] = (0.0, 0.0),
    n: int = 512,
) -> Contour:
    """Ellipse with semi-axes ``a`` (along ``angle``, radians from x) and ``b``: ``n`` points.

    Points are at equal steps of the parameter t: ``(a cos t, b sin t)``, rotated and shifted.
    """
    a, b = _positive(a, "a"), _positive(b, "b")
    t = 2 * np.pi * np.arange(_count(n)) / n
    return Contour(_place(np.stack([a * np.cos(t), b * np.sin(t)], axis=-1), angle, center))


def rounded_rectangle_points(
    width: float,
    height: float,
    radius: float,
    *,
    angle: float = 0.0,
    center: tuple[float, float] = (0.0, 0.0),
    n: int = 512,
) -> Contour:
    """Rectangle with corners rounded by ``radius``: ``n`` points at equal arc-length steps.

    Starts at the bottom of the right side (before rotation by ``angle``); ``radius`` in
    ``[0, min(width, height) / 2]``.
    """
    w, h = _positive(width, "width"), _positive(height, "height")
    r = float(radius)
    if not 0 <= r <= min(w, h) / 2:
        raise InputError(
            f"expected 0 <= radius <= {min(w, h) / 2:g}, got {radius!r}", source="radius"
        )
    dist = np.array([w, h, w, h]) / 2  # side's distance from the centre, in the quadrant's frame
    half = np.array([h, w, h, w]) / 2 - r  # half of the straight part
    piece = 2 * half + np.pi * r / 2
    s = np.arange(_count(n)) * piece.sum() / n
    q = np.minimum(np.searchsorted(np.cumsum(piece), s, side="right"), 3)
    u = s - (np.cumsum(piece) - piece)[q] - 2 * half[q]  # < 0 on the side, >= 0 on the arc
    phi = np.clip(u, 0, None) / (r if r > 0 else 1.0)
    local = np.where(
        (u < 0)[:, None],
        np.stack([dist[q], half[q] + u], axis=-1),
        np.stack([dist[q] - r + r * np.cos(phi), half[q] + r * np.sin(phi)], axis=-1),
    )
    c, s_ = np.cos(q * np.pi / 2), np.sin(q * np.pi / 2)
    turned = np.stack(
        [c * local[:, 0] - s_ * local[:, 1], s_ * local[:, 0] + c * local[:, 1]], axis=-1
    )
    return Contour(_place(turned, angle, center))


def ellipse_area(a: float, b: float) -> float:
    """Exact area ``pi a b`` of an ellipse."""
    return float(np.pi * a * b)


def ellipse_perimeter(a: float, b: float) -> float:
    """Exact perimeter of an ellipse, ``4 a E(1 - b^2 / a^2)`` for ``a >= b``."""
    a, b = max(a, b), min(a, b)
    return float(4 * a * special.ellipe(1 - (b / a) ** 2))


def rounded_rectangle_area(width: float, height: float, radius: float) -> float:
    """Exact area of a rounded rectangle."""
    return float(width * height - (4 - np.pi) * radius**2)


def rounded_rectangle_perimeter(width: float, height: float, radius: float) -> float:
    """Exact perimeter of a rounded rectangle."""
    return float(2 * (width + height) - (8 - 2 * np.pi) * radius)


def render_ellipse(
    a: float,
    b: float,
    *,
    angle: float = 0.0,
    image_size: int | tuple[int, int],
    center: tuple[float, float] | None = None,
) -> np.ndarray:
    """Binary image of an ellipse: pixels whose centre lies inside (no anti-aliasing).

    Parameters
    ----------
    a, b, angle
        As in :func:`ellipse_points`, in pixels.
    image_size
        (H, W), or one int for a square image.
    center
        (x, y) in the shape frame of :mod:`planargrasp.shape.contour`; default the image centre
        ``((W - 1) / 2, (H - 1) / 2)``.

    Returns
    -------
    mask : (H, W) bool ndarray
    """
    a, b = _positive(a, "a"), _positive(b, "b")
    size = np.broadcast_to(np.asarray(image_size), (2,))
    if size.dtype.kind not in "iu" or (size < 1).any():
        raise InputError(
            f"expected positive integers (H, W), got {image_size!r}", source="image_size"
        )
    height, width = int(size[0]), int(size[1])
    if center is None:
        center = ((width - 1) / 2, (height - 1) / 2)
    rc = np.stack(np.meshgrid(np.arange(height), np.arange(width), indexing="ij"), axis=-1)
    xy = points_from_image_coords(rc, image_shape=(height, width)) - np.asarray(center, float)
    c, s = np.cos(angle), np.sin(angle)
    u, v = c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1]
    return (u / a) ** 2 + (v / b) ** 2 <= 1


def _place(p: np.ndarray, angle: float, center: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return p @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=float)


def _positive(value: float, name: str, *, inf: bool = False) -> float:
    ok = isinstance(value, int | float | np.number) and not isinstance(value, bool)
    if not ok or not value > 0 or not (np.isfinite(value) or inf):
        raise InputError(
            f"expected a {'' if inf else 'finite '}positive number, got {value!r}", source=name
        )
    return float(value)


def _count(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < MIN_POINTS:
        raise InputError(f"expected an integer >= {MIN_POINTS}, got {n!r}", source="n")
    return int(n)
