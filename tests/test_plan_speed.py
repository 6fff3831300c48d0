"""The planner's shortcuts keep its results within their stated tolerances (issue 24)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import planargrasp as pg
import planargrasp.planning._pose_ranking as pose_ranking
from planargrasp.grasp.gripper import Gripper
from planargrasp.planning._candidates import Candidate, angle_distance, suppress
from planargrasp.planning._plan_metrics import plan_metric
from planargrasp.planning._pose_ranking import (
    SEARCH_TOLERANCE,
    NodeMaps,
    robust_candidates,
    robust_ranking,
    robust_search,
)
from planargrasp.shape.classes import load_class
from planargrasp.uncertainty.pose import PoseNoise


def _cache(splines) -> NodeMaps:
    return NodeMaps(
        splines,
        np.full(len(splines), 1 / len(splines)),
        resolution=24,
        mu=1.0,
        gripper=Gripper.independent(),
        threads=1,
        metric=None,
    )


def _count_pose_maps(monkeypatch) -> list[int]:
    """The number of centers of each map call of the pose ranking, appended as they come."""
    computed: list[int] = []
    center_maps = pose_ranking.center_maps

    def counted(splines, weights, centers, **kw):
        computed.append(len(centers))
        return center_maps(splines, weights, centers, **kw)

    monkeypatch.setattr(pose_ranking, "center_maps", counted)
    return computed


def test_a_candidate_at_the_bound_is_not_searched():
    splines = [a.spline for a in pg.synthetic_class("bottle", n=2, rng=0, size=96)]
    pose = PoseNoise(0.05)  # class units
    start = Candidate(1.0 - SEARCH_TOLERANCE / 2, np.zeros(2), np.array([np.pi / 2, -np.pi / 2]))
    cache = _cache(splines)
    out = robust_search([start], pose, cache, parallel=False, radius=0.35)
    assert out[0] is start and len(cache) == 0  # no move can gain more than the tolerance
    full = _cache(splines)
    robust_search([start], pose, full, parallel=False, radius=0.35, tolerance=0.0)
    assert len(full) > 0  # the full search probes (and computes node maps)


def _lattice_candidates(splines, n: int) -> list[Candidate]:
    centers = np.array([[x, y] for x in (-0.1, 0.0, 0.1) for y in (-0.2, 0.0, 0.2)])[:n]
    return [Candidate(0.5, c, np.array([np.pi / 2, -np.pi / 2])) for c in centers]


def test_the_ranking_stops_once_the_kept_plans_are_at_the_bound():
    splines = [a.spline for a in pg.synthetic_class("bottle", n=2, rng=0, size=96)]
    pose, cands = PoseNoise(0.05), _lattice_candidates(splines, 6)

    def distinct(cs, n):
        return suppress(cs, (0.05, 0.35), False, n)

    kw = dict(pose=pose, keep=2, suppress=distinct, parallel=False, radius=0.35)
    cache = _cache(splines)
    full = robust_candidates(cands, pose, cache, parallel=False, radius=0.35)
    # Tolerance 0: every candidate, bit for bit as robust_candidates.
    again = robust_ranking(cands, cache=_cache(splines), tolerance=0.0, **kw)
    assert [c.value for c in again] == [c.value for c in full]
    assert all(np.array_equal(a.center, b.center) for a, b in zip(again, full, strict=True))
    # Everything "at the bound" (tolerance 1): only the `keep` first are evaluated.
    short = _cache(splines)
    first = robust_ranking(cands, cache=short, tolerance=1.0, **kw)
    assert [c.value for c in first] == [c.value for c in full[:2]]
    assert len(short) < len(cache)


def test_the_metric_bound_is_its_largest_value():
    shapes = pg.ShapeSet([a.spline for a in pg.synthetic_class("bottle", n=2, rng=0, size=96)])
    rng = np.random.default_rng(0)
    assert plan_metric(shapes, pg.Metric.closure(1.0), rng=rng).upper == 1.0
    assert plan_metric(shapes, pg.Metric.closure(friction="normal:0.5,0.1"), rng=rng).upper == 1.0
    pm = plan_metric(shapes, pg.Metric.epsilon(1.0), rng=rng)
    assert pm.upper == pytest.approx(pm.quality.bound(1.0)) and pm.upper != 1.0


@pytest.mark.slow
@pytest.mark.parametrize("gripper", ["independent", "parallel"])
def test_the_search_tolerance_keeps_the_top_plan(mpeg7_dir, monkeypatch, gripper):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bottles = load_class(mpeg7_dir, "bottle")
    computed = _count_pose_maps(monkeypatch)
    search = pg.PlanSearch(n_centers=60, mc_samples=0)
    kw = dict(gripper=Gripper.from_name(gripper), top=3, rng=0, search=search, resolution=90)
    fast = pg.plan_grasps(bottles, pose=PoseNoise(1.0), **kw)
    n_fast = sum(computed)
    computed.clear()
    monkeypatch.setattr(pose_ranking, "SEARCH_TOLERANCE", 0.0)
    full = pg.plan_grasps(bottles, pose=PoseNoise(1.0), **kw)
    n_full = sum(computed)
    a, b = fast.plans[0], full.plans[0]
    # The stated guarantee: the top plan's P_pose within the tolerance of the full search's
    # (never above it: the full search only accepts moves that raise a value) ...
    assert b.probability - SEARCH_TOLERANCE <= a.probability <= b.probability + 1e-12
    # ... and, on these shapes (not a guarantee: a skipped candidate may rank first), the same
    # plan up to the distinct-plan distance (center and directions).
    separation = search.min_separation
    assert np.linalg.norm(a.center - b.center) < separation[0]
    theta_a, theta_b = np.array([a.theta1, a.theta2]), np.array([b.theta1, b.theta2])
    assert angle_distance(theta_a, theta_b, gripper == "parallel") < separation[1]
    assert n_fast <= n_full
    # The where values are not touched by the cut.
    assert np.array_equal(fast.where_values.best, full.where_values.best)
    if gripper == "independent":  # the bottles' plans at 1 px: P_pose > 1 - tolerance, so
        # the ranking and the search were cut, and every returned plan is at the bound
        assert all(p.probability >= 1 - SEARCH_TOLERANCE for p in fast.plans)
        assert n_fast < n_full


def test_known_maps_are_taken_only_at_the_same_centers():
    from planargrasp.estimators.multicenter import center_maps

    splines = [a.spline for a in pg.synthetic_class("key", n=2, rng=0, size=96)]
    jaw = Gripper.parallel()
    kw = dict(resolution=24, mu=1.0, gripper=jaw, threads=1, metric=None)
    weights = np.full(2, 0.5)
    lattice = np.array([[0.0, 0.0], [0.1, -0.05]])
    known = center_maps(splines, weights, lattice, peaks=4, keep_maps=True, **kw)
    nodes = pose_ranking.pose_nodes(PoseNoise(0.05), lattice[1], orders=(3, 3))[0]
    near = [lattice[:1] + 1e-13, -lattice[:1]]  # near lattice[0], or -0.0: not the same bits
    for other in near:
        asked = np.concatenate([nodes, other])
        seeded = NodeMaps(splines, weights, **kw)
        seeded.known(known.centers, known.maps + 0.0)
        fresh = NodeMaps(splines, weights, **kw)
        assert np.array_equal(seeded.get(asked), fresh.get(asked))  # the same maps, bit for bit
        assert seeded.reused == 1  # the middle node only (lattice[1] itself)
        assert fresh.reused == 0 and len(seeded) == len(fresh) == len(asked)
    seeded = NodeMaps(splines, weights, **kw)
    seeded.known(known.centers, known.maps)
    assert np.array_equal(seeded.get(lattice), known.maps) and seeded.reused == 2


@pytest.mark.parametrize("name", ["bottle", "key"])
def test_the_jaw_reuses_its_lattice_maps_with_the_same_plans(monkeypatch, name):
    shapes = pg.synthetic_class(name, n=3, rng=1, size=96)
    computed = _count_pose_maps(monkeypatch)
    kw = dict(gripper=Gripper.parallel(), top=3, rng=0, resolution=60, pose=PoseNoise(1.0))
    kw["search"] = pg.PlanSearch(n_centers=40, mc_samples=0)
    seeded = pg.plan_grasps(shapes, **kw)
    n_seeded, computed[:] = sum(computed), []
    monkeypatch.setattr(NodeMaps, "known", lambda self, centers, maps: None)
    plain = pg.plan_grasps(shapes, **kw)
    assert n_seeded < sum(computed)  # the ranked candidates' middle nodes were not recomputed
    assert len(seeded.plans) == len(plain.plans)
    for a, b in zip(seeded.plans, plain.plans, strict=True):
        assert a.probability == b.probability and a.theta1 == b.theta1
        assert np.array_equal(a.center, b.center)
    assert np.array_equal(seeded.where_values.best, plain.where_values.best)
