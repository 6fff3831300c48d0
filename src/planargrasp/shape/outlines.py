"""Outlines that do not come from images: point files and polygons.

Points are ``(N, 2)`` (x, y) in the shape frame of :mod:`planargrasp.shape.contour`. Analytic
shapes with known answers are in :mod:`planargrasp.shape.analytic`.
"""

from __future__ import annotations

import json
import os
import warnings

import numpy as np

from planargrasp.errors import InputError, ShapeWarning
from planargrasp.shape.contour import Contour

__all__ = ["MIN_POINTS", "POINT_EXTENSIONS", "contour_from_points", "read_points"]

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


def _positive(value: float, name: str, *, inf: bool = False) -> float:
    ok = isinstance(value, int | float | np.number) and not isinstance(value, bool)
    if not ok or not value > 0 or not (np.isfinite(value) or inf):
        raise InputError(
            f"expected a {'' if inf else 'finite '}positive number, got {value!r}", source=name
        )
    return float(value)
