"""Force closure of two frictional point contacts in the plane.

Nguyen's two-finger test: two point contacts with Coulomb friction ``mu`` hold a planar object in
force closure iff the segment between them lies inside both friction cones. The cone at a contact
has half-angle ``atan(mu)`` about the INWARD unit normal ``n`` (pointing into the object), so with
``d = p2 - p1`` the grasp closes iff::

    mu * (n1 . d) >= |t1 . d|    and    mu * (n2 . -d) >= |t2 . -d|

with ``t`` being a unit vector perpendicular to ``n``. These inequalities imply ``n1 . d > 0`` and
``n2 . -d > 0`` for distinct contacts, so outward (wrong-side) normals fail. The derivation, and
the sign slips of the paper's Eqs. (6)-(9) and (12), are in ``docs/force_closure.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.errors import InputError

__all__ = ["closure_margin", "force_closure", "force_closure_unit"]


def _vectors(name: str, value: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0 or array.shape[-1] != 2:
        raise InputError(
            f"expected an array of shape (..., 2), got shape {array.shape}", source=name
        )
    return array


def _friction(mu: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(mu, dtype=np.float64)
    if not np.all(np.isfinite(array) & (array > 0)):
        raise InputError(f"expected finite friction coefficients > 0, got {mu!r}", source="mu")
    return array


def _cone_terms(
    p1: ArrayLike, n1: ArrayLike, p2: ArrayLike, n2: ArrayLike, mu: ArrayLike
) -> tuple[NDArray[np.float64], ...]:
    """Normal and tangential components of the segment at both contacts, plus validity."""
    p1, n1, p2, n2 = _vectors("p1", p1), _vectors("n1", n1), _vectors("p2", p2), _vectors("n2", n2)
    mu = _friction(mu)
    try:
        shape = np.broadcast_shapes(p1.shape[:-1], n1.shape[:-1], p2.shape[:-1], n2.shape[:-1])
        shape = np.broadcast_shapes(shape, mu.shape)
    except ValueError:
        shapes = ", ".join(str(a.shape) for a in (p1, n1, p2, n2))
        raise InputError(
            f"expected p1, n1, p2, n2 of mutually broadcastable shapes (..., 2) and mu "
            f"broadcastable to their batch shape, got {shapes} and mu {mu.shape}",
            source="p1, n1, p2, n2",
        ) from None
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        n1 = n1 / np.linalg.norm(n1, axis=-1, keepdims=True)
        n2 = n2 / np.linalg.norm(n2, axis=-1, keepdims=True)
        d = p2 - p1
        # Components of d at contact 1 and of -d at contact 2; t = n rotated by -90 degrees.
        normal1 = n1[..., 0] * d[..., 0] + n1[..., 1] * d[..., 1]
        tangent1 = np.abs(n1[..., 1] * d[..., 0] - n1[..., 0] * d[..., 1])
        normal2 = -(n2[..., 0] * d[..., 0] + n2[..., 1] * d[..., 1])
        tangent2 = np.abs(n2[..., 1] * d[..., 0] - n2[..., 0] * d[..., 1])
        length = np.hypot(d[..., 0], d[..., 1])
    valid = (
        np.all(np.isfinite(p1) & np.isfinite(p2), axis=-1)
        & np.all(np.isfinite(n1) & np.isfinite(n2), axis=-1)
        & np.isfinite(length)
        & (length > 0)
    )
    terms = (normal1, tangent1, normal2, tangent2, length, valid)
    return tuple(np.broadcast_to(term, shape) for term in terms) + (np.broadcast_to(mu, shape),)


def force_closure(
    p1: ArrayLike, n1: ArrayLike, p2: ArrayLike, n2: ArrayLike, *, mu: ArrayLike
) -> NDArray[np.bool_]:
    """Whether two frictional point contacts are in force closure.

    Parameters
    ----------
    p1, p2
        Contact points, shape ``(..., 2)``.
    n1, n2
        INWARD contact normals (pointing into the object), shape ``(..., 2)``. They are
        normalized here, so any positive length works; a zero normal counts as missing.
    mu
        Coulomb friction coefficient, finite and > 0; a scalar or an array broadcastable to the
        batch shape.

    Returns
    -------
    closes : ndarray of bool, shape ``broadcast(p1, n1, p2, n2)[:-1]`` (broadcast with ``mu``)
        True where ``d = p2 - p1`` lies in the closed friction cone at contact 1 and ``-d`` in
        the one at contact 2: ``mu * (n1 . d) >= |t1 . d|`` and ``mu * (n2 . -d) >= |t2 . -d|``.
        False for coincident contacts, for outward normals, and where any input is NaN or
        infinite (a finger that missed the object).

    Raises
    ------
    InputError
        If an array does not end in an axis of length 2, the shapes do not broadcast, or ``mu``
        is not finite and > 0.

    Examples
    --------
    Antipodal contacts on the unit circle close; the same contacts with outward normals do not.

    >>> force_closure([-1, 0], [1, 0], [1, 0], [-1, 0], mu=0.5)
    array(True)
    >>> force_closure([-1, 0], [-1, 0], [1, 0], [1, 0], mu=0.5)
    array(False)
    """
    normal1, tangent1, normal2, tangent2, _, valid, mu = _cone_terms(p1, n1, p2, n2, mu)
    with np.errstate(invalid="ignore", over="ignore"):
        inside = (mu * normal1 >= tangent1) & (mu * normal2 >= tangent2)
    return np.asarray(inside & valid & (normal1 > 0) & (normal2 > 0))


def force_closure_unit(
    p1: np.ndarray, n1: np.ndarray, p2: np.ndarray, n2: np.ndarray, mu: float
) -> NDArray[np.bool_]:
    """`force_closure` for trusted inputs, without checks: the estimators' inner loop.

    The normals must already be unit length (contacts from `planargrasp.grasp.contacts` are), the
    arrays of one broadcastable shape ``(..., 2)`` and ``mu`` a finite float > 0. NaN contacts
    (missed fingers) and coincident contacts give False, as in `force_closure`.

    Parameters
    ----------
    p1, n1, p2, n2 : (..., 2) arrays
        Contact points and unit inward normals of the two fingers.
    mu : float
        Coulomb friction coefficient.

    Returns
    -------
    (...) bool array
        Whether each contact pair is in force closure.
    """
    dx = p2[..., 0] - p1[..., 0]
    dy = p2[..., 1] - p1[..., 1]
    with np.errstate(invalid="ignore"):
        normal1 = n1[..., 0] * dx + n1[..., 1] * dy
        normal2 = -(n2[..., 0] * dx + n2[..., 1] * dy)
        inside1 = mu * normal1 >= np.abs(n1[..., 1] * dx - n1[..., 0] * dy)
        inside2 = mu * normal2 >= np.abs(n2[..., 1] * dx - n2[..., 0] * dy)
        return inside1 & inside2 & (normal1 > 0) & (normal2 > 0)


def closure_margin(
    p1: ArrayLike, n1: ArrayLike, p2: ArrayLike, n2: ArrayLike, *, mu: ArrayLike
) -> NDArray[np.float64]:
    """Signed, scale-free distance of a two-contact grasp from the force-closure boundary.

    Parameters
    ----------
    p1, n1, p2, n2, mu
        As in `force_closure`.

    Returns
    -------
    margin : ndarray of float, shape as in `force_closure`
        ``min(mu * (n1 . d) - |t1 . d|, mu * (n2 . -d) - |t2 . -d|) / |d|``: positive inside
        both cones, negative outside one of them. With ``phi_i`` the angle between the segment and
        the inward normal at contact ``i`` it equals
        ``sqrt(1 + mu**2) * min_i sin(atan(mu) - |phi_i|)``, so it is invariant under rotation,
        translation and scaling. NaN for coincident contacts and missing (NaN) inputs.

    Examples
    --------
    >>> float(closure_margin([-1, 0], [1, 0], [1, 0], [-1, 0], mu=0.5))
    0.5
    """
    normal1, tangent1, normal2, tangent2, length, valid, mu = _cone_terms(p1, n1, p2, n2, mu)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        margin = np.minimum(mu * normal1 - tangent1, mu * normal2 - tangent2) / length
    return np.asarray(np.where(valid, margin, np.nan))
