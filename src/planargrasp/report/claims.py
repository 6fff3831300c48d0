"""The paper's claims (Section VI) as numeric tests on the results of `reproduce`.

Claims and thresholds (``S(c)`` is the integrated score, the mean of the map at offset ``c``;
``P_par(c, theta1)`` the parallel-jaw probability; ``DELTA = 0.05``):

* (i) bottle: the integrated curve is nearly flat: ``max S - min S`` over ``|c| <= 0.5`` is
  below ``DELTA``.
* (ii) key: approaching near the head (``c = -0.5``, the head is at ``-x``) beats near the teeth
  (``c = +0.5``): ``S(-0.5) - S(+0.5) > DELTA`` and more than twice its standard error over
  the shapes (paired per-shape differences).
* (iii) parallel jaw, bottle, at the center of mass: across the body (``theta1`` nearest
  ``pi/2``, ``3 pi/2``) ``P_par >= 0.95`` ("about 1"), along the long axis (``theta1``
  nearest ``0``, ``pi``) ``P_par <= 0.5`` ("low": fails at least as often as it holds).
* (iv) parallel jaw, key: no plan at the center of mass reaches 1 (``max P_par(0) < 0.99``)
  and the head beats the center of mass (``max P_par(-0.5) - max P_par(0) > DELTA``).

``DELTA`` is 5 percentage points of probability: one shape in 20 moving from always to never
closing over the whole direction space. On the MPEG-7 classes it is about 30 times the
discretization error of ``S`` (its change from 180 to 90 directions, at most 0.002) and 6 to 50
times the standard error of ``S`` over the 20 shapes (0.001 to 0.008); both are measured and
reported. 0.95
("about 1") allows one shape in 20 to fail; 0.99 is "1" up to 1% failures; 0.5 ("low") fails at
least as often as it holds. (i) uses the centers within half a ``sqrt(lambda1)`` of the center
of mass, the span of Figs. 9-11, and (ii) the Fig. 9 points on the head and teeth sides.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["DELTA", "check_claims", "nearest_direction"]

DELTA = 0.05


def nearest_direction(values: np.ndarray, target: float) -> int:
    """Index of the angle in ``values`` (radians) nearest to ``target`` on the circle.

    Parameters
    ----------
    values : (K,) array
        Angles in radians.
    target : float
        Angle in radians.

    Returns
    -------
    int
        Index into ``values``.
    """
    return int(np.argmin(np.abs(np.mod(values - target + np.pi, 2 * np.pi) - np.pi)))


def check_claims(results: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Evaluate claims (i)-(iv) (module docstring) on the per-class numbers of `reproduce`.

    Parameters
    ----------
    results : dict
        ``results["bottle"]`` / ``results["key"]`` as in ``results.json`` (a class that is
        absent skips its claims).

    Returns
    -------
    list of dict
        ``id``, ``class``, ``claim``, ``criterion``, ``measured`` (dict of numbers), ``holds``.
    """
    claims = []

    def score(res: dict[str, Any], c: float) -> float:
        return float(res["integrated"][int(np.argmin(np.abs(np.array(res["centers"]) - c)))])

    if "bottle" in results:
        res = results["bottle"]
        cs, s = np.array(res["centers"]), np.array(res["integrated"])
        inner = s[np.abs(cs) <= 0.5 + 1e-9]
        spread = float(inner.max() - inner.min())
        claims.append(
            {
                "id": "i",
                "class": "bottle",
                "claim": "the integrated curve is nearly flat across approach centers",
                "criterion": f"max - min of S(c) over |c| <= 0.5 < {DELTA}",
                "measured": {
                    "spread": spread,
                    "min": float(inner.min()),
                    "max": float(inner.max()),
                    "relative_spread": spread / float(inner.mean()),
                },
                "holds": spread < DELTA,
            }
        )
        par = res["parallel_at"]["0"]
        claims.append(
            {
                "id": "iii",
                "class": "bottle",
                "claim": (
                    "parallel jaw: grasps across the body reach about 1, along the axis are low"
                ),
                "criterion": "at c = 0: P(across) >= 0.95 and P(along) <= 0.5",
                "measured": {"across": par["across"], "along": par["along"]},
                "holds": par["across"] >= 0.95 and par["along"] <= 0.5,
            }
        )
    if "key" in results:
        res = results["key"]
        diff = score(res, -0.5) - score(res, 0.5)
        se = float(res["head_teeth_se"])
        claims.append(
            {
                "id": "ii",
                "class": "key",
                "claim": "approaching near the head beats approaching near the teeth",
                "criterion": f"S(-0.5) - S(+0.5) > {DELTA} and > 2 standard errors",
                "measured": {
                    "S_head": score(res, -0.5),
                    "S_teeth": score(res, 0.5),
                    "difference": diff,
                    "std_error": se,
                },
                "holds": diff > DELTA and diff > 2 * se,
            }
        )
        best0 = res["parallel_at"]["0"]["best"]
        best_head = res["parallel_at"]["-0.5"]["best"]
        claims.append(
            {
                "id": "iv",
                "class": "key",
                "claim": "parallel jaw: no plan at the center of mass reaches 1; the head beats it",
                "criterion": f"max P(c=0) < 0.99 and max P(c=-0.5) - max P(c=0) > {DELTA}",
                "measured": {
                    "best_center_of_mass": best0,
                    "best_head": best_head,
                    "best_any_center": max(res["parallel_best"]),
                },
                "holds": best0 < 0.99 and best_head - best0 > DELTA,
            }
        )
    return sorted(claims, key=lambda c: ["i", "ii", "iii", "iv"].index(c["id"]))
