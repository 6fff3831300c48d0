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

from planargrasp.errors import InputError
from planargrasp.grasp._fingertip_kernels import fingertip_hits
from planargrasp.shape._kernels import (
    center_hits,
    center_hits_serial,
    general_hits,
    general_hits_serial,
    span_bins,
)
from planargrasp.shape.spline import ClosedBSpline

__all__ = ["Contacts", "contacts_from_rays", "outermost_hit"]

# Below this many rays one thread does the work: launching threads costs more than it saves,
# and on a 2-core machine a launch stalls while the other core is busy.
_PARALLEL_MIN_RAYS = 20_000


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


def _outermost_hits(
    polys: np.ndarray, ctrl: np.ndarray, circles: np.ndarray, p: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`planargrasp.shape._kernels.general_hits` (its arguments and results); below
    `_PARALLEL_MIN_RAYS` rays `general_hits_serial` (the same hits on one thread, and a first
    run compiles no parallel loop: a plan's Monte Carlo check traces about 2000 rays a call)."""
    if p.shape[0] < _PARALLEL_MIN_RAYS:
        return general_hits_serial(polys, ctrl, circles, p, u)
    return general_hits(polys, ctrl, circles, p, u)


def _outermost_hits_from_center(
    polys: np.ndarray, ctrl: np.ndarray, center: np.ndarray, theta: np.ndarray, n_bins: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`_outermost_hits` for rays that share one origin, with spans binned by viewing angle.

    Parameters
    ----------
    polys, ctrl : as in `_outermost_hits`.
    center : (2,) common ray origin.
    theta : (R,) ray directions in radians.
    n_bins : number of angle bins.
    """
    counts, spans, reach = span_bins(ctrl, center[0], center[1], n_bins)
    args = (polys, ctrl, counts, spans, reach, center[0], center[1], theta, n_bins)
    if theta.shape[0] < _PARALLEL_MIN_RAYS:  # one thread does it (and compiles 5x faster)
        return center_hits_serial(*args)
    return center_hits(*args)


def _rays(spline: ClosedBSpline, origin: np.ndarray, theta: np.ndarray):
    """Kernel dispatch: one shared origin uses the angle-binned kernel."""
    if origin.shape == (2,):
        flat = np.ascontiguousarray(theta.reshape(-1))
        n_bins = int(np.clip(8 * spline.n_ctrl, 256, 8192))
        out = _outermost_hits_from_center(spline.polys, spline.coef, origin, flat, n_bins)
        shape = theta.shape
    else:
        p, th = np.broadcast_arrays(origin, theta[..., None])
        shape = th.shape[:-1]
        u = np.stack([np.cos(th[..., 0]), np.sin(th[..., 0])], axis=-1)
        out = _outermost_hits(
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


def _fingertip_rays(spline: ClosedBSpline, origin: np.ndarray, theta: np.ndarray, radius: float):
    """`_rays` for fingertips of radius ``radius > 0`` (`_fingertip_kernels.fingertip_hits`)."""
    if origin.shape == (2,):  # one shared origin: no broadcasting (the grid's many small calls)
        shape = theta.shape
        flat = theta.reshape(-1)
        u = np.empty((flat.size, 2))
        np.cos(flat, out=u[:, 0])
        np.sin(flat, out=u[:, 1])
        p = np.empty((flat.size, 2))
        p[:] = origin
    else:
        pb, th = np.broadcast_arrays(origin, theta[..., None])
        shape = th.shape[:-1]
        u = np.ascontiguousarray(
            np.stack([np.cos(th[..., 0]), np.sin(th[..., 0])], axis=-1).reshape(-1, 2)
        )
        p = np.ascontiguousarray(pb.reshape(-1, 2))
    lam, sp, point, tangent = fingertip_hits(
        spline.polys, spline.coef, spline.span_circles, p, u, float(radius)
    )
    return (
        lam.reshape(shape),
        (sp * spline.knot_spacing).reshape(shape),
        point.reshape(*shape, 2),
        tangent.reshape(*shape, 2),
    )


def contacts_from_rays(
    spline: ClosedBSpline, center: ArrayLike, theta: ArrayLike, *, radius: float = 0.0
) -> Contacts:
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
    radius : float
        Fingertip radius ``r >= 0`` (shape units). 0: a point finger, the outermost hit of the
        line. ``r > 0``: a disc whose center moves along the line and stops at first touch
        (`planargrasp.grasp._fingertip_kernels`); ``distance`` is then the disc center's
        distance from ``center`` and the contact the curve point it touches, found to
        ``1e-12`` in each span's local parameter. A disc does not enter a slot narrower than
        ``2 r``: it stops on the slot's rims.

    Returns
    -------
    Contacts
        Batch shape ``broadcast(center[..., 0], theta)``.
    """
    if isinstance(radius, bool) or not (np.isfinite(radius) and radius >= 0):
        raise InputError(f"expected a finite radius >= 0, got {radius!r}", source="radius")
    origin, angles = np.asarray(center, float), np.asarray(theta, float)
    if radius > 0:
        lam, s, point, tangent = _fingertip_rays(spline, origin, angles, float(radius))
    else:
        lam, s, point, tangent = _rays(spline, origin, angles)
    normal = np.stack([-tangent[..., 1], tangent[..., 0]], axis=-1)
    return Contacts(point, normal, tangent, s, lam, np.isfinite(lam))
