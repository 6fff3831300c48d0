"""`DistinctPlans.same_as_any` (the suppression's test against every kept plan at once) makes
the decisions of ``any(same(c, k) for k in kept)``, pair by pair, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import planargrasp as pg
from planargrasp.planning._candidates import Candidate
from planargrasp.planning._distinct import DistinctPlans
from planargrasp.planning.planner import PlanSearch
from planargrasp.shape.analytic import ellipse_points
from planargrasp.shape.fit import fit_closed_spline


def _candidates(rng: np.random.Generator, n: int, parallel: bool) -> list[Candidate]:
    centers = rng.normal(scale=0.3, size=(n, 2))
    t1 = rng.uniform(0, 2 * np.pi, n)
    t2 = t1 + np.pi if parallel else rng.uniform(0, 2 * np.pi, n)
    return [
        Candidate(float(v), c, np.array([a, b]))
        for v, c, a, b in zip(rng.uniform(size=n), centers, t1, t2, strict=True)
    ]


@pytest.mark.parametrize("kind", ["parallel", "independent"])
@pytest.mark.parametrize("fraction", [0.0, 0.05, 0.2])
def test_same_as_any_decides_as_pair_by_pair(kind, fraction):
    spline = fit_closed_spline(ellipse_points(2.0, 0.8).points, n_ctrl=48)[0]
    gripper = pg.Gripper.parallel() if kind == "parallel" else pg.Gripper.independent()
    search = PlanSearch(contact_separation=fraction, min_separation=(0.25, 0.3))
    rule = DistinctPlans.of([spline], np.ones(1), search=search, gripper=gripper)
    rng = np.random.default_rng(7)
    cands = _candidates(rng, 120, gripper.is_parallel)
    # some exactly at the center separation from another (the boundary of the rule)
    for i in range(0, 40, 4):
        u = rng.normal(size=2)
        cands[i + 1] = Candidate(
            cands[i + 1].value, cands[i].center + 0.25 * u / np.linalg.norm(u), cands[i].theta
        )
    agree, hits = 0, 0
    for i, cand in enumerate(cands):
        kept = cands[max(0, i - 9) : i]
        expected = any(rule.same(cand, k) for k in kept)
        assert rule.same_as_any(cand, kept) == expected, i
        agree += 1
        hits += expected
    assert agree == len(cands) and 0 < hits < len(cands)  # both answers occur
    assert rule.same_as_any(cands[0], []) is False
    # and the suppression keeps what the pair-by-pair rule keeps
    kept: list[Candidate] = []
    for cand in sorted(cands, key=lambda c: -c.value):
        if len(kept) < 8 and not any(rule.same(cand, k) for k in kept):
            kept.append(cand)
    assert [id(c) for c in rule.suppress(cands, 8)] == [id(c) for c in kept]
