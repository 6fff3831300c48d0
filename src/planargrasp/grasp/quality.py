"""Ferrari-Canny quality ``epsilon`` of two frictional point contacts in the plane.

Wrenches are ``w = (f_x, f_y, tau / rho)`` with ``tau = (p - origin) x f`` (z-component of the
2-D cross product) and ``rho`` the torque scale, a length. The primitive forces of contact ``i``
are the two friction-cone edges with unit normal component, ``f = n_i +- mu t_i`` (length
``sqrt(1 + mu**2)``), giving primitive wrenches ``w_i+, w_i-``. The grasp wrench space is

* ``"l1"`` (sum of the normal forces <= 1): ``W1 = conv{w_1+, w_1-, w_2+, w_2-}``, a
  tetrahedron in the 3-D wrench space;
* ``"linf"`` (each normal force <= 1): ``Winf = conv{0, w_1+, w_1-} + conv{0, w_2+, w_2-}``
  (Minkowski sum), the hull of the 9 sums of ``{0, w_1+-}`` and ``{0, w_2+-}``. The zero force
  must be included: the hull of the four sums ``w_1a + w_2b`` alone is a parallelogram (flat
  in 3-D), which contains no ball.

``epsilon`` is the radius of the largest ball about the origin inside ``W``: the distance from
the origin to the boundary, 0 when the origin is not strictly inside. It is computed in closed
form as ``max(0, min_u h_W(u))`` over the unit normals ``u`` of every possible facet (the
support function ``h_W`` attains the distance at a facet normal and is no smaller elsewhere):
for ``W1`` the 4 facet planes of the tetrahedron (8 oriented normals), for ``Winf`` the planes
of the two triangles and the 9 cross products of their edges (22 oriented normals).

Force closure. ``epsilon > 0`` iff the origin is interior, iff the four primitive wrenches
positively span the wrench space, iff (Nguyen) the segment lies in both OPEN friction cones:
``mu > mu*`` (`planargrasp.grasp.friction.critical_friction`). On the cone boundary ``mu =
mu*`` `force_closure` (closed cones) says True while ``epsilon = 0``.

Invariance. A rigid motion of the contacts together with ``origin`` rotates the force
components and keeps the torques: ``epsilon`` is unchanged. Scaling the contacts and the origin
by ``s`` scales the torques by ``s``: ``epsilon`` is unchanged if ``rho`` scales with them (as
the default ``rho = sqrt(lambda1)`` of a class does), and otherwise changes (it never grows
above the force part's bound ``sqrt(1 + mu**2)``).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.errors import InputError
from planargrasp.grasp.closure import _vectors

__all__ = ["NORMS", "epsilon_quality", "epsilon_unit", "primitive_wrenches"]

NORMS: tuple[str, ...] = ("l1", "linf")


def primitive_wrenches(
    p: np.ndarray, n: np.ndarray, mu: ArrayLike, rho: float, origin: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The cone-edge wrenches ``(f_x, f_y, tau / rho)`` of contacts ``p``, unit normals ``n``.

    Parameters
    ----------
    p, n : (..., 2) contact points and unit inward normals.
    mu : friction coefficient, broadcastable to the batch shape.
    rho : torque scale (length) > 0.
    origin : (2,) torque reference point.

    Returns
    -------
    w_plus, w_minus : (..., 3) wrenches of the edges ``n + mu t`` and ``n - mu t``,
        ``t = R(-90 deg) n``.
    """
    mu = np.asarray(mu, dtype=float)[..., None]
    t = np.stack([n[..., 1], -n[..., 0]], axis=-1)
    rx = p[..., 0:1] - origin[0]
    ry = p[..., 1:2] - origin[1]
    out = []
    for sign in (1.0, -1.0):
        f = n + sign * mu * t
        tau = rx[..., 0] * f[..., 1] - ry[..., 0] * f[..., 0]
        out.append(np.concatenate([f, (tau / rho)[..., None]], axis=-1))
    return out[0], out[1]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _support_min(normals: list[np.ndarray], support) -> np.ndarray:
    """``min`` over the candidate planes (both orientations) of ``h_W(u)``, ``u`` unit."""
    best = None
    for u in normals:
        length = np.sqrt(_dot(u, u))
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = u / length[..., None]
        for s in (1.0, -1.0):
            h = np.where(length > 0, support(s * unit), np.inf)
            best = h if best is None else np.minimum(best, h)
    return best


def epsilon_unit(
    p1: np.ndarray,
    n1: np.ndarray,
    p2: np.ndarray,
    n2: np.ndarray,
    mu: ArrayLike,
    *,
    rho: float = 1.0,
    norm: str = "l1",
    origin: np.ndarray | None = None,
) -> NDArray[np.float64]:
    """`epsilon_quality` for trusted inputs: unit normals, ``(..., 2)`` arrays, no checks.

    Parameters
    ----------
    p1, p2 : (..., 2) ndarray
        Contact points, broadcastable.
    n1, n2 : (..., 2) ndarray
        UNIT inward contact normals (not normalized here).
    mu : float or array_like
        Friction coefficient > 0, broadcastable to the batch shape ``(...)``.
    rho : float
        Torque scale: wrenches are ``(f_x, f_y, tau / rho)``.
    norm : {"l1", "linf"}
        Combination of the normal forces; anything but ``"l1"`` is taken as ``"linf"``.
    origin : (2,) ndarray or None
        Torque reference point; None is ``(0, 0)``.

    Returns
    -------
    epsilon : ndarray of float, shape ``broadcast(p1, n1, p2, n2)[:-1]``
        As `epsilon_quality`: 0 where the grasp is not in open-cone force closure, for
        coincident contacts and where an input is NaN.
    """
    o = np.zeros(2) if origin is None else origin
    a1, b1 = primitive_wrenches(p1, n1, mu, rho, o)
    a2, b2 = primitive_wrenches(p2, n2, mu, rho, o)
    if norm == "l1":
        verts = (a1, b1, a2, b2)
        normals = [
            _cross(verts[j] - verts[i], verts[k] - verts[i])
            for i, j, k in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))
        ]

        def support(u):
            return np.maximum(
                np.maximum(_dot(u, a1), _dot(u, b1)), np.maximum(_dot(u, a2), _dot(u, b2))
            )
    else:
        edges1, edges2 = (a1, b1, b1 - a1), (a2, b2, b2 - a2)
        normals = [_cross(a1, b1), _cross(a2, b2)]
        normals += [_cross(e, f) for e in edges1 for f in edges2]

        def support(u):
            h1 = np.maximum(np.maximum(_dot(u, a1), _dot(u, b1)), 0.0)
            return h1 + np.maximum(np.maximum(_dot(u, a2), _dot(u, b2)), 0.0)

    eps = np.maximum(_support_min(normals, support), 0.0)
    return np.asarray(np.where(_open_closure(p1, n1, p2, n2, mu) & np.isfinite(eps), eps, 0.0))


def _open_closure(p1, n1, p2, n2, mu) -> np.ndarray:
    """The strict (open-cone) form of `force_closure_unit`: ``mu (n_i . d_i) > |t_i . d_i|``.

    It decides whether the origin is interior: for ``"linf"`` the origin is a vertex of the
    wrench space otherwise, where the support function is 0 only up to rounding."""
    dx = p2[..., 0] - p1[..., 0]
    dy = p2[..., 1] - p1[..., 1]
    with np.errstate(invalid="ignore"):
        inside1 = mu * (n1[..., 0] * dx + n1[..., 1] * dy) > np.abs(
            n1[..., 1] * dx - n1[..., 0] * dy
        )
        inside2 = mu * -(n2[..., 0] * dx + n2[..., 1] * dy) > np.abs(
            n2[..., 1] * dx - n2[..., 0] * dy
        )
    return inside1 & inside2


def epsilon_quality(
    p1: ArrayLike,
    n1: ArrayLike,
    p2: ArrayLike,
    n2: ArrayLike,
    *,
    mu: ArrayLike,
    rho: float = 1.0,
    norm: Literal["l1", "linf"] = "l1",
    origin: ArrayLike = (0.0, 0.0),
) -> NDArray[np.float64]:
    """Ferrari-Canny ``epsilon`` of two frictional point contacts (see the module docstring).

    Parameters
    ----------
    p1, p2 : (..., 2) array_like
        Contact points.
    n1, n2 : (..., 2) array_like
        INWARD contact normals, any positive length (normalized here).
    mu : float or array_like
        Friction coefficient > 0, broadcastable to the batch shape.
    rho : float
        Torque scale (a length > 0): wrenches are ``(f_x, f_y, tau / rho)``. For shapes of an
        aligned class (`planargrasp.shape.classes.load_class`, ``sqrt(lambda1) = 1``) the
        default 1 is the class's ``sqrt(lambda1)``.
    norm : {"l1", "linf"}
        Sum of the normal forces <= 1, or each normal force <= 1.
    origin : (2,) array_like
        Torque reference point (default the origin: the center of mass of an aligned class).

    Returns
    -------
    epsilon : ndarray of float, shape ``broadcast(p1, n1, p2, n2)[:-1]``
        Radius of the largest origin-centred ball inside the grasp wrench space; 0 where the
        grasp is not in (open-cone) force closure, for coincident contacts and where an input
        is NaN (a missed finger).

    Raises
    ------
    InputError
        For arrays not ending in 2, ``mu`` not finite and > 0, ``rho`` not finite and > 0, or
        an unknown ``norm``.

    Examples
    --------
    Antipodal contacts on the unit circle, ``mu = 0.5``:

    >>> round(float(epsilon_quality([-1, 0], [1, 0], [1, 0], [-1, 0], mu=0.5)), 6)
    0.333333
    >>> round(float(epsilon_quality([-1, 0], [1, 0], [1, 0], [-1, 0], mu=0.5, norm="linf")), 6)
    0.57735
    """
    p1, n1, p2, n2 = _vectors("p1", p1), _vectors("n1", n1), _vectors("p2", p2), _vectors("n2", n2)
    mu = np.asarray(mu, dtype=float)
    if not np.all(np.isfinite(mu) & (mu > 0)):
        raise InputError(f"expected finite friction coefficients > 0, got {mu!r}", source="mu")
    if isinstance(rho, bool) or not (
        isinstance(rho, int | float) and math.isfinite(rho) and rho > 0
    ):
        raise InputError(f"expected a finite number > 0, got {rho!r}", source="rho")
    if norm not in NORMS:
        raise InputError(f"expected one of {NORMS}, got {norm!r}", source="norm")
    o = _vectors("origin", origin)
    if o.shape != (2,) or not np.all(np.isfinite(o)):
        raise InputError(f"expected a finite point of shape (2,), got {origin!r}", source="origin")
    with np.errstate(invalid="ignore", divide="ignore"):
        n1 = n1 / np.linalg.norm(n1, axis=-1, keepdims=True)
        n2 = n2 / np.linalg.norm(n2, axis=-1, keepdims=True)
    shape = np.broadcast_shapes(p1.shape, n1.shape, p2.shape, n2.shape)
    p1, n1, p2, n2 = (np.broadcast_to(a, shape) for a in (p1, n1, p2, n2))
    return epsilon_unit(p1, n1, p2, n2, mu, rho=float(rho), norm=norm, origin=o)
