"""Analytic outlines with exact answers: circle, ellipse, rounded rectangle.

Each comes as counter-clockwise points (a `~planargrasp.shape.contour.Contour`) with its exact
area and perimeter, and the ellipse also as an image, so that the image and spline pipeline can be
checked against known answers. Points are ``(N, 2)`` (x, y) in the shape frame of
:mod:`planargrasp.shape.contour`.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from planargrasp.errors import InputError
from planargrasp.shape.contour import Contour, points_from_image_coords
from planargrasp.shape.outlines import MIN_POINTS, _positive

__all__ = [
    "circle_points",
    "ellipse_area",
    "ellipse_perimeter",
    "ellipse_points",
    "render_ellipse",
    "rounded_rectangle_area",
    "rounded_rectangle_perimeter",
    "rounded_rectangle_points",
]


def circle_points(
    radius: float = 1.0, *, center: tuple[float, float] = (0.0, 0.0), n: int = 512
) -> Contour:
    """Circle as ``n`` equally spaced counter-clockwise points, starting at angle 0.

    Parameters
    ----------
    radius : float
        Radius, finite and > 0.
    center : (2,) tuple
        Center (x, y).
    n : int
        Number of points, >= 3.

    Returns
    -------
    Contour
        ``n`` counter-clockwise points.
    """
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

    Parameters
    ----------
    a, b : float
        Semi-axes, finite and > 0.
    angle : float
        Direction of the ``a`` axis, radians from +x.
    center : (2,) tuple
        Center (x, y).
    n : int
        Number of points, >= 3.

    Returns
    -------
    Contour
        ``n`` counter-clockwise points.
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

    Parameters
    ----------
    width, height : float
        Side lengths (along x and y before rotation), finite and > 0.
    radius : float
        Corner radius.
    angle : float
        Rotation, radians counter-clockwise.
    center : (2,) tuple
        Center (x, y).
    n : int
        Number of points, >= 3.

    Returns
    -------
    Contour
        ``n`` counter-clockwise points.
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
    """Exact area ``pi a b`` of an ellipse.

    Parameters
    ----------
    a, b : float
        Semi-axes.

    Returns
    -------
    float
    """
    return float(np.pi * a * b)


def ellipse_perimeter(a: float, b: float) -> float:
    """Exact perimeter of an ellipse, ``4 a E(1 - b^2 / a^2)`` for ``a >= b``.

    Parameters
    ----------
    a, b : float
        Semi-axes.

    Returns
    -------
    float
    """
    a, b = max(a, b), min(a, b)
    return float(4 * a * special.ellipe(1 - (b / a) ** 2))


def rounded_rectangle_area(width: float, height: float, radius: float) -> float:
    """Exact area of a rounded rectangle.

    Parameters
    ----------
    width, height, radius : float
        As in :func:`rounded_rectangle_points`.

    Returns
    -------
    float
    """
    return float(width * height - (4 - np.pi) * radius**2)


def rounded_rectangle_perimeter(width: float, height: float, radius: float) -> float:
    """Exact perimeter of a rounded rectangle.

    Parameters
    ----------
    width, height, radius : float
        As in :func:`rounded_rectangle_points`.

    Returns
    -------
    float
    """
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


def _count(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < MIN_POINTS:
        raise InputError(f"expected an integer >= {MIN_POINTS}, got {n!r}", source="n")
    return int(n)
