"""What a grasp's number measures: closure at ``mu`` or under a friction law, Ferrari-Canny
epsilon, or the minimum friction; one frozen `Metric` for every estimator, map and the planner.

* `Metric.closure`: P(force closure) at a fixed friction coefficient ``mu``, or under a friction
  law ``E[S(mu*)]`` (`planargrasp.grasp.friction`; a point mass is its fixed ``mu``, bit for
  bit);
* `Metric.epsilon`: the expected Ferrari-Canny epsilon (`planargrasp.grasp.quality`), or
  ``P(epsilon >= threshold)``, with an L1 or Linf force bound and torque scale ``rho`` (None:
  1 for the estimators, the class's ``sqrt(lambda1)`` for the maps and the planner), about the
  torque origin (None: the origin of an aligned class, or the class's center);
* `Metric.min_friction`: closure as above, and the maps and plans also get P(force closure) at
  each ``mu`` of the ladder 0.2, 0.4, ..., 1.2 and the smallest ``mu`` of it with P >= 0.5.

A law's ``mu`` is its median (the friction the planner's direction search and the plan figure
use); `Metric.quality` gives the epsilon settings of the kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from planargrasp.defaults import DEFAULT_MU
from planargrasp.errors import InputError

if TYPE_CHECKING:
    from planargrasp.estimators.metrics import Quality
    from planargrasp.grasp.friction import FrictionLaw

__all__ = ["METRIC_KINDS", "MU_LADDER", "NORMS", "Metric"]

METRIC_KINDS: tuple[str, ...] = ("closure", "epsilon", "min-friction")
NORMS: tuple[str, ...] = ("l1", "linf")
MU_LADDER = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)


def _positive(value: object, name: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, Real)
        or not (math.isfinite(value) and value > 0)
    ):
        raise InputError(f"expected a finite number > 0, got {value!r}", source=name)
    return float(value)


def _law(friction: object) -> tuple[FrictionLaw | None, float | None]:
    """``(law, mu)``: a non-degenerate law and its median, or ``(None, mu)`` of a point mass."""
    if friction is None:
        return None, None
    from planargrasp.grasp.friction import PointMass, parse_friction

    law = parse_friction(friction)  # type: ignore[arg-type]
    if isinstance(law, PointMass):
        return None, float(law.mu)
    return law, float(law.quantile(0.5))


@dataclass(frozen=True)
class Metric:
    """The quantity a grasp is scored by; build it with `closure`, `epsilon` or `min_friction`.

    Parameters
    ----------
    kind : {"closure", "epsilon", "min-friction"}
    mu : float
        Fixed friction coefficient (> 0); under a law, the law's median.
    friction : FrictionLaw or None
        A non-degenerate friction law, or None for the fixed ``mu``.
    threshold : float or None
        Epsilon only: ``P(epsilon >= threshold)`` (> 0) instead of the expected epsilon.
    norm : {"l1", "linf"}
        Epsilon's force bound: the sum of the normal forces <= 1, or each <= 1.
    rho : float or None
        Epsilon's torque scale (a length > 0); None for the default (see the module).
    origin : (float, float) or None
        Epsilon's torque origin; None for the default (see the module).

    Examples
    --------
    >>> Metric.closure(mu=0.5)
    Metric.closure(mu=0.5)
    >>> Metric.closure(friction="lognormal:0.8,0.3").mu
    0.8
    >>> Metric.closure(friction="fixed:0.7") == Metric.closure(mu=0.7)
    True
    >>> Metric.epsilon(threshold=0.1, norm="linf")
    Metric.epsilon(mu=1, threshold=0.1, norm='linf')
    """

    kind: Literal["closure", "epsilon", "min-friction"] = "closure"
    mu: float = DEFAULT_MU
    friction: FrictionLaw | None = None
    threshold: float | None = None
    norm: Literal["l1", "linf"] = "l1"
    rho: float | None = None
    origin: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.kind not in METRIC_KINDS:
            raise InputError(
                f"expected one of {', '.join(map(repr, METRIC_KINDS))}, got {self.kind!r}",
                source="metric",
            )
        object.__setattr__(self, "mu", _positive(self.mu, "mu"))
        if self.friction is not None:
            from planargrasp.grasp.friction import FrictionLaw, PointMass

            if not isinstance(self.friction, FrictionLaw) or isinstance(self.friction, PointMass):
                raise InputError(
                    f"expected a non-degenerate FrictionLaw (build the Metric with "
                    f"Metric.closure(friction=...)), got {self.friction!r}",
                    source="friction",
                )
        if self.norm not in NORMS:
            raise InputError(f"expected one of {NORMS}, got {self.norm!r}", source="norm")
        if self.kind != "epsilon":
            for name in ("threshold", "rho", "origin"):
                if getattr(self, name) is not None:
                    raise InputError(
                        f"expected the metric 'epsilon' with {name}, got {self.kind!r}",
                        source=name,
                    )
            if self.norm != "l1":
                raise InputError(
                    f"expected the metric 'epsilon' with norm, got {self.kind!r}", source="norm"
                )
        if self.threshold is not None:
            object.__setattr__(self, "threshold", _positive(self.threshold, "threshold"))
        if self.rho is not None:
            object.__setattr__(self, "rho", _positive(self.rho, "rho"))
        if self.origin is not None:
            o = np.asarray(self.origin, dtype=float)
            if o.shape != (2,) or not np.all(np.isfinite(o)):
                raise InputError(
                    f"expected a finite point (x, y), got {self.origin!r}", source="origin"
                )
            object.__setattr__(self, "origin", (float(o[0]), float(o[1])))

    # ------------------------------------------------------------------ constructors

    @classmethod
    def closure(cls, mu: float = DEFAULT_MU, *, friction: object = None) -> Metric:
        """P(force closure) at ``mu``, or under ``friction`` (a law in any form
        `planargrasp.grasp.friction.parse_friction` reads; it replaces ``mu``)."""
        law, law_mu = _law(friction)
        return cls("closure", mu if law_mu is None else law_mu, law)

    @classmethod
    def epsilon(
        cls,
        mu: float = DEFAULT_MU,
        *,
        threshold: float | None = None,
        norm: Literal["l1", "linf"] = "l1",
        rho: float | None = None,
        origin: ArrayLike | None = None,
        friction: object = None,
    ) -> Metric:
        """The expected Ferrari-Canny epsilon at ``mu``, or ``P(epsilon >= threshold)``."""
        law, law_mu = _law(friction)
        origin_t = None if origin is None else tuple(np.asarray(origin, dtype=float).tolist())
        return cls("epsilon", mu if law_mu is None else law_mu, law, threshold, norm, rho, origin_t)  # type: ignore[arg-type]

    @classmethod
    def min_friction(cls, mu: float = DEFAULT_MU, *, friction: object = None) -> Metric:
        """Closure as `closure`, plus P(force closure) on the friction ladder and ``mu_needed``."""
        law, law_mu = _law(friction)
        return cls("min-friction", mu if law_mu is None else law_mu, law)

    @classmethod
    def from_name(
        cls,
        name: str,
        mu: float = DEFAULT_MU,
        *,
        friction: object = None,
        threshold: float | None = None,
        norm: Literal["l1", "linf"] = "l1",
        rho: float | None = None,
    ) -> Metric:
        """The metric the command line and saved settings name (``--metric``)."""
        if name == "epsilon":
            return cls.epsilon(mu, threshold=threshold, norm=norm, rho=rho, friction=friction)
        if name not in METRIC_KINDS:
            raise InputError(
                f"expected one of {', '.join(map(repr, METRIC_KINDS))}, got {name!r}",
                source="metric",
            )
        if threshold is not None:
            raise InputError(f"expected the metric 'epsilon', got {name!r}", source="threshold")
        if rho is not None or norm != "l1":
            raise InputError(
                f"expected the metric 'epsilon', got {name!r}", source="rho" if rho else "norm"
            )
        return (cls.closure if name == "closure" else cls.min_friction)(mu, friction=friction)

    def __repr__(self) -> str:
        name = self.kind.replace("-", "_")
        parts = [f"mu={self.mu:g}" if self.friction is None else f"friction={self.friction!r}"]
        if self.kind == "epsilon":
            if self.threshold is not None:
                parts.append(f"threshold={self.threshold:g}")
            if self.norm != "l1":
                parts.append(f"norm={self.norm!r}")
            if self.rho is not None:
                parts.append(f"rho={self.rho:g}")
            if self.origin is not None:
                parts.append(f"origin={self.origin!r}")
        return f"Metric.{name}({', '.join(parts)})"

    # ------------------------------------------------------------------ use

    @property
    def is_mean(self) -> bool:
        """Whether the value is the expected epsilon (not a probability in [0, 1])."""
        return self.kind == "epsilon" and self.threshold is None

    def as_closure(self) -> Metric:
        """Closure under the same friction (``mu`` or the law)."""
        return Metric("closure", self.mu, self.friction)

    def quality(self, rho: float = 1.0, origin: ArrayLike = (0.0, 0.0)) -> Quality | None:
        """The kernels' epsilon settings (None unless epsilon), with these defaults for the
        unset ``rho`` and ``origin``."""
        if self.kind != "epsilon":
            return None
        from planargrasp.estimators.metrics import Quality

        o = self.origin if self.origin is not None else tuple(np.asarray(origin, float))
        return Quality(
            rho=self.rho if self.rho is not None else rho,
            norm=self.norm,
            epsilon0=self.threshold,
            origin=o,  # type: ignore[arg-type]
        )

    def label(self) -> str:
        """What the numbers are, in words (``metric_value`` of the outputs)."""
        if self.kind == "epsilon":
            if self.threshold is None:
                return "expected epsilon"
            return f"P(epsilon >= {self.threshold:g})"
        return "P(force closure)"

    def settings(self) -> dict[str, Any]:
        """JSON-ready settings, the inverse of `from_settings` (the batch settings' form)."""
        return {
            "friction": None if self.friction is None else self.friction.spec,
            "metric": self.kind,
            "rho": self.rho,
            "epsilon0": self.threshold,
            "epsilon_norm": self.norm,
        }

    @classmethod
    def from_settings(cls, settings: dict[str, Any], mu: float) -> Metric:
        """The metric of saved `settings` (missing keys: closure at ``mu``)."""
        return cls.from_name(
            settings.get("metric", "closure"),
            mu,
            friction=settings.get("friction"),
            threshold=settings.get("epsilon0"),
            norm=settings.get("epsilon_norm", "l1"),
            rho=settings.get("rho"),
        )


def as_metric(value: object) -> Metric:
    """``value`` if it is a `Metric` (None: closure at ``mu = 1``), else an `InputError`."""
    if value is None:
        return Metric.closure()
    if not isinstance(value, Metric):
        raise InputError(
            f"expected a Metric (Metric.closure(), Metric.epsilon(), Metric.min_friction()), "
            f"got {type(value).__name__}",
            source="metric",
        )
    return value
