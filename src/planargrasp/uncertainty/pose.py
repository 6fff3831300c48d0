"""Uncertainty of where the object is: Gaussian noise on the executed approach center.

`PoseNoise` is the object's translation error as seen from the gripper: the executed approach
center is the planned one plus ``N(0, translation**2 I)`` (shape units). Only the Monte Carlo
estimator takes it (``estimate_mc(..., pose=)``); the grid estimator and the planner integrate
over the finger directions only (a convolution on the direction torus), so they have no
``pose`` option yet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planargrasp.errors import InputError
from planargrasp.grasp.gripper import nonnegative, positive_count

__all__ = ["PoseNoise"]


@dataclass(frozen=True)
class PoseNoise:
    """Isotropic Gaussian noise on the approach center (the object's translation error).

    Parameters
    ----------
    translation : float
        Standard deviation of each coordinate of the executed center, in shape units; finite
        and >= 0 (0: the center is executed exactly).

    Examples
    --------
    >>> PoseNoise(translation=0.1).sample([0.0, 0.0], n_samples=3, rng=0).shape
    (3, 2)
    """

    translation: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "translation", nonnegative("translation", self.translation))

    @property
    def is_zero(self) -> bool:
        """Whether the center is executed exactly."""
        return self.translation == 0

    def attrs(self) -> dict[str, float]:
        """NetCDF- and JSON-safe settings."""
        return {"pose_translation": self.translation}

    def sample(
        self, center: ArrayLike, *, n_samples: int, rng: np.random.Generator | int | None = None
    ) -> NDArray[np.float64]:
        """Executed centers: ``center`` of shape ``(..., 2)`` -> ``(..., n_samples, 2)``."""
        n_samples = positive_count(n_samples, "n_samples")
        center = np.asarray(center, dtype=np.float64)
        if center.ndim == 0 or center.shape[-1] != 2:
            raise InputError(f"expected shape (..., 2), got {center.shape}", source="center")
        out = np.broadcast_to(center[..., None, :], (*center.shape[:-1], n_samples, 2)).copy()
        if not self.is_zero:
            out += np.random.default_rng(rng).normal(0.0, self.translation, out.shape)
        return out


def as_pose(value: object) -> PoseNoise:
    """``value`` if it is a `PoseNoise` (None: none), else an `InputError`."""
    if value is None:
        return PoseNoise()
    if not isinstance(value, PoseNoise):
        raise InputError(f"expected a PoseNoise, got {type(value).__name__}", source="pose")
    return value
