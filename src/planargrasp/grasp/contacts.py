"""Finger contacts: where a finger moving along its approach line first touches the contour.

Finger ``i`` moves along the line through the approach center ``x0`` with direction
``u(theta_i) = (cos theta_i, sin theta_i)`` (paper Eq. 10), coming from outside toward ``x0``. It
touches the contour at the outermost intersection of the ray ``x0 + lam u``, ``lam > 0`` (the hit
with the largest ``lam``). A center outside the object follows the same rule; a ray that misses
the contour gives no contact (``hit`` False, NaN geometry), never an exception.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.shape._kernels import outermost_hits, outermost_hits_from_center
from planargrasp.shape.spline import ClosedBSpline

__all__ = ["Contacts", "contacts_from_rays", "outermost_hit"]


@dataclass(frozen=True)
class Contacts:
    """Finger contacts for a batch of rays; NaN where ``hit`` is False.

    Attributes
    ----------
    point : (..., 2) contact points.
    normal : (..., 2) unit inward normals.
    tangent : (..., 2) unit tangents (counter-clockwise direction).
    s : (...) curve parameters.
    distance : (...) distance from the ray origin to the contact.
    hit : (...) bool, whether the ray met the contour.
    """

    point: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    s: np.ndarray
    distance: np.ndarray
    hit: np.ndarray


def _rays(spline: ClosedBSpline, origin: np.ndarray, theta: np.ndarray):
    """Kernel dispatch: one shared origin uses the angle-binned kernel."""
    if origin.shape == (2,):
        flat = np.ascontiguousarray(theta.reshape(-1))
        n_bins = int(np.clip(8 * spline.n_ctrl, 256, 8192))
        out = outermost_hits_from_center(spline.polys, spline.coef, origin, flat, n_bins)
        shape = theta.shape
    else:
        p, th = np.broadcast_arrays(origin, theta[..., None])
        shape = th.shape[:-1]
        u = np.stack([np.cos(th[..., 0]), np.sin(th[..., 0])], axis=-1)
        out = outermost_hits(
            spline.polys,
            spline.coef,
            spline.span_circles,
            np.ascontiguousarray(p.reshape(-1, 2)),
            np.ascontiguousarray(u.reshape(-1, 2)),
        )
    lam, sp, point, tangent = out
    return (
        lam.reshape(shape),
        (sp * spline.knot_spacing).reshape(shape),
        point.reshape(*shape, 2),
        tangent.reshape(*shape, 2),
    )


def outermost_hit(
    spline: ClosedBSpline, origin: ArrayLike, theta: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Outermost intersection of rays ``origin + lam * u(theta)``, ``lam > 0``.

    Parameters
    ----------
    spline : ClosedBSpline
    origin : (..., 2) array
    theta : (...) array
        Ray directions in radians.

    Returns
    -------
    distance : (...) array
        ``lam`` of the outermost hit, NaN on a miss.
    s : (...) array
        Curve parameter of the hit, NaN on a miss.
    """
    lam, s, _, _ = _rays(spline, np.asarray(origin, float), np.asarray(theta, float))
    return lam, s


def contacts_from_rays(spline: ClosedBSpline, center: ArrayLike, theta: ArrayLike) -> Contacts:
    """Contacts of fingers approaching ``center`` along directions ``theta``.

    Parameters
    ----------
    spline : ClosedBSpline
        The contour (counter-clockwise).
    center : (2,) or (..., 2) array
        Approach centers ``x0``; broadcast against ``theta``. A single center shared by all
        rays takes a faster path.
    theta : (...) array
        Finger directions in radians, counter-clockwise from +x.

    Returns
    -------
    Contacts
        Batch shape ``broadcast(center[..., 0], theta)``.
    """
    lam, s, point, tangent = _rays(spline, np.asarray(center, float), np.asarray(theta, float))
    normal = np.stack([-tangent[..., 1], tangent[..., 0]], axis=-1)
    return Contacts(point, normal, tangent, s, lam, np.isfinite(lam))
