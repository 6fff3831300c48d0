"""Grasp plans as arrays: an approach center and two finger directions per plan.

Shared by the estimators so that both accept and reject exactly the same plans.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.errors import InputError

__all__ = ["check_plans"]


def check_plans(
    center: ArrayLike, theta1: ArrayLike, theta2: ArrayLike
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
    """Validate and flatten plans.

    Parameters
    ----------
    center : (2,) or (..., 2) array
        Approach centers.
    theta1, theta2 : (...) arrays
        Finger directions (radians).

    Returns
    -------
    shared : (2,) array or None
        The center when one is shared by every plan.
    per_plan : (P, 2) array
        The center of each plan.
    theta1, theta2 : (P,) arrays
    shape : tuple
        The plans' batch shape, ``broadcast(center[..., 0], theta1, theta2)``.

    Raises
    ------
    InputError
        A center not of shape ``(..., 2)``, a NaN or infinite value, shapes that do not
        broadcast, or no plan at all (an empty ``theta1``, ``theta2`` or ``center``).
    """
    c = np.asarray(center, dtype=float)
    t1 = np.asarray(theta1, dtype=float)
    t2 = np.asarray(theta2, dtype=float)
    if c.ndim == 0 or c.shape[-1] != 2:
        raise InputError(f"expected shape (2,) or (..., 2), got {c.shape}", source="center")
    for name, value in (("center", c), ("theta1", t1), ("theta2", t2)):
        if not np.all(np.isfinite(value)):
            raise InputError("expected finite values, got NaN or infinity", source=name)
    try:
        shape = np.broadcast_shapes(c.shape[:-1], t1.shape, t2.shape)
    except ValueError:
        raise InputError(
            f"expected broadcastable plan shapes, got center {c.shape}, theta1 {t1.shape} and "
            f"theta2 {t2.shape}",
            source="center, theta1, theta2",
        ) from None
    if 0 in shape:
        empty = [
            n for n, v in (("center", c[..., 0]), ("theta1", t1), ("theta2", t2)) if not v.size
        ]
        raise InputError(
            f"expected at least one plan, got none: {' and '.join(empty)} empty (plan shape "
            f"{shape}); give each at least one value",
            source=", ".join(empty),
        )
    t1 = np.broadcast_to(t1, shape).reshape(-1)
    t2 = np.broadcast_to(t2, shape).reshape(-1)
    shared = c.reshape(2) if c.ndim == 1 else None
    per_plan = np.broadcast_to(c, (*shape, 2)).reshape(-1, 2)
    return shared, per_plan, t1, t2, shape
